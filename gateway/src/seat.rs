//! The sim side: the controller's seat of a run, taken on the run's iceoryx2 bus and served over
//! zenoh. To the plant, the supervisor and the launcher this process is the controller: it
//! subscribes State and Mode and publishes Command and the controller's heartbeat as
//! dfav-controller does, so it is watched, reported and failsafe-handled as the controller is
//! (its death is the controller's death).
//!
//! The loop's two legs, each without a thread hand-off:
//!
//! - **up**: the uplink (the calling thread) waits for Mode k on the run's bus and puts State k
//!   and Mode k on zenoh (`dfav/<run>/state`, `.../mode`) the moment Mode k arrives;
//! - **down**: the zenoh callback that receives the holder's Command k publishes it on the
//!   run's bus with the heartbeat "handled k" before it returns ([`crate::downlink`], with
//!   ports of iceoryx2's thread-safe variant); the downlink's own thread only keeps deadlines.
//!
//! **One owner** ([`crate::owner`]): the first remote seat that claims the seat on
//! `dfav/<run>/claim` holds it for the run, under a secret token in its keys; later claimants
//! are refused, and Commands, heartbeats and seat tokens of any other session are ignored and
//! counted (`seat.json` in the run folder, then report.json).
//!
//! **Exact under misbehaviour.** The gateway forwards every Command of the holder unchanged and
//! reports to the plant only "step k handled" for the step it is at: a wrong sequence number,
//! a duplicate, a Command of a past step, a NaN or a wrong protocol version costs exactly the
//! one Command, as on the local bus (the plant judges; [`crate::downlink`] says how).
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

use crate::downlink::{Down, Downlink, DownlinkOptions};
use crate::info::RunInfo;
use crate::link::{self, Role as LinkRole};
use crate::owner::{lock_owners, new_token, Claim, Owners, Ownership, Verdict};
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::process::{PeerWatch, ProcessArgs, StopFlag, TimingMode};
use bus::{chain_flags, clock, seat_pairing, Bus, CommandMsg, HeartbeatMsg, Role, StateMsg};
use crossbeam_channel::Sender as ChanTx;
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
    let downlink = Downlink::open(
        DownlinkOptions {
            run_id: args.run_id.clone(),
            mode: args.mode,
            drop_every: args.drop_every,
            link_timeout: opts.link_timeout,
            startup: opts.startup,
        },
        Arc::clone(&owners),
    )?;
    let zenoh = declare_sim_side(&session, &info, &owners, &downlink)?;
    let (up_ready_tx, up_ready_rx) = crossbeam_channel::bounded::<()>(1);
    let down = {
        let (stop, downlink, run) = (stop.clone(), Arc::clone(&downlink), args.run_id.clone());
        std::thread::Builder::new()
            .name("downlink".into())
            .spawn(move || {
                up_ready_rx.recv().map_err(|_| GatewayError::Thread {
                    what: "the uplink could not start",
                    source: None,
                })?;
                eprintln!(
                    "dfav-gateway: waiting for a remote seat to claim {} (dfav attach controller, or a seat of the Python package)",
                    keys::claim(&run)
                );
                downlink.run(&stop)
            })
            .map_err(|e| GatewayError::Thread {
                what: "cannot start the downlink thread",
                source: Some(e),
            })?
    };
    let up = uplink(&session, opts, h, &downlink, up_ready_tx, &stop);
    if up.is_err() {
        downlink.deliver(Down::End);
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
    let o = lock_owners(owners);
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
    downlink: &Arc<Downlink>,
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
                        let v = lock_owners(&owners).claim(&claim, clock::now_ns(), token);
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
        let (owners, tx, prefix) = (
            Arc::clone(owners),
            Arc::clone(downlink),
            keys::seat_alive(run),
        );
        session
            .liveliness()
            .declare_subscriber(keys::any_seat_alive(run))
            .history(true)
            .callback(move |s| {
                let present = s.kind() == SampleKind::Put;
                let mut o = lock_owners(&owners);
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
                    tx.deliver(Down::Seat(e));
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("liveliness subscriber", e))?
    };
    let commands = {
        let (owners, tx, prefix) = (Arc::clone(owners), Arc::clone(downlink), keys::command(run));
        let warned = AtomicBool::new(false);
        session
            .declare_subscriber(keys::any_command(run))
            .callback(move |s| {
                let key = s.key_expr().as_str();
                if !lock_owners(&owners).is_holders(keys::token_in(key, &prefix)) {
                    if !warned.swap(true, Ordering::Relaxed) {
                        eprintln!("dfav-gateway: a Command put on {key} by a session that does not hold the seat: ignored (all such puts are counted in seat.json)");
                    }
                    return;
                }
                match CommandMsg::read(&s.payload().to_bytes()) {
                    Ok(c) => {
                        // On the run's bus before this callback returns.
                        tx.deliver(Down::Command(c));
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
            Arc::clone(downlink),
            protocol::service_name(run, "beat"),
        );
        session
            .declare_subscriber(keys::any_beat(run))
            .callback(move |s| {
                if !lock_owners(&owners).holds(keys::token_in(s.key_expr().as_str(), &prefix)) {
                    return;
                }
                if let Ok(hb) = HeartbeatMsg::read(&s.payload().to_bytes()) {
                    tx.deliver(Down::Beat {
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
    downlink: &Downlink,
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
        if downlink.ended() {
            // The downlink ended first (the seat is lost): nothing goes out any more.
            return Ok(());
        }
        let Some(mode) = modes.recv_timeout(slice, args.wait)? else {
            if stop.stopped() {
                downlink.deliver(Down::End);
                return Err(GatewayError::Stopped);
            }

            plant.poll();
            if !plant.alive() {
                eprintln!("dfav-gateway: the plant is gone: nothing left to relay");
                downlink.deliver(Down::End);
                return Ok(());
            }
            continue;
        };
        let k = mode.header.seq;
        let give_up = if mode.flags & chain_flags::STATE_LOST != 0 {
            0
        } else {
            clock::now_ns() + state_wait.as_nanos() as u64
        };
        // State k before Mode k, as on the bus; earlier States that queued up go too.
        while sent.is_none_or(|s| seat_pairing::is_behind(&mode, &s)) {
            let next = match states.try_recv()? {
                Some(s) => Some(s),
                None if clock::now_ns() < give_up => states.recv_until(give_up, args.wait)?,
                None => None,
            };
            let Some(s) = next else { break };
            put(&state_pub, s.bytes(), "state")?;
            sent = Some(s);
        }
        let terminal = sent.is_some_and(|s| s.header.seq == k && s.is_terminal());
        // The downlink awaits Command k before Mode k goes out: the answer, which the zenoh
        // callback delivers, may come before this thread is back from the put.
        downlink.deliver(Down::Forwarded {
            seq: k,
            at_ns: clock::now_ns(),
            terminal,
        });
        put(&mode_pub, mode.bytes(), "mode")?;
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
