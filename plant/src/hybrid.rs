//! The hybrid integrator: continuous flow per mode (RK4), guards, event location by bisection,
//! mode switches with impact maps.
//!
//! Continuous state `Y` (7 numbers), laid out per mode:
//! * FF  `[x, z, φ, ẋ, ż, φ̇, u_M]`                          free flight (1)
//! * ToL `[α, θ, α̇, θ̇, 0, 0, u_M]` in the *pivot frame*     pinned (8) or sliding (4)
//! * SS  `[β, θ, β̇, θ̇, 0, 0, u_M]`                          wall (7)
//! * L   `[0, 0, 0, 0, 0, 0, u_M]`, pose in `rest_pose`      at rest
//!
//! The pivot frame is the world for foot P1 and its mirror image (x, φ, u_F → −x, −φ, −u_F) for
//! P2, so the P1 formulas of `model` serve either foot.
//!
//! Guards are functions that are > 0 while the mode holds and fire at ≤ 0. Within a sub-step a
//! sign change is located by bisection on the sub-step length (RK4 from the sub-step start).
//! "Entry" guards (lift-off, turn, overturn, separation, SING) are also evaluated at every mode
//! entry and at every sub-step start, so a jump of the held inputs or a post-impact state that
//! already violates the guard (W3-P) fires at once. Contact guards (touchdown, impact, and the
//! return to rest, which is the other foot reaching its support) fire at the sub-step start
//! when the contact point is already on the far side *and moving deeper* (re-contact right after
//! a lift-off or a separation; a pivot entered at a level touchdown with the other foot a
//! rounding error below the ground and turning down). At a turn the return-to-rest guard is 0
//! and the pivot starts from rest turning away, so it fires only on the way back.
//!
//! Every accepted state (each sub-step end, each event's result) must keep every foot and the
//! bumper on the allowed side of the ground and the wall (`contact::penetration`); a violation
//! ends the run in SING with the reason kept in `violation()`.

mod transitions;

use crate::config::{GroundModel, InitError, InitialCondition, InitialState, PlantConfig};
use crate::contact::Violation;
use crate::step_protocol;
use model::dynamics::{self, ContactModel, GroundCoords, WallCoords};
use model::params::{Guard, MotorModel};
use model::signals::{Event, EventKind, Foot, PlantMode, PlantOutput, Pose, MAX_EVENTS_PER_STEP};
use model::thresholds::u_tn;
use std::convert::Infallible;

type Y = [f64; 7];
const U_M: usize = 6;

/// Events handled per control step before event detection is switched off for the rest of
/// the step (protects against chattering at a contact). Only MAX_EVENTS_PER_STEP are reported.
const MAX_EVENTS_INTERNAL: usize = 64;
/// Bisection stops when the bracket is shorter than this (s).
const EVENT_TIME_TOL: f64 = 1e-13;
/// A pivot within this distance of its initial position is "back on the take-off spot".
const REST_SPOT_RADIUS: f64 = 0.05;

/// Which equations the continuous state currently follows (terminal modes keep the layout of
/// the mode they were entered from, so the frozen pose stays readable).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layout {
    Rest,
    Pivot,
    Free,
    Wall,
}

/// The foot in (or last in) contact with the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pivot {
    foot: Foot,
    /// +1 for P1, −1 for P2 (the pivot frame is mirrored for P2).
    sign: f64,
    /// Height of the ground under the pivot (0, or the bump for the initial "Lb" rest).
    height: f64,
    /// Rest angle in the pivot frame: ToL → L when φ returns to it.
    rest_phi: f64,
}

/// The take-off spot of a run that started in L: initial x of both feet, initial φ.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RestSpot {
    alpha: [f64; 2],
    phi: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Trigger {
    Turn(Foot),
    Liftoff,
    Overturn,
    Landed,
    Touchdown(Foot),
    Impact,
    Separation,
    Singular,
}

