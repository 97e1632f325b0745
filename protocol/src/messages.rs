//! The `#[repr(C)]` payloads carried over iceoryx2 shared memory, one per service.
//!
//! Layout rules: fixed size, no pointers, no padding holes left implicit (explicit `_pad` fields),
//! every message starts with a [`Header`]. A Python/C subscriber can read them with a struct of the
//! same layout; the `type_name` is what iceoryx2 matches when a port connects.

use bytemuck::{Pod, Zeroable};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use model::signals::{
    Actuation, Decision, Event, EventKind, Foot, Law, PlantMode, PlantOutput, Pose, Reference,
    MAX_EVENTS_PER_STEP,
};
use std::fmt;

/// Bumped whenever a payload's layout or meaning changes. Processes of different protocol versions
/// refuse to connect (service attribute `dfav.protocol`, and the type names below).
pub const PROTOCOL_VERSION: u32 = 6;

/// Why a received message fails its input hygiene (`validate`): the receiver does not use it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Invalid {
    /// The header's protocol version is not [`PROTOCOL_VERSION`].
    ProtocolVersion,
    /// A mode number no [`PlantMode`] has.
    UnknownMode,
    /// A law number no [`Law`] has.
    UnknownLaw,
    /// A float of the message is NaN or infinite.
    NonFinite,
    /// A Command's u_M or u_F is NaN or infinite.
    NonFiniteInput,
    /// A Command's u_M or u_F is outside the vehicle's bounds.
    OutOfRange,
}

impl Invalid {
    /// The reason in a few words ("unknown mode").
    pub fn as_str(self) -> &'static str {
        match self {
            Invalid::ProtocolVersion => "protocol version",
            Invalid::UnknownMode => "unknown mode",
            Invalid::UnknownLaw => "unknown law",
            Invalid::NonFinite => "non-finite value",
            Invalid::NonFiniteInput => "non-finite input",
            Invalid::OutOfRange => "input out of range",
        }
    }
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::error::Error for Invalid {}

/// Common header: protocol version, sequence number and CLOCK_MONOTONIC publish stamp.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
pub struct Header {
    pub protocol: u32,
    pub _pad: u32,
    /// Step index k.
    pub seq: u64,
    /// CLOCK_MONOTONIC nanoseconds at publish.
    pub stamp_ns: u64,
}

impl Header {
    pub fn new(seq: u64, stamp_ns: u64) -> Header {
        Header {
            protocol: PROTOCOL_VERSION,
            _pad: 0,
            seq,
            stamp_ns,
        }
    }
}

/// An event located inside a plant step.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
pub struct EventMsg {
    pub kind: u32,
    pub _pad: u32,
    pub t: f64,
    /// x, z, phi, xd, zd, phid at the event.
    pub pose: [f64; 6],
}

/// State flags.
pub mod state_flags {
    /// The run ends with this state (terminal mode, horizon reached, mission done or failure).
    pub const TERMINAL: u32 = 1 << 0;
    /// Command k-1 did not arrive in time: the previous command was held (realtime).
    pub const COMMAND_HELD: u32 = 1 << 1;
    /// The plant flies its own failsafe law: a peer is dead (CONTROLLER_LOST / SUPERVISOR_LOST) or
    /// the chain was silent past watchdog.failsafe_ms (PEER_SILENT).
    pub const FAILSAFE: u32 = 1 << 2;
    /// The supervisor is lost (its node is dead): the plant applies its safe default.
    pub const SUPERVISOR_LOST: u32 = 1 << 3;
    /// The controller is lost (its node is dead).
    pub const CONTROLLER_LOST: u32 = 1 << 4;
    /// The chain is silent past the scenario's watchdog.hold_ms while both peers are alive: the
    /// last command is still held (alone), or the failsafe flies (with FAILSAFE, from
    /// watchdog.failsafe_ms on).
    pub const PEER_SILENT: u32 = 1 << 5;
    /// With COMMAND_LOST: a Command came for step k and was not applied (it failed
    /// `CommandMsg::validate`, carried `chain_flags::REJECTED`, or its seq was ahead of the step).
    pub const INPUT_REJECTED: u32 = 1 << 6;
    /// No Command k was applied: the controller reported it sent and it never arrived
    /// (lockstep), or it came and was rejected (with INPUT_REJECTED). The last one is held and
    /// the watchdog counts the step.
    pub const COMMAND_LOST: u32 = 1 << 7;
    /// A contact inside step k (a wall impact at t = this State's t): the plant paused the step
    /// there and asks for Command k again, resampled at the contact. Same seq k as the State
    /// that opened the step; readers that keep one row per step ignore it.
    pub const RESAMPLE: u32 = 1 << 8;
}

