//! The sim side: the controller's seat of a run, taken on the run's iceoryx2 bus and served over
//! zenoh. To the plant, the supervisor and the launcher this process is the controller: it
//! subscribes State and Mode and publishes Command and the controller's heartbeat as
//! dfav-controller does, so it is watched, reported and failsafe-handled as the controller is
//! (its death is the controller's death).
//!
//! Two threads, each with its own iceoryx2 node (ports are not `Send`):
//!
//! - the **uplink** (the calling thread) waits for Mode k, puts State k and Mode k on zenoh
//!   (`dfav/<run>/state`, `.../mode`) the moment Mode k arrives, and tells the downlink;
//! - the **downlink** takes each Command of the seat's holder from zenoh (a subscriber callback
//!   copies it into a bounded channel: no allocation) and publishes it with the heartbeat
//!   "handled k".
//!
//! **One owner** ([`crate::owner`]): the first remote seat that claims the seat on
//! `dfav/<run>/claim` holds it for the run, under a secret token in its keys; later claimants
//! are refused, and Commands, heartbeats and seat tokens of any other session are ignored and
//! counted (`seat.json` in the run folder, then report.json).
//!
//! **Exact under misbehaviour.** The gateway forwards every Command of the holder unchanged and
//! reports to the plant only "step k handled" for the step it is at: a wrong sequence number,
//! a duplicate, a Command of a past step, a NaN or a wrong protocol version costs exactly the
//! one Command, as on the local bus (the plant judges; `relay_commands` says how).
//!
//! **A lost seat is a failure.** Once the run has started, the holder's liveliness token going
//! away (its session closed, its link broke, or zenoh's lease on a silent link expired) ends
//! this process with exit 1, "remote seat NAME gone at step k": to the plant and the launcher
//! that is the controller's death, failsafe at once and a failure in report.json; with
//! `--restart-on-failure controller` the launcher starts a new sim side, which a new seat
//! claims. Realtime: a Command that does not come is late at the plant, which holds the last
//! one and then flies its failsafe (the graduated watchdog), as for a silent controller.
//! Lockstep: the gateway waits for Command k as long as the seat is held, or at most
//! `--link-timeout-ms` when that is given; then the downlink reports step k handled without a
//! Command, exactly what a muted controller does: the plant counts it lost, holds, then fails
//! safe.

use crate::info::RunInfo;
use crate::link::{self, Role as LinkRole};
use crate::owner::{new_token, Claim, Ownership, SeatEvent, Verdict};
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::process::{Dropper, Heartbeat, PeerWatch, ProcessArgs, StopFlag, TimingMode};
use bus::{chain_flags, clock, life, state_flags, Bus, CommandMsg, HeartbeatMsg, Role, StateMsg};
use crossbeam_channel::{Receiver as ChanRx, RecvTimeoutError, Sender as ChanTx};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// Everything the sim side needs.
#[derive(Clone, Debug)]
pub struct SeatOptions {
    pub args: ProcessArgs,
    pub listen: Vec<String>,
    pub config_file: Option<PathBuf>,
    /// Lockstep: how long Command k may take over the link before step k is reported handled
    /// without it (`None`: as long as the remote seat is present).
    pub link_timeout: Option<Duration>,
    /// How long to wait for a remote seat before the run can start.
    pub startup: Duration,
}

