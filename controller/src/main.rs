//! dfav-controller: the continuous control laws. Each step: wait for Mode k, read State k,
//! compute (u_M, u_F) for the law the supervisor selected, publish Command k. It can start
//! mid-run (a restart): it waits for the next Mode and continues from there. A Mode or State
//! that fails validation is never computed on: Command k is zero and flagged MODE_REJECTED, which
//! sends the plant to its failsafe for that step. In busy-poll it also keeps the core it shares
//! with the plant and the supervisor in the loop's round-robin order (`bus::yield_order`).

use bus::applied::{AppliedInputs, Replay};
use bus::process::{
    announce_ready_until_first, fail, Dropper, Heartbeat, PeerWatch, ProcessArgs, StopFlag,
    TimingMode,
};
use bus::yield_order::{OrderAction, YieldOrder};
use bus::{
    chain_flags, clock, life, Bus, BusError, CommandMsg, ModeMsg, Receiver, Role, Sender, StateMsg,
};
use clap::Parser;
use controller::step::{rejected_command, Rejected, SeatLaw};
use model::signals::Law;
use scenario::Scenario;
use std::process::ExitCode;
use std::time::Duration;

mod process_error;
use process_error::ProcessError;

#[derive(Parser)]
#[command(
    name = "dfav-controller",
    about = "dfav controller process (continuous control laws)"
)]
struct Cli {
    #[command(flatten)]
    common: ProcessArgs,
    /// Fault injection: publish one Command with a NaN thrust at the first step with t >= T.
    #[arg(long, value_name = "T")]
    corrupt_command_at: Option<f64>,
    /// Fault injection: publish no Command for the steps with t in [T, T + MS/1000), while
    /// alive and reporting each step handled (a silent seat).
    #[arg(long, value_name = "T:MS", value_parser = parse_mute)]
    mute: Option<(f64, f64)>,
    /// Fault injection: busy-poll's order watch judges every step out of order, as if no draw
    /// ever restored the core's round-robin, so that it falls back to waiting for Mode by event
    /// after `bus::yield_order::FALLBACK_STEPS` steps.
    #[arg(long)]
    order_stuck: bool,
    /// Replay (`dfav replay`): answer each step with the inputs the plant applied in the run
    /// whose trace.csv this is, instead of computing the law.
    #[arg(long, value_name = "TRACE_CSV")]
    replay: Option<std::path::PathBuf>,
}

fn parse_mute(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("--mute {s}: expected T:MS (sim time in s, duration in ms)");
    let (t, ms) = s.split_once(':').ok_or_else(bad)?;
    let t: f64 = t.parse().map_err(|_| bad())?;
    let ms: f64 = ms.parse().map_err(|_| bad())?;
    if !(t.is_finite() && t >= 0.0 && ms.is_finite() && ms > 0.0) {
        return Err(bad());
    }
    Ok((t, t + ms / 1000.0))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail("dfav-controller", e),
    }
}

/// Every run the gate opens to (one, unless `--resident`).
fn run(cli: &Cli) -> Result<(), ProcessError> {
    let args = &cli.common;
    bus::process::report_options("dfav-controller", &args.apply_process_options());
    let stop = StopFlag::install();
    let bus = Bus::join(&args.run_id, Role::Controller)?;
    // The ports need nothing of the scenario: a pre-started process opens them, then holds.
    let mut ports = Ports::open(&bus)?;
    let mut gate = args.gate();
    while let Some(opened) = gate.pass("dfav-controller", args, &stop, || ports.reset())? {
        ports = run_once(cli, &opened.scenario, ports, &stop)?;
    }
    Ok(())
}

