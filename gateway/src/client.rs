//! A zenoh client that holds a run's controller seat itself and flies it pull-style: `next_step()`
//! gives State k and Mode k, `reply()` sends Command k. It is the remote path of the C seat
//! library (`dfav_seat_open_zenoh`, `dfav_seat::Seat::open_zenoh`) and of any Rust program that
//! computes its own Commands on another host; `dfav attach` is the other client, which runs the
//! stock controller instead (docs/remote.md).
//!
//! Steps 1 to 3 and the sim side's watch are those of `dfav attach` ([`crate::join`]). The wire
//! protocol is the one the sim side serves ([`crate::seat`]) and the Python package's
//! `ZenohControllerSeat` speaks (python/dfav/zenoh_transport.py), step for step:
//!
//! 1. a zenoh **client** session connected to the given endpoints, listening nowhere, no
//!    multicast scouting or gossip ([`crate::link`]; a JSON5 configuration file adds
//!    user/password or TLS), retried until the sim side accepts or the timeout passes;
//! 2. the run's description on `dfav/<run>/run` ([`RunInfo`]), asked again until it answers:
//!    another protocol version is refused here;
//! 3. the **claim** on `dfav/<run>/claim` ([`crate::owner`]): the grant's secret seat token T, or
//!    the sim side's reason for a refusal (another seat holds it);
//! 4. State and Mode subscribed on `dfav/<run>/state` and `.../mode`, the sim side's liveliness
//!    token `dfav/<run>/alive/gateway` watched (its end, or three unanswered liveliness queries
//!    after a quiet second, is the run's end for the seat, as the plant's death is locally);
//! 5. at the first `next_step()` the seat's own liveliness token `dfav/<run>/alive/seat/<T>`: the sim
//!    side starts the run when it appears (as a local seat's first READY beat);
//! 6. per step the local seat's logic (seat/src/lib.rs): Mode k, then State k (waited for 500 ms
//!    in lockstep, 1 ms in realtime, then the last one flagged STATE_LOST), the newest step in
//!    realtime; Command k put on `dfav/<run>/command/<T>`; in lockstep a step left unanswered is
//!    reported with a RUNNING heartbeat on `dfav/<run>/beat/<T>` (the plant counts Command k
//!    lost, as on the local bus); the terminal step answered (zero inputs if the caller did
//!    not), then `next_step()` says the run ended.
//!
//! Dropping the seat withdraws its token and closes the session (within 2 s).

use crate::info::{RunInfo, RunInfoError};
use crate::join::{self, Reach, SimWatch, SESSION_CLOSE};
use crate::link::{self, Role as LinkRole};
use crate::seat::loop_publisher;
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::process::TimingMode;
use bus::{
    clock, life, seat_pairing, state_flags, CommandMsg, Header, HeartbeatMsg, ModeMsg, Role,
    StateMsg,
};
use crossbeam_channel::{Receiver, RecvTimeoutError};
use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// How often a seat waiting for its next step checks that the sim side is still there.
const LIVENESS_EVERY: Duration = Duration::from_millis(100);

/// What a client seat needs.
#[derive(Clone, Debug)]
pub struct ClientOptions {
    /// The run (1 to 64 characters of `[A-Za-z0-9_-]`).
    pub run_id: String,
    /// The sim side's endpoints (`tcp/192.168.10.1:7447`, `tls/sim-host:7447`).
    pub connect: Vec<String>,
    /// A zenoh JSON5 configuration (user/password, TLS certificates); the endpoints, client
    /// mode and scouting are set on top of it.
    pub config_file: Option<PathBuf>,
    /// How long to wait for the sim side to accept the session and the run to answer, and
    /// then for the first step.
    pub timeout: Duration,
    /// How the seat is shown to the sim side and to later claimants (1 to 200 bytes).
    pub name: String,
}

/// Why a client seat could not be taken or flown. Each says why in a sentence.
#[derive(Clone, Debug, PartialEq)]
pub enum ClientError {
    /// A bad argument: the run id, an endpoint, the configuration file, the name.
    Usage(String),
    /// Nothing accepted the session, or no such run answered, within the timeout.
    NotFound(String),
    /// The sim side refused the claim (another seat holds it), or the run speaks another
    /// protocol version.
    Refused(String),
    /// The run is over for this seat: the sim side went away, or no step came in time.
    RunEnded(String),
    /// A reply out of turn: outside a step, or twice for one step.
    OutOfTurn(String),
    /// zenoh failed under the seat (a declaration, a put, the session).
    Link(String),
}