impl Trigger {
    fn checked_on_entry(self) -> bool {
        matches!(
            self,
            Trigger::Turn(_)
                | Trigger::Liftoff
                | Trigger::Overturn
                | Trigger::Separation
                | Trigger::Singular
        )
    }
    fn fires_when_deeper(self) -> bool {
        matches!(
            self,
            Trigger::Touchdown(_) | Trigger::Impact | Trigger::Landed
        )
    }
    fn kind(self) -> EventKind {
        match self {
            Trigger::Turn(_) => EventKind::Turn,
            Trigger::Liftoff => EventKind::Liftoff,
            Trigger::Overturn => EventKind::Overturn,
            Trigger::Landed => EventKind::Landed,
            Trigger::Touchdown(_) => EventKind::Touchdown,
            Trigger::Impact => EventKind::Impact,
            Trigger::Separation => EventKind::Separation,
            Trigger::Singular => EventKind::Singular,
        }
    }
}

/// Guard values of one mode, in priority order (the first firing one wins a tie).
#[derive(Clone, Copy, Debug)]
struct Guards {
    n: usize,
    trig: [Trigger; 3],
    val: [f64; 3],
}

impl Guards {
    fn new() -> Self {
        Guards {
            n: 0,
            trig: [Trigger::Liftoff; 3],
            val: [f64::INFINITY; 3],
        }
    }
    fn push(&mut self, t: Trigger, v: f64) {
        self.trig[self.n] = t;
        self.val[self.n] = v;
        self.n += 1;
    }
}

/// Hybrid plant of the DFAV (docs/model.md section 5). Deterministic; no allocation in `step`.
#[derive(Clone, Debug)]
pub struct HybridPlant {
    cfg: PlantConfig,
    foot: ContactModel,
    bumper: ContactModel,
    mode: PlantMode,
    layout: Layout,
    frozen: bool,
    y: Y,
    t: f64,
    pivot: Pivot,
    rest_pose: Pose,
    spot: Option<RestSpot>,
    u_c: f64,
    u_f: f64,
    /// (F_X, N) right after the inputs of the last control instant took effect
    /// (`PlantOutput::start_f_x`).
    start_forces: (f64, f64),
    events: [Option<Event>; MAX_EVENTS_PER_STEP],
    n_events: usize,
    events_this_step: usize,
    dropped_events: u64,
    /// The step in progress: (t_start, t_end, sub-steps); a step paused at a wall contact
    /// resumes on the same sub-step grid.
    span: (f64, f64, u32),
    /// Paused right after a wall impact, its entry checks not yet run (they need the inputs
    /// resampled at the contact).
    paused: bool,
    /// An instant inside the step in progress at which its inputs change (a Command arriving
    /// over the link, `crate::link`): the step pauses there for them.
    switch_at: Option<f64>,
    /// Paused at `switch_at` (not at a contact).
    at_switch: bool,
    /// Why the run ended in SING through the penetration invariant (None otherwise).
    violation: Option<Violation>,
}

fn foot_sign(foot: Foot) -> f64 {
    match foot {
        Foot::P1 => 1.0,
        Foot::P2 => -1.0,
    }
}

impl HybridPlant {
    /// Builds the plant. Fails on invalid parameters or an impossible initial condition.
    pub fn new(cfg: PlantConfig, init: InitialState) -> Result<Self, InitError> {
        cfg.params.validate().map_err(InitError::Params)?;
        cfg.motor.validate().map_err(InitError::Motor)?;
        if cfg.substeps == 0 {
            return Err(InitError::Substeps);
        }
        if !init.u_m.is_finite() || !init.t0.is_finite() {
            return Err(InitError::NotFinite);
        }
        let p = cfg.params;
        let mut plant = HybridPlant {
            cfg,
            foot: ContactModel::foot(&p, cfg.variant),
            bumper: ContactModel::bumper(&p, cfg.variant),
            mode: PlantMode::FF,
            layout: Layout::Free,
            frozen: false,
            y: [0.0; 7],
            t: init.t0,
            pivot: Pivot {
                foot: Foot::P1,
                sign: 1.0,
                height: 0.0,
                rest_phi: 0.0,
            },
            rest_pose: Pose::default(),
            spot: None,
            u_c: 0.0,
            u_f: 0.0,
            start_forces: (0.0, 0.0),
            events: [None; MAX_EVENTS_PER_STEP],
            n_events: 0,
            events_this_step: 0,
            dropped_events: 0,
            span: (init.t0, init.t0, 1),
            paused: false,
            switch_at: None,
            at_switch: false,
            violation: None,
        };
        plant.init_state(init.condition)?;
        plant.y[U_M] = p.clamp_thrust(init.u_m);
        plant.u_c = plant.y[U_M];
        plant.check_contacts();
        if let Some(v) = plant.violation {
            return Err(InitError::Penetration(v));
        }
        // The initial mode is not "entered": end_on does not apply to it. Its entry guards are
        // checked at the start of the first step, with the first command.
        Ok(plant)
    }

