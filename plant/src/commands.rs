//! Where the plant's inputs come from each step: Command k, the last command held while the chain
//! is silent (the graduated watchdog, `plant::watchdog`), or the plant's own failsafe law
//! (`model::failsafe`) when the silence lasts, a peer is dead or its command is rejected.
//!
//! | situation                                   | inputs over step k           | State flags        |
//! |---------------------------------------------|------------------------------|--------------------|
//! | valid Command k                             | Command k                    | -                  |
//! | Command k late (realtime) / lost (lockstep), silence ≤ watchdog.hold_ms | last command (zero-order) | COMMAND_HELD/LOST |
//! | silence past watchdog.hold_ms               | last command (zero-order)    | COMMAND_HELD/LOST, PEER_SILENT |
//! | silence from watchdog.failsafe_ms on        | failsafe                     | FAILSAFE, PEER_SILENT |
//! | Command k garbled, flagged rejected, or a Command of a step ahead | last command (as lost) | COMMAND_LOST, INPUT_REJECTED |
//! | controller / supervisor process dead        | failsafe at once, until a valid command | FAILSAFE, CONTROLLER_LOST / SUPERVISOR_LOST |
//!
//! Lockstep waits for an alive peer however slow it is (deterministic), in slices of
//! `--lockstep-timeout-ms`; after each slice it checks the peers' nodes, so a dead peer is
//! detected at the step it failed to serve. Once a peer is known dead the plant never waits for
//! it again, in either mode: realtime steps keep their deadlines, lockstep steps run at once.
//! (The one wait left is lockstep's for a restarted controller, `--await-restart`.) Every
//! blocking wait goes through `CommandSource::wait_until`, which counts the steps that waited
//! on a peer already known dead (`dead_peer_waits`, 0 by design, in report.json).

use crate::error::PlantError;
use crate::pacing::StepClock;
use bus::process::{PeerWatch, ProcessArgs, StopFlag, TimingMode};
use bus::{
    chain_flags, clock, state_flags, Bus, BusError, CommandMsg, Receiver, Role, StateMsg,
    StepTiming, WaitStrategy,
};
use model::params::Params;
use model::signals::{flags, Pose};
use plant::watchdog::{Verdict, Watchdog, WatchdogLimits};
use scenario::Scenario;
use std::time::Duration;

/// How long a lockstep plant waits for a restarted controller (`--await-restart`).
const RESTART_WAIT: Duration = Duration::from_secs(10);
/// How long a lockstep plant waits for a resampled Command (the chain answers in microseconds;
/// a lost one leaves the step's inputs as they were).
const RESAMPLE_WAIT: Duration = Duration::from_secs(2);

/// What arrived for step k. Lives on the stack for one step; boxing the Command (clippy's
/// large_enum_variant) would allocate on the loop's path at every step.
#[allow(clippy::large_enum_variant)]
enum Input {
    Command(CommandMsg),
    /// Realtime: the deadline passed without Command k.
    Late,
    /// Lockstep: the controller reported Command k sent, it never arrived.
    Lost,
    /// Command k came and is not applied: it counts as lost (held, then the watchdog).
    Rejected(Rejection),
    PeerDead(Role),
}

/// Why a Command that came for step k is not applied.
#[derive(Clone, Copy, Debug)]
enum Rejection {
    /// It fails the protocol's check (`CommandMsg::validate`): NaN, out of range, version...
    Invalid(bus::Invalid),
    /// Its sequence number is ahead of the step (no chain can answer a State not yet sent).
    Ahead(u64),
    /// The controller flagged it rejected (it could not compute on its inputs).
    Upstream,
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::Invalid(why) => write!(f, "{why}"),
            Rejection::Ahead(seq) => write!(f, "its seq {seq} is ahead of the step"),
            Rejection::Upstream => f.write_str("the controller flagged it rejected"),
        }
    }
}

/// The plant's failsafe law and since when it is engaged.
struct Failsafe {
    params: Params,
    since: Option<f64>,
    cause: u32,
}