/// One run of `scenario` on `ports`, to its terminal step; the ports for the next.
fn run_once(
    cli: &Cli,
    scenario: &std::path::Path,
    ports: Ports,
    stop: &StopFlag,
) -> Result<Ports, ProcessError> {
    let args = &cli.common;
    let scenario = Scenario::load(scenario)?;
    let mut node = ControllerNode::new(ports, cli, &scenario)?;
    // Started mid-run (a restart): the first Mode that arrives is the step we rejoin at.
    let mut first = Some(announce_ready_until_first(
        &node.ports.modes,
        &mut node.ports.heartbeat,
        args.wait,
        stop,
        STARTUP,
    )?);
    let slice = args.peer_wait_slice();

    loop {
        let next = match first.take() {
            Some(m) => Some(m),
            None => {
                let wait = node.order.wait(args.wait);
                node.ports
                    .heartbeat
                    .recv_beating(&node.ports.modes, slice, wait)?
            }
        };
        let done = match next {
            Some(mode) => node.on_mode(&mode)?,
            None if stop.stopped() => return Err(ProcessError::Stopped),
            None => node.on_silence(args.mode)?,
        };
        if done {
            return Ok(node.ports);
        }
    }
}

/// The controller's ports.
struct Ports {
    states: Receiver<StateMsg>,
    modes: Receiver<ModeMsg>,
    commands: Sender<CommandMsg>,
    heartbeat: Heartbeat,
    supervisor: PeerWatch,
    plant: PeerWatch,
}

impl Ports {
    fn open(bus: &Bus) -> Result<Ports, BusError> {
        Ok(Ports {
            states: bus.state().and_then(|t| t.receiver_polled(16))?,
            modes: bus.mode().and_then(|t| t.receiver(16))?,
            commands: bus.command().and_then(|t| t.sender())?,
            heartbeat: Heartbeat::new(bus)?,
            supervisor: PeerWatch::new(bus, Role::Supervisor)?,
            plant: PeerWatch::new(bus, Role::Plant)?,
        })
    }
}

impl Ports {
    /// Forget what is left of the run before (nothing publishes while this one is held).
    fn reset(&mut self) -> Result<(), BusError> {
        self.states.discard_queued()?;
        self.modes.discard_queued()?;
        self.supervisor.reset()?;
        self.plant.reset()
    }
}

/// The controller's ports and what it holds between steps.
struct ControllerNode {
    law: SeatLaw,
    h: f64,
    ports: Ports,
    drop: Dropper,
    corrupt_at: Option<f64>,
    /// Sim-time window [from, to) in which no Command is published (`--mute`).
    mute: Option<(f64, f64)>,
    /// How long a State may trail its Mode before it counts as lost (lockstep: long; realtime:
    /// one period).
    state_wait: Duration,
    wait: bus::WaitStrategy,
    timing: TimingMode,
    /// Busy-poll on a shared core: the round-robin's watch, and the realtime period it draws in.
    order: YieldOrder,
    period_ns: Option<u64>,
    /// Latest State used (held when one is lost).
    state: Option<StateMsg>,
    /// `--replay`: the recorded inputs that answer each Mode.
    replay: Option<Replay>,
}

impl ControllerNode {
    fn new(ports: Ports, cli: &Cli, scenario: &Scenario) -> Result<Self, ProcessError> {
        let h = 1.0 / cli.common.rate.unwrap_or(scenario.sim.rate);
        let period = Duration::from_secs_f64(h);
        let realtime = cli.common.mode == TimingMode::Realtime;
        Ok(ControllerNode {
            law: SeatLaw::new(scenario, h)?,
            h,
            ports,
            drop: Dropper::new(cli.common.drop_every),
            corrupt_at: cli.corrupt_command_at,
            mute: cli.mute,
            state_wait: if realtime {
                period
            } else {
                Duration::from_millis(500)
            },
            wait: cli.common.wait,
            timing: cli.common.mode,
            order: if cli.order_stuck {
                YieldOrder::new(cli.common.wait).stuck()
            } else {
                YieldOrder::new(cli.common.wait)
            },
            period_ns: realtime.then_some(period.as_nanos() as u64),
            state: None,
            replay: match &cli.replay {
                None => None,
                Some(f) => {
                    let text =
                        std::fs::read_to_string(f).map_err(|source| ProcessError::ReplayRead {
                            path: f.clone(),
                            source,
                        })?;
                    let inputs = AppliedInputs::from_trace(&text, &f.display().to_string())?;
                    Some(Replay::new(inputs, None))
                }
            },
        })
    }

