//! Pacing of the plant loop: the step clock of each timing mode, reader flow control and the end
//! of a run. (The inputs of each step come from `commands`.)

use bus::process::{StopFlag, TimingMode};
use bus::{clock, life, Bus, BusError, Receiver, Role, WaitStrategy};
use model::signals::{PlantMode, PlantOutput};
use plant::PlantConfig;
use std::time::Duration;

/// Step deadlines: realtime steps on t0 + k h (CLOCK_MONOTONIC, absolute); lockstep has none.
pub struct StepClock {
    mode: TimingMode,
    wait: WaitStrategy,
    t0_ns: u64,
    h_ns: u64,
    last_wake_jitter_ns: i64,
    last_publish_ns: u64,
}

impl StepClock {
    /// Realtime: the first deadline two periods from now, moved so that the kernel's tick falls
    /// where the loop is idle (`bus::clock::first_realtime_deadline`).
    pub fn start(mode: TimingMode, wait: WaitStrategy, rate: f64) -> StepClock {
        let h_ns = (1e9 / rate).round() as u64;
        let t0_ns = match mode {
            TimingMode::Realtime => clock::first_realtime_deadline(h_ns),
            TimingMode::Lockstep => clock::now_ns() + 2 * h_ns,
        };
        StepClock {
            mode,
            wait,
            t0_ns,
            h_ns,
            last_wake_jitter_ns: -1,
            last_publish_ns: 0,
        }
    }

    /// Absolute deadline of step k.
    pub fn deadline(&self, k: u64) -> u64 {
        self.t0_ns + k * self.h_ns
    }

    pub fn last_wake_jitter_ns(&self) -> i64 {
        self.last_wake_jitter_ns
    }

    /// The stamp of the State about to go out (remembered for `command_deadline`).
    pub fn publish_stamp(&mut self) -> u64 {
        self.last_publish_ns = clock::now_ns();
        self.last_publish_ns
    }

    /// Until when the plant waits for Command k: the chain gets one period from State k's
    /// publication, and at least until the deadline of step k+1. On time (State k out at t_k plus
    /// the wake-up jitter) that is t_{k+1} plus the jitter. After a stall (the VM descheduled, a
    /// wake-up several periods late) the plant catches up step by step with the controller's real
    /// commands, each step as fast as the chain answers, instead of declaring every step it is
    /// behind a miss and holding the last command through the stall.
    pub fn command_deadline(&self, k: u64) -> u64 {
        self.deadline(k + 1)
            .max(self.last_publish_ns.saturating_add(self.h_ns))
    }

    /// Before step k. Realtime: wait for the deadline of step k (`bus::clock::wait_until`:
    /// busy-poll polls the clock, so that the core's round-robin keeps its order,
    /// `bus::yield_order`; the other strategies sleep) and record the wake-up jitter. Lockstep:
    /// no deadline.
    pub fn wait_for_step(&mut self, k: u64) {
        if self.mode == TimingMode::Realtime {
            let deadline = self.deadline(k);
            clock::wait_until(deadline, self.wait);
            self.last_wake_jitter_ns = clock::now_ns() as i64 - deadline as i64;
        }
    }
}

/// Lockstep flow control: readers that must lose nothing (the recorder, a saving bridge) report
/// their progress in their heartbeat; the plant stays at most `WINDOW` steps ahead of them.
pub struct FlowControl {
    readers: Vec<Reader>,
    enabled: bool,
    /// Busy-poll yields the core while it waits for a reader, instead of sleeping: a sleep
    /// would draw the core's round-robin again (`bus::yield_order`).
    wait: WaitStrategy,
    run_id: String,
}

/// One reader that must lose nothing: its progress, pid and whether it still reads.
struct Reader {
    role: Role,
    rx: Receiver<bus::HeartbeatMsg>,
    progress: u64,
    pid: u32,
    alive: bool,
}

const WINDOW: u64 = 512;

