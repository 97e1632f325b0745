//! A dfav seat for a process that `dfav run` did not start: claim the controller's or the
//! supervisor's seat of a run, then take each step's State (and Mode) in order and answer it,
//! until the run's terminal step (docs/protocol.md: the seat handshake, the step handshake,
//! liveness). Two ways in:
//!
//! - [`Seat::open`]: over the run's iceoryx2 services on this host (`dfav run --external ROLE`);
//! - [`Seat::open_zenoh`]: the controller's seat over zenoh from any host (`dfav run --remote
//!   controller --zenoh-listen ENDPOINT`, docs/remote.md), by the gateway crate's client seat
//!   ([`gateway::client`]).
//!
//! [`Seat`] is the Rust API; [`ffi`] is the same as a C ABI (`include/dfav_seat.h`), built as
//! `libdfav_seat.so` and `libdfav_seat.a`. The logic is that of the Python package's seats
//! (python/dfav/seat.py): the claim repeated until answered, READY beats until the first step,
//! a "handled" beat per step in lockstep, DONE after the terminal step, and the plant's
//! liveness watched while waiting. Over zenoh the same steps, the same Commands and the same
//! return values; the liveness watched is the sim side's (its zenoh liveliness token).

#![deny(unsafe_code)]

// The C ABI is the crate's only unsafe code (C strings and the caller's pointers).
#[allow(unsafe_code)]
pub mod ffi;
mod header;

pub use header::SEAT_HEADER;

use bus::process::{process_alive, Heartbeat, TimingMode};
use bus::{
    chain_flags, clock, life, seat_pairing, seat_verdict, state_flags, Bus, BusError, CommandMsg,
    Header, HeartbeatMsg, ModeMsg, Receiver, Role, SeatMsg, Sender, StateMsg, WaitStrategy,
    PROTOCOL_VERSION,
};
use gateway::client::{ClientError, ClientOptions, ClientSeat};
use std::fmt;
use std::path::Path;
use std::time::{Duration, Instant};

/// How often an unanswered claim is sent again, and READY beaten before the first step.
const CLAIM_REPEAT: Duration = Duration::from_millis(50);
const READY_EVERY: Duration = Duration::from_millis(5);
/// How often a seat waiting for its next message checks that the plant still exists.
const LIVENESS_EVERY: Duration = Duration::from_millis(100);

/// Why a seat could not be taken or flown.
#[derive(Debug)]
pub enum SeatError {
    /// `role` is not `controller` or `supervisor`.
    Role(String),
    /// No run with that id answered the claim within the timeout.
    RunNotFound {
        run_id: String,
        role: Role,
        timeout: Duration,
    },
    /// The run refused the claim: another process holds the seat, or it speaks another
    /// protocol (the run's version and sizes as it answered).
    Refused {
        run_id: String,
        role: Role,
        run_protocol: u32,
    },
    /// The run's plant is gone before the terminal step, or no step came within the timeout.
    RunEnded(String),
    /// A reply out of turn: outside a step, twice for one step, or of the other role.
    OutOfTurn(String),
    /// The shared-memory transport failed.
    Bus(BusError),
    /// The seat over zenoh could not be taken (a bad endpoint or configuration, nothing
    /// answering within the timeout, the sim side's refusal) or its link failed.
    Remote(ClientError),
}

