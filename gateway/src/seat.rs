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
//! - the **downlink** takes each Command from zenoh (`.../command`, a subscriber callback copies
//!   it into a bounded channel: no allocation) and publishes it with the heartbeat "handled k".
//!
//! Link loss. Realtime: a Command that does not come is late at the plant, which holds the last
//! one and then flies its failsafe (the graduated watchdog), as for a silent controller. Lockstep:
//! the plant waits for an alive controller however slow, and the gateway waits for Command k as
//! long as the remote seat is present (its liveliness token, which zenoh withdraws when the
//! seat's session closes or its lease expires on a link that went silent), or at most
//! `--link-timeout-ms` when that is given; then, or at once while no remote seat is present,
//! the downlink reports step k handled without a Command, exactly what a muted controller does:
//! the plant counts it lost, holds, then fails safe. A remote seat that comes
//! back (a new `dfav attach`) answers the next Mode: the plant's silence ends, as with a
//! restarted controller.

use crate::info::RunInfo;
use crate::link::{self, Role as LinkRole};
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::process::{Dropper, Heartbeat, PeerWatch, ProcessArgs, StopFlag, TimingMode};
use bus::{chain_flags, clock, life, state_flags, Bus, CommandMsg, Role, StateMsg};
use crossbeam_channel::{Receiver as ChanRx, RecvTimeoutError, Sender as ChanTx};
use std::path::PathBuf;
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
    /// Command k from the remote seat.
    Command(CommandMsg),
    /// Mode k (and State k) went out on zenoh at `at_ns`; `terminal`: it is the run's last step.
    Forwarded {
        seq: u64,
        at_ns: u64,
        terminal: bool,
    },
    /// The remote seat's liveliness token appeared (true) or went away (false).
    Seat(bool),
    /// The plant is gone or a signal arrived: nothing left to relay.
    End,
}

/// Serve the seat until the run ends (the terminal step is relayed, or the plant is gone).
pub fn serve(opts: &SeatOptions) -> Result<(), GatewayError> {
    let args = &opts.args;
    let stop = StopFlag::install();
    let scenario = std::fs::read_to_string(&args.scenario).map_err(|e| GatewayError::Io {
        path: args.scenario.clone(),
        why: e.to_string(),
    })?;
    let sc =
        scenario::Scenario::load(&args.scenario).map_err(|e| GatewayError::Bus(e.to_string()))?;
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
    let (tx, rx) = crossbeam_channel::bounded::<Down>(256);
    let _zenoh = declare_sim_side(&session, &info, &tx)?;
    let (up_ready_tx, up_ready_rx) = crossbeam_channel::bounded::<()>(1);
    let down = {
        let opts = opts.clone();
        let stop = stop.clone();
        std::thread::Builder::new()
            .name("downlink".into())
            .spawn(move || downlink(&opts, &rx, &up_ready_rx, &stop))
            .map_err(|e| GatewayError::Bus(format!("cannot start the downlink thread: {e}")))?
    };
    let up = uplink(&session, opts, h, &tx, up_ready_tx, &stop);
    if up.is_err() {
        let _ = tx.send(Down::End);
    }
    let down = down
        .join()
        .map_err(|_| GatewayError::Bus("the downlink thread panicked".into()))?;
    let _ = session.close().wait();
    up.and(down)
}

/// What the sim side declares on zenoh, held for the run (dropping undeclares).
struct SimSide {
    _queryable: zenoh::query::Queryable<()>,
    _token: zenoh::liveliness::LivelinessToken,
    _seat: zenoh::pubsub::Subscriber<()>,
    _commands: zenoh::pubsub::Subscriber<()>,
}