/// Flags a receiver adds to the message it publishes downstream (Mode.flags, Command.flags;
/// the Command forwards the Mode's), above the supervisor's own flags (model::signals::flags).
pub mod chain_flags {
    /// The supervisor rejected State k (non-finite or unknown mode): the decision is held, and
    /// the plant does not apply the Command k that carries the flag (Command k counts as lost:
    /// the last command held, the watchdog counts the step).
    pub const STATE_REJECTED: u32 = 1 << 16;
    /// The controller rejected Mode k or State k: it sends zero inputs with this flag, which the
    /// plant does not apply (Command k counts as lost, as above).
    pub const MODE_REJECTED: u32 = 1 << 17;
    /// State k was lost on the way to the supervisor or the controller: the last one was used.
    pub const STATE_LOST: u32 = 1 << 18;
    /// Mode k was lost on the way to the controller: the last decision was used.
    pub const MODE_LOST: u32 = 1 << 19;
    /// Mode k / Command k answer a resample State k (state_flags::RESAMPLE).
    pub const RESAMPLE: u32 = 1 << 20;
    /// Either rejection: the plant must not apply the command.
    pub const REJECTED: u32 = STATE_REJECTED | MODE_REJECTED;
}

/// The controller's busy-poll order watch, as of Command k (`CommandMsg::order_flags`).
pub mod order_flags {
    /// Step k ran out of the loop's round-robin order.
    pub const OUT_OF_ORDER: u32 = 1 << 0;
    /// The watch could not restore the order and the controller waits for Mode by event.
    pub const FELL_BACK: u32 = 1 << 1;
}

/// Timing of the step that produced a State, measured by the plant from the Command's stamps.
/// Nanoseconds; -1 when not measured (no command received for that step).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
pub struct StepTiming {
    /// State k published -> received by the supervisor.
    pub hop_state_ns: i64,
    /// Supervisor compute (State received -> Mode published).
    pub supervisor_compute_ns: i64,
    /// Mode k published -> received by the controller.
    pub hop_mode_ns: i64,
    /// Controller compute (Mode received -> Command published).
    pub controller_compute_ns: i64,
    /// Command k published -> received by the plant.
    pub hop_command_ns: i64,
    /// Closed loop: State k published -> Command k received at the plant.
    pub loop_ns: i64,
    /// Realtime: actual wake-up minus the deadline t0 + k h.
    pub wake_jitter_ns: i64,
    /// Plant compute for the step (integration + publish).
    pub plant_compute_ns: i64,
}

impl Default for StepTiming {
    fn default() -> Self {
        StepTiming {
            hop_state_ns: -1,
            supervisor_compute_ns: -1,
            hop_mode_ns: -1,
            controller_compute_ns: -1,
            hop_command_ns: -1,
            loop_ns: -1,
            wake_jitter_ns: -1,
            plant_compute_ns: -1,
        }
    }
}