    fn init_state(&mut self, c: InitialCondition) -> Result<(), InitError> {
        match c {
            InitialCondition::Rest { alpha, phi } => self.init_rest(alpha, phi),
            InitialCondition::Pivot {
                foot,
                alpha,
                phi,
                phid,
                alphad,
            } => {
                let sign = foot_sign(foot);
                let rest_phi = self.rest_angle(foot, alpha);
                self.pivot = Pivot {
                    foot,
                    sign,
                    height: 0.0,
                    rest_phi,
                };
                let theta = self.foot.geom.theta(sign * phi);
                let alphad = if self.cfg.ground == GroundModel::Pinned {
                    0.0
                } else {
                    alphad
                };
                self.y = [
                    sign * alpha,
                    theta,
                    sign * alphad,
                    sign * phid,
                    0.0,
                    0.0,
                    0.0,
                ];
                self.mode = PlantMode::ToL;
                self.layout = Layout::Pivot;
            }
            InitialCondition::Free { pose, foot_height } => {
                let mut pose = pose;
                if let Some(h) = foot_height {
                    let theta = self.foot.geom.theta(pose.phi);
                    pose.z = h + self.foot.geom.l * theta.sin();
                }
                self.y = free_state(&pose, 0.0);
                self.mode = PlantMode::FF;
                self.layout = Layout::Free;
            }
            InitialCondition::Wall {
                beta,
                theta,
                betad,
                thetad,
            } => {
                if self.cfg.wall_x.is_none() {
                    return Err(InitError::NoWall);
                }
                self.y = [beta, theta, betad, thetad, 0.0, 0.0, 0.0];
                self.mode = PlantMode::SS;
                self.layout = Layout::Wall;
            }
        }
        Ok(())
    }

    /// L start: the lower foot on z = 0 at x = α, the other on a bump ("Lb").
    fn init_rest(&mut self, alpha: f64, phi: f64) {
        let foot = if phi >= 0.0 { Foot::P1 } else { Foot::P2 };
        let sign = foot_sign(foot);
        let g = GroundCoords {
            alpha: sign * alpha,
            theta: self.foot.geom.theta(sign * phi),
            alphad: 0.0,
            thetad: 0.0,
        };
        let pose = self.unmirror(sign, self.foot.ground_pose(&g, 0.0));
        let (x1, x2) = (
            self.foot_point(Foot::P1, &pose).0,
            self.foot_point(Foot::P2, &pose).0,
        );
        self.spot = Some(RestSpot {
            alpha: [x1, x2],
            phi,
        });
        self.pivot = Pivot {
            foot,
            sign,
            height: 0.0,
            rest_phi: sign * phi,
        };
        self.rest_pose = pose;
        self.y = [0.0; 7];
        self.mode = PlantMode::L;
        self.layout = Layout::Rest;
    }

    // ------------------------------------------------------------------ public API

    /// Advances one control period `h` with (u_c, u_F) held (ZOH), `substeps` RK4 sub-steps,
    /// events located inside the step. u_c is saturated to [0, ū_M], u_F to [−ū_F, ū_F].
    /// In a terminal mode only the time advances. This is [`step_protocol::advance`] with the
    /// same inputs given again at a wall contact inside the step.
    pub fn step(&mut self, u_c: f64, u_f: f64, h: f64) {
        let inputs = step_protocol::Inputs::new(u_c, u_f);
        let Ok(()) = step_protocol::advance::<Infallible>(self, inputs, h, |_| Ok(inputs));
    }

    /// Paused at a wall contact inside a step, waiting for the resampled inputs?
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// Paused at an input switch inside the step (`pause_at`), not at a contact?
    pub fn is_at_switch(&self) -> bool {
        self.paused && self.at_switch
    }

    /// Pause the step in progress (or the next one begun) at `t`, where the inputs change;
    /// None: no pause. A `t` outside the step's span is never reached.
    pub(crate) fn pause_at(&mut self, t: Option<f64>) {
        self.switch_at = t;
    }