impl fmt::Display for SeatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SeatError::Role(r) => write!(f, "role `{r}`: a seat is `controller` or `supervisor`"),
            SeatError::RunNotFound { run_id, role, timeout } => write!(
                f,
                "no run {run_id} answered a claim of its {} seat within {} s (start it with: dfav run SCENARIO --run-id {run_id} --external {})",
                role.name(),
                timeout.as_secs_f64(),
                role.name()
            ),
            SeatError::Refused { run_id, role, run_protocol } => write!(
                f,
                "run {run_id} refused the {} seat: it is held by another process, or the run speaks dfav protocol v{run_protocol} and this library v{PROTOCOL_VERSION}",
                role.name()
            ),
            SeatError::RunEnded(why) | SeatError::OutOfTurn(why) => f.write_str(why),
            SeatError::Bus(e) => write!(f, "{e}"),
            SeatError::Remote(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SeatError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SeatError::Bus(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ClientError> for SeatError {
    fn from(e: ClientError) -> SeatError {
        match e {
            ClientError::RunEnded(why) => SeatError::RunEnded(why),
            ClientError::OutOfTurn(why) => SeatError::OutOfTurn(why),
            e => SeatError::Remote(e),
        }
    }
}

impl From<BusError> for SeatError {
    fn from(e: BusError) -> SeatError {
        SeatError::Bus(e)
    }
}

/// One step as a seat sees it: State k, and for the controller Mode k.
#[derive(Clone, Copy, Debug)]
pub struct Step {
    pub state: StateMsg,
    /// Mode k (the controller's seat; None for the supervisor's).
    pub mode: Option<ModeMsg>,
}

/// The ports of the seat's role (one per seat, never moved: the size difference is harmless).
#[allow(clippy::large_enum_variant)]
enum Loop {
    Controller {
        states: Receiver<StateMsg>,
        modes: Receiver<ModeMsg>,
        commands: Sender<CommandMsg>,
        last_state: Option<StateMsg>,
    },
    Supervisor {
        states: Receiver<StateMsg>,
        modes: Sender<ModeMsg>,
    },
}

/// The step being answered.
#[derive(Clone, Copy)]
struct Current {
    state: StateMsg,
    mode: Option<ModeMsg>,
    received_ns: u64,
    /// chain_flags::STATE_LOST when State k was replaced by the last one.
    lost: u32,
    replied: bool,
}

/// A held seat of a run: on this host's iceoryx2 bus, or the controller's over zenoh.
pub struct Seat {
    inner: Inner,
}

/// The two transports (one per seat, never moved: the size difference is harmless).
#[allow(clippy::large_enum_variant)]
enum Inner {
    Local(LocalSeat),
    Zenoh(ClientSeat),
}

impl Seat {
    /// Claim seat `role` ("controller" or "supervisor") of run `run_id` over iceoryx2, waiting
    /// up to `timeout` for the run to answer.
    pub fn open(run_id: &str, role: &str, timeout: Duration) -> Result<Seat, SeatError> {
        Ok(Seat {
            inner: Inner::Local(LocalSeat::open(run_id, role, timeout)?),
        })
    }

    /// Claim the controller's seat of run `run_id` over zenoh from the sim side at `endpoint`
    /// (`tcp/192.168.10.1:7447`), with the zenoh JSON5 configuration `config` if given
    /// (user/password, TLS), waiting up to `timeout` for the sim side to accept the session and
    /// the run to answer (and then as long again for the first step). The seat is shown to the
    /// sim side and to later claimants as `libdfav_seat (pid P on HOST)`.
    pub fn open_zenoh(
        run_id: &str,
        endpoint: &str,
        config: Option<&Path>,
        timeout: Duration,
    ) -> Result<Seat, SeatError> {
        let opts = ClientOptions {
            run_id: run_id.to_string(),
            connect: vec![endpoint.to_string()],
            config_file: config.map(Path::to_path_buf),
            timeout,
            name: gateway::join::seat_name("libdfav_seat"),
        };
        Ok(Seat {
            inner: Inner::Zenoh(ClientSeat::open(&opts)?),
        })
    }

    /// Does the run step in realtime (else lockstep)?
    pub fn realtime(&self) -> bool {
        match &self.inner {
            Inner::Local(s) => s.realtime(),
            Inner::Zenoh(s) => s.realtime(),
        }
    }

    /// Realtime: steps passed over because a newer one had already arrived.
    pub fn skipped(&self) -> u64 {
        match &self.inner {
            Inner::Local(s) => s.skipped,
            Inner::Zenoh(s) => s.skipped(),
        }
    }

    /// The next step (None: the run's terminal step was answered). A step left unanswered is
    /// not answered now: the plant counts its Command lost (in lockstep the seat reports the
    /// step handled, so the run goes on).
    pub fn next_step(&mut self) -> Result<Option<Step>, SeatError> {
        match &mut self.inner {
            Inner::Local(s) => s.next_step(),
            Inner::Zenoh(s) => Ok(s.next_step()?.map(|step| Step {
                state: step.state,
                mode: Some(step.mode),
            })),
        }
    }

    /// The controller's Command for this step: commanded thrust `u_c` (N) and flap force `u_f`
    /// (N). The header, the sequence, the chain's stamps, the law and the flags (Mode k's,
    /// forwarded) are filled in. A non-finite or out-of-range input is sent as given: the plant
    /// rejects it.
    pub fn reply_command(&mut self, u_c: f64, u_f: f64) -> Result<(), SeatError> {
        match &mut self.inner {
            Inner::Local(s) => s.reply_command(u_c, u_f),
            Inner::Zenoh(s) => Ok(s.reply(u_c, u_f)?),
        }
    }

    /// The supervisor's Mode for this step: the estimated mode and law (protocol's PlantMode
    /// and Law numbers), the reference (x_r[0..5], z_r[0..5], θ_r[0..3], β_r[0..3]), the phase
    /// and its start time, and the supervisor flags.
    pub fn reply_mode(
        &mut self,
        est_mode: u32,
        law: u32,
        reference: &[f64; 16],
        phase: u32,
        phase_t0: f64,
        flags: u32,
    ) -> Result<(), SeatError> {
        match &mut self.inner {
            Inner::Local(s) => s.reply_mode(est_mode, law, reference, phase, phase_t0, flags),
            Inner::Zenoh(_) => Err(SeatError::OutOfTurn(
                "reply_mode: this is a controller seat (it answers with a Command)".into(),
            )),
        }
    }

    /// The run this seat belongs to, and its role.
    pub fn describe(&self) -> String {
        match &self.inner {
            Inner::Local(s) => s.describe(),
            Inner::Zenoh(s) => s.describe(),
        }
    }
}

/// A held seat of a run on this host's iceoryx2 bus.
struct LocalSeat {
    run_id: String,
    role: Role,
    timing: TimingMode,
    timeout: Duration,
    heartbeat: Heartbeat,
    plant: Receiver<HeartbeatMsg>,
    plant_pid: u32,
    io: Loop,
    current: Option<Current>,
    first: bool,
    ended: bool,
    /// Realtime: steps passed over because a newer one had already arrived.
    skipped: u64,
    // Dropped last: the ports above belong to its node.
    _bus: Bus,
}

impl LocalSeat {
    /// Claim seat `role` ("controller" or "supervisor") of run `run_id`, waiting up to
    /// `timeout` for the run to answer.
    fn open(run_id: &str, role: &str, timeout: Duration) -> Result<LocalSeat, SeatError> {
        let role = match role {
            "controller" => Role::Controller,
            "supervisor" => Role::Supervisor,
            other => return Err(SeatError::Role(other.to_string())),
        };
        let bus = Bus::join(run_id, role)?;
        let reply = claim(&bus, role, timeout)?;
        if reply.verdict != seat_verdict::GRANTED {
            return Err(SeatError::Refused {
                run_id: run_id.to_string(),
                role,
                run_protocol: reply.protocol,
            });
        }
        let timing = if reply.timing == protocol::seat_timing::REALTIME {
            TimingMode::Realtime
        } else {
            TimingMode::Lockstep
        };
        let io = match role {
            Role::Controller => Loop::Controller {
                states: bus.state()?.receiver_polled(bus::LOOP_BUFFER)?,
                modes: bus.mode()?.receiver(bus::LOOP_BUFFER)?,
                commands: bus.command()?.sender()?,
                last_state: None,
            },
            _ => Loop::Supervisor {
                states: bus.state()?.receiver(bus::LOOP_BUFFER)?,
                modes: bus.mode()?.sender()?,
            },
        };
        Ok(LocalSeat {
            run_id: run_id.to_string(),
            role,
            timing,
            timeout,
            heartbeat: Heartbeat::new(&bus)?,
            plant: bus.heartbeat(Role::Plant)?.receiver_polled(64)?,
            plant_pid: 0,
            io,
            current: None,
            first: true,
            ended: false,
            skipped: 0,
            _bus: bus,
        })
    }

    /// Does the run step in realtime (else lockstep)?
    pub fn realtime(&self) -> bool {
        self.timing == TimingMode::Realtime
    }

    /// The next step (None: the run's terminal step was answered). A step left unanswered is
    /// not answered now: the plant counts its Command lost.
    pub fn next_step(&mut self) -> Result<Option<Step>, SeatError> {
        if let Some(c) = self.current.take() {
            if c.state.flags & state_flags::TERMINAL != 0 && c.state.header.seq == seq_of(&c) {
                if !c.replied {
                    self.current = Some(c);
                    self.reply_default()?;
                }
                self.heartbeat.beat(life::DONE, seq_of(&c));
                self.ended = true;
            } else if !c.replied {
                // Lockstep: step k handled without an answer (the plant counts Command k lost,
                // or the controller Mode k, and the run goes on instead of waiting for it).
                self.heartbeat.handled(seq_of(&c), self.timing);
            }
        }
        if self.ended {
            return Ok(None);
        }
        let (state, mode, lost) = self.wait_step()?;
        self.current = Some(Current {
            state,
            mode,
            received_ns: clock::now_ns(),
            lost,
            replied: false,
        });
        Ok(Some(Step { state, mode }))
    }

    /// The controller's Command for this step: commanded thrust `u_c` (N) and flap force `u_f`
    /// (N). The header, the sequence, the chain's stamps, the law and the flags (Mode k's,
    /// forwarded) are filled in. A non-finite or out-of-range input is sent as given: the plant
    /// rejects it.
    pub fn reply_command(&mut self, u_c: f64, u_f: f64) -> Result<(), SeatError> {
        let c = self.take_current("reply_command")?;
        let Loop::Controller { commands, .. } = &self.io else {
            return Err(SeatError::OutOfTurn(
                "reply_command: this is a supervisor seat (it answers with a Mode)".into(),
            ));
        };
        let mode = c.mode.expect("a controller step has its Mode");
        let cmd = CommandMsg::reply(&mode, c.received_ns, clock::now_ns(), u_c, u_f, c.lost);
        commands.send(&cmd)?;
        self.replied(mode.header.seq);
        Ok(())
    }

    /// The supervisor's Mode for this step: the estimated mode and law (protocol's PlantMode
    /// and Law numbers), the reference (x_r[0..5], z_r[0..5], θ_r[0..3], β_r[0..3]), the phase
    /// and its start time, and the supervisor flags.
    pub fn reply_mode(
        &mut self,
        est_mode: u32,
        law: u32,
        reference: &[f64; 16],
        phase: u32,
        phase_t0: f64,
        flags: u32,
    ) -> Result<(), SeatError> {
        let c = self.take_current("reply_mode")?;
        let Loop::Supervisor { modes, .. } = &self.io else {
            return Err(SeatError::OutOfTurn(
                "reply_mode: this is a controller seat (it answers with a Command)".into(),
            ));
        };
        let k = c.state.header.seq;
        let resample = if c.state.flags & state_flags::RESAMPLE != 0 {
            chain_flags::RESAMPLE
        } else {
            0
        };
        let mut m = ModeMsg {
            header: Header::new(k, 0),
            state_stamp_ns: c.state.header.stamp_ns,
            state_recv_ns: c.received_ns,
            est_mode,
            law,
            phase,
            phase_t0,
            flags: flags | resample,
            reference: *reference,
        };
        m.header.stamp_ns = clock::now_ns();
        modes.send(&m)?;
        self.replied(k);
        Ok(())
    }

    fn reply_default(&mut self) -> Result<(), SeatError> {
        match self.io {
            Loop::Controller { .. } => self.reply_command(0.0, 0.0),
            Loop::Supervisor { .. } => {
                let est = self.current.map_or(0, |c| c.state.mode);
                self.reply_mode(est, 0, &[0.0; 16], 0, 0.0, 0)
            }
        }
    }

    fn take_current(&mut self, what: &str) -> Result<Current, SeatError> {
        match self.current {
            None => Err(SeatError::OutOfTurn(format!(
                "{what}: no step to answer (call next first; one reply per step)"
            ))),
            Some(c) if c.replied => Err(SeatError::OutOfTurn(format!(
                "{what}: step {} already answered",
                seq_of(&c)
            ))),
            Some(c) => Ok(c),
        }
    }

    fn replied(&mut self, k: u64) {
        if let Some(c) = self.current.as_mut() {
            c.replied = true;
        }
        // Lockstep: "step k handled" (the plant tells a lost message from a slow one by it).
        self.heartbeat.handled(k, self.timing);
    }

    /// The next step's messages, waiting: READY beats before the first, the plant watched.
    fn wait_step(&mut self) -> Result<(StateMsg, Option<ModeMsg>, u32), SeatError> {
        let started = Instant::now();
        let mut last_check = Instant::now();
        let mut last_ready: Option<Instant> = None;
        loop {
            if self.first && last_ready.is_none_or(|t| t.elapsed() >= READY_EVERY) {
                self.heartbeat.beat(life::READY, 0);
                last_ready = Some(Instant::now());
            }
            let nap = if self.first {
                READY_EVERY
            } else {
                LIVENESS_EVERY
            };
            if let Some(step) = self.take_step(nap)? {
                self.first = false;
                return Ok(step);
            }
            if last_check.elapsed() >= LIVENESS_EVERY {
                self.check_plant()?;
                last_check = Instant::now();
                if self.first && started.elapsed() > self.timeout {
                    return Err(SeatError::RunEnded(format!(
                        "run {}: no step came within {} s",
                        self.run_id,
                        self.timeout.as_secs_f64()
                    )));
                }
            }
        }
    }

    /// The next step if its input comes within `nap`. Realtime: the newest input (a step whose
    /// deadline passed is not answered any more; those passed over count in `skipped`).
    fn take_step(
        &mut self,
        nap: Duration,
    ) -> Result<Option<(StateMsg, Option<ModeMsg>, u32)>, SeatError> {
        let realtime = self.realtime();
        let run_id = self.run_id.clone();
        let mut skipped = 0;
        let newest = |first: Option<u64>, seq: u64, skipped: &mut u64| {
            if first.is_some_and(|f| f != seq) {
                *skipped += 1;
            }
        };
        let step = match &mut self.io {
            Loop::Controller {
                states,
                modes,
                last_state,
                ..
            } => {
                let Some(mut mode) = modes.recv_timeout(nap, WaitStrategy::Event)? else {
                    return Ok(None);
                };
                if realtime {
                    while let Some(m) = modes.try_recv()? {
                        newest(Some(mode.header.seq), m.header.seq, &mut skipped);
                        mode = m;
                    }
                }
                let (state, lost) = state_for(states, last_state, &mode, realtime, &run_id)?;
                (state, Some(mode), lost)
            }
            Loop::Supervisor { states, .. } => {
                let Some(mut state) = states.recv_timeout(nap, WaitStrategy::Event)? else {
                    return Ok(None);
                };
                if realtime {
                    while let Some(s) = states.try_recv()? {
                        newest(Some(state.header.seq), s.header.seq, &mut skipped);
                        state = s;
                    }
                }
                (state, None, 0)
            }
        };
        self.skipped += skipped;
        Ok(Some(step))
    }

    /// Raise RunEnded when the plant's process is gone.
    fn check_plant(&mut self) -> Result<(), SeatError> {
        while let Some(hb) = self.plant.try_recv()? {
            self.plant_pid = hb.pid;
        }
        if self.plant_pid != 0 && !process_alive(self.plant_pid) {
            return Err(SeatError::RunEnded(format!(
                "run {}: the plant (pid {}) is gone",
                self.run_id, self.plant_pid
            )));
        }
        Ok(())
    }

    /// The run this seat belongs to, and its role.
    pub fn describe(&self) -> String {
        format!("the {} seat of run {}", self.role.name(), self.run_id)
    }
}

/// State k for Mode k (the resample State k for a resampled Mode k); a State k still missing
/// after the wait is replaced by the last one, flagged STATE_LOST.
fn state_for(
    states: &Receiver<StateMsg>,
    last: &mut Option<StateMsg>,
    mode: &ModeMsg,
    realtime: bool,
    run_id: &str,
) -> Result<(StateMsg, u32), SeatError> {
    let recv = |wait: Duration| {
        if wait.is_zero() {
            states.try_recv()
        } else {
            states.recv_timeout(wait, WaitStrategy::Event)
        }
    };
    seat_pairing::await_state(last, mode, realtime, recv)?.ok_or_else(|| {
        SeatError::RunEnded(format!(
            "run {run_id}: Mode {} came without any State",
            mode.header.seq
        ))
    })
}

fn seq_of(c: &Current) -> u64 {
    c.mode.map_or(c.state.header.seq, |m| m.header.seq)
}

/// Send the claim until the launcher answers it (its reply names our pid).
fn claim(bus: &Bus, role: Role, timeout: Duration) -> Result<SeatMsg, SeatError> {
    let claims = bus.seat_claims(role)?.sender()?;
    let replies = bus.seat_replies(role)?.receiver_polled(8)?;
    let pid = std::process::id();
    let msg = SeatMsg::new(role, pid, seat_verdict::CLAIM);
    let deadline = Instant::now() + timeout;
    let mut next_claim = Instant::now();
    while Instant::now() < deadline {
        if Instant::now() >= next_claim {
            claims.update_connections();
            claims.send(&msg)?;
            next_claim = Instant::now() + CLAIM_REPEAT;
        }
        match replies.try_recv()? {
            Some(reply) if reply.pid == pid => return Ok(reply),
            Some(_) => {}
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    Err(SeatError::RunNotFound {
        run_id: bus.run_id().to_string(),
        role,
        timeout,
    })
}