    /// Command k: the law's, or under `--replay` the recorded inputs of the segment of step k
    /// this Mode opens (a resampled Mode k: the next segment after a contact).
    fn command_for(&mut self, mode: &ModeMsg, received: u64) -> CommandMsg {
        let Some(replay) = self.replay.as_mut() else {
            return self.computed(mode, received);
        };
        let k = mode.header.seq;
        let (u_m_cmd, u_f) = replay.answer(k, mode.flags & chain_flags::RESAMPLE != 0);
        // State k still has to be read: the terminal step is known by it.
        if let Err(why) = self.inputs_for(mode) {
            eprintln!("dfav-controller: step {k}: {why} (replayed all the same)");
        }
        let a = model::signals::Actuation {
            law: Law::from_u32(mode.law).unwrap_or(Law::Off),
            ..Default::default()
        };
        let mut command = CommandMsg::from_actuation(k, mode, received, clock::now_ns(), &a);
        command.u_m_cmd = u_m_cmd;
        command.u_f = u_f;
        // The recorded run ended where it ended: the stock supervisor that follows the replay
        // does not end it earlier (its own run may have had another supervisor).
        command.flags &= !model::signals::flags::MISSION_DONE;
        command
    }

    /// Mode k: compute and publish Command k. Returns true once the terminal step is handled.
    fn on_mode(&mut self, mode: &ModeMsg) -> Result<bool, BusError> {
        let received = clock::now_ns();
        let k = mode.header.seq;
        let mut command = self.command_for(mode, received);
        command.steps_out_of_order = self.order.steps_out_of_order;
        command.order_redraws = self.order.redraws;
        command.order_flags = self.order.flags();
        command.header.stamp_ns = clock::now_ns();
        let terminal = self
            .state
            .is_some_and(|s| s.header.seq == k && s.is_terminal());
        let muted = self.mute.is_some_and(|(from, to)| {
            let t = self.state.map_or(f64::NAN, |s| s.t);
            t >= from - 0.5 * self.h && t < to - 0.5 * self.h
        });
        if terminal || (!self.drop.drop_this() && !muted) {
            self.ports.commands.send(&command)?;
        }
        self.ports.heartbeat.handled_deferred(k, self.timing);
        if terminal {
            self.ports.heartbeat.beat(life::DONE, k);
        }
        if !terminal && mode.flags & chain_flags::MODE_LOST == 0 {
            // Off the loop's path (Command k is out): busy-poll may sleep here to draw the core's
            // round-robin again.
            let last_poll = self.ports.modes.last_empty_poll_ns();
            let action = self
                .order
                .after_command(mode.state_stamp_ns, last_poll, self.period_ns);
            if action == OrderAction::FellBack {
                eprintln!(
                    "dfav-controller: step {k}: busy-poll order: {} draws in a row failed to restore the loop's round-robin ({} steps out of order); waiting for Mode by event from here on",
                    bus::yield_order::FALLBACK_AFTER,
                    self.order.steps_out_of_order
                );
            }
        }
        Ok(terminal)
    }

    /// Command k from the control law (or a rejected one when Mode k or State k is unusable).
    fn computed(&mut self, mode: &ModeMsg, received: u64) -> CommandMsg {
        let k = mode.header.seq;
        match self.inputs_for(mode) {
            Ok((state, extra)) => {
                let mut c = self.law.compute(mode, &state, extra, received);
                self.corrupt_if_due(&mut c, state.t);
                c
            }
            Err(why) => {
                eprintln!("dfav-controller: step {k}: {why}; zero inputs, flagged for the plant's failsafe");
                rejected_command(k, mode, received)
            }
        }
    }

