//! The bus side: subscribes to State, Mode and Command of one run, pairs them by step, decides
//! when the run is over, and publishes the bridge's heartbeat. Never blocks a publisher: iceoryx2
//! overwrites the oldest samples of a full subscriber buffer (counted as sequence gaps).

use crate::pairing::{Pairing, StepRecord};
use bus::{clock, Bus, BusError, Receiver, Sender};
use protocol::{life, CommandMsg, Header, HeartbeatMsg, ModeMsg, Role, StateMsg};
use std::sync::atomic::{AtomicBool, Ordering};

/// Subscriber buffer of each topic: the bridge may lag this many steps before it loses samples.
pub const BUFFER: usize = 1024;
/// Longest single wait for the next State (also the reaction time to a signal).
const WAIT_NS: u64 = 50_000_000;
/// How often the bridge looks for new samples.
const POLL_NS: u64 = 2_000_000;
/// After a TERMINAL State, how long to wait for its Mode and Command.
const TERMINAL_GRACE_NS: u64 = 200_000_000;
const HEARTBEAT_NS: u64 = 200_000_000;
/// A heartbeat also goes out whenever the reported progress advanced by this many steps.
const HEARTBEAT_STEPS: u64 = 64;
/// Reported progress stays at most this many steps ahead of what the file logger took from its
/// channel, so a lockstep plant (at most 512 steps ahead of the heartbeat) cannot fill the channel.
pub const FILE_SLACK: u64 = 4096;
/// Wait while the reported progress is held back by the file logger (to re-report soon).
const GATED_WAIT_NS: u64 = 2_000_000;

/// Why the bridge stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// A State with the TERMINAL flag arrived.
    Terminal,
    /// SIGTERM or SIGINT.
    Signal,
    /// No State for the plant timeout and the plant's node is gone.
    PlantGone,
}

impl End {
    pub fn name(self) -> &'static str {
        match self {
            End::Terminal => "terminal",
            End::Signal => "signal",
            End::PlantGone => "plant_gone",
        }
    }
}

pub struct BusReader {
    states: Receiver<StateMsg>,
    modes: Receiver<ModeMsg>,
    commands: Receiver<CommandMsg>,
    heartbeat: Sender<HeartbeatMsg>,
    pub pairing: Pairing,
    run_id: String,
    plant_timeout_ns: u64,
    last_state_ns: u64,
    plant_seen: bool,
    terminal: Option<(u64, u64)>,
    heartbeat_seq: u64,
    last_heartbeat_ns: u64,
    progress: u64,
    reported: u64,
    gated: bool,
    // Declared last: dropped after the ports.
    _bus: Bus,
}

impl BusReader {
    pub fn join(run_id: &str, plant_timeout_s: f64) -> Result<BusReader, BusError> {
        let bus = Bus::join(run_id, Role::Bridge)?;
        let states = bus.log_state()?.receiver_polled(BUFFER)?;
        let modes = bus.log_mode()?.receiver_polled(BUFFER)?;
        let commands = bus.log_command()?.receiver_polled(BUFFER)?;
        let heartbeat = bus.heartbeat(Role::Bridge)?.sender()?;
        Ok(BusReader {
            states,
            modes,
            commands,
            heartbeat,
            pairing: Pairing::default(),
            run_id: run_id.to_string(),
            plant_timeout_ns: (plant_timeout_s.max(0.05) * 1e9) as u64,
            last_state_ns: clock::now_ns(),
            plant_seen: false,
            terminal: None,
            heartbeat_seq: 0,
            last_heartbeat_ns: 0,
            progress: 0,
            reported: 0,
            gated: false,
            _bus: bus,
        })
    }

    /// Publish the bridge's heartbeat.
    pub fn heartbeat(&mut self, life: u32) {
        let now = clock::now_ns();
        let step = self.progress;
        self.reported = step;
        let msg = HeartbeatMsg {
            header: Header::new(self.heartbeat_seq, now),
            role: Role::Bridge as u32,
            pid: std::process::id(),
            life,
            _pad: 0,
            step,
        };
        self.heartbeat_seq += 1;
        self.last_heartbeat_ns = now;
        if let Err(e) = self.heartbeat.send(&msg) {
            eprintln!("dfav-viewer-bridge: heartbeat: {e}");
        }
    }