/// What the downlink thread learns, in order.
#[allow(clippy::large_enum_variant)] // on the stack, copied into a preallocated channel slot
enum Down {
    /// A Command from the seat's holder (any sequence number: the plant judges it).
    Command(CommandMsg),
    /// The holder's lockstep heartbeat: it has handled step `step` (answered Mode `step`, or
    /// decided not to).
    Beat { life: u32, step: u64 },
    /// Mode k (and State k) went out on zenoh at `at_ns`; `terminal`: it is the run's last step.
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

/// The seat's ownership, shared by the zenoh callbacks and the downlink.
type Owners = Arc<Mutex<Ownership>>;

fn lock(o: &Owners) -> std::sync::MutexGuard<'_, Ownership> {
    o.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Serve the seat until the run ends (the terminal step is relayed, or the plant is gone).
pub fn serve(opts: &SeatOptions) -> Result<(), GatewayError> {
    let args = &opts.args;
    let stop = StopFlag::install();
    let scenario =
        std::fs::read_to_string(&args.scenario).map_err(|e| GatewayError::io(&args.scenario, e))?;
    let sc = scenario::Scenario::load(&args.scenario)?;
    let h = 1.0 / args.rate.unwrap_or(sc.sim.rate);
    let info = RunInfo {
        run_id: args.run_id.clone(),
        protocol: protocol::PROTOCOL_VERSION,
        mode: args.mode,
        scenario,
    };
    let config = link::config(
        &LinkRole::Listen(opts.listen.clone()),
        opts.config_file.as_deref(),
    )?;
    let session = link::open(config, &format!("listening on {}", opts.listen.join(", ")))?;
    eprintln!(
        "dfav-gateway: run {} served on {} (zenoh {})",
        args.run_id,
        opts.listen.join(", "),
        session.zid()
    );
    let owners: Owners = Arc::new(Mutex::new(Ownership::new(
        &args.run_id,
        protocol::PROTOCOL_VERSION,
    )));
    let (tx, rx) = crossbeam_channel::bounded::<Down>(256);
    let zenoh = declare_sim_side(&session, &info, &owners, &tx)?;
    let (up_ready_tx, up_ready_rx) = crossbeam_channel::bounded::<()>(1);
    let down_ended = Arc::new(AtomicBool::new(false));
    let down = {
        let opts = opts.clone();
        let stop = stop.clone();
        let (owners, ended) = (Arc::clone(&owners), Arc::clone(&down_ended));
        std::thread::Builder::new()
            .name("downlink".into())
            .spawn(move || {
                let r = downlink(&opts, &rx, &up_ready_rx, &owners, &stop);
                ended.store(true, Ordering::Release);
                r
            })
            .map_err(|e| GatewayError::Thread {
                what: "cannot start the downlink thread",
                source: Some(e),
            })?
    };
    let up = uplink(&session, opts, h, &tx, up_ready_tx, &stop, &down_ended);
    if up.is_err() {
        let _ = tx.send(Down::End);
    }
    let down = down.join().map_err(|_| GatewayError::Thread {
        what: "the downlink thread panicked",
        source: None,
    })?;
    drop(zenoh);
    let _ = session.close().wait();
    report_ownership(args, &owners);
    // The downlink's verdict first: a lost seat ends the uplink too, as "the plant is gone".
    down.and(up)
}

/// The seat's ownership at the end, into `seat.json` beside the run's scenario (the run
/// folder), which the launcher puts into report.json; and one line when anything was ignored.
fn report_ownership(args: &ProcessArgs, owners: &Owners) {
    let o = lock(owners);
    if o.foreign_commands + o.foreign_tokens + o.refused_claims > 0 {
        eprintln!(
            "dfav-gateway: ignored {} Command(s) and {} seat token(s) from sessions other than the seat's holder; refused {} claim(s)",
            o.foreign_commands, o.foreign_tokens, o.refused_claims
        );
    }
    if let Some(dir) = args.scenario.parent() {
        let path = dir.join(SEAT_REPORT);
        if let Err(e) = std::fs::write(&path, o.to_json().to_string()) {
            eprintln!("dfav-gateway: cannot write {}: {e}", path.display());
        }
    }
}

/// The file, in the run folder, where the sim side leaves the seat's ownership.
pub const SEAT_REPORT: &str = "seat.json";

/// What the sim side declares on zenoh, held for the run (dropping undeclares).
struct SimSide {
    _info: zenoh::query::Queryable<()>,
    _claim: zenoh::query::Queryable<()>,
    _token: zenoh::liveliness::LivelinessToken,
    _seat: zenoh::pubsub::Subscriber<()>,
    _commands: zenoh::pubsub::Subscriber<()>,
    _beats: zenoh::pubsub::Subscriber<()>,
}

fn declare_sim_side(
    session: &Session,
    info: &RunInfo,
    owners: &Owners,
    tx: &ChanTx<Down>,
) -> Result<SimSide, GatewayError> {
    let run = &info.run_id;
    let description = info.to_json();
    let info_key = keys::run_info(run);
    let reply_key = info_key.clone();
    let info_queryable = session
        .declare_queryable(&info_key)
        .callback(move |query| {
            let _ = query.reply(&reply_key, description.as_str()).wait();
        })
        .wait()
        .map_err(|e| GatewayError::zenoh(format!("queryable {info_key}"), e))?;
    let claim_key = keys::claim(run);
    let claim_queryable = {
        let (owners, key, mode) = (Arc::clone(owners), claim_key.clone(), info.mode.name());
        session
            .declare_queryable(&claim_key)
            .callback(move |query| {
                let text = query
                    .payload()
                    .map(|p| String::from_utf8_lossy(&p.to_bytes()).into_owned())
                    .unwrap_or_default();
                let verdict = match (Claim::from_json(&text), new_token()) {
                    (Ok(claim), Ok(token)) => {
                        let v = lock(&owners).claim(&claim, clock::now_ns(), token);
                        match &v {
                            Verdict::Granted { .. } => {
                                eprintln!("dfav-gateway: seat granted to {}", claim.name)
                            }
                            Verdict::Refused { why } => {
                                eprintln!("dfav-gateway: claim of {} refused: {why}", claim.name)
                            }
                        }
                        v
                    }
                    (Err(why), _) => Verdict::Refused {
                        why: format!(
                            "a claim must be JSON {{\"protocol\": N, \"name\": \"...\"}}: {}",
                            crate::error::chain(&why)
                        ),
                    },
                    (_, Err(e)) => Verdict::Refused {
                        why: format!("the sim side cannot make a seat token: {e}"),
                    },
                };
                let _ = query.reply(&key, verdict.to_json(mode)).wait();
            })
            .wait()
            .map_err(|e| GatewayError::zenoh(format!("queryable {claim_key}"), e))?
    };
    let token = session
        .liveliness()
        .declare_token(keys::gateway_alive(run))
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness token", e))?;
    let seat = {
        let (owners, tx, prefix) = (Arc::clone(owners), tx.clone(), keys::seat_alive(run));
        session
            .liveliness()
            .declare_subscriber(keys::any_seat_alive(run))
            .history(true)
            .callback(move |s| {
                let present = s.kind() == SampleKind::Put;
                let mut o = lock(&owners);
                let event = match keys::token_in(s.key_expr().as_str(), &prefix) {
                    Some(token) => o.seat_token(token, present),
                    None => {
                        if present {
                            o.foreign_tokens += 1;
                        }
                        None
                    }
                };
                drop(o);
                if let Some(e) = event {
                    let _ = tx.send(Down::Seat(e));
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("liveliness subscriber", e))?
    };
    let commands = {
        let (owners, tx, prefix) = (Arc::clone(owners), tx.clone(), keys::command(run));
        let warned = AtomicBool::new(false);
        session
            .declare_subscriber(keys::any_command(run))
            .callback(move |s| {
                let key = s.key_expr().as_str();
                if !lock(&owners).is_holders(keys::token_in(key, &prefix)) {
                    if !warned.swap(true, Ordering::Relaxed) {
                        eprintln!("dfav-gateway: a Command put on {key} by a session that does not hold the seat: ignored (all such puts are counted in seat.json)");
                    }
                    return;
                }
                match CommandMsg::read(&s.payload().to_bytes()) {
                    Ok(c) => {
                        let _ = tx.send(Down::Command(c));
                    }
                    Err(e) => eprintln!("dfav-gateway: dropped {e} from the seat's holder"),
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("command subscriber", e))?
    };
    let beats = {
        let (owners, tx, prefix) = (
            Arc::clone(owners),
            tx.clone(),
            protocol::service_name(run, "beat"),
        );
        session
            .declare_subscriber(keys::any_beat(run))
            .callback(move |s| {
                if !lock(&owners).holds(keys::token_in(s.key_expr().as_str(), &prefix)) {
                    return;
                }
                if let Ok(hb) = HeartbeatMsg::read(&s.payload().to_bytes()) {
                    let _ = tx.send(Down::Beat {
                        life: hb.life,
                        step: hb.step,
                    });
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("heartbeat subscriber", e))?
    };
    Ok(SimSide {
        _info: info_queryable,
        _claim: claim_queryable,
        _token: token,
        _seat: seat,
        _commands: commands,
        _beats: beats,
    })
}

/// A publisher on the loop's path: no batching (express), never dropped, the highest priority.
pub fn loop_publisher(session: &Session, key: String) -> Result<Publisher<'static>, GatewayError> {
    session
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| GatewayError::zenoh(format!("publisher {key}"), e))
}

fn uplink(
    session: &Session,
    opts: &SeatOptions,
    h: f64,
    tx: &ChanTx<Down>,
    ready: ChanTx<()>,
    stop: &StopFlag,
    down_ended: &AtomicBool,
) -> Result<(), GatewayError> {
    let args = &opts.args;
    let run = &args.run_id;
    let bus = Bus::join(run, Role::Controller)?;
    let modes = bus.mode()?.receiver(16)?;
    let states = bus.state()?.receiver_polled(16)?;
    let mut plant = PeerWatch::new(&bus, Role::Plant)?;
    let state_pub = loop_publisher(session, keys::state(run))?;
    let mode_pub = loop_publisher(session, keys::mode(run))?;
    let _ = ready.send(());
    let realtime = args.mode == TimingMode::Realtime;
    // As long as the controller waits for a State that trails its Mode.
    let state_wait = if realtime {
        Duration::from_secs_f64(h)
    } else {
        Duration::from_millis(500)
    };
    let slice = args.peer_wait_slice();
    // The last State put on zenoh (a resample Mode needs the resample State).
    let mut sent: Option<StateMsg> = None;
    loop {
        if down_ended.load(Ordering::Acquire) {
            // The downlink ended first (the seat is lost): nothing goes out any more.
            return Ok(());
        }
        let Some(mode) = modes.recv_timeout(slice, args.wait)? else {
            if stop.stopped() {
                let _ = tx.send(Down::End);
                return Err(GatewayError::Stopped);
            }

            plant.poll();
            if !plant.alive() {
                eprintln!("dfav-gateway: the plant is gone: nothing left to relay");
                let _ = tx.send(Down::End);
                return Ok(());
            }
            continue;
        };
        let k = mode.header.seq;
        let resample = mode.flags & chain_flags::RESAMPLE != 0;
        let behind = |s: &StateMsg| {
            s.header.seq < k
                || (resample && s.header.seq == k && s.flags & state_flags::RESAMPLE == 0)
        };
        let give_up = if mode.flags & chain_flags::STATE_LOST != 0 {
            0
        } else {
            clock::now_ns() + state_wait.as_nanos() as u64
        };
        // State k before Mode k, as on the bus; earlier States that queued up go too.
        while sent.is_none_or(|s| behind(&s)) {
            let next = match states.try_recv()? {
                Some(s) => Some(s),
                None if clock::now_ns() < give_up => states.recv_until(give_up, args.wait)?,
                None => None,
            };
            let Some(s) = next else { break };
            put(&state_pub, s.bytes(), "state")?;
            sent = Some(s);
        }
        put(&mode_pub, mode.bytes(), "mode")?;
        let terminal = sent.is_some_and(|s| s.header.seq == k && s.is_terminal());
        let _ = tx.send(Down::Forwarded {
            seq: k,
            at_ns: clock::now_ns(),
            terminal,
        });
        if terminal {
            return Ok(());
        }
    }
}

fn put(publisher: &Publisher<'_>, bytes: &[u8], what: &str) -> Result<(), GatewayError> {
    publisher
        .put(bytes)
        .wait()
        .map_err(|e| GatewayError::zenoh(format!("put {what}"), e))
}

/// Where the downlink is in the run.
struct DownState {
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
}

/// How long the terminal Command may come after its seat's liveliness token went away (zenoh
/// sends the token's end at a higher priority than the puts before it, and the downlink learns
/// that a Mode went out only once its put returned: either may come after the token's end).
const TERMINAL_GRACE: Duration = Duration::from_millis(500);

/// How the downlink ends: the run relayed to its end, or the seat lost.
enum Ended {
    Done(u64),
    SeatLost { name: String, step: u64 },
}

fn downlink(
    opts: &SeatOptions,
    rx: &ChanRx<Down>,
    up_ready: &ChanRx<()>,
    owners: &Owners,
    stop: &StopFlag,
) -> Result<(), GatewayError> {
    let args = &opts.args;
    let bus = Bus::join(&args.run_id, Role::Controller)?;
    let commands = bus.command()?.sender()?;
    let mut heartbeat = Heartbeat::new(&bus)?;
    up_ready.recv().map_err(|_| GatewayError::Thread {
        what: "the uplink could not start",
        source: None,
    })?;
    eprintln!(
        "dfav-gateway: waiting for a remote seat to claim {} (dfav attach controller, or a seat of the Python package)",
        keys::claim(&args.run_id)
    );
    let ended = relay_commands(opts, rx, owners, stop, &commands, &mut heartbeat)?;
    match ended {
        Ended::Done(k) => {
            heartbeat.beat(life::DONE, k);
            Ok(())
        }
        Ended::SeatLost { name, step } => {
            heartbeat.beat(life::FAILED, step);
            Err(GatewayError::Gone(format!(
                "remote seat {name} gone at step {step} (its zenoh session closed, its link was lost or it withdrew its liveliness token): the controller's seat is empty"
            )))
        }
    }
}

/// Each Command of the seat's holder to the bus with its "handled" beat, until the run's end.
///
/// Lockstep, for Command k awaited (Mode k is out): a Command numbered k, or wrongly numbered
/// ahead, is the seat's answer to Mode k (the plant applies the one and rejects the other, as
/// Command k lost); one numbered behind (a duplicate, a past step) goes to the plant, which
/// discards it, and Command k is still awaited; the holder's heartbeat "step k handled" without
/// a Command k means it sent none. The beat this process publishes for the plant is always "k
/// handled", never a wrong number: the plant's count of lost Commands is the local seat's.
fn relay_commands(
    opts: &SeatOptions,
    rx: &ChanRx<Down>,
    owners: &Owners,
    stop: &StopFlag,
    commands: &bus::Sender<CommandMsg>,
    heartbeat: &mut Heartbeat,
) -> Result<Ended, GatewayError> {
    let args = &opts.args;
    let mut drop = Dropper::new(args.drop_every);
    let lockstep = args.mode == TimingMode::Lockstep;
    let mut st = DownState {
        pending: None,
        seat: None,
        started: false,
        forwarded: 0,
        terminal: None,
        lost: None,
    };
    let startup_end = clock::now_ns() + opts.startup.as_nanos() as u64;
    loop {
        let now = clock::now_ns();
        if let Some((name, deadline)) = st.lost.take() {
            if now >= deadline {
                return Ok(Ended::SeatLost {
                    name,
                    step: st.pending.map_or(st.forwarded, |(k, _)| k),
                });
            }
            st.lost = Some((name, deadline));
        }
        // Before the first step: READY every 5 ms once a seat is there (the plant starts then).
        let wait_ns = match st.pending {
            _ if !st.started => 5_000_000,
            // Sliced, so that a signal is seen while Command k is awaited without a limit.
            Some((_, until)) => until.saturating_sub(now).clamp(1, 50_000_000),
            None => 50_000_000,
        };
        let wait_ns = st
            .lost
            .as_ref()
            .map_or(wait_ns, |(_, d)| wait_ns.min(d.saturating_sub(now).max(1)));
        // Step `answered` is handled: beat it for the plant; the terminal one ends the relay.
        let answered = |st: &mut DownState, k: u64, heartbeat: &mut Heartbeat| {
            st.pending = None;
            heartbeat.handled(k, args.mode);
            st.terminal.is_some_and(|t| k >= t)
        };
        match rx.recv_timeout(Duration::from_nanos(wait_ns)) {
            Ok(Down::Command(c)) => {
                let seq = c.header.seq;
                if !drop.drop_this() {
                    commands.send(&c)?;
                }
                if let Some((k, _)) = st.pending.filter(|&(k, _)| seq >= k) {
                    if answered(&mut st, k, heartbeat) {
                        return Ok(Ended::Done(k));
                    }
                }
            }
            Ok(Down::Beat { life: l, step }) => {
                if l != life::RUNNING {
                    continue;
                }
                if let Some((k, _)) = st.pending.filter(|&(k, _)| step >= k) {
                    if answered(&mut st, k, heartbeat) {
                        return Ok(Ended::Done(k));
                    }
                }
            }
            Ok(Down::Forwarded {
                seq,
                at_ns,
                terminal,
            }) => {
                if !st.started {
                    st.started = true;
                    lock(owners).start();
                }
                st.forwarded = seq;
                if terminal {
                    st.terminal = Some(seq);
                }
                if lockstep && st.seat.is_none() {
                    // No seat yet (a sim side restarted mid-run): nothing will answer; the
                    // plant counts Command k lost at once, holds, then fails safe.
                    if answered(&mut st, seq, heartbeat) {
                        return Ok(Ended::Done(seq));
                    }
                    continue;
                }
                let limit = if lockstep {
                    opts.link_timeout
                } else {
                    // Realtime: the plant does not wait; only the terminal step is waited for.
                    Some(Duration::from_secs(1))
                };
                let until = limit.map_or(u64::MAX, |l| at_ns + l.as_nanos() as u64);
                st.pending = Some((seq, until));
            }
            Ok(Down::Seat(event)) => match event {
                SeatEvent::Joined(name) => {
                    eprintln!("dfav-gateway: remote seat {name} joined");
                    st.seat = Some(name);
                    if st.started {
                        // A sim side started mid-run (a restart): the plant counts the
                        // controller back once it announces READY.
                        heartbeat.beat(life::READY, st.forwarded);
                    }
                }
                SeatEvent::LeftBeforeStart(name) => {
                    eprintln!("dfav-gateway: remote seat {name} left before the run started: the seat is free again");
                    st.seat = None;
                }
                SeatEvent::Lost(name) => {
                    st.seat = None;
                    if st.terminal.is_some() {
                        // It left after the run's last Mode: the run is over for it too. Its
                        // last Command may still be on the way (zenoh sends the token's end
                        // at a higher priority than the put before it): wait for it a while.
                        let grace = clock::now_ns() + TERMINAL_GRACE.as_nanos() as u64;
                        match st.pending {
                            Some((k, until)) => st.pending = Some((k, until.min(grace))),
                            None => return Ok(Ended::Done(st.forwarded)),
                        }
                        continue;
                    }
                    if !lockstep {
                        // Realtime: the plant does not wait; the seat is lost at once.
                        return Ok(Ended::SeatLost {
                            name,
                            step: st.pending.map_or(st.forwarded, |(k, _)| k),
                        });
                    }
                    // Lockstep (the plant waits, so the wait changes no step): lost once what it
                    // sent before leaving, and the run's last Mode, had their time to come.
                    st.lost = Some((name, clock::now_ns() + TERMINAL_GRACE.as_nanos() as u64));
                }
            },
            Ok(Down::End) | Err(RecvTimeoutError::Disconnected) => {
                return Ok(Ended::Done(st.forwarded))
            }
            Err(RecvTimeoutError::Timeout) => {
                if !st.started {
                    if st.seat.is_some() {
                        heartbeat.beat(life::READY, 0);
                    } else if clock::now_ns() > startup_end {
                        return Err(GatewayError::Timeout {
                            waiting: format!(
                                "for a remote seat to claim {} (dfav attach controller)",
                                keys::claim(&args.run_id)
                            ),
                            seconds: opts.startup.as_secs_f64(),
                        });
                    }
                    if stop.stopped() {
                        return Err(GatewayError::Stopped);
                    }
                    continue;
                }
                if let Some((k, until)) = st.pending {
                    if clock::now_ns() >= until {
                        if lockstep {
                            eprintln!(
                                "dfav-gateway: Command {k} did not come within {} ms: step reported handled without it (the plant holds, then fails safe)",
                                opts.link_timeout.unwrap_or_default().as_millis()
                            );
                        }
                        if answered(&mut st, k, heartbeat) {
                            return Ok(Ended::Done(k));
                        }
                    }
                }
                if stop.stopped() {
                    return Err(GatewayError::Stopped);
                }
            }
        }
    }
}
