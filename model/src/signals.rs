//! Plain data exchanged each step between plant, supervisor and controller.
//!
//! These are the *logical* signals of docs/architecture.md section 2. The `bus` crate carries them as
//! `#[repr(C)]` messages; the in-process reference loop passes them directly. Keep them `Copy`
//! and free of heap data.

/// Hybrid mode of the vehicle (docs/model.md section 5). The plant's is the truth; the supervisor
/// publishes its own estimate with the same type.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum PlantMode {
    /// Both feet down (or P1 down and P2 on the take-off bump, "Lb"), at rest.
    #[default]
    L = 0,
    /// Take-off / landing pivot on one foot, model (8) (pinned) or (4) (sliding).
    ToL = 1,
    /// Free flight, model (1).
    FF = 2,
    /// Set-stand: bumper P1' on the wall, model (7).
    SS = 3,
    /// Overturned: phi reached the limit angle phi^L (terminal).
    Fault = 4,
    /// Separated from the wall (SS left by the active guard); terminal only when the scenario says so.
    SEP = 5,
    /// Allocation singular: phi reached |gamma_F| in SS; or a foot or the bumper was found
    /// through the ground or the wall (the plant's penetration invariant). Terminal.
    SING = 6,
}

impl PlantMode {
    pub const ALL: [PlantMode; 7] = [
        PlantMode::L,
        PlantMode::ToL,
        PlantMode::FF,
        PlantMode::SS,
        PlantMode::Fault,
        PlantMode::SEP,
        PlantMode::SING,
    ];
    pub fn name(self) -> &'static str {
        match self {
            PlantMode::L => "L",
            PlantMode::ToL => "ToL",
            PlantMode::FF => "FF",
            PlantMode::SS => "SS",
            PlantMode::Fault => "Fault",
            PlantMode::SEP => "SEP",
            PlantMode::SING => "SING",
        }
    }
    pub fn from_u32(v: u32) -> Option<PlantMode> {
        PlantMode::ALL.get(v as usize).copied()
    }
    pub fn parse(s: &str) -> Option<PlantMode> {
        PlantMode::ALL
            .iter()
            .copied()
            .find(|m| m.name().eq_ignore_ascii_case(s))
    }
}

/// Which foot the vehicle pivots on in ToL.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Foot {
    #[default]
    P1 = 0,
    P2 = 1,
}

/// Kinds of discrete events reported by the plant (truth) or the supervisor (decisions).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// L -> ToL: the pivot starts turning (u_M > u_tn).
    Turn = 0,
    /// Supervisor abort: (phi, phid) entered D_us, inputs off.
    Abort = 1,
    /// ToL/L -> FF.
    Liftoff = 2,
    /// A foot touched the ground from FF.
    Touchdown = 3,
    /// Bumper hit the wall (FF -> SS impact map).
    Impact = 4,
    /// SS left by the active guard.
    Separation = 5,
    /// phi reached phi^L.
    Overturn = 6,
    /// Back at rest on both feet (ToL -> L, or FF -> L at a two-contact touchdown).
    Landed = 7,
    /// Allocation singular (phi reached |gamma_F|), or a contact point through the ground or
    /// the wall (the plant's penetration invariant).
    Singular = 8,
}

impl EventKind {
    pub const ALL: [EventKind; 9] = [
        EventKind::Turn,
        EventKind::Abort,
        EventKind::Liftoff,
        EventKind::Touchdown,
        EventKind::Impact,
        EventKind::Separation,
        EventKind::Overturn,
        EventKind::Landed,
        EventKind::Singular,
    ];
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Turn => "turn",
            EventKind::Abort => "abort",
            EventKind::Liftoff => "liftoff",
            EventKind::Touchdown => "touchdown",
            EventKind::Impact => "impact",
            EventKind::Separation => "separation",
            EventKind::Overturn => "overturn",
            EventKind::Landed => "landed",
            EventKind::Singular => "singular",
        }
    }
    pub fn from_u32(v: u32) -> Option<EventKind> {
        EventKind::ALL.get(v as usize).copied()
    }
}

/// Free-flight coordinates of the CoM and attitude (always valid, whatever the mode).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub z: f64,
    pub phi: f64,
    pub xd: f64,
    pub zd: f64,
    pub phid: f64,
}

/// An event located inside a step, with the state at that instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub kind: EventKind,
    pub t: f64,
    pub pose: Pose,
}

/// Up to this many events are reported per control step.
pub const MAX_EVENTS_PER_STEP: usize = 4;