impl Failsafe {
    fn engage(&mut self, t: f64, cause: u32) {
        self.since.get_or_insert(t);
        self.cause |= cause;
    }

    fn release(&mut self) {
        self.since = None;
        self.cause = 0;
    }

    fn inputs(&self, pose: &Pose, t: f64) -> (f64, f64) {
        let since = self.since.map_or(0.0, |t0| t - t0);
        model::failsafe::failsafe(&self.params, pose, since)
    }
}

pub struct CommandSource {
    rx: Receiver<CommandMsg>,
    controller: PeerWatch,
    supervisor: PeerWatch,
    mode: TimingMode,
    wait: WaitStrategy,
    slice: Duration,
    u_m_max: f64,
    u_f_max: f64,
    await_restart: bool,
    /// The graduated watchdog on silences of a live chain (the scenario's `[watchdog]`).
    watchdog: Watchdog,
    failsafe: Failsafe,
    /// A peer whose node was found dead (until a process of that role announces READY again).
    dead: Option<Role>,
    held: (f64, f64),
    last_flags: u32,
    applied_seq: u64,
    /// The Command the last `next` or `resample` applied (its seq; None: held, lost, failsafe).
    fresh: Option<u64>,
    /// Command k as received this step (applied or rejected), for the log services.
    received: Option<CommandMsg>,
    /// Commands of earlier steps that arrived during this one (too late to apply), for the log
    /// services: the trace rows of their steps still get their Mode and Command.
    late: LateCommands,
    timing: StepTiming,
    step_flags: u32,
    /// The controller's busy-poll order watch (`bus::yield_order`), as of the last Command:
    /// steps out of order and draws, passed on in each State.
    order: (u64, u64),
    compute_ns: i64,
    deadline_misses: u64,
    /// Steps whose inputs waited on a peer already known dead (0 by design).
    dead_peer_waits: u64,
    late_commands: u64,
    rejected_commands: u64,
}

/// The ports of a [`CommandSource`]: opened before the scenario is read (a pre-started plant
/// opens them, then holds at its gate).
pub struct CommandPorts {
    rx: Receiver<CommandMsg>,
    controller: PeerWatch,
    supervisor: PeerWatch,
}

impl CommandPorts {
    pub fn open(bus: &Bus) -> Result<CommandPorts, BusError> {
        Ok(CommandPorts {
            rx: bus.command().and_then(|t| t.receiver(bus::LOOP_BUFFER))?,
            controller: PeerWatch::new(bus, Role::Controller)?,
            supervisor: PeerWatch::new(bus, Role::Supervisor)?,
        })
    }
}

impl CommandPorts {
    /// Forget the run before (a resident plant's next run, `--resident`).
    pub fn reset(&mut self) -> Result<(), BusError> {
        self.rx.discard_queued()?;
        self.controller.reset()?;
        self.supervisor.reset()
    }
}

impl CommandSource {
    /// The ports back, for the next run of a resident plant.
    pub fn into_ports(self) -> CommandPorts {
        CommandPorts {
            rx: self.rx,
            controller: self.controller,
            supervisor: self.supervisor,
        }
    }

    pub fn new(
        ports: CommandPorts,
        args: &ProcessArgs,
        scenario: &Scenario,
        await_restart: bool,
    ) -> Result<CommandSource, PlantError> {
        Ok(CommandSource {
            rx: ports.rx,
            controller: ports.controller,
            supervisor: ports.supervisor,
            mode: args.mode,
            wait: args.wait,
            slice: Duration::from_millis(args.lockstep_timeout_ms.max(1)),
            u_m_max: scenario.vehicle.u_M_max,
            u_f_max: scenario.vehicle.u_F_max,
            await_restart,
            watchdog: Watchdog::new(
                WatchdogLimits {
                    hold_ms: scenario.watchdog.hold_ms,
                    failsafe_ms: scenario.watchdog.failsafe_ms,
                },
                args.rate.unwrap_or(scenario.sim.rate),
            )?,
            failsafe: Failsafe {
                params: scenario.params(),
                since: None,
                cause: 0,
            },
            dead: None,
            held: (scenario.initial.u_m, 0.0),
            last_flags: 0,
            applied_seq: u64::MAX,
            fresh: None,
            received: None,
            late: LateCommands::default(),
            timing: StepTiming::default(),
            step_flags: 0,
            order: (0, 0),
            compute_ns: -1,
            deadline_misses: 0,
            dead_peer_waits: 0,
            late_commands: 0,
            rejected_commands: 0,
        })
    }