/// State k: published by the plant at t_k.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dfav::State/v5")]
pub struct StateMsg {
    pub header: Header,
    pub t: f64,
    pub mode: u32,
    pub pivot: u32,
    /// x, z, phi, xd, zd, phid.
    pub pose: [f64; 6],
    pub alpha: f64,
    pub alphad: f64,
    pub beta: f64,
    pub betad: f64,
    pub theta: f64,
    pub thetad: f64,
    pub u_m: f64,
    pub u_m_cmd: f64,
    pub u_f: f64,
    pub f_x: f64,
    pub f_z: f64,
    pub n_wall: f64,
    pub n_ground: f64,
    pub flags: u32,
    pub n_events: u32,
    pub events: [EventMsg; MAX_EVENTS_PER_STEP],
    /// Sequence number of the Command applied over the step that produced this state
    /// (u64::MAX: none yet).
    pub applied_command_seq: u64,
    pub timing: StepTiming,
    /// Cumulative counters.
    pub deadline_misses: u64,
    pub late_commands: u64,
    pub rejected_commands: u64,
    /// Busy-poll on one core: the controller's steps out of the loop's order, and its sleeps that
    /// drew the core's round-robin again (`yield_order`), as of the last Command received.
    pub steps_out_of_order: u64,
    pub order_redraws: u64,
    /// Steps whose inputs waited on a peer the plant already knew dead (0: a dead peer costs
    /// the loop nothing).
    pub dead_peer_waits: u64,
    /// The pose the seats saw (`[sensors]`): in the loop's State it is `pose` itself; in the
    /// logged State `pose` is the truth and this the measurement.
    pub measured: [f64; 6],
    /// When the Command `applied_command_seq` took effect (ns of simulation time; at or before
    /// the step's start: in force over the whole step; i64::MIN: the link is off or none yet).
    pub applied_arrival_ns: i64,
    /// The command link's counters so far (`[link]`; all 0 when it is off).
    pub link: LinkCounters,
    /// The inputs (u_c, u_F) the step that produced this State began with (`[link]` on; the
    /// record a replay needs with `arrivals`: 0 when it is off).
    pub start_inputs: [f64; 2],
    /// Commands that took effect strictly inside the step that produced this State (the
    /// integrator split the step there), in time order; `n_arrivals` may exceed the array's
    /// length, then only the first MAX_ARRIVALS_PER_STEP are listed.
    pub n_arrivals: u32,
    pub _pad: u32,
    pub arrivals: [ArrivalMsg; MAX_ARRIVALS_PER_STEP],
    /// F_X of (1) and the wall's reaction N (0 outside SS) at the last control instant before
    /// this State (the step's start, or a wall contact inside the step where the control was
    /// resampled, i.e. the previous State the plant logged), right after the inputs given there
    /// took effect: the wall forces at t_k+. The plant's values, from the true pose. 0 in State 0.
    pub start_forces: [f64; 2],
}

/// How many Command arrivals inside one step a State lists.
pub const MAX_ARRIVALS_PER_STEP: usize = 8;

/// A Command that took effect inside a step: when, which, and its inputs (saturated).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
pub struct ArrivalMsg {
    pub t: f64,
    pub seq: u64,
    pub u_m: f64,
    pub u_f: f64,
}

/// The command link's cumulative counters: Commands sent into it, lost, overtaken (arrived
/// after a newer one took effect) and applied, and the delays of the applied ones (ns; the sum
/// of the squares of their jitter, the delay less the fixed one, in ns²).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
pub struct LinkCounters {
    pub sent: u64,
    pub lost: u64,
    pub overtaken: u64,
    pub applied: u64,
    pub delay_sum_ns: u64,
    pub delay_min_ns: u64,
    pub delay_max_ns: u64,
    pub jitter_sq_sum_ns2: f64,
}

impl Default for StateMsg {
    fn default() -> Self {
        StateMsg::from_output(0, 0, &PlantOutput::default())
    }
}

fn pose_array(p: &Pose) -> [f64; 6] {
    [p.x, p.z, p.phi, p.xd, p.zd, p.phid]
}

fn pose_from(a: &[f64; 6]) -> Pose {
    Pose {
        x: a[0],
        z: a[1],
        phi: a[2],
        xd: a[3],
        zd: a[4],
        phid: a[5],
    }
}

