//! Pacing of the plant loop: the step clock of each timing mode, the command source (lockstep
//! wait or realtime deadline with zero-order hold), reader flow control and the end of a run.

use bus::process::{ProcessArgs, StopFlag, TimingMode};
use bus::{
    clock, life, state_flags, Bus, CommandMsg, Receiver, Role, StateMsg, StepTiming, WaitStrategy,
};
use model::signals::{flags, PlantMode, PlantOutput};
use plant::PlantConfig;
use scenario::Scenario;
use std::time::Duration;

/// Step deadlines: realtime steps on t0 + k h (CLOCK_MONOTONIC, absolute); lockstep has none.
pub struct StepClock {
    mode: TimingMode,
    t0_ns: u64,
    h_ns: u64,
    last_wake_jitter_ns: i64,
}

impl StepClock {
    pub fn start(mode: TimingMode, rate: f64) -> StepClock {
        let h_ns = (1e9 / rate).round() as u64;
        StepClock {
            mode,
            t0_ns: clock::now_ns() + 2 * h_ns,
            h_ns,
            last_wake_jitter_ns: -1,
        }
    }

    /// Absolute deadline of step k.
    pub fn deadline(&self, k: u64) -> u64 {
        self.t0_ns + k * self.h_ns
    }

    pub fn publish_stamp(&self) -> u64 {
        clock::now_ns()
    }

    /// Realtime: sleep until the deadline of step k (clock_nanosleep, TIMER_ABSTIME) and record
    /// the wake-up jitter. Lockstep: return at once.
    pub fn wait_for_step(&mut self, k: u64) {
        if self.mode == TimingMode::Realtime {
            let deadline = self.deadline(k);
            clock::sleep_until(deadline);
            self.last_wake_jitter_ns = clock::now_ns() as i64 - deadline as i64;
        }
    }
}

/// Where the plant's inputs come from each step.
pub struct CommandSource {
    rx: Receiver<CommandMsg>,
    mode: TimingMode,
    wait: WaitStrategy,
    lockstep_timeout: Duration,
    u_m_max: f64,
    u_f_max: f64,
    held: (f64, f64),
    last_flags: u32,
    applied_seq: u64,
    timing: StepTiming,
    held_this_step: bool,
    compute_ns: i64,
    deadline_misses: u64,
    late_commands: u64,
    rejected_commands: u64,
}

impl CommandSource {
    pub fn new(
        bus: &Bus,
        args: &ProcessArgs,
        scenario: &Scenario,
    ) -> Result<CommandSource, String> {
        let rx = bus
            .command()
            .and_then(|t| t.receiver(16))
            .map_err(|e| e.to_string())?;
        Ok(CommandSource {
            rx,
            mode: args.mode,
            wait: args.wait,
            lockstep_timeout: Duration::from_millis(args.lockstep_timeout_ms),
            u_m_max: scenario.vehicle.u_M_max,
            u_f_max: scenario.vehicle.u_F_max,
            held: (scenario.initial.u_m, 0.0),
            last_flags: 0,
            applied_seq: u64::MAX,
            timing: StepTiming::default(),
            held_this_step: false,
            compute_ns: -1,
            deadline_misses: 0,
            late_commands: 0,
            rejected_commands: 0,
        })
    }

    /// Did the supervisor declare the mission done (forwarded in the last command)?
    pub fn mission_done(&self) -> bool {
        self.last_flags & flags::MISSION_DONE != 0
    }

    /// The inputs to hold over step k: Command k, or the last command if it is late (realtime).
    /// Commands of earlier steps are discarded: never applied out of order.
    pub fn next(&mut self, k: u64, clock: &mut StepClock, bus: &Bus) -> Result<(f64, f64), String> {
        self.held_this_step = false;
        loop {
            let received = match self.mode {
                TimingMode::Lockstep => self.rx.recv_timeout(self.lockstep_timeout, self.wait),
                TimingMode::Realtime => self.rx.recv_until(clock.deadline(k + 1), self.wait),
            }
            .map_err(|e| e.to_string())?;
            let Some(cmd) = received else {
                if self.mode == TimingMode::Realtime {
                    self.deadline_misses += 1;
                    self.held_this_step = true;
                    self.timing = StepTiming::default();
                    return Ok(self.held);
                }
                check_peers(bus, k)?;
                continue;
            };
            if cmd.header.seq < k {
                self.late_commands += 1;
                continue;
            }
            if cmd.header.seq > k {
                continue;
            }
            let now = clock::now_ns();
            if let Err(why) = cmd.validate(self.u_m_max, self.u_f_max) {
                self.rejected_commands += 1;
                eprintln!("dfav-plant: rejected Command {k}: {why}; holding the last command");
                self.held_this_step = true;
                return Ok(self.held);
            }
            self.timing = chain_timing(&cmd, now);
            self.applied_seq = cmd.header.seq;
            self.last_flags = cmd.flags;
            self.held = (cmd.u_m_cmd, cmd.u_f);
            return Ok(self.held);
        }
    }

