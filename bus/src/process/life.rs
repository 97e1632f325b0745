//! Signals, heartbeats, the watch of a peer and waiting for peers to be ready.

use super::TimingMode;
use crate::{clock, Bus, BusError, Receiver, Sender, WaitStrategy};
use protocol::{life, Header, HeartbeatMsg, Role};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// SIGTERM / SIGINT received?
#[derive(Clone)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// Register SIGTERM, SIGINT and SIGHUP.
    pub fn install() -> StopFlag {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [
            signal_hook::consts::SIGTERM,
            signal_hook::consts::SIGINT,
            signal_hook::consts::SIGHUP,
        ] {
            let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        }
        StopFlag(flag)
    }
    pub fn stopped(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Publishes this process's heartbeat.
///
/// What a beat says depends on the timing mode. Lockstep: "step k handled", right after the
/// step's message, every step ([`Heartbeat::handled`]); a reader that sees step k without the
/// message of step k knows that the message was lost. Realtime: the message of step k itself is
/// the liveness signal (State k, Mode k and Command k arrive every period, and the plant counts
/// a late Command as a miss and flies the failsafe after a few), so the supervisor and the
/// controller send no RUNNING beats there, only READY and DONE; the plant beats every
/// [`REALTIME_BEAT_PERIOD_S`] after its integration, when the chain is idle until the next step
/// ([`Heartbeat::after_step`]). A beat costs the core it runs on an iceoryx2 send, and a supervisor
/// or controller has no idle moment of its own: right after the step's message a beat sits on
/// the loop's critical path, and on a timer half a period later it still costs a 10 kHz loop its
/// p99 (docs/performance.md, "Heartbeats in realtime", has the measurements).
pub struct Heartbeat<S: iceoryx2::prelude::Service = iceoryx2::prelude::ipc::Service> {
    sender: Sender<HeartbeatMsg, S>,
    role: Role,
    seq: u64,
    pid: u32,
    /// Realtime: the plant beats every this many steps ([`realtime_beat_every`]).
    every: u64,
    /// Lockstep: the step handled whose beat waits for [`Heartbeat::recv_beating`].
    pending: Option<u64>,
}

impl<S: iceoryx2::prelude::Service> Heartbeat<S> {
    pub fn new(bus: &Bus<S>) -> Result<Heartbeat<S>, BusError> {
        let sender = bus.heartbeat(bus.role())?.sender()?;
        Ok(Heartbeat {
            sender,
            role: bus.role(),
            seq: 0,
            pid: std::process::id(),
            every: REALTIME_BEAT_EVERY,
            pending: None,
        })
    }

    /// Realtime beats ([`Heartbeat::after_step`]) at `rate_hz`: one every
    /// [`REALTIME_BEAT_PERIOD_S`], and at most every [`REALTIME_BEAT_EVERY`] steps.
    pub fn paced(mut self, rate_hz: f64) -> Heartbeat<S> {
        self.every = realtime_beat_every(rate_hz);
        self
    }

    /// Step `k` handled, right after publishing its message: lockstep beats now (the peers tell a
    /// lost message from a slow one by it); realtime does not (the message is the signal).
    pub fn handled(&mut self, k: u64, mode: TimingMode) {
        if mode == TimingMode::Lockstep {
            self.beat(life::RUNNING, k);
        }
    }

    /// Step `k` handled, as [`Heartbeat::handled`], but in lockstep the beat goes out only if
    /// the next wait ([`Heartbeat::recv_beating`]) lasts [`BEAT_DEFER`]: in a chain that keeps
    /// moving, the next message (and its own beat) comes first and the beat is never sent. On a
    /// core the three processes share, a send right after the step's message is on the loop's
    /// critical path (the next process runs only once the sender waits), and the supervisor's
    /// and the controller's beats were two of the loop's sends per lockstep step. A peer reads a
    /// beat only after waiting `--lockstep-timeout-ms` (2 ms, ten times [`BEAT_DEFER`]): a lost
    /// message stops the chain, so the beat that reports it goes out in time.
    pub fn handled_deferred(&mut self, k: u64, mode: TimingMode) {
        if mode == TimingMode::Lockstep {
            self.pending = Some(k);
        }
    }

    /// Wait for the next sample of `rx` for at most `timeout`; a deferred beat
    /// ([`Heartbeat::handled_deferred`]) goes out once [`BEAT_DEFER`] of it has passed.
    pub fn recv_beating<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static>(
        &mut self,
        rx: &Receiver<T>,
        timeout: Duration,
        wait: WaitStrategy,
    ) -> Result<Option<T>, BusError> {
        let until = clock::now_ns().saturating_add(timeout.as_nanos() as u64);
        if let Some(k) = self.pending {
            let first = clock::now_ns()
                .saturating_add(BEAT_DEFER.as_nanos() as u64)
                .min(until);
            if let Some(v) = rx.recv_until(first, wait)? {
                return Ok(Some(v));
            }
            self.beat(life::RUNNING, k);
        }
        rx.recv_until(until, wait)
    }

    /// Realtime plant, after integrating step `k` (the chain is idle until the next deadline):
    /// a RUNNING beat every [`realtime_beat_every`] steps.
    pub fn after_step(&mut self, k: u64, mode: TimingMode) {
        if mode == TimingMode::Realtime && k.is_multiple_of(self.every) {
            self.beat(life::RUNNING, k);
        }
    }

    /// Publish `life` and the last step this process handled (without a wake-up: heartbeat
    /// readers poll).
    pub fn beat(&mut self, life: u32, step: u64) {
        self.pending = None;
        self.seq += 1;
        let msg = HeartbeatMsg {
            header: Header::new(self.seq, clock::now_ns()),
            role: self.role as u32,
            pid: self.pid,
            life,
            _pad: 0,
            step,
        };
        let _ = self.sender.send_silent(&msg);
    }
}

/// Lockstep: how long the supervisor's and the controller's wait for their next message lasts
/// before the beat of the step they handled goes out ([`Heartbeat::handled_deferred`]).
pub const BEAT_DEFER: Duration = Duration::from_micros(200);

/// Realtime: the plant's RUNNING heartbeat at most every this many steps ...
pub const REALTIME_BEAT_EVERY: u64 = 32;
/// ... and at most this often (seconds): 32 steps at 1 kHz, 320 at 10 kHz.
pub const REALTIME_BEAT_PERIOD_S: f64 = 0.032;

/// Steps between two realtime RUNNING beats of the plant at `rate_hz`.
pub fn realtime_beat_every(rate_hz: f64) -> u64 {
    let by_time = (rate_hz * REALTIME_BEAT_PERIOD_S).round();
    if by_time.is_finite() && by_time > REALTIME_BEAT_EVERY as f64 {
        by_time as u64
    } else {
        REALTIME_BEAT_EVERY
    }
}

/// What one process knows of a peer: its heartbeat (life, pid, last step) and its iceoryx2 node.
pub struct PeerWatch {
    rx: Receiver<HeartbeatMsg>,
    role: Role,
    run_id: String,
    /// Last step the peer reported as handled (None before its first RUNNING beat).
    pub step: Option<u64>,
    /// Pid of the peer's latest READY beat (a new pid: the peer was restarted).
    pub pid: u32,
    /// Step of the peer's DONE beat: it handled that step, its last, and ends normally.
    pub done: Option<u64>,
}

impl PeerWatch {
    pub fn new(bus: &Bus, role: Role) -> Result<PeerWatch, BusError> {
        Ok(PeerWatch {
            rx: bus.heartbeat(role)?.receiver(64)?,
            role,
            run_id: bus.run_id().to_string(),
            step: None,
            pid: 0,
            done: None,
        })
    }

    pub fn role(&self) -> Role {
        self.role
    }

    /// Read the beats received so far. Returns true when a new process of this role announced
    /// READY (it joined or rejoined the run).
    pub fn poll(&mut self) -> bool {
        let mut joined = false;
        while let Ok(Some(hb)) = self.rx.try_recv() {
            if hb.life == life::READY && hb.pid != self.pid {
                joined = true;
                self.pid = hb.pid;
                self.step = None;
                self.done = None;
            }
            if hb.life == life::DONE {
                self.pid = hb.pid;
                self.done = Some(hb.step);
            }
            if hb.life == life::RUNNING {
                self.pid = hb.pid;
                self.step = Some(self.step.map_or(hb.step, |s| s.max(hb.step)));
            }
        }
        joined
    }

    /// Did the peer end its run at step `k` or later (its DONE beat)? Then it published its
    /// message of step k, and its exit is its normal end, not a death, as far as step k goes.
    /// Forget the run before (a resident process's next run): its beats queued, its peer's pid,
    /// progress and end.
    pub fn reset(&mut self) -> Result<(), BusError> {
        self.rx.discard_queued()?;
        self.step = None;
        self.pid = 0;
        self.done = None;
        Ok(())
    }

    pub fn finished(&self, k: u64) -> bool {
        self.done.is_some_and(|d| d >= k)
    }

    /// Has the peer reported step `k` as handled (its message for k was published or lost)?
    pub fn handled(&self, k: u64) -> bool {
        self.step.is_some_and(|s| s >= k)
    }

    /// Is the peer alive? Once its heartbeat named its pid: that process exists and is not a
    /// zombie (microseconds; a killed process is dead at once). While no heartbeat has named a
    /// pid: its iceoryx2 node is alive (`peer_alive`, milliseconds: it lists every node of the machine).
    pub fn alive(&self) -> bool {
        if self.pid != 0 {
            process_alive(self.pid)
        } else {
            crate::transport::peer_alive(&self.run_id, self.role)
        }
    }
}

/// Does process `pid` exist and is it not a zombie (dead, not yet reaped)?
pub fn process_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // "pid (comm) S ...": the state follows the last ')'.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.trim_start().chars().next())
            .is_some_and(|state| !matches!(state, 'Z' | 'X' | 'x')),
        Err(_) => false,
    }
}