impl StateMsg {
    pub fn from_output(seq: u64, stamp_ns: u64, o: &PlantOutput) -> StateMsg {
        let mut events = [EventMsg::default(); MAX_EVENTS_PER_STEP];
        for (slot, e) in events.iter_mut().zip(o.events.iter()) {
            if let Some(e) = e {
                *slot = EventMsg {
                    kind: e.kind as u32,
                    _pad: 0,
                    t: e.t,
                    pose: pose_array(&e.pose),
                };
            }
        }
        StateMsg {
            header: Header::new(seq, stamp_ns),
            t: o.t,
            mode: o.mode as u32,
            pivot: o.pivot as u32,
            pose: pose_array(&o.pose),
            alpha: o.alpha,
            alphad: o.alphad,
            beta: o.beta,
            betad: o.betad,
            theta: o.theta,
            thetad: o.thetad,
            u_m: o.u_m,
            u_m_cmd: o.u_m_cmd,
            u_f: o.u_f,
            f_x: o.f_x,
            f_z: o.f_z,
            n_wall: o.n_wall,
            n_ground: o.n_ground,
            flags: 0,
            n_events: o.n_events.min(MAX_EVENTS_PER_STEP as u32),
            events,
            applied_command_seq: u64::MAX,
            timing: StepTiming::default(),
            deadline_misses: 0,
            late_commands: 0,
            rejected_commands: 0,
            steps_out_of_order: 0,
            order_redraws: 0,
            dead_peer_waits: 0,
            measured: pose_array(&o.pose),
            applied_arrival_ns: i64::MIN,
            link: LinkCounters::default(),
            start_inputs: [0.0; 2],
            n_arrivals: 0,
            _pad: 0,
            arrivals: [ArrivalMsg::default(); MAX_ARRIVALS_PER_STEP],
            start_forces: [o.start_f_x, o.start_n_wall],
        }
    }

    /// The logical plant output carried by this message.
    pub fn output(&self) -> PlantOutput {
        let mut events = [None; MAX_EVENTS_PER_STEP];
        for (slot, e) in events
            .iter_mut()
            .zip(self.events.iter())
            .take(self.n_events as usize)
        {
            if let Some(kind) = EventKind::from_u32(e.kind) {
                *slot = Some(Event {
                    kind,
                    t: e.t,
                    pose: pose_from(&e.pose),
                });
            }
        }
        PlantOutput {
            t: self.t,
            mode: PlantMode::from_u32(self.mode).unwrap_or(PlantMode::Fault),
            pivot: if self.pivot == 1 { Foot::P2 } else { Foot::P1 },
            pose: pose_from(&self.pose),
            alpha: self.alpha,
            alphad: self.alphad,
            beta: self.beta,
            betad: self.betad,
            theta: self.theta,
            thetad: self.thetad,
            u_m: self.u_m,
            u_m_cmd: self.u_m_cmd,
            u_f: self.u_f,
            f_x: self.f_x,
            f_z: self.f_z,
            n_wall: self.n_wall,
            n_ground: self.n_ground,
            start_f_x: self.start_forces[0],
            start_n_wall: self.start_forces[1],
            n_events: self.n_events,
            events,
        }
    }

    pub fn is_terminal(&self) -> bool {
        self.flags & state_flags::TERMINAL != 0
    }

    /// Input hygiene: every float finite and the mode known.
    pub fn validate(&self) -> Result<(), Invalid> {
        if self.header.protocol != PROTOCOL_VERSION {
            return Err(Invalid::ProtocolVersion);
        }
        if PlantMode::from_u32(self.mode).is_none() {
            return Err(Invalid::UnknownMode);
        }
        let floats = [
            self.t,
            self.alpha,
            self.alphad,
            self.beta,
            self.betad,
            self.theta,
            self.thetad,
            self.u_m,
            self.u_m_cmd,
            self.u_f,
            self.f_x,
            self.f_z,
            self.n_wall,
            self.n_ground,
        ];
        if floats
            .iter()
            .chain(self.pose.iter())
            .chain(self.start_forces.iter())
            .any(|v| !v.is_finite())
        {
            return Err(Invalid::NonFinite);
        }
        Ok(())
    }
}