/// What the plant reports after each step (State k). All values at time t.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantOutput {
    pub t: f64,
    pub mode: PlantMode,
    pub pivot: Foot,
    pub pose: Pose,
    /// Ground contact coordinates (alpha = x of the contact foot, theta = phi + gamma) in ToL/L.
    pub alpha: f64,
    pub alphad: f64,
    /// Wall contact coordinates (beta = z of the bumper, theta = phi + gamma') in SS.
    pub beta: f64,
    pub betad: f64,
    /// theta of the active contact (foot or bumper); 0 in FF.
    pub theta: f64,
    pub thetad: f64,
    /// Actual motor thrust u_M (after the motor model), the commanded u_c, the applied flap u_F.
    pub u_m: f64,
    pub u_m_cmd: f64,
    pub u_f: f64,
    /// The paper's static resultants, (1).
    pub f_x: f64,
    pub f_z: f64,
    /// True contact reactions: wall N (SS, else 0) and ground N_g (ToL/L, else 0).
    pub n_wall: f64,
    pub n_ground: f64,
    /// F_X of (1) and the wall's N (0 outside SS) at the last control instant before t (the
    /// step's start, or a wall contact inside the step where the control was resampled), right
    /// after the inputs given there took effect: the wall forces of a control instant t_k+, which
    /// `f_x` and `n_wall` (at t, with the inputs held up to it) are not. 0 before the first step.
    pub start_f_x: f64,
    pub start_n_wall: f64,
    pub n_events: u32,
    pub events: [Option<Event>; MAX_EVENTS_PER_STEP],
}

/// Control law selected by the supervisor (docs/model.md section 5). The controller computes it.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Law {
    #[default]
    Off = 0,
    NaiveRamp = 1,
    ThrustStep = 2,
    HybridTakeoff = 3,
    FreeFlight = 4,
    Wall = 5,
    Adaptive = 6,
    Land = 7,
    /// Failsafe: level attitude, vertical speed held at 0 for 1 s (braking a climb), then a
    /// 0.3 m/s descent (`model::failsafe`; used when a peer is lost).
    Failsafe = 8,
}

impl Law {
    pub const ALL: [Law; 9] = [
        Law::Off,
        Law::NaiveRamp,
        Law::ThrustStep,
        Law::HybridTakeoff,
        Law::FreeFlight,
        Law::Wall,
        Law::Adaptive,
        Law::Land,
        Law::Failsafe,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Law::Off => "off",
            Law::NaiveRamp => "naive_ramp",
            Law::ThrustStep => "thrust_step",
            Law::HybridTakeoff => "hybrid_takeoff",
            Law::FreeFlight => "free_flight",
            Law::Wall => "wall",
            Law::Adaptive => "adaptive",
            Law::Land => "land",
            Law::Failsafe => "failsafe",
        }
    }
    pub fn from_u32(v: u32) -> Option<Law> {
        Law::ALL.get(v as usize).copied()
    }
    pub fn parse(s: &str) -> Option<Law> {
        Law::ALL.iter().copied().find(|m| m.name() == s)
    }
}

/// Reference sample for one step: free-flight output (x_r, z_r) with derivatives 0..=4
/// (flatness needs snap), and wall coordinates (theta_r, beta_r) with derivatives 0..=2.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    pub x: [f64; 5],
    pub z: [f64; 5],
    pub theta: [f64; 3],
    pub beta: [f64; 3],
}

/// Supervisor flags.
pub mod flags {
    pub const ABORT: u32 = 1 << 0;
    pub const FAILSAFE: u32 = 1 << 1;
    pub const FAULT_LATCHED: u32 = 1 << 2;
    pub const MISSION_DONE: u32 = 1 << 3;
    pub const CONTACT_STEP: u32 = 1 << 4;
    pub const SEPARATED: u32 = 1 << 5;
    pub const SINGULAR: u32 = 1 << 6;
}

/// What the supervisor decides for step k (Mode k).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Decision {
    pub est_mode: PlantMode,
    pub law: Law,
    /// Index of the active mission phase (scenario `[[phase]]`).
    pub phase: u32,
    /// Simulation time at which the active phase started.
    pub phase_t0: f64,
    pub flags: u32,
    pub reference: Reference,
}

/// Saturation flags of the controller.
pub mod sat {
    pub const U_M_LOW: u32 = 1 << 0;
    pub const U_M_HIGH: u32 = 1 << 1;
    pub const U_F: u32 = 1 << 2;
    pub const SINGULAR: u32 = 1 << 3;
}

/// What the controller computes for step k (Command k).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuation {
    /// Commanded thrust u_c (the plant's motor model turns it into u_M) and flap u_F, saturated.
    pub u_m_cmd: f64,
    pub u_f: f64,
    pub law: Law,
    /// Virtual inputs (F1, F2) of (14)/(17) in wall laws, 0 otherwise.
    pub f1: f64,
    pub f2: f64,
    /// Adaptive friction estimate lambda_hat (22)-(23); 0 when no adaptive law ran.
    pub lambda_hat: f64,
    /// Tracking errors: [x - x_r, z - z_r, theta - theta_r, beta - beta_r].
    pub err: [f64; 4],
    pub sat: u32,
}