impl FlowControl {
    pub fn new(
        bus: &Bus,
        roles: &[Role],
        mode: TimingMode,
        wait: WaitStrategy,
    ) -> Result<FlowControl, BusError> {
        let readers = roles
            .iter()
            .map(|r| {
                bus.heartbeat(*r)
                    .and_then(|t| t.receiver(16))
                    .map(|rx| Reader {
                        role: *r,
                        rx,
                        progress: 0,
                        pid: 0,
                        alive: true,
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(FlowControl {
            readers,
            enabled: mode == TimingMode::Lockstep,
            wait,
            run_id: bus.run_id().to_string(),
        })
    }

    /// Forget the run before (a resident plant's next run): the readers' beats queued, their
    /// progress and their end.
    pub fn reset(&mut self) -> Result<(), BusError> {
        for r in self.readers.iter_mut() {
            r.rx.discard_queued()?;
            r.progress = 0;
            r.pid = 0;
            r.alive = true;
        }
        Ok(())
    }

    /// Lockstep: wait until every live reader is within `WINDOW` steps of `k`. A reader that
    /// died (the bridge killed, say) is no longer waited for.
    pub fn wait_for_readers(&mut self, k: u64, stop: &StopFlag) -> Result<(), BusError> {
        if !self.enabled || !k.is_multiple_of(32) {
            return Ok(());
        }
        for r in self.readers.iter_mut() {
            loop {
                while let Some(hb) = r.rx.try_recv()? {
                    r.progress = r.progress.max(hb.step);
                    r.pid = hb.pid;
                    if hb.life >= life::DONE {
                        r.alive = false;
                    }
                }
                if !r.alive || k <= r.progress + WINDOW || stop.stopped() {
                    break;
                }
                let alive = if r.pid != 0 {
                    bus::process::process_alive(r.pid)
                } else {
                    bus::peer_alive(&self.run_id, r.role)
                };
                if !alive {
                    eprintln!(
                        "dfav-plant: the {} is gone: no longer waited for",
                        r.role.name()
                    );
                    r.alive = false;
                    break;
                }
                if self.wait == WaitStrategy::BusyPoll {
                    std::thread::yield_now();
                } else {
                    std::thread::sleep(Duration::from_micros(100));
                }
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
    /// The plant flew its failsafe (a peer is dead) down to the ground.
    FailsafeLanded,
    Signal,
    /// Pre-started, and the start gate closed without `go` (`--gate`): no step was made.
    NotReleased,
}

impl EndReason {
    pub fn describe(&self) -> String {
        match self {
            EndReason::Horizon => "horizon reached".into(),
            EndReason::Terminal(m) => format!("terminal mode {}", m.name()),
            EndReason::MissionDone => "mission done".into(),
            EndReason::FailsafeLanded => {
                "failsafe landing (a peer is lost; the failsafe brought the vehicle down)".into()
            }
            EndReason::Signal => "stopped by a signal".into(),
            EndReason::NotReleased => "not released at the start gate: nothing ran".into(),
        }
    }

    /// Does the run end at this state?
    pub fn check(
        config: &PlantConfig,
        out: &PlantOutput,
        k: u64,
        run: &RunState,
    ) -> Option<EndReason> {
        let terminal = matches!(out.mode, PlantMode::Fault | PlantMode::SING)
            || (run.left_initial_mode && config.end_on.contains(out.mode));
        if terminal {
            Some(EndReason::Terminal(out.mode))
        } else if run.mission_done {
            Some(EndReason::MissionDone)
        } else if run.failsafe_for_good && out.mode == PlantMode::L {
            Some(EndReason::FailsafeLanded)
        } else if run.stopped {
            Some(EndReason::Signal)
        } else if k >= run.steps {
            Some(EndReason::Horizon)
        } else {
            None
        }
    }
}

/// What besides the vehicle's state decides the end of a run.
pub struct RunState {
    pub steps: u64,
    pub left_initial_mode: bool,
    pub mission_done: bool,
    pub failsafe_for_good: bool,
    pub stopped: bool,
}
