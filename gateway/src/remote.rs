//! The remote side's relay: in the remote host's own iceoryx2 domain it plays the plant and the
//! supervisor for the stock dfav-controller (State and Mode from zenoh published on that domain's
//! `state` and `mode`, with the plant's and the supervisor's heartbeats), and puts the
//! controller's Commands on zenoh. The controller cannot tell it from a local run.
//!
//! Two threads with a node each (iceoryx2 ports are not `Send`): the calling thread publishes
//! what the zenoh callbacks copied into a bounded channel (State k, then Mode k, in the order
//! they were put); the command thread waits for each Command and puts it on zenoh.

use crate::info::RunInfo;
use crate::seat::loop_publisher;
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::process::{Heartbeat, PeerWatch, StopFlag};
use bus::{clock, life, Bus, ModeMsg, Role, StateMsg, WaitStrategy};
use crossbeam_channel::{RecvTimeoutError, Sender as ChanTx};
use std::process::Child;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// What the zenoh callbacks hand to the relay, in arrival order.
#[allow(clippy::large_enum_variant)] // copied into a preallocated channel slot, never boxed
enum Up {
    State(StateMsg),
    Mode(ModeMsg),
    /// The sim side's liveliness token went away: the run is over or its gateway died.
    SimGone,
}

/// After this long without State or Mode, the relay asks whether the sim side's liveliness
/// token is still there (a client whose router vanished is not always told of the token's end).
const QUIET_CHECK: Duration = Duration::from_secs(1);

/// How many liveliness queries in a row must go unanswered before the sim side counts as gone.
const QUIET_CHECKS_TO_GIVE_UP: u32 = 3;

/// Is the sim side's gateway of `run` still on the link (its liveliness token answers)?
fn sim_side_alive(session: &Session, run: &str) -> Result<bool, GatewayError> {
    let replies = session
        .liveliness()
        .get(keys::gateway_alive(run))
        .timeout(Duration::from_millis(500))
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness query", e))?;
    let mut alive = false;
    while let Ok(reply) = replies.recv() {
        alive |= reply.result().is_ok();
    }
    Ok(alive)
}

/// How long the remote controller may take to announce READY.
const CONTROLLER_STARTUP: Duration = Duration::from_secs(30);