    /// The State and the flags to compute Command k with: Mode k and State k both valid; a
    /// missing State k (lost) is replaced by the last one.
    fn inputs_for(&mut self, mode: &ModeMsg) -> Result<(StateMsg, u32), InputsError> {
        let k = mode.header.seq;
        self.law.accept_mode(mode)?;
        // State k was published before Mode k, but iceoryx2 delivers a sample to its subscribers
        // one after the other: a plant preempted inside that send may have reached the supervisor
        // and not yet us. So wait for it (briefly); only then count it lost.
        let upstream_lost = mode.flags & chain_flags::STATE_LOST != 0;
        let wait_ns = if upstream_lost {
            0
        } else {
            self.state_wait.as_nanos() as u64
        };
        let give_up = clock::now_ns() + wait_ns;
        // A resampled Mode k needs the resample State k (the contact), not the step's first.
        while self
            .state
            .is_none_or(|s| bus::seat_pairing::is_behind(mode, &s))
        {
            let next = match self.ports.states.try_recv()? {
                Some(s) => Some(s),
                None if clock::now_ns() < give_up => {
                    self.ports.states.recv_until(give_up, self.wait)?
                }
                None => None,
            };
            match next {
                Some(s) => self.state = Some(s),
                None => break,
            }
        }
        Ok(SeatLaw::pair_state(k, self.state)?)
    }

    /// No Mode for a while. In lockstep, a Mode the supervisor reports published but that never
    /// arrived was lost: Command k is computed with the last decision.
    fn on_silence(&mut self, mode: TimingMode) -> Result<bool, BusError> {
        self.ports.supervisor.poll();
        let last = self.law.last_mode();
        let expected = last.map_or(0, |m| m.header.seq + 1);
        match last {
            Some(mut held)
                if mode == TimingMode::Lockstep && self.ports.supervisor.handled(expected) =>
            {
                if let Some(m) = self.ports.modes.try_recv()? {
                    return self.on_mode(&m);
                }
                eprintln!("dfav-controller: Mode {expected} lost; last decision held");
                held.header.seq = expected;
                held.flags |= chain_flags::MODE_LOST;
                return self.on_mode(&held);
            }
            _ => {}
        }
        // The plant's heartbeat names its pid: then liveness is a /proc read, not iceoryx2's
        // Node::list (milliseconds and ~10 000 allocations, which a loaded VM can ill afford).
        self.ports.plant.poll();
        if !self.ports.plant.alive() {
            eprintln!("dfav-controller: the plant is gone: nothing left to control");
            return Ok(true);
        }
        Ok(false)
    }

    /// Fault injection: one Command with a NaN thrust at the first step with t >= T.
    fn corrupt_if_due(&mut self, c: &mut CommandMsg, t: f64) {
        if self.corrupt_at.is_some_and(|at| t >= at - 0.5 * self.h) {
            eprintln!(
                "dfav-controller: injecting a corrupt Command {} (u_M = NaN) at t = {t:.4}",
                c.header.seq
            );
            c.u_m_cmd = f64::NAN;
            self.corrupt_at = None;
        }
    }
}

/// Why Command k is not computed: Mode k or its State unusable, or the bus failed reading State k.
#[derive(Debug)]
enum InputsError {
    Rejected(Rejected),
    Bus(BusError),
}

impl std::fmt::Display for InputsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputsError::Rejected(r) => write!(f, "{r}"),
            InputsError::Bus(e) => write!(f, "{e}"),
        }
    }
}

impl From<Rejected> for InputsError {
    fn from(r: Rejected) -> Self {
        InputsError::Rejected(r)
    }
}

impl From<BusError> for InputsError {
    fn from(e: BusError) -> Self {
        InputsError::Bus(e)
    }
}

/// How long the chain may take to deliver Mode 0 after this process started.
const STARTUP: Duration = Duration::from_secs(60);