    /// Starts a step (see `step_protocol`); true if it paused at a wall contact or at the
    /// instant given to [`pause_at`](Self::pause_at).
    pub(crate) fn begin_step(&mut self, u_c: f64, u_f: f64, h: f64) -> bool {
        self.n_events = 0;
        self.events = [None; MAX_EVENTS_PER_STEP];
        self.events_this_step = 0;
        self.paused = false;
        self.at_switch = false;
        self.span = (self.t, self.t + h, self.cfg.substeps);
        if !self.frozen {
            self.set_inputs(u_c, u_f);
            self.start_forces = self.control_instant_forces();
            self.run_entry_checks();
        }
        self.integrate()
    }

    /// Continues a step paused at a contact with the inputs resampled there: the contact's
    /// entry checks see them. True if it paused again (another contact within the same step).
    pub(crate) fn resume(&mut self, u_c: f64, u_f: f64) -> bool {
        if !self.paused {
            return false;
        }
        let at_contact = !self.at_switch;
        self.paused = false;
        self.at_switch = false;
        self.set_inputs(u_c, u_f);
        if at_contact {
            self.start_forces = self.control_instant_forces();
        }
        self.run_entry_checks();
        self.integrate()
    }

    fn set_inputs(&mut self, u_c: f64, u_f: f64) {
        if self.frozen {
            return;
        }
        let p = &self.cfg.params;
        self.u_c = p.clamp_thrust(u_c);
        self.u_f = p.clamp_flap(u_f);
        if self.cfg.motor == MotorModel::Instant {
            self.y[U_M] = self.u_c;
        }
    }

    /// Integrate the step in progress from the current time to its end on its sub-step grid;
    /// true if it paused at a contact.
    fn integrate(&mut self) -> bool {
        let (t_start, t_end, n) = self.span;
        let hs = (t_end - t_start) / n as f64;
        for i in 1..=n {
            let t_sub_end = if i == n {
                t_end
            } else {
                t_start + i as f64 * hs
            };
            if t_sub_end - self.t <= hs * 1e-9 && i < n {
                continue; // sub-step done before a pause
            }
            while !self.frozen {
                // An input switch inside this sub-step ends the stretch there.
                let switch = self.switch_at.filter(|&ts| ts < t_sub_end - hs * 1e-9);
                let dt = switch.unwrap_or(t_sub_end) - self.t;
                if dt <= hs * 1e-9 {
                    if let Some(ts) = switch {
                        self.t = ts;
                        self.switch_at = None;
                        self.paused = true;
                        self.at_switch = true;
                        return true;
                    }
                    break;
                }
                self.advance(dt);
                if self.paused {
                    return true;
                }
            }
            self.t = t_sub_end;
        }
        self.t = t_end;
        self.switch_at = None;
        false
    }

    /// Everything the plant reports at the current time (the State of docs/architecture.md
    /// section 2).
    pub fn output(&self) -> PlantOutput {
        let p = &self.cfg.params;
        let pose = self.pose_of(&self.y);
        let u_m = self.y[U_M];
        let (f_x, f_z) = dynamics::resultant_forces(p, pose.phi, u_m, self.u_f);
        let mut out = PlantOutput {
            t: self.t,
            mode: self.mode,
            pivot: self.pivot.foot,
            pose,
            u_m,
            u_m_cmd: self.u_c,
            u_f: self.u_f,
            f_x,
            f_z,
            start_f_x: self.start_forces.0,
            start_n_wall: self.start_forces.1,
            n_events: self.n_events as u32,
            events: self.events,
            ..PlantOutput::default()
        };
        match self.layout {
            Layout::Rest => {
                out.alpha = self.foot_point(self.pivot.foot, &pose).0;
                out.theta = self.pivot.rest_phi + self.foot.geom.gamma;
            }
            Layout::Pivot => {
                out.alpha = self.pivot.sign * self.y[0];
                out.alphad = self.pivot.sign * self.y[2];
                out.theta = self.y[1];
                out.thetad = self.y[3];
            }
            Layout::Wall => {
                out.beta = self.y[0];
                out.betad = self.y[2];
                out.theta = self.y[1];
                out.thetad = self.y[3];
            }
            Layout::Free => {}
        }
        match self.mode {
            PlantMode::L => out.n_ground = -f_z,
            PlantMode::ToL => out.n_ground = self.ground_reaction(&self.y),
            PlantMode::SS => out.n_wall = self.wall_reaction(&self.y),
            _ => {}
        }
        out
    }