    /// Command k again, resampled at a contact inside step k (the plant published a RESAMPLE
    /// State at the contact): the inputs for the rest of the step. Lockstep waits for it (up to
    /// RESAMPLE_WAIT, or until a peer is found dead); realtime until the step's command deadline.
    /// Without it the inputs already applied over the step stand; nothing counts as a miss, and
    /// the step's chain timing stays that of its first Command.
    pub fn resample(
        &mut self,
        k: u64,
        clock: &StepClock,
        pose: &Pose,
        t: f64,
        stop: &StopFlag,
    ) -> Result<(f64, f64), BusError> {
        self.fresh = None;
        let applied = if self.failsafe.since.is_some() {
            self.failsafe.inputs(pose, t)
        } else {
            self.held
        };
        if self.dead.is_some() {
            return Ok(applied);
        }
        let deadline = match self.mode {
            TimingMode::Lockstep => clock::now_ns() + RESAMPLE_WAIT.as_nanos() as u64,
            TimingMode::Realtime => clock.command_deadline(k),
        };
        let timing = self.timing;
        self.received = None;
        self.late.clear();
        let mut got = None;
        while got.is_none() && clock::now_ns() < deadline && !stop.stopped() {
            let until = deadline.min(clock::now_ns() + self.slice.as_nanos() as u64);
            match self.wait_until(until)? {
                Some(cmd) if cmd.header.seq == k && cmd.flags & chain_flags::RESAMPLE != 0 => {
                    got = self.classify(cmd, k);
                }
                Some(cmd) if cmd.header.seq < k => {
                    self.late_commands += 1;
                    self.late.push(cmd);
                }
                Some(_) => {}
                None if self.dead_peer(k).is_some() => break,
                None => {}
            }
        }
        self.timing = timing;
        Ok(match got {
            Some(input @ (Input::Command(_) | Input::Rejected(_))) => self.apply(input, k, pose, t),
            _ => applied,
        })
    }

    /// The run ends at step k and Command k did not come by its deadline: wait up to `timeout`
    /// more for it (nothing depends on its timing now), so that the log, and the trace's last row,
    /// still get the terminal step's Mode and Command. Not applied, not counted.
    pub fn await_terminal(
        &mut self,
        k: u64,
        timeout: Duration,
        stop: &StopFlag,
    ) -> Result<(), BusError> {
        let give_up = clock::now_ns() + timeout.as_nanos() as u64;
        while self.received.is_none() && self.dead.is_none() && !stop.stopped() {
            match self.wait_until(give_up)? {
                Some(cmd) if cmd.header.seq == k => self.received = Some(cmd),
                Some(cmd) if cmd.header.seq < k => self.late.push(cmd),
                Some(_) => {}
                None => break,
            }
        }
        Ok(())
    }

    /// Command k as it arrived in the last `next` or `resample` (None: none came for step k).
    pub fn received(&self) -> Option<&CommandMsg> {
        self.received.as_ref()
    }

    /// Commands of earlier steps that arrived during the last `next` or `resample`, too late.
    pub fn late(&self) -> &[CommandMsg] {
        self.late.as_slice()
    }

    /// The Command the last `next` or `resample` applied, by seq (None: it held the last one,
    /// or the failsafe flies).
    pub fn fresh(&self) -> Option<u64> {
        self.fresh
    }

    /// Does the plant's failsafe law fly?
    pub fn failsafe_flying(&self) -> bool {
        self.failsafe.since.is_some()
    }

