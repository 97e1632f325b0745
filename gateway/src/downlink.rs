//! The sim side's downlink: each Command of the seat's holder onto the run's bus, with the
//! heartbeat "step k handled" the plant waits for, published by whichever thread brings the
//! event: the zenoh callback that receives Command k publishes it on iceoryx2 before it
//! returns (ports of iceoryx2's thread-safe variant, [`bus::Bus::join_threadsafe`]), so no
//! thread hand-off is on the loop's path. What the downlink knows of the run (the step awaited,
//! the seat's holder, the run's end) is one state behind a mutex that every event goes through,
//! in the order the events come:
//!
//! - from the zenoh callbacks: the holder's Commands, its lockstep heartbeats, its liveliness
//!   token appearing or going away ([`crate::seat`] checks ownership first);
//! - from the uplink thread: Mode k forwarded, or the plant gone;
//! - from the downlink's own thread: deadlines (a Command that does not come within
//!   `--link-timeout-ms`, a lost seat's grace, READY before the first step, startup), and the
//!   run's end, which it reports to the plant with the last heartbeat.
//!
//! **Exact under misbehaviour.** Lockstep, for Command k awaited (Mode k is out): a Command
//! numbered k, or wrongly numbered ahead, is the seat's answer to Mode k (the plant applies the
//! one and rejects the other, as Command k lost); one numbered behind (a duplicate, a past
//! step) goes to the plant, which discards it, and Command k is still awaited; the holder's
//! heartbeat "step k handled" without a Command k means it sent none. The beat this process
//! publishes for the plant is always "k handled", never a wrong number: the plant's count of
//! lost Commands is the local seat's.

use crate::owner::SeatEvent;
use crate::owner::{lock_owners, Owners};
use crate::GatewayError;
use bus::process::{Dropper, Heartbeat, StopFlag, TimingMode};
use bus::{clock, life, Bus, CommandMsg, Role, ThreadSafe};
use crossbeam_channel::{Receiver as ChanRx, Sender as ChanTx};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

/// What the downlink learns, in order.
#[allow(clippy::large_enum_variant)] // on the stack, handled where it is made
pub enum Down {
    /// A Command from the seat's holder (any sequence number: the plant judges it).
    Command(CommandMsg),
    /// The holder's lockstep heartbeat: it has handled step `step` (answered Mode `step`, or
    /// decided not to).
    Beat { life: u32, step: u64 },
    /// Mode k (after State k) goes out on zenoh at `at_ns`: told just before the put, so that
    /// it comes before any answer to it; `terminal`: it is the run's last step.
    Forwarded {
        seq: u64,
        at_ns: u64,
        terminal: bool,
    },
    /// The holder's liveliness token appeared or went away.
    Seat(SeatEvent),
    /// The plant is gone or a signal arrived: nothing left to relay.
    End,
}

/// How long the terminal Command may come after its seat's liveliness token went away (zenoh
/// sends the token's end at a higher priority than the puts before it: the seat's last Command
/// may come after the token's end).
const TERMINAL_GRACE: Duration = Duration::from_millis(500);

/// How the downlink ends: the run relayed to its end, or the seat lost.
enum Ended {
    Done(u64),
    SeatLost { name: String, step: u64 },
}

/// How the downlink is configured.
#[derive(Clone, Debug)]
pub struct DownlinkOptions {
    pub run_id: String,
    pub mode: TimingMode,
    /// `--drop-every N` (fault injection): every Nth Command of the holder is not published
    /// (0: none).
    pub drop_every: u64,
    /// Lockstep: how long Command k may take over the link before step k is reported handled
    /// without it (`None`: as long as the remote seat is present).
    pub link_timeout: Option<Duration>,
    /// How long to wait for a remote seat before the run can start.
    pub startup: Duration,
}

/// Where the downlink is in the run, and its ports.
struct State {
    opts: DownlinkOptions,
    commands: bus::Sender<CommandMsg, ThreadSafe>,
    heartbeat: Heartbeat<ThreadSafe>,
    drop: Dropper,
    /// Mode k is out and Command k has not come: (k, when to give up on it, lockstep).
    pending: Option<(u64, u64)>,
    /// The holder, while its liveliness token is there.
    seat: Option<String>,
    started: bool,
    /// The last Mode forwarded.
    forwarded: u64,
    terminal: Option<u64>,
    /// The holder's liveliness token went away mid-run: its name, and when it counts as lost
    /// (what it sent before leaving may still be on the way, and so may the run's last Mode).
    lost: Option<(String, u64)>,
    startup_end: u64,
    /// How the downlink ended, once it has: later events change nothing.
    outcome: Option<Result<Ended, GatewayError>>,
    /// When the downlink's thread will next look at the deadlines on its own.
    next_look_ns: u64,
    /// The run's end is reported: later events change nothing.
    closed: bool,
    /// The seat's ownership, told when the run starts (later claimants are refused from then).
    owners: Owners,
}