    pub fn mode(&self) -> PlantMode {
        self.mode
    }
    /// True once a terminal mode was entered (Fault, SING, or a mode of `end_on`).
    pub fn finished(&self) -> bool {
        self.frozen
    }
    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn pose(&self) -> Pose {
        self.pose_of(&self.y)
    }
    pub fn config(&self) -> &PlantConfig {
        &self.cfg
    }
    /// Events located but not reported because a step had more than MAX_EVENTS_PER_STEP.
    pub fn dropped_events(&self) -> u64 {
        self.dropped_events
    }
    /// The penetration that ended the run in SING (a foot or the bumper found more than
    /// `contact::CONTACT_TOL` below the ground or beyond the wall), if that is how it ended.
    pub fn violation(&self) -> Option<Violation> {
        self.violation
    }

    // ------------------------------------------------------------------ flow

    fn motor_rate(&self, u_m: f64) -> f64 {
        self.cfg.motor.rate(self.u_c, u_m)
    }

    /// Right-hand side of the active mode.
    fn rhs(&self, y: &Y) -> Y {
        let mut dy = [0.0; 7];
        if self.frozen {
            return dy;
        }
        let u_m = y[U_M];
        dy[U_M] = self.motor_rate(u_m);
        match self.layout {
            Layout::Rest => {}
            Layout::Pivot => {
                let u_f = self.pivot.sign * self.u_f;
                let (add, tdd) = self.pivot_accel(y, u_f);
                dy[0] = y[2];
                dy[1] = y[3];
                dy[2] = add;
                dy[3] = tdd;
            }
            Layout::Free => {
                let a = dynamics::ff_accel(&self.cfg.params, y[2], u_m, self.u_f);
                dy[..3].copy_from_slice(&y[3..6]);
                dy[3..6].copy_from_slice(&a);
            }
            Layout::Wall => {
                let (bdd, tdd) = self.bumper.wall_accel(&wall_coords(y), u_m, self.u_f);
                dy[0] = y[2];
                dy[1] = y[3];
                dy[2] = bdd;
                dy[3] = tdd;
            }
        }
        dy
    }

    /// (α̈, θ̈) of the pivot in the pivot frame: (8) pinned, or (4) sliding.
    fn pivot_accel(&self, y: &Y, u_f: f64) -> (f64, f64) {
        let u_m = y[U_M];
        match self.cfg.ground {
            GroundModel::Pinned => (
                0.0,
                self.foot.pinned_phi_dd(self.foot.geom.phi(y[1]), u_m, u_f),
            ),
            GroundModel::Sliding => self.foot.ground_accel(&ground_coords(y), u_m, u_f),
        }
    }