    /// Did the supervisor declare the mission done (forwarded in the last command)?
    pub fn mission_done(&self) -> bool {
        self.last_flags & flags::MISSION_DONE != 0
    }

    /// The failsafe flies because a peer is dead and no restart is awaited: once the vehicle is
    /// down, the run ends.
    pub fn failsafe_for_good(&self) -> bool {
        self.dead.is_some() && self.failsafe.since.is_some() && !self.await_restart
    }

    /// The inputs to hold over step k, taken at pose `pose` and time `t` (for the failsafe).
    pub fn next(
        &mut self,
        k: u64,
        clock: &StepClock,
        pose: &Pose,
        t: f64,
        stop: &StopFlag,
    ) -> Result<(f64, f64), BusError> {
        self.step_flags = 0;
        self.timing = StepTiming::default();
        self.received = None;
        self.fresh = None;
        self.late.clear();
        let input = match (self.mode, self.dead) {
            (TimingMode::Lockstep, None) => self.wait_lockstep(k, stop)?,
            (TimingMode::Lockstep, Some(role)) => self.poll_while_dead(k, role, stop)?,
            (TimingMode::Realtime, _) => self.wait_realtime(k, clock)?,
        };
        Ok(self.apply(input, k, pose, t))
    }

    /// Read the peers' heartbeats (after each step): a process of a dead role that announced
    /// READY rejoined; wait for its commands again.
    pub fn watch_peers(&mut self) {
        let controller_back = self.controller.poll();
        let supervisor_back = self.supervisor.poll();
        match self.dead {
            Some(Role::Controller) if controller_back => self.dead = None,
            Some(Role::Supervisor) if supervisor_back => self.dead = None,
            _ => {}
        }
    }

    fn wait_lockstep(&mut self, k: u64, stop: &StopFlag) -> Result<Input, BusError> {
        loop {
            let until = clock::now_ns() + self.slice.as_nanos() as u64;
            if let Some(cmd) = self.wait_until(until)? {
                if let Some(input) = self.classify(cmd, k) {
                    return Ok(input);
                }
                continue;
            }
            if stop.stopped() {
                return Ok(Input::Late);
            }
            self.controller.poll();
            if self.controller.handled(k) {
                // Command k was published before the beat that reports it: it is lost.
                return Ok(self.take_pending(k).unwrap_or(Input::Lost));
            }
            if let Some(role) = self.dead_peer(k) {
                return Ok(self.take_pending(k).unwrap_or(Input::PeerDead(role)));
            }
        }
    }

    /// Lockstep with a dead peer: no waiting, except for a controller restart when asked to.
    fn poll_while_dead(&mut self, k: u64, role: Role, stop: &StopFlag) -> Result<Input, BusError> {
        if role == Role::Controller && self.await_restart {
            let deadline = clock::now_ns() + RESTART_WAIT.as_nanos() as u64;
            while !self.controller.poll() && clock::now_ns() < deadline && !stop.stopped() {
                std::thread::sleep(Duration::from_micros(500));
            }
            if clock::now_ns() < deadline && !stop.stopped() {
                self.dead = None;
            }
        }
        Ok(self.take_pending(k).unwrap_or(Input::PeerDead(role)))
    }

    /// Realtime: Command k until its deadline, or, with a peer known dead, only what is already
    /// buffered (a restarted controller's first Command): the step keeps its deadline.
    fn wait_realtime(&mut self, k: u64, clock: &StepClock) -> Result<Input, BusError> {
        if let Some(role) = self.dead {
            return Ok(self.take_pending(k).unwrap_or(Input::PeerDead(role)));
        }
        let deadline = clock.command_deadline(k);
        while let Some(cmd) = self.wait_until(deadline)? {
            if let Some(input) = self.classify(cmd, k) {
                return Ok(input);
            }
        }
        Ok(match self.dead_peer(k) {
            Some(role) => Input::PeerDead(role),
            None => {
                self.deadline_misses += 1;
                Input::Late
            }
        })
    }