fn declare_sim_side(
    session: &Session,
    info: &RunInfo,
    tx: &ChanTx<Down>,
) -> Result<SimSide, GatewayError> {
    let run = &info.run_id;
    let description = info.to_json();
    let info_key = keys::run_info(run);
    let reply_key = info_key.clone();
    let queryable = session
        .declare_queryable(&info_key)
        .callback(move |query| {
            let _ = query.reply(&reply_key, description.as_str()).wait();
        })
        .wait()
        .map_err(|e| GatewayError::zenoh(format!("queryable {info_key}"), e))?;
    let token = session
        .liveliness()
        .declare_token(keys::gateway_alive(run))
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness token", e))?;
    let seat_tx = tx.clone();
    let seat = session
        .liveliness()
        .declare_subscriber(keys::seat_alive(run))
        .history(true)
        .callback(move |s| {
            let _ = seat_tx.send(Down::Seat(s.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness subscriber", e))?;
    let cmd_tx = tx.clone();
    let commands = session
        .declare_subscriber(keys::command(run))
        .callback(move |s| match CommandMsg::read(&s.payload().to_bytes()) {
            Ok(c) => {
                let _ = cmd_tx.send(Down::Command(c));
            }
            Err(e) => eprintln!("dfav-gateway: dropped {e}"),
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("command subscriber", e))?;
    Ok(SimSide {
        _queryable: queryable,
        _token: token,
        _seat: seat,
        _commands: commands,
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
    seat: bool,
    started: bool,
    terminal: Option<u64>,
}

fn downlink(
    opts: &SeatOptions,
    rx: &ChanRx<Down>,
    up_ready: &ChanRx<()>,
    stop: &StopFlag,
) -> Result<(), GatewayError> {
    let args = &opts.args;
    let bus = Bus::join(&args.run_id, Role::Controller)?;
    let commands = bus.command()?.sender()?;
    let mut heartbeat = Heartbeat::new(&bus)?;
    let mut drop = Dropper::new(args.drop_every);
    let lockstep = args.mode == TimingMode::Lockstep;
    up_ready
        .recv()
        .map_err(|_| GatewayError::Bus("the uplink could not start".into()))?;
    let mut st = DownState {
        pending: None,
        seat: false,
        started: false,
        terminal: None,
    };
    let startup_end = clock::now_ns() + opts.startup.as_nanos() as u64;
    eprintln!("dfav-gateway: waiting for a remote seat (dfav attach controller)");
    loop {
        let now = clock::now_ns();
        // Before the first step: READY every 5 ms once a seat is there (the plant starts then).
        let wait_ns = match st.pending {
            _ if !st.started => 5_000_000,
            // Sliced, so that a signal is seen while Command k is awaited without a limit.
            Some((_, until)) => until.saturating_sub(now).clamp(1, 50_000_000),
            None => 50_000_000,
        };
        match rx.recv_timeout(Duration::from_nanos(wait_ns)) {
            Ok(Down::Command(c)) => {
                let k = c.header.seq;
                if !drop.drop_this() {
                    commands.send(&c)?;
                }
                heartbeat.handled(k, args.mode);
                if st.pending.is_some_and(|(p, _)| p <= k) {
                    st.pending = None;
                }
                if st.terminal.is_some_and(|t| k >= t) {
                    heartbeat.beat(life::DONE, k);
                    return Ok(());
                }
            }
            Ok(Down::Forwarded {
                seq,
                at_ns,
                terminal,
            }) => {
                st.started = true;
                if terminal {
                    st.terminal = Some(seq);
                }
                if lockstep && !st.seat {
                    // No seat: nothing will answer; the plant counts Command k lost at once.
                    heartbeat.handled(seq, args.mode);
                    if terminal {
                        heartbeat.beat(life::DONE, seq);
                        return Ok(());
                    }
                } else {
                    let limit = if lockstep {
                        opts.link_timeout
                    } else {
                        // Realtime: the plant does not wait; only the terminal step is waited for.
                        Some(Duration::from_secs(1))
                    };
                    let until = limit.map_or(u64::MAX, |l| at_ns + l.as_nanos() as u64);
                    st.pending = Some((seq, until));
                }
            }
            Ok(Down::Seat(present)) => {
                if present != st.seat {
                    eprintln!(
                        "dfav-gateway: remote seat {}",
                        if present { "joined" } else { "gone" }
                    );
                }
                st.seat = present;
                if !present && lockstep {
                    if let Some((k, _)) = st.pending.take() {
                        heartbeat.handled(k, args.mode);
                    }
                }
            }
            Ok(Down::End) | Err(RecvTimeoutError::Disconnected) => return Ok(()),
            Err(RecvTimeoutError::Timeout) => {
                if !st.started {
                    if st.seat {
                        heartbeat.beat(life::READY, 0);
                    } else if clock::now_ns() > startup_end {
                        return Err(GatewayError::Timeout {
                            waiting: "for a remote seat (dfav attach controller)".into(),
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
                        st.pending = None;
                        if lockstep {
                            eprintln!(
                                "dfav-gateway: Command {k} did not come within {} ms: step reported handled without it (the plant holds, then fails safe)",
                                opts.link_timeout.unwrap_or_default().as_millis()
                            );
                            heartbeat.handled(k, args.mode);
                        }
                        if st.terminal.is_some_and(|t| k >= t) {
                            heartbeat.beat(life::DONE, k);
                            return Ok(());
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