    /// Integration time of the last step (ns).
    pub fn record_compute(&mut self, ns: u64) {
        self.compute_ns = ns as i64;
    }

    /// Fill the timing and counters of the step that produced `msg`.
    pub fn annotate(&self, msg: &mut StateMsg, clock: &StepClock) {
        msg.applied_command_seq = self.applied_seq;
        msg.timing = self.timing;
        msg.timing.wake_jitter_ns = clock.last_wake_jitter_ns;
        msg.timing.plant_compute_ns = self.compute_ns;
        msg.deadline_misses = self.deadline_misses;
        msg.late_commands = self.late_commands;
        msg.rejected_commands = self.rejected_commands;
        if self.held_this_step {
            msg.flags |= state_flags::COMMAND_HELD;
        }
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

/// Lockstep: no command for a while. A dead peer ends the run; a slow one is waited for.
fn check_peers(bus: &Bus, k: u64) -> Result<(), String> {
    for role in [Role::Controller, Role::Supervisor] {
        if !bus.peer_alive(role) {
            return Err(format!(
                "the {} is gone: no Command {k} and its node is not alive",
                role.name()
            ));
        }
    }
    Ok(())
}

/// Lockstep flow control: readers that must lose nothing (the recorder, a saving bridge) report
/// their progress in their heartbeat; the plant stays at most `WINDOW` steps ahead of them.
pub struct FlowControl {
    readers: Vec<(Role, Receiver<bus::HeartbeatMsg>, u64, bool)>,
    enabled: bool,
    run_id: String,
}

const WINDOW: u64 = 512;

impl FlowControl {
    pub fn new(bus: &Bus, roles: &[Role], mode: TimingMode) -> Result<FlowControl, String> {
        let readers = roles
            .iter()
            .map(|r| {
                bus.heartbeat(*r)
                    .and_then(|t| t.receiver(16))
                    .map(|rx| (*r, rx, 0, true))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        Ok(FlowControl {
            readers,
            enabled: mode == TimingMode::Lockstep,
            run_id: bus.run_id().to_string(),
        })
    }

    pub fn wait_for_readers(&mut self, k: u64, stop: &StopFlag) -> Result<(), String> {
        if !self.enabled || !k.is_multiple_of(32) {
            return Ok(());
        }
        for (role, rx, progress, alive) in self.readers.iter_mut() {
            loop {
                while let Some(hb) = rx.try_recv().map_err(|e| e.to_string())? {
                    *progress = (*progress).max(hb.step);
                    if hb.life >= life::DONE {
                        *alive = false;
                    }
                }
                if !*alive || k <= *progress + WINDOW || stop.stopped() {
                    break;
                }
                if !bus::peer_alive(&self.run_id, *role) {
                    *alive = false;
                    break;
                }
                std::thread::sleep(Duration::from_micros(100));
            }
        }
        Ok(())
    }
}

/// Why the run ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EndReason {
    Horizon,
    Terminal(PlantMode),
    MissionDone,
    Signal,
}

impl EndReason {
    pub fn describe(&self) -> String {
        match self {
            EndReason::Horizon => "horizon reached".into(),
            EndReason::Terminal(m) => format!("terminal mode {}", m.name()),
            EndReason::MissionDone => "mission done".into(),
            EndReason::Signal => "stopped by a signal".into(),
        }
    }

    /// Does the run end at this state?
    pub fn check(
        config: &PlantConfig,
        out: &PlantOutput,
        k: u64,
        steps: u64,
        left_initial_mode: bool,
        mission_done: bool,
        stopped: bool,
    ) -> Option<EndReason> {
        let terminal = matches!(out.mode, PlantMode::Fault | PlantMode::SING)
            || (left_initial_mode && config.end_on.contains(out.mode));
        if terminal {
            Some(EndReason::Terminal(out.mode))
        } else if mission_done {
            Some(EndReason::MissionDone)
        } else if stopped {
            Some(EndReason::Signal)
        } else if k >= steps {
            Some(EndReason::Horizon)
        } else {
            None
        }
    }
}