    /// One classical RK4 step of length `dt` from `y0`.
    fn rk4(&self, y0: &Y, dt: f64) -> Y {
        let k1 = self.rhs(y0);
        let k2 = self.rhs(&axpy(y0, 0.5 * dt, &k1));
        let k3 = self.rhs(&axpy(y0, 0.5 * dt, &k2));
        let k4 = self.rhs(&axpy(y0, dt, &k3));
        let mut y = *y0;
        for i in 0..7 {
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        y
    }

    /// Integrates up to `dt`, stopping at the first event (which is then applied).
    fn advance(&mut self, dt: f64) {
        let y0 = self.y;
        let y1 = self.rk4(&y0, dt);
        if self.events_this_step >= MAX_EVENTS_INTERNAL {
            self.y = y1;
            self.t += dt;
            self.check_contacts();
            return;
        }
        let g0 = self.guards(&y0);
        let g1 = self.guards(&y1);
        if let Some(trig) = immediate_trigger(&g0, &g1) {
            self.fire(trig, y0);
            return;
        }
        let crossing = |i: usize| g0.val[i] > 0.0 && g1.val[i] <= 0.0;
        if !(0..g0.n).any(crossing) {
            self.y = y1;
            self.t += dt;
            self.check_contacts();
            return;
        }
        let (tau, y_ev) = self.locate(&y0, dt, |g: &Guards, i| crossing(i) && g.val[i] <= 0.0);
        let g = self.guards(&y_ev);
        let i = (0..g.n)
            .find(|&i| crossing(i) && g.val[i] <= 0.0)
            .unwrap_or_else(|| (0..g.n).find(|&i| crossing(i)).unwrap_or(0));
        self.t += tau;
        self.fire(g.trig[i], y_ev);
    }

    /// Bisection on the sub-step length: the shortest τ ∈ (0, dt] at which `fired` holds
    /// (to EVENT_TIME_TOL). Returns τ and the state there (on the fired side).
    fn locate<F: Fn(&Guards, usize) -> bool>(&self, y0: &Y, dt: f64, fired: F) -> (f64, Y) {
        let any_fired = |y: &Y| {
            let g = self.guards(y);
            (0..g.n).any(|i| fired(&g, i))
        };
        let (mut lo, mut hi) = (0.0, dt);
        let mut y_hi = self.rk4(y0, dt);
        while hi - lo > EVENT_TIME_TOL {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            let y_mid = self.rk4(y0, mid);
            if any_fired(&y_mid) {
                hi = mid;
                y_hi = y_mid;
            } else {
                lo = mid;
            }
        }
        (hi, y_hi)
    }

    // ------------------------------------------------------------------ guards

    fn guards(&self, y: &Y) -> Guards {
        let mut g = Guards::new();
        let p = &self.cfg.params;
        let u_m = y[U_M];
        match self.mode {
            PlantMode::L => {
                let phi = self.rest_pose.phi;
                let (_, f_z) = dynamics::resultant_forces(p, phi, u_m, self.u_f);
                // At rest N_g = −F_Z, so both guard choices coincide.
                g.push(Trigger::Liftoff, -f_z);
                let geom = &self.foot.geom;
                g.push(Trigger::Turn(Foot::P1), u_tn(p, geom, phi, self.u_f) - u_m);
                g.push(
                    Trigger::Turn(Foot::P2),
                    u_tn(p, geom, -phi, -self.u_f) - u_m,
                );
            }
            PlantMode::ToL => {
                let phi = self.foot.geom.phi(y[1]);
                g.push(Trigger::Overturn, self.foot.geom.limit_angle() - phi);
                g.push(Trigger::Liftoff, self.liftoff_guard(y));
                g.push(Trigger::Landed, phi - self.pivot.rest_phi);
            }
            PlantMode::FF => {
                let pose = free_pose(y);
                g.push(
                    Trigger::Touchdown(Foot::P1),
                    self.foot_point(Foot::P1, &pose).1,
                );
                g.push(
                    Trigger::Touchdown(Foot::P2),
                    self.foot_point(Foot::P2, &pose).1,
                );
                if let Some(wall_x) = self.cfg.wall_x {
                    g.push(Trigger::Impact, wall_x - self.bumper.contact_point(&pose).0);
                }
            }
            PlantMode::SS => {
                let phi = self.bumper.geom.phi(y[1]);
                g.push(Trigger::Singular, self.bumper.geom.gamma_F.abs() - phi);
                let sep = match self.cfg.guard {
                    Guard::Paper => dynamics::resultant_forces(p, phi, u_m, self.u_f).0,
                    Guard::Reaction => self.wall_reaction(y),
                };
                g.push(Trigger::Separation, sep);
            }
            PlantMode::Fault | PlantMode::SEP | PlantMode::SING => {}
        }
        g
    }

    /// ToL lift-off guard: −F_Z (paper: F_Z ≥ 0 lifts off) or N_g (reaction: N_g ≤ 0).
    fn liftoff_guard(&self, y: &Y) -> f64 {
        match self.cfg.guard {
            Guard::Paper => {
                let phi = self.foot.geom.phi(y[1]);
                let u_f = self.pivot.sign * self.u_f;
                -dynamics::resultant_forces(&self.cfg.params, phi, y[U_M], u_f).1
            }
            Guard::Reaction => self.ground_reaction(y),
        }
    }

    /// N_g of the pivot foot (ToL layout).
    fn ground_reaction(&self, y: &Y) -> f64 {
        let u_f = self.pivot.sign * self.u_f;
        let (_, tdd) = self.pivot_accel(y, u_f);
        self.foot.ground_reaction(y[1], y[3], tdd, y[U_M], u_f)
    }

    /// F_X of (1) and the wall's N (0 outside SS) now, with the inputs in force: taken right
    /// after a control instant's inputs took effect, before its entry checks.
    fn control_instant_forces(&self) -> (f64, f64) {
        let phi = self.pose_of(&self.y).phi;
        let (f_x, _) = dynamics::resultant_forces(&self.cfg.params, phi, self.y[U_M], self.u_f);
        let n = match self.mode {
            PlantMode::SS => self.wall_reaction(&self.y),
            _ => 0.0,
        };
        (f_x, n)
    }

    /// N of the wall (SS layout).
    fn wall_reaction(&self, y: &Y) -> f64 {
        self.bumper.wall_reaction(&wall_coords(y), y[U_M], self.u_f)
    }

    /// Fires the first entry guard that is already ≤ 0 (after a mode entry or an input jump).
    fn run_entry_checks(&mut self) {
        while !self.frozen && self.events_this_step < MAX_EVENTS_INTERNAL {
            let g = self.guards(&self.y);
            let hit = (0..g.n).find(|&i| g.trig[i].checked_on_entry() && g.val[i] <= 0.0);
            match hit {
                Some(i) => self.fire_now(g.trig[i], self.y),
                None => break,
            }
        }
    }

    // ------------------------------------------------------------------ geometry helpers

    /// Rest angle (pivot frame) for `foot` at x = `alpha`: the initial φ if the run started in
    /// L and the foot is within REST_SPOT_RADIUS of where it stood, else 0 (flat ground).
    fn rest_angle(&self, foot: Foot, alpha: f64) -> f64 {
        match self.spot {
            Some(s) if (alpha - s.alpha[foot as usize]).abs() < REST_SPOT_RADIUS => {
                foot_sign(foot) * s.phi
            }
            _ => 0.0,
        }
    }

    /// (x, z) of foot P1 or P2 for a free-flight pose.
    fn foot_point(&self, foot: Foot, pose: &Pose) -> (f64, f64) {
        let sign = foot_sign(foot);
        let (x, z) = self.foot.contact_point(&self.unmirror(sign, *pose));
        (sign * x, z)
    }

    /// Mirror image for sign = −1 (the map is its own inverse).
    fn unmirror(&self, sign: f64, pose: Pose) -> Pose {
        if sign < 0.0 {
            dynamics::mirror(&pose)
        } else {
            pose
        }
    }

    fn pose_of(&self, y: &Y) -> Pose {
        match self.layout {
            Layout::Rest => self.rest_pose,
            Layout::Pivot => {
                let pose_m = self.foot.ground_pose(&ground_coords(y), self.pivot.height);
                self.unmirror(self.pivot.sign, pose_m)
            }
            Layout::Free => free_pose(y),
            Layout::Wall => self
                .bumper
                .wall_pose(&wall_coords(y), self.cfg.wall_x.unwrap_or(0.0)),
        }
    }
}

/// The first guard that fires at the sub-step start: an entry guard already ≤ 0, or a contact
/// guard already ≤ 0 and getting deeper.
fn immediate_trigger(g0: &Guards, g1: &Guards) -> Option<Trigger> {
    (0..g0.n)
        .find(|&i| {
            let t = g0.trig[i];
            g0.val[i] <= 0.0
                && (t.checked_on_entry() || (t.fires_when_deeper() && g1.val[i] < g0.val[i]))
        })
        .map(|i| g0.trig[i])
}

fn axpy(y: &Y, a: f64, k: &Y) -> Y {
    let mut r = *y;
    for i in 0..7 {
        r[i] += a * k[i];
    }
    r
}

fn free_state(p: &Pose, u_m: f64) -> Y {
    [p.x, p.z, p.phi, p.xd, p.zd, p.phid, u_m]
}

fn free_pose(y: &Y) -> Pose {
    Pose {
        x: y[0],
        z: y[1],
        phi: y[2],
        xd: y[3],
        zd: y[4],
        phid: y[5],
    }
}

fn ground_coords(y: &Y) -> GroundCoords {
    GroundCoords {
        alpha: y[0],
        theta: y[1],
        alphad: y[2],
        thetad: y[3],
    }
}

fn wall_coords(y: &Y) -> WallCoords {
    WallCoords {
        beta: y[0],
        theta: y[1],
        betad: y[2],
        thetad: y[3],
    }
}