impl fmt::Display for ClientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ClientError::Usage(why)
            | ClientError::NotFound(why)
            | ClientError::Refused(why)
            | ClientError::RunEnded(why)
            | ClientError::OutOfTurn(why)
            | ClientError::Link(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for ClientError {}

impl From<GatewayError> for ClientError {
    fn from(e: GatewayError) -> ClientError {
        let why = e.message();
        match e {
            GatewayError::Usage { .. } | GatewayError::RunId(_) | GatewayError::Config { .. } => {
                ClientError::Usage(why)
            }
            GatewayError::Timeout { .. } => ClientError::NotFound(why),
            GatewayError::Refused(_)
            | GatewayError::RunInfo(RunInfoError::OtherProtocol { .. }) => {
                ClientError::Refused(why)
            }
            GatewayError::Gone(_) | GatewayError::Stopped => ClientError::RunEnded(why),
            _ => ClientError::Link(why),
        }
    }
}

/// One step: State k and Mode k.
#[derive(Clone, Copy, Debug)]
pub struct ClientStep {
    pub state: StateMsg,
    pub mode: ModeMsg,
}

/// The step being answered.
#[derive(Clone, Copy)]
struct Current {
    state: StateMsg,
    mode: ModeMsg,
    received_ns: u64,
    /// chain_flags::STATE_LOST when State k was replaced by the last one.
    lost: u32,
    replied: bool,
}

/// What the liveliness callback and the message callbacks tell the seat about the sim side.
#[derive(Default)]
struct SimSide {
    /// Its liveliness token was seen.
    seen: AtomicBool,
    /// Its liveliness token went away.
    gone: AtomicBool,
    /// When the last State or Mode came (CLOCK_MONOTONIC ns).
    last_ns: AtomicU64,
}

/// The controller's seat of a run, held over zenoh.
pub struct ClientSeat {
    info: RunInfo,
    endpoints: String,
    token: String,
    timeout: Duration,
    states: Receiver<StateMsg>,
    modes: Receiver<ModeMsg>,
    sim: Arc<SimSide>,
    commands: Publisher<'static>,
    beats: Publisher<'static>,
    seat_token: Option<LivelinessToken>,
    last_state: Option<StateMsg>,
    current: Option<Current>,
    first: bool,
    ended: bool,
    beat_seq: u64,
    watch: SimWatch,
    skipped: u64,
    _subscribers: Vec<Subscriber<()>>,
    // Closed last (Drop): everything above was declared on it.
    session: Option<Session>,
}

impl ClientSeat {
    /// Connect to the sim side, fetch the run's description and claim the controller seat.
    pub fn open(opts: &ClientOptions) -> Result<ClientSeat, ClientError> {
        let run = opts.run_id.as_str();
        // Its message names the run id.
        protocol::validate_run_id(run).map_err(|e| ClientError::Usage(crate::error::chain(&e)))?;
        if opts.connect.is_empty() {
            return Err(ClientError::Usage(
                "no endpoint: give the sim side's, e.g. tcp/127.0.0.1:7447".into(),
            ));
        }
        for ep in &opts.connect {
            link::check_endpoint(ep, "endpoint")?;
        }
        if opts.name.is_empty() || opts.name.len() > 200 {
            return Err(ClientError::Usage(format!(
                "the seat's name must be 1 to 200 bytes, not {}",
                opts.name.len()
            )));
        }
        let config = link::config(
            &LinkRole::Connect(opts.connect.clone()),
            opts.config_file.as_deref(),
        )
        .map_err(|e| match e {
            GatewayError::Config { file, source } => ClientError::Usage(format!(
                "zenoh configuration {}: {}",
                file.display(),
                crate::error::chain(source.as_ref())
            )),
            e => e.into(),
        })?;
        let endpoints = opts.connect.join(", ");
        let never = || false;
        let reach = Reach {
            endpoints: &opts.connect,
            timeout: opts.timeout,
            deadline_ns: clock::now_ns() + opts.timeout.as_nanos() as u64,
            stopped: &never,
        };
        let session = join::open_when_reachable(config, &reach).map_err(|e| {
            ClientError::NotFound(format!(
                "{}; the sim side is `dfav run SCENARIO --run-id {run} --remote controller --zenoh-listen ENDPOINT`",
                e.message()
            ))
        })?;
        // From here on a failure closes the session it opened.
        let joined = join::fetch(&session, Some(run), &reach)
            .map_err(|e| match e {
                GatewayError::Timeout { .. } => ClientError::NotFound(format!(
                    "run {run} at {endpoints}: {} (start it with: dfav run SCENARIO --run-id {run} --remote controller --zenoh-listen ENDPOINT)",
                    e.message()
                )),
                e => e.into(),
            })
            .and_then(|info| {
                let token = join::claim(&session, &info, &opts.name)?;
                Ok((info, token))
            });
        let (info, token) = match joined {
            Ok(j) => j,
            Err(e) => {
                join::close_within(session, SESSION_CLOSE);
                return Err(e);
            }
        };
        declare(session, info, endpoints, token, opts.timeout)
    }

    /// The run's id.
    pub fn run_id(&self) -> &str {
        &self.info.run_id
    }

    /// The run's description as the sim side gave it (protocol, timing mode, scenario TOML).
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// Does the run step in realtime (else lockstep)?
    pub fn realtime(&self) -> bool {
        self.info.mode == TimingMode::Realtime
    }

    /// Realtime: steps passed over because a newer one had already arrived.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// The next step (None: the run's terminal step was answered). A step left unanswered is
    /// not answered now: the plant counts its Command lost (in lockstep this seat says so at
    /// once with a heartbeat, as the sim side expects).
    pub fn next_step(&mut self) -> Result<Option<ClientStep>, ClientError> {
        if let Some(c) = self.current.take() {
            let k = c.mode.header.seq;
            let terminal = c.state.header.seq == k && c.state.flags & state_flags::TERMINAL != 0;
            if !c.replied {
                if terminal {
                    self.current = Some(c);
                    self.reply(0.0, 0.0)?;
                } else if !self.realtime() {
                    self.beat_unanswered(k)?;
                }
            }
            if terminal {
                self.ended = true;
            }
        }
        if self.ended {
            return Ok(None);
        }
        if self.seat_token.is_none() {
            // The sim side starts the run once this appears (the subscribers exist by now).
            let key = keys::seat_alive_of(&self.info.run_id, &self.token);
            let t = self.session().liveliness().declare_token(&key).wait();
            self.seat_token =
                Some(t.map_err(|e| link_error(&format!("liveliness token {key}"), e))?);
        }
        let (state, mode, lost) = self.wait_step()?;
        self.current = Some(Current {
            state,
            mode,
            received_ns: clock::now_ns(),
            lost,
            replied: false,
        });
        Ok(Some(ClientStep { state, mode }))
    }

    /// Command k for this step: commanded thrust `u_c` (N) and flap force `u_f` (N). The header,
    /// the sequence, the chain's stamps, the law and the flags (Mode k's, forwarded, with
    /// STATE_LOST when State k was replaced) are filled in, as by the local seat. A non-finite
    /// or out-of-range input is sent as given: the plant rejects it.
    pub fn reply(&mut self, u_c: f64, u_f: f64) -> Result<(), ClientError> {
        let c = match self.current {
            None => {
                return Err(ClientError::OutOfTurn(
                    "reply_command: no step to answer (call next first; one reply per step)".into(),
                ))
            }
            Some(c) if c.replied => {
                return Err(ClientError::OutOfTurn(format!(
                    "reply_command: step {} already answered",
                    c.mode.header.seq
                )))
            }
            Some(c) => c,
        };
        let cmd = CommandMsg::reply(&c.mode, c.received_ns, clock::now_ns(), u_c, u_f, c.lost);
        self.commands
            .put(cmd.bytes())
            .wait()
            .map_err(|e| link_error("put Command", e))?;
        if let Some(c) = self.current.as_mut() {
            c.replied = true;
        }
        Ok(())
    }

    /// The run this seat belongs to, and where.
    pub fn describe(&self) -> String {
        format!(
            "the controller seat of run {} over zenoh at {}",
            self.info.run_id, self.endpoints
        )
    }

    fn session(&self) -> &Session {
        self.session
            .as_ref()
            .expect("the session is closed only on drop")
    }

    /// Lockstep: step `k` handled without a Command (the sim side reports it to the plant,
    /// which counts Command k lost and goes on).
    fn beat_unanswered(&mut self, k: u64) -> Result<(), ClientError> {
        self.beat_seq += 1;
        let hb = HeartbeatMsg {
            header: Header::new(self.beat_seq, clock::now_ns()),
            role: Role::Controller as u32,
            pid: std::process::id(),
            life: life::RUNNING,
            _pad: 0,
            step: k,
        };
        self.beats
            .put(hb.bytes())
            .wait()
            .map_err(|e| link_error("put heartbeat", e))
    }

    /// The next step's messages, waiting; the sim side watched.
    fn wait_step(&mut self) -> Result<(StateMsg, ModeMsg, u32), ClientError> {
        let started = Instant::now();
        loop {
            match self.modes.recv_timeout(LIVENESS_EVERY) {
                Ok(mut mode) => {
                    if self.realtime() {
                        // The newest step: one whose deadline passed is not answered any more.
                        while let Ok(m) = self.modes.try_recv() {
                            if m.header.seq != mode.header.seq {
                                self.skipped += 1;
                            }
                            mode = m;
                        }
                    }
                    let (state, lost) = self.state_for(&mode)?;
                    self.first = false;
                    return Ok((state, mode, lost));
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(ClientError::RunEnded(format!(
                        "run {}: the zenoh session closed",
                        self.info.run_id
                    )))
                }
            }
            self.check_sim_side()?;
            if self.first && started.elapsed() > self.timeout {
                return Err(ClientError::RunEnded(format!(
                    "run {}: no step came within {} s of taking the seat",
                    self.info.run_id,
                    self.timeout.as_secs_f64()
                )));
            }
        }
    }

    /// State k for Mode k (the resample State k for a resampled Mode k); a State k still
    /// missing after the wait is replaced by the last one, flagged STATE_LOST.
    fn state_for(&mut self, mode: &ModeMsg) -> Result<(StateMsg, u32), ClientError> {
        let (states, realtime) = (&self.states, self.realtime());
        let recv = |wait: Duration| {
            Ok::<_, ClientError>(if wait.is_zero() {
                states.try_recv().ok()
            } else {
                states.recv_timeout(wait).ok()
            })
        };
        seat_pairing::await_state(&mut self.last_state, mode, realtime, recv)?.ok_or_else(|| {
            ClientError::RunEnded(format!(
                "run {}: Mode {} came without any State",
                self.info.run_id, mode.header.seq
            ))
        })
    }

    /// RunEnded when the sim side's token went away, or did not answer three queries in a row
    /// after quiet seconds.
    fn check_sim_side(&mut self) -> Result<(), ClientError> {
        let run = &self.info.run_id;
        if self.sim.gone.load(Ordering::Acquire) {
            return Err(join::sim_side_left(run).into());
        }
        if !self.sim.seen.load(Ordering::Acquire) {
            return Ok(());
        }
        let session = self
            .session
            .as_ref()
            .expect("the session is closed only on drop");
        let heard = self.sim.last_ns.load(Ordering::Acquire);
        Ok(self.watch.check(session, run, heard)?)
    }
}

impl Drop for ClientSeat {
    fn drop(&mut self) {
        if let Some(t) = self.seat_token.take() {
            let _ = t.undeclare().wait();
        }
        if let Some(s) = self.session.take() {
            join::close_within(s, SESSION_CLOSE);
        }
    }
}

fn link_error(what: &str, e: zenoh::Error) -> ClientError {
    ClientError::Link(GatewayError::zenoh(what.to_string(), e).message())
}

/// The subscribers, the sim side's watch and the publishers of a granted seat.
fn declare(
    session: Session,
    info: RunInfo,
    endpoints: String,
    token: String,
    timeout: Duration,
) -> Result<ClientSeat, ClientError> {
    let run = info.run_id.clone();
    let sim = Arc::new(SimSide {
        last_ns: AtomicU64::new(clock::now_ns()),
        ..Default::default()
    });
    let declared = (|| {
        let (s_tx, states) = crossbeam_channel::unbounded::<StateMsg>();
        let (m_tx, modes) = crossbeam_channel::unbounded::<ModeMsg>();
        let s_sim = Arc::clone(&sim);
        let state_sub = session
            .declare_subscriber(keys::state(&run))
            .callback(move |s| match StateMsg::read(&s.payload().to_bytes()) {
                Ok(v) => {
                    s_sim.last_ns.store(clock::now_ns(), Ordering::Release);
                    let _ = s_tx.send(v);
                }
                Err(e) => eprintln!("dfav seat (zenoh): dropped {e}"),
            })
            .wait()
            .map_err(|e| link_error("state subscriber", e))?;
        let m_sim = Arc::clone(&sim);
        let mode_sub = session
            .declare_subscriber(keys::mode(&run))
            .callback(move |s| match ModeMsg::read(&s.payload().to_bytes()) {
                Ok(v) => {
                    m_sim.last_ns.store(clock::now_ns(), Ordering::Release);
                    let _ = m_tx.send(v);
                }
                Err(e) => eprintln!("dfav seat (zenoh): dropped {e}"),
            })
            .wait()
            .map_err(|e| link_error("mode subscriber", e))?;
        let g_sim = Arc::clone(&sim);
        let gateway_sub = session
            .liveliness()
            .declare_subscriber(keys::gateway_alive(&run))
            .history(true)
            .callback(move |s| {
                if s.kind() == SampleKind::Put {
                    g_sim.seen.store(true, Ordering::Release);
                } else {
                    g_sim.gone.store(true, Ordering::Release);
                }
            })
            .wait()
            .map_err(|e| link_error("liveliness subscriber", e))?;
        let commands = loop_publisher(&session, keys::command_of(&run, &token))?;
        let beats = loop_publisher(&session, keys::beat_of(&run, &token))?;
        Ok::<_, ClientError>((
            states,
            modes,
            vec![state_sub, mode_sub, gateway_sub],
            commands,
            beats,
        ))
    })();
    let (states, modes, subscribers, commands, beats) = match declared {
        Ok(d) => d,
        Err(e) => {
            join::close_within(session, SESSION_CLOSE);
            return Err(e);
        }
    };
    Ok(ClientSeat {
        info,
        endpoints,
        token,
        timeout,
        states,
        modes,
        sim,
        commands,
        beats,
        seat_token: None,
        last_state: None,
        current: None,
        first: true,
        ended: false,
        beat_seq: 0,
        watch: SimWatch::new(),
        skipped: 0,
        _subscribers: subscribers,
        session: Some(session),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(connect: &[&str]) -> ClientOptions {
        ClientOptions {
            run_id: "r1".into(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            config_file: None,
            timeout: Duration::from_millis(300),
            name: join::seat_name("test"),
        }
    }

    fn refused(opts: &ClientOptions) -> ClientError {
        match ClientSeat::open(opts) {
            Ok(_) => panic!("a seat opened with {opts:?}"),
            Err(e) => e,
        }
    }

    #[test]
    fn bad_arguments_are_refused_before_anything_connects() {
        let e = refused(&options(&[]));
        assert!(
            matches!(&e, ClientError::Usage(w) if w.starts_with("no endpoint")),
            "{e}"
        );
        let e = refused(&options(&["127.0.0.1:7447"]));
        assert!(
            matches!(&e, ClientError::Usage(w) if w.starts_with("endpoint: `127.0.0.1:7447` is not a zenoh endpoint")),
            "{e}"
        );
        let mut o = options(&["tcp/127.0.0.1:1"]);
        o.run_id = "a/b".into();
        let e = refused(&o);
        assert!(
            matches!(&e, ClientError::Usage(w) if w.starts_with("run id `a/b`")),
            "{e}"
        );
        let mut o = options(&["tcp/127.0.0.1:1"]);
        o.config_file = Some("/nonexistent/dfav.json5".into());
        let e = refused(&o);
        assert!(
            matches!(&e, ClientError::Usage(w) if w.starts_with("zenoh configuration /nonexistent/dfav.json5")),
            "{e}"
        );
    }

    #[test]
    fn nothing_listening_is_not_found_within_the_timeout() {
        let port = {
            let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
            l.local_addr().unwrap().port()
        };
        let ep = format!("tcp/127.0.0.1:{port}");
        let t0 = Instant::now();
        let e = refused(&options(&[&ep]));
        assert!(
            matches!(&e, ClientError::NotFound(w) if w.starts_with(&format!("no answer after 0.3 s while waiting for {ep} to accept"))),
            "{e}"
        );
        assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    }
}