/// The downlink, shared by the callbacks, the uplink and its own thread.
pub struct Downlink {
    state: Mutex<State>,
    /// Wakes the downlink's thread: the run ended, or a deadline came nearer.
    wake: ChanTx<()>,
    woken: ChanRx<()>,
}

impl Downlink {
    /// The downlink of run `opts.run_id`, with its ports on the run's bus.
    pub fn open(opts: DownlinkOptions, owners: Owners) -> Result<Arc<Downlink>, GatewayError> {
        let bus = Bus::join_threadsafe(&opts.run_id, Role::Controller)?;
        let commands = bus.command()?.sender()?;
        let heartbeat = Heartbeat::new(&bus)?;
        let (wake, woken) = crossbeam_channel::bounded(1);
        let now = clock::now_ns();
        Ok(Arc::new(Downlink {
            state: Mutex::new(State {
                drop: Dropper::new(opts.drop_every),
                startup_end: now + opts.startup.as_nanos() as u64,
                opts,
                commands,
                heartbeat,
                pending: None,
                seat: None,
                started: false,
                forwarded: 0,
                terminal: None,
                lost: None,
                outcome: None,
                next_look_ns: now,
                closed: false,
                owners,
            }),
            wake,
            woken,
        }))
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Take `event` into account now, on the calling thread (the Command goes to the plant
    /// before this returns).
    pub fn deliver(&self, event: Down) {
        let mut st = self.lock();
        if st.closed || st.outcome.is_some() {
            return;
        }
        let now = clock::now_ns();
        if let Some(end) = st.on(event, now) {
            st.outcome = Some(end);
            drop(st);
            let _ = self.wake.try_send(());
            return;
        }
        if st.next_deadline(now) < st.next_look_ns {
            drop(st);
            let _ = self.wake.try_send(());
        }
    }

    /// Has the downlink ended (the run relayed to its end, or the seat lost)?
    pub fn ended(&self) -> bool {
        let st = self.lock();
        st.closed || st.outcome.is_some()
    }

    /// The downlink's own thread: deadlines, until the run's end; then the last heartbeat.
    pub fn run(&self, stop: &StopFlag) -> Result<(), GatewayError> {
        let outcome = loop {
            let wait_ns = {
                let mut st = self.lock();
                if let Some(o) = st.outcome.take() {
                    break o;
                }
                let now = clock::now_ns();
                if let Some(end) = st.on_deadlines(now, stop) {
                    break end;
                }
                let wait = st.next_deadline(now).saturating_sub(now).max(1);
                st.next_look_ns = now + wait;
                wait
            };
            let _ = self.woken.recv_timeout(Duration::from_nanos(wait_ns));
        };
        let mut st = self.lock();
        st.closed = true;
        match outcome? {
            Ended::Done(k) => {
                st.heartbeat.beat(life::DONE, k);
                Ok(())
            }
            Ended::SeatLost { name, step } => {
                st.heartbeat.beat(life::FAILED, step);
                Err(GatewayError::Gone(format!(
                    "remote seat {name} gone at step {step} (its zenoh session closed, its link was lost or it withdrew its liveliness token): the controller's seat is empty"
                )))
            }
        }
    }
}

impl State {
    fn lockstep(&self) -> bool {
        self.opts.mode == TimingMode::Lockstep
    }

    /// Step `k` is handled: beat it for the plant. True once the terminal one is.
    fn answered(&mut self, k: u64) -> bool {
        self.pending = None;
        self.heartbeat.handled(k, self.opts.mode);
        self.terminal.is_some_and(|t| k >= t)
    }

    /// When the downlink's thread must next look: before the first step, READY every 5 ms;
    /// a Command awaited, its deadline (sliced to 50 ms, so that a signal is seen); a lost seat,
    /// its grace's end.
    fn next_deadline(&self, now: u64) -> u64 {
        let wait_ns = match self.pending {
            _ if !self.started => 5_000_000,
            Some((_, until)) => until.saturating_sub(now).clamp(1, 50_000_000),
            None => 50_000_000,
        };
        let wait_ns = self
            .lost
            .as_ref()
            .map_or(wait_ns, |(_, d)| wait_ns.min(d.saturating_sub(now).max(1)));
        now + wait_ns
    }

    /// One event; `Some` once the downlink has ended.
    fn on(&mut self, event: Down, now: u64) -> Option<Result<Ended, GatewayError>> {
        match event {
            Down::Command(c) => {
                let seq = c.header.seq;
                if !self.drop.drop_this() {
                    if let Err(e) = self.commands.send(&c) {
                        return Some(Err(e.into()));
                    }
                }
                if let Some((k, _)) = self.pending.filter(|&(k, _)| seq >= k) {
                    if self.answered(k) {
                        return Some(Ok(Ended::Done(k)));
                    }
                }
            }
            Down::Beat { life: l, step } => {
                if l != life::RUNNING {
                    return None;
                }
                if let Some((k, _)) = self.pending.filter(|&(k, _)| step >= k) {
                    if self.answered(k) {
                        return Some(Ok(Ended::Done(k)));
                    }
                }
            }
            Down::Forwarded {
                seq,
                at_ns,
                terminal,
            } => {
                if !self.started {
                    self.started = true;
                    lock_owners(&self.owners).start();
                }
                self.forwarded = seq;
                if terminal {
                    self.terminal = Some(seq);
                }
                if self.lockstep() && self.seat.is_none() {
                    // No seat yet (a sim side restarted mid-run): nothing will answer; the
                    // plant counts Command k lost at once, holds, then fails safe.
                    if self.answered(seq) {
                        return Some(Ok(Ended::Done(seq)));
                    }
                    return None;
                }
                let limit = if self.lockstep() {
                    self.opts.link_timeout
                } else {
                    // Realtime: the plant does not wait; only the terminal step is waited for.
                    Some(Duration::from_secs(1))
                };
                let until = limit.map_or(u64::MAX, |l| at_ns + l.as_nanos() as u64);
                self.pending = Some((seq, until));
            }
            Down::Seat(event) => return self.on_seat(event, now),
            Down::End => return Some(Ok(Ended::Done(self.forwarded))),
        }
        None
    }

    fn on_seat(&mut self, event: SeatEvent, now: u64) -> Option<Result<Ended, GatewayError>> {
        match event {
            SeatEvent::Joined(name) => {
                eprintln!("dfav-gateway: remote seat {name} joined");
                self.seat = Some(name);
                if self.started {
                    // A sim side started mid-run (a restart): the plant counts the controller
                    // back once it announces READY.
                    self.heartbeat.beat(life::READY, self.forwarded);
                }
            }
            SeatEvent::LeftBeforeStart(name) => {
                eprintln!("dfav-gateway: remote seat {name} left before the run started: the seat is free again");
                self.seat = None;
            }
            SeatEvent::Lost(name) => {
                self.seat = None;
                if self.terminal.is_some() {
                    // It left after the run's last Mode: the run is over for it too. Its last
                    // Command may still be on the way (zenoh sends the token's end at a higher
                    // priority than the put before it): wait for it a while.
                    let grace = now + TERMINAL_GRACE.as_nanos() as u64;
                    return match self.pending {
                        Some((k, until)) => {
                            self.pending = Some((k, until.min(grace)));
                            None
                        }
                        None => Some(Ok(Ended::Done(self.forwarded))),
                    };
                }
                if !self.lockstep() {
                    // Realtime: the plant does not wait; the seat is lost at once.
                    return Some(Ok(Ended::SeatLost {
                        name,
                        step: self.pending.map_or(self.forwarded, |(k, _)| k),
                    }));
                }
                // Lockstep (the plant waits, so the wait changes no step): lost once what it
                // sent before leaving, and the run's last Mode, had their time to come.
                self.lost = Some((name, now + TERMINAL_GRACE.as_nanos() as u64));
            }
        }
        None
    }

    /// The deadlines due at `now`; `Some` once the downlink has ended.
    fn on_deadlines(&mut self, now: u64, stop: &StopFlag) -> Option<Result<Ended, GatewayError>> {
        if let Some((name, deadline)) = self.lost.take() {
            if now >= deadline {
                return Some(Ok(Ended::SeatLost {
                    name,
                    step: self.pending.map_or(self.forwarded, |(k, _)| k),
                }));
            }
            self.lost = Some((name, deadline));
        }
        if !self.started {
            if self.seat.is_some() {
                self.heartbeat.beat(life::READY, 0);
            } else if now > self.startup_end {
                return Some(Err(GatewayError::Timeout {
                    waiting: format!(
                        "for a remote seat to claim {} (dfav attach controller)",
                        crate::keys::claim(&self.opts.run_id)
                    ),
                    seconds: self.opts.startup.as_secs_f64(),
                }));
            }
            return stop.stopped().then_some(Err(GatewayError::Stopped));
        }
        if let Some((k, until)) = self.pending {
            if now >= until {
                if self.lockstep() {
                    eprintln!(
                        "dfav-gateway: Command {k} did not come within {} ms: step reported handled without it (the plant holds, then fails safe)",
                        self.opts.link_timeout.unwrap_or_default().as_millis()
                    );
                }
                if self.answered(k) {
                    return Some(Ok(Ended::Done(k)));
                }
            }
        }
        stop.stopped().then_some(Err(GatewayError::Stopped))
    }
}