/// Relay run `info` between zenoh and this domain's controller until the run's terminal step
/// is relayed. The controller is started by `start` (into `controller`) once this side's
/// services exist: a controller that came first would find none of them (it opens what the
/// plant and the supervisor make).
pub fn relay(
    session: &Session,
    info: &RunInfo,
    token: &str,
    controller: &mut Option<Child>,
    start: impl FnOnce() -> Result<Child, GatewayError>,
    wait: WaitStrategy,
    stop: &StopFlag,
) -> Result<(), GatewayError> {
    let run = &info.run_id;
    let (tx, rx) = crossbeam_channel::bounded::<Up>(256);
    let _subs = subscribe(session, run, &tx)?;
    let plant_bus = Bus::join(run, Role::Plant)?;
    let supervisor_bus = Bus::join(run, Role::Supervisor)?;
    let states = plant_bus.state()?.sender()?;
    let modes = supervisor_bus.mode()?.sender()?;
    let mut plant_hb = Heartbeat::new(&plant_bus)?;
    let mut supervisor_hb = Heartbeat::new(&supervisor_bus)?;
    let mut controller_watch = PeerWatch::new(&plant_bus, Role::Controller)?;
    let terminal = Arc::new(AtomicU64::new(u64::MAX));
    let quit = Arc::new(AtomicBool::new(false));
    let commands = {
        let (session, run, token) = (session.clone(), run.clone(), token.to_string());
        let (terminal, quit, stop) = (Arc::clone(&terminal), Arc::clone(&quit), stop.clone());
        let (ready_tx, ready_rx) = crossbeam_channel::bounded::<Result<(), GatewayError>>(1);
        let t = std::thread::Builder::new()
            .name("commands".into())
            .spawn(move || {
                let keys = (run.as_str(), token.as_str());
                forward_commands(&session, keys, wait, &terminal, &quit, &stop, ready_tx)
            })
            .map_err(|e| GatewayError::Thread {
                what: "cannot start the command thread",
                source: Some(e),
            })?;
        ready_rx.recv().map_err(|_| GatewayError::Thread {
            what: "the command thread ended at start",
            source: None,
        })??;
        t
    };
    let result = (|| {
        let controller = controller.insert(start()?);
        wait_for_controller(
            &mut controller_watch,
            controller,
            &mut [&mut plant_hb, &mut supervisor_hb],
            stop,
        )?;
        let _token = session
            .liveliness()
            .declare_token(keys::seat_alive_of(run, token))
            .wait()
            .map_err(|e| GatewayError::zenoh("liveliness token", e))?;
        eprintln!("dfav-gateway: seat of run {run} taken (the controller is ready)");
        let mut last_state: Option<StateMsg> = None;
        let mut quiet_since = clock::now_ns();
        let mut unanswered = 0;
        loop {
            let got = rx.recv_timeout(Duration::from_millis(100));
            if got.is_ok() {
                quiet_since = clock::now_ns();
            }
            match got {
                Ok(Up::State(s)) => {
                    states.send(&s)?;
                    last_state = Some(s);
                }
                Ok(Up::Mode(m)) => {
                    let k = m.header.seq;
                    if last_state.is_some_and(|s| s.header.seq == k && s.is_terminal()) {
                        terminal.store(k, Ordering::Release);
                    }
                    modes.send(&m)?;
                    supervisor_hb.handled(k, info.mode);
                    if terminal.load(Ordering::Acquire) == k {
                        return Ok(());
                    }
                }
                Ok(Up::SimGone) => {
                    return Err(GatewayError::Gone(format!(
                        "the sim side of run {run} went away (its gateway left the link)"
                    )))
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(GatewayError::Gone("the zenoh session closed".into()))
                }
                Err(RecvTimeoutError::Timeout) => {
                    if stop.stopped() {
                        return Err(GatewayError::Stopped);
                    }
                    if let Ok(Some(status)) = controller.try_wait() {
                        return Err(GatewayError::Gone(format!(
                            "the controller ended ({status}) before the run did"
                        )));
                    }
                    if clock::now_ns() - quiet_since > QUIET_CHECK.as_nanos() as u64 {
                        // One unanswered query is not the end: on a loaded host an answer can
                        // take longer than the query's timeout (a slow lockstep step is quiet).
                        unanswered = if sim_side_alive(session, run)? {
                            0
                        } else {
                            unanswered + 1
                        };
                        if unanswered >= QUIET_CHECKS_TO_GIVE_UP {
                            return Err(GatewayError::Gone(format!(
                                "the sim side of run {run} went away (its liveliness token did not answer {unanswered} queries in a row)"
                            )));
                        }
                        quiet_since = clock::now_ns();
                    }
                }
            }
        }
    })();
    // The terminal Command follows the terminal Mode within microseconds; a controller that
    // never sends it does not hold the remote side up for more than two seconds.
    for _ in 0..40 {
        if result.is_err() || commands.is_finished() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    quit.store(true, Ordering::Release);
    let forwarded = commands.join().map_err(|_| GatewayError::Thread {
        what: "the command thread panicked",
        source: None,
    })?;
    let end = if result.is_ok() {
        life::DONE
    } else {
        life::FAILED
    };
    let last = terminal.load(Ordering::Acquire);
    plant_hb.beat(end, last);
    supervisor_hb.beat(end, last);
    result.and(forwarded)
}

fn subscribe(
    session: &Session,
    run: &str,
    tx: &ChanTx<Up>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, GatewayError> {
    let (s_tx, m_tx, g_tx) = (tx.clone(), tx.clone(), tx.clone());
    let state = session
        .declare_subscriber(keys::state(run))
        .callback(move |s| match StateMsg::read(&s.payload().to_bytes()) {
            Ok(v) => {
                let _ = s_tx.send(Up::State(v));
            }
            Err(e) => eprintln!("dfav-gateway: dropped {e}"),
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("state subscriber", e))?;
    let mode = session
        .declare_subscriber(keys::mode(run))
        .callback(move |s| match ModeMsg::read(&s.payload().to_bytes()) {
            Ok(v) => {
                let _ = m_tx.send(Up::Mode(v));
            }
            Err(e) => eprintln!("dfav-gateway: dropped {e}"),
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("mode subscriber", e))?;
    let gone = session
        .liveliness()
        .declare_subscriber(keys::gateway_alive(run))
        .callback(move |s| {
            if s.kind() == SampleKind::Delete {
                let _ = g_tx.send(Up::SimGone);
            }
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness subscriber", e))?;
    Ok(vec![state, mode, gone])
}

/// Announce the plant and the supervisor READY until the controller has announced READY.
fn wait_for_controller(
    watch: &mut PeerWatch,
    controller: &mut Child,
    beats: &mut [&mut Heartbeat],
    stop: &StopFlag,
) -> Result<(), GatewayError> {
    let deadline = clock::now_ns() + CONTROLLER_STARTUP.as_nanos() as u64;
    loop {
        for hb in beats.iter_mut() {
            hb.beat(life::READY, 0);
        }
        if watch.poll() {
            return Ok(());
        }
        if let Ok(Some(status)) = controller.try_wait() {
            return Err(GatewayError::Gone(format!(
                "the controller ended at start ({status})"
            )));
        }
        if stop.stopped() {
            return Err(GatewayError::Stopped);
        }
        if clock::now_ns() > deadline {
            return Err(GatewayError::Timeout {
                waiting: "for the controller to announce READY".into(),
                seconds: CONTROLLER_STARTUP.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The command thread: each Command of this domain's controller, put on zenoh as it comes on
/// the holder's key; and, in lockstep, each of its heartbeats "step k handled" for a step it
/// sent no Command k for (the sim side then knows it sent none; a beat right after Command k
/// says nothing new and stays here).
fn forward_commands(
    session: &Session,
    (run, token): (&str, &str),
    wait: WaitStrategy,
    terminal: &AtomicU64,
    quit: &AtomicBool,
    stop: &StopFlag,
    ready: ChanTx<Result<(), GatewayError>>,
) -> Result<(), GatewayError> {
    let setup = (|| {
        let bus = Bus::join(run, Role::Plant)?;
        let rx = bus.command()?.receiver(16)?;
        let beats = bus.heartbeat(Role::Controller)?.receiver_polled(64)?;
        let publisher = loop_publisher(session, keys::command_of(run, token))?;
        let beat_publisher = loop_publisher(session, keys::beat_of(run, token))?;
        Ok::<_, GatewayError>((bus, rx, beats, publisher, beat_publisher))
    })();
    let (_bus, rx, beats, publisher, beat_publisher) = match setup {
        Ok(v) => {
            let _ = ready.send(Ok(()));
            v
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return Ok(());
        }
    };
    let slice = Duration::from_millis(5);
    let mut last_command: Option<u64> = None;
    loop {
        let got = rx.recv_timeout(slice, wait)?;
        if let Some(c) = got {
            publisher
                .put(c.bytes())
                .wait()
                .map_err(|e| GatewayError::zenoh("put command", e))?;
            last_command = Some(c.header.seq);
            if c.header.seq >= terminal.load(Ordering::Acquire) {
                return Ok(());
            }
        }
        while let Some(hb) = beats.try_recv()? {
            if hb.life == life::RUNNING && last_command.is_none_or(|c| hb.step > c) {
                beat_publisher
                    .put(hb.bytes())
                    .wait()
                    .map_err(|e| GatewayError::zenoh("put heartbeat", e))?;
            }
        }
        if got.is_none() && (quit.load(Ordering::Acquire) || stop.stopped()) {
            return Ok(());
        }
    }
}