    /// The one blocking wait for a Command (every mode and phase of a step goes through it):
    /// it counts the waits on a peer already known dead, which the loop never does.
    fn wait_until(&mut self, until_ns: u64) -> Result<Option<CommandMsg>, BusError> {
        if self.dead.is_some() && clock::now_ns() < until_ns {
            self.dead_peer_waits += 1;
        }
        self.rx.recv_until(until_ns, self.wait)
    }

    /// Command k if it is already buffered (without waiting).
    fn take_pending(&mut self, k: u64) -> Option<Input> {
        while let Ok(Some(cmd)) = self.rx.try_recv() {
            if let Some(input) = self.classify(cmd, k) {
                return Some(input);
            }
        }
        None
    }

    /// Command of step `k`: an input; of an earlier step (late, or a duplicate): discarded,
    /// never applied out of order; of a later step: rejected (counts as Command k lost).
    fn classify(&mut self, cmd: CommandMsg, k: u64) -> Option<Input> {
        let seq = cmd.header.seq;
        if seq < k {
            self.late_commands += 1;
            self.late.push(cmd);
            if self.mode == TimingMode::Lockstep {
                // Lockstep waited for every Command: one of an earlier step is a duplicate or
                // an answer to the wrong Mode, never a slow one.
                eprintln!("dfav-plant: step {k}: a Command of step {seq} came (a duplicate, or for a step already past): not applied");
            }
            return None;
        }
        if seq > k {
            return Some(Input::Rejected(Rejection::Ahead(seq)));
        }
        let received = clock::now_ns();
        self.timing = chain_timing(&cmd, received);
        self.received = Some(cmd);
        self.order = (cmd.steps_out_of_order, cmd.order_redraws);
        if let Err(why) = cmd.validate(self.u_m_max, self.u_f_max) {
            return Some(Input::Rejected(Rejection::Invalid(why)));
        }
        if cmd.flags & chain_flags::REJECTED != 0 {
            return Some(Input::Rejected(Rejection::Upstream));
        }
        Some(Input::Command(cmd))
    }

    /// A dead controller or supervisor (iceoryx2 node state), remembered until it rejoins.
    /// A peer gone before it handled step `k`. The supervisor ends right after its terminal
    /// Mode k (its DONE beat): the controller still owes Command k, so that exit is no death
    /// for step k. A controller's DONE comes after its Command k, which is then in the buffer.
    fn dead_peer(&mut self, k: u64) -> Option<Role> {
        if self.dead.is_some() {
            return self.dead;
        }
        if !self.controller.alive() {
            self.dead = Some(Role::Controller);
            return self.dead;
        }
        // No peer is known dead here, so a rejoin this poll may report changes nothing.
        self.supervisor.poll();
        if !self.supervisor.finished(k) && !self.supervisor.alive() {
            self.dead = Some(Role::Supervisor);
            return self.dead;
        }
        None
    }