/// Mode k: published by the supervisor after State k.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dfav::Mode/v1")]
pub struct ModeMsg {
    pub header: Header,
    /// Stamp of State k (plant publish) and when the supervisor received it.
    pub state_stamp_ns: u64,
    pub state_recv_ns: u64,
    pub est_mode: u32,
    pub law: u32,
    pub phase: u32,
    pub flags: u32,
    pub phase_t0: f64,
    /// x_r[0..5], z_r[0..5], theta_r[0..3], beta_r[0..3].
    pub reference: [f64; 16],
}

impl ModeMsg {
    pub fn from_decision(
        seq: u64,
        state_stamp_ns: u64,
        state_recv_ns: u64,
        stamp_ns: u64,
        d: &Decision,
    ) -> ModeMsg {
        let r = &d.reference;
        let mut reference = [0.0; 16];
        reference[0..5].copy_from_slice(&r.x);
        reference[5..10].copy_from_slice(&r.z);
        reference[10..13].copy_from_slice(&r.theta);
        reference[13..16].copy_from_slice(&r.beta);
        ModeMsg {
            header: Header::new(seq, stamp_ns),
            state_stamp_ns,
            state_recv_ns,
            est_mode: d.est_mode as u32,
            law: d.law as u32,
            phase: d.phase,
            flags: d.flags,
            phase_t0: d.phase_t0,
            reference,
        }
    }

    pub fn decision(&self) -> Decision {
        let mut r = Reference::default();
        r.x.copy_from_slice(&self.reference[0..5]);
        r.z.copy_from_slice(&self.reference[5..10]);
        r.theta.copy_from_slice(&self.reference[10..13]);
        r.beta.copy_from_slice(&self.reference[13..16]);
        Decision {
            est_mode: PlantMode::from_u32(self.est_mode).unwrap_or(PlantMode::Fault),
            law: Law::from_u32(self.law).unwrap_or(Law::Failsafe),
            phase: self.phase,
            phase_t0: self.phase_t0,
            flags: self.flags,
            reference: r,
        }
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        if self.header.protocol != PROTOCOL_VERSION {
            return Err(Invalid::ProtocolVersion);
        }
        if PlantMode::from_u32(self.est_mode).is_none() {
            return Err(Invalid::UnknownMode);
        }
        if Law::from_u32(self.law).is_none() {
            return Err(Invalid::UnknownLaw);
        }
        if !self.phase_t0.is_finite() || self.reference.iter().any(|v| !v.is_finite()) {
            return Err(Invalid::NonFinite);
        }
        Ok(())
    }
}

/// Command k: published by the controller after Mode k; carries the stamps of the whole chain.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dfav::Command/v3")]
pub struct CommandMsg {
    pub header: Header,
    pub state_stamp_ns: u64,
    pub state_recv_ns: u64,
    pub mode_stamp_ns: u64,
    pub mode_recv_ns: u64,
    pub u_m_cmd: f64,
    pub u_f: f64,
    pub law: u32,
    pub sat: u32,
    /// Supervisor flags of Mode k, forwarded (the plant ends the run on MISSION_DONE).
    pub flags: u32,
    /// Busy-poll on one core: the state of the controller's order watch ([`order_flags`]).
    pub order_flags: u32,
    pub f1: f64,
    pub f2: f64,
    pub lambda_hat: f64,
    pub err: [f64; 4],
    /// Busy-poll on one core: the controller's watch of the core's round-robin so far
    /// (`yield_order`), which the plant passes on in each State.
    pub steps_out_of_order: u64,
    pub order_redraws: u64,
    /// Mode k as the controller received it (its held copy, flagged MODE_LOST, when Mode k was
    /// lost): the plant republishes it on the log services for the recorder and the bridge, so
    /// that they never read the loop's own services.
    pub mode: ModeMsg,
}

impl CommandMsg {
    pub fn from_actuation(
        seq: u64,
        mode: &ModeMsg,
        mode_recv_ns: u64,
        stamp_ns: u64,
        a: &Actuation,
    ) -> CommandMsg {
        CommandMsg {
            header: Header::new(seq, stamp_ns),
            state_stamp_ns: mode.state_stamp_ns,
            state_recv_ns: mode.state_recv_ns,
            mode_stamp_ns: mode.header.stamp_ns,
            mode_recv_ns,
            u_m_cmd: a.u_m_cmd,
            u_f: a.u_f,
            law: a.law as u32,
            sat: a.sat,
            flags: mode.flags,
            order_flags: 0,
            f1: a.f1,
            f2: a.f2,
            lambda_hat: a.lambda_hat,
            err: a.err,
            steps_out_of_order: 0,
            order_redraws: 0,
            mode: *mode,
        }
    }