/// Wait until each role in `roles` has published a READY (or later) heartbeat.
pub fn wait_for_peers(
    bus: &Bus,
    roles: &[Role],
    timeout: Duration,
    stop: &StopFlag,
) -> Result<(), BusError> {
    PeersReady::open(bus, roles)?.wait(timeout, stop)
}

/// The heartbeat subscribers [`wait_for_peers`] reads, opened ahead: a pre-started plant opens
/// them before its start gate, so that each peer's first READY after the gate reaches it
/// directly (a subscriber that joins after a beat gets it only at the peer's next one).
/// How often [`PeersReady::wait`] looks at the beats: each poll period it sleeps past the last
/// READY is start-up cost of every run (a sweep's point, on a resident run, starts in a few ms).
const READY_POLL: Duration = Duration::from_micros(100);

pub struct PeersReady {
    receivers: Vec<(Role, Receiver<HeartbeatMsg>)>,
    run_id: String,
}

impl PeersReady {
    pub fn open(bus: &Bus, roles: &[Role]) -> Result<PeersReady, BusError> {
        let receivers = roles
            .iter()
            .map(|r| {
                bus.heartbeat(*r)
                    .and_then(|t| t.receiver(4))
                    .map(|rx| (*r, rx))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PeersReady {
            receivers,
            run_id: bus.run_id().to_string(),
        })
    }

    /// Throw away the beats of the run before (a resident process's next run): a DONE or
    /// RUNNING beat still queued would count as ready.
    pub fn reset(&self) -> Result<(), BusError> {
        for (_, rx) in &self.receivers {
            rx.discard_queued()?;
        }
        Ok(())
    }

    /// Wait until every role has published a READY (or later) heartbeat.
    pub fn wait(&self, timeout: Duration, stop: &StopFlag) -> Result<(), BusError> {
        let deadline = clock::now_ns() + timeout.as_nanos() as u64;
        let mut ready = vec![false; self.receivers.len()];
        while !ready.iter().all(|r| *r) {
            for (i, (_, rx)) in self.receivers.iter().enumerate() {
                while let Some(hb) = rx.try_recv()? {
                    if hb.life >= life::READY {
                        ready[i] = true;
                    }
                }
            }
            if stop.stopped() {
                return Err(BusError::Stopped {
                    waiting: "while waiting for peers",
                });
            }
            if clock::now_ns() > deadline {
                let missing: Vec<&'static str> = self
                    .receivers
                    .iter()
                    .zip(&ready)
                    .filter(|(_, r)| !**r)
                    .map(|((role, _), _)| role.name())
                    .collect();
                return Err(BusError::PeersNotReady {
                    missing,
                    seconds: timeout.as_secs_f64(),
                    run_id: self.run_id.clone(),
                });
            }
            std::thread::sleep(READY_POLL);
        }
        Ok(())
    }
}

/// Before the first sample: announce READY every few milliseconds (a heartbeat subscriber that
/// joins later sees it), and wait for the first sample on `rx`.
pub fn announce_ready_until_first<
    T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static,
>(
    rx: &Receiver<T>,
    heartbeat: &mut Heartbeat,
    wait: WaitStrategy,
    stop: &StopFlag,
    startup_timeout: Duration,
) -> Result<T, BusError> {
    let deadline = clock::now_ns() + startup_timeout.as_nanos() as u64;
    loop {
        heartbeat.beat(life::READY, 0);
        if let Some(first) = rx.recv_timeout(Duration::from_millis(5), wait)? {
            return Ok(first);
        }
        if stop.stopped() {
            return Err(BusError::Stopped {
                waiting: "before the run started",
            });
        }
        if clock::now_ns() > deadline {
            return Err(BusError::NoData {
                service: rx.name().to_string(),
                seconds: startup_timeout.as_secs_f64(),
            });
        }
    }
}