    fn drain(&mut self) -> Result<bool, BusError> {
        let mut got_state = false;
        while let Some(s) = self.states.try_recv()? {
            self.take_state(s);
            got_state = true;
        }
        while let Some(m) = self.modes.try_recv()? {
            self.pairing.push_mode(m);
        }
        while let Some(c) = self.commands.try_recv()? {
            self.pairing.push_command(c);
        }
        Ok(got_state)
    }

    fn take_state(&mut self, s: StateMsg) {
        if s.is_terminal() && self.terminal.is_none() {
            self.terminal = Some((s.header.seq, clock::now_ns()));
        }
        self.pairing.push_state(s);
    }

    /// Wait (at most 50 ms) for news from the bus and append the step records that are ready to
    /// `out`. Returns Some(end) when the run is over; `out` then holds everything still pending.
    pub fn poll(
        &mut self,
        out: &mut Vec<StepRecord>,
        stop: &AtomicBool,
    ) -> Result<Option<End>, BusError> {
        let end = self.wait_and_drain(stop)?;
        self.pairing.emit(out, end.is_some());
        Ok(end)
    }

    /// Report progress in the heartbeat: the newest State read, held back to at most
    /// [`FILE_SLACK`] steps beyond `file_progress` (the file logger's) when saving.
    pub fn report_progress(&mut self, file_progress: Option<Option<u64>>) {
        let read = self.pairing.states().last().unwrap_or(0);
        self.progress = match file_progress {
            None => read,
            Some(consumed) => read.min(consumed.map_or(FILE_SLACK, |c| c + FILE_SLACK)),
        };
        self.gated = self.progress < read;
        let now = clock::now_ns();
        if self.progress >= self.reported + HEARTBEAT_STEPS
            || now.saturating_sub(self.last_heartbeat_ns) >= HEARTBEAT_NS
        {
            self.heartbeat(if self.plant_seen {
                life::RUNNING
            } else {
                life::READY
            });
        }
    }

    fn wait_and_drain(&mut self, stop: &AtomicBool) -> Result<Option<End>, BusError> {
        if stop.load(Ordering::Relaxed) {
            self.drain()?;
            return Ok(Some(End::Signal));
        }
        let mut got_state = false;
        // Poll (never wake on every State: each listener costs the plant's every send a
        // datagram, and the bridge a wake-up per step); the buffer covers far more than a sleep.
        let wait = if self.gated { GATED_WAIT_NS } else { WAIT_NS };
        let first = match self.states.try_recv() {
            Ok(None) => {
                std::thread::sleep(std::time::Duration::from_nanos(wait.min(POLL_NS)));
                self.states.try_recv()
            }
            other => other,
        };
        match first {
            Ok(Some(s)) => {
                self.take_state(s);
                got_state = true;
            }
            Ok(None) => {}
            // A signal interrupted the wait: not a bus failure (the stop flag says what to do).
            Err(e) if e.to_string().contains("Interrupt") => {}
            Err(e) => return Err(e),
        }
        got_state |= self.drain()?;
        let now = clock::now_ns();
        if got_state {
            self.last_state_ns = now;
            self.plant_seen = true;
        }
        if let Some((k, at)) = self.terminal {
            if self.pairing.is_complete(k) || now.saturating_sub(at) >= TERMINAL_GRACE_NS {
                return Ok(Some(End::Terminal));
            }
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(Some(End::Signal));
        }
        if now.saturating_sub(self.last_state_ns) >= self.plant_timeout_ns {
            // Quiet for a while: is the plant still there? (Before it ever showed up, keep waiting.)
            self.last_state_ns = now;
            if bus::peer_alive(&self.run_id, Role::Plant) {
                self.plant_seen = true;
            } else if self.plant_seen {
                self.drain()?;
                return Ok(Some(End::PlantGone));
            }
        }
        Ok(None)
    }
}