    /// Turn what arrived into the inputs of the step, with the failsafe where the table says.
    fn apply(&mut self, input: Input, k: u64, pose: &Pose, t: f64) -> (f64, f64) {
        match input {
            Input::Command(cmd) => {
                self.failsafe.release();
                self.watchdog.fresh();
                self.applied_seq = cmd.header.seq;
                self.fresh = Some(cmd.header.seq);
                self.last_flags = cmd.flags;
                self.held = (cmd.u_m_cmd, cmd.u_f);
                return self.held;
            }
            Input::Late | Input::Lost | Input::Rejected(_) => {
                self.step_flags |= match input {
                    Input::Late => state_flags::COMMAND_HELD,
                    Input::Lost => state_flags::COMMAND_LOST,
                    _ => state_flags::COMMAND_LOST | state_flags::INPUT_REJECTED,
                };
                if let Input::Rejected(why) = input {
                    self.rejected_commands += 1;
                    eprintln!("dfav-plant: step {k} (t = {t:.4}): Command rejected ({why}): not applied, counted as lost (the last command is held)");
                }
                match self.watchdog.missed() {
                    Verdict::Fresh | Verdict::Hold => {}
                    Verdict::Silent => self.step_flags |= state_flags::PEER_SILENT,
                    Verdict::Failsafe => self.failsafe.engage(t, state_flags::PEER_SILENT),
                }
            }
            Input::PeerDead(role) => {
                let cause = match role {
                    Role::Supervisor => state_flags::SUPERVISOR_LOST,
                    _ => state_flags::CONTROLLER_LOST,
                };
                if self.failsafe.cause & cause == 0 {
                    eprintln!(
                        "dfav-plant: the {} is dead at t = {t:.4}: failsafe",
                        role.name()
                    );
                }
                self.failsafe.engage(t, cause);
            }
        }
        if self.failsafe.since.is_some() {
            self.step_flags |= state_flags::FAILSAFE | self.failsafe.cause;
            return self.failsafe.inputs(pose, t);
        }
        self.held
    }

    /// A what-if integrates `inputs`, recorded, in place of what [`next`](Self::next) or
    /// [`resample`](Self::resample) returned: they are what a hold holds, and a MISSION_DONE
    /// the seat forwarded does not end the run before the recorded one ended.
    pub fn replayed(&mut self, inputs: (f64, f64)) {
        self.held = inputs;
        self.last_flags &= !flags::MISSION_DONE;
    }

    /// Integration time of the last step (ns).
    pub fn record_compute(&mut self, ns: u64) {
        self.compute_ns = ns as i64;
    }

    /// Fill the timing, flags and counters of the step that produced `msg`.
    pub fn annotate(&self, msg: &mut StateMsg, clock: &StepClock) {
        msg.applied_command_seq = self.applied_seq;
        msg.timing = self.timing;
        msg.timing.wake_jitter_ns = clock.last_wake_jitter_ns();
        msg.timing.plant_compute_ns = self.compute_ns;
        msg.deadline_misses = self.deadline_misses;
        msg.dead_peer_waits = self.dead_peer_waits;
        msg.late_commands = self.late_commands;
        msg.rejected_commands = self.rejected_commands;
        (msg.steps_out_of_order, msg.order_redraws) = self.order;
        msg.flags |= self.step_flags;
    }
}

/// The late Commands of one step, in arrival order, without allocating: as many as the plant's
/// Command subscriber buffers (after a stall of the chain they arrive in a burst).
struct LateCommands {
    commands: [CommandMsg; bus::LOOP_BUFFER],
    len: usize,
}

impl Default for LateCommands {
    fn default() -> Self {
        LateCommands {
            commands: [CommandMsg::default(); bus::LOOP_BUFFER],
            len: 0,
        }
    }
}

impl LateCommands {
    fn push(&mut self, cmd: CommandMsg) {
        if self.len < self.commands.len() {
            self.commands[self.len] = cmd;
            self.len += 1;
        }
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    fn as_slice(&self) -> &[CommandMsg] {
        &self.commands[..self.len]
    }
}

/// Per-hop latencies from the stamps a Command carries.
fn chain_timing(cmd: &CommandMsg, received_ns: u64) -> StepTiming {
    let d = |a: u64, b: u64| if b >= a && a > 0 { (b - a) as i64 } else { -1 };
    StepTiming {
        hop_state_ns: d(cmd.state_stamp_ns, cmd.state_recv_ns),
        supervisor_compute_ns: d(cmd.state_recv_ns, cmd.mode_stamp_ns),
        hop_mode_ns: d(cmd.mode_stamp_ns, cmd.mode_recv_ns),
        controller_compute_ns: d(cmd.mode_recv_ns, cmd.header.stamp_ns),
        hop_command_ns: d(cmd.header.stamp_ns, received_ns),
        loop_ns: d(cmd.state_stamp_ns, received_ns),
        wake_jitter_ns: -1,
        plant_compute_ns: -1,
    }
}