    /// A seat's reply to Mode k (the seat library's, local or over zenoh): the caller's
    /// commanded thrust `u_m_cmd` and flap force `u_f` (N), sent as given; the sequence, the
    /// chain's stamps and Mode k's law and flags (with `extra_flags`, `STATE_LOST` when State k
    /// was replaced) filled in; nothing of the law's internals.
    pub fn reply(
        mode: &ModeMsg,
        mode_recv_ns: u64,
        stamp_ns: u64,
        u_m_cmd: f64,
        u_f: f64,
        extra_flags: u32,
    ) -> CommandMsg {
        CommandMsg {
            header: Header::new(mode.header.seq, stamp_ns),
            state_stamp_ns: mode.state_stamp_ns,
            state_recv_ns: mode.state_recv_ns,
            mode_stamp_ns: mode.header.stamp_ns,
            mode_recv_ns,
            u_m_cmd,
            u_f,
            law: mode.law,
            flags: mode.flags | extra_flags,
            mode: *mode,
            ..Default::default()
        }
    }

    pub fn actuation(&self) -> Actuation {
        Actuation {
            u_m_cmd: self.u_m_cmd,
            u_f: self.u_f,
            law: Law::from_u32(self.law).unwrap_or(Law::Failsafe),
            f1: self.f1,
            f2: self.f2,
            lambda_hat: self.lambda_hat,
            err: self.err,
            sat: self.sat,
        }
    }

    /// Input hygiene: finite inputs within physical bounds (thrust >= 0 and <= u_m_max, |u_F| <= u_f_max,
    /// with a small tolerance), known law.
    pub fn validate(&self, u_m_max: f64, u_f_max: f64) -> Result<(), Invalid> {
        if self.header.protocol != PROTOCOL_VERSION {
            return Err(Invalid::ProtocolVersion);
        }
        if !self.u_m_cmd.is_finite() || !self.u_f.is_finite() {
            return Err(Invalid::NonFiniteInput);
        }
        if self.u_m_cmd < -1e-9
            || self.u_m_cmd > u_m_max * (1.0 + 1e-9)
            || self.u_f.abs() > u_f_max * (1.0 + 1e-9)
        {
            return Err(Invalid::OutOfRange);
        }
        if Law::from_u32(self.law).is_none() {
            return Err(Invalid::UnknownLaw);
        }
        Ok(())
    }
}

/// Process roles on the bus.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    Plant = 0,
    Supervisor = 1,
    Controller = 2,
    Bridge = 3,
    Recorder = 4,
}

impl Role {
    pub const ALL: [Role; 5] = [
        Role::Plant,
        Role::Supervisor,
        Role::Controller,
        Role::Bridge,
        Role::Recorder,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Supervisor => "supervisor",
            Role::Controller => "controller",
            Role::Bridge => "viewer-bridge",
            Role::Recorder => "recorder",
        }
    }
    pub fn parse(s: &str) -> Option<Role> {
        match s {
            "bridge" => Some(Role::Bridge),
            _ => Role::ALL.iter().copied().find(|r| r.name() == s),
        }
    }
}

/// Heartbeat states.
pub mod life {
    pub const STARTING: u32 = 0;
    pub const READY: u32 = 1;
    pub const RUNNING: u32 = 2;
    pub const DONE: u32 = 3;
    pub const FAILED: u32 = 4;
}

/// Liveness and progress of one process (one heartbeat service per role).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("dfav::Heartbeat/v1")]
pub struct HeartbeatMsg {
    pub header: Header,
    pub role: u32,
    pub pid: u32,
    pub life: u32,
    pub _pad: u32,
    /// Last step processed (the recorder's progress is the plant's lockstep flow control).
    pub step: u64,
}
