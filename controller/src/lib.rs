//! The continuous control laws of docs/model.md section 5 (the controller's part of the loop:
//! docs/architecture.md section 1).
//!
//! [`Controller::compute`] evaluates the law the supervisor selected at the start of a step; the
//! plant holds the result (zero-order hold) for the step h. Laws:
//! - `off`: u_c = 0, u_F = 0;
//! - take-off ([`takeoff`]): naive ramp, thrust step, hybrid take-off of III-A;
//! - free-flight tracking ([`free_flight`]): flatness feed-forward (II-C) plus feedback (W3);
//! - wall tracking (17) and adaptive (22)-(23) ([`wall`]), with the controller variant's J_c;
//! - landing descent ([`land`]) and the failsafe ([`failsafe::failsafe`]), which the plant can
//!   call without this process.
//!
//! Actual inputs are saturated to [0, ū_M] × [−ū_F, ū_F]; saturation and an allocation
//! singularity are flagged in [`Actuation::sat`].

pub mod error;
/// The failsafe law lives in `model` (the plant runs it without the controller).
pub use model::failsafe;
pub mod free_flight;
pub mod land;
pub mod step;
pub mod takeoff;
pub mod wall;

pub use error::ControllerError;
use model::params::{MotorModel, Params};
use model::signals::{sat, Actuation, Decision, Law, PlantMode, PlantOutput};
use model::wall_control::WallModel;
use scenario::{LawCfg, Scenario};

/// What a law asks for before saturation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RawCommand {
    pub u_m: f64,
    pub u_f: f64,
    pub f1: f64,
    pub f2: f64,
    pub err: [f64; 4],
    /// Flags the law itself raises (allocation singularity).
    pub sat: u32,
}

impl RawCommand {
    pub fn inputs(u_m: f64, u_f: f64) -> RawCommand {
        RawCommand {
            u_m,
            u_f,
            ..RawCommand::default()
        }
    }
}

/// The time each law evaluation integrates over (λ̂ of (23)): the period h, except around a
/// resample at a wall contact inside a step (t_k → t_e → t_{k+1}), where it is the part of the
/// period each evaluation covers. The controller process and the in-process chain both feed it
/// every State they compute on, in order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawClock {
    h: f64,
    /// t of the State the laws last ran on, and whether that was a resample.
    last_t: Option<f64>,
    last_was_resample: bool,
}

impl LawClock {
    /// A clock for control period `h`, before any evaluation.
    pub fn new(h: f64) -> LawClock {
        LawClock {
            h,
            last_t: None,
            last_was_resample: false,
        }
    }

    /// The dt for an evaluation on a State at time `t`; `resample`: that State is a contact
    /// inside a step (a resample) rather than a step's start. Always within [0, h].
    pub fn dt(&mut self, t: f64, resample: bool) -> f64 {
        let dt = match self.last_t {
            Some(t0) if resample || self.last_was_resample => (t - t0).clamp(0.0, self.h),
            _ => self.h,
        };
        self.last_t = Some(t);
        self.last_was_resample = resample;
        dt
    }
}

/// Values captured when a phase starts (the laws are phase-relative).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PhaseStart {
    index: u32,
    /// φ at the phase start: φ* of the take-off laws.
    phi: f64,
}

/// The controller of one run: parameters, the wall model it inverts, and the phase laws.
#[derive(Clone, Debug)]
pub struct Controller {
    params: Params,
    motor: MotorModel,
    wall: WallModel,
    /// The law of each phase (shared, so a step borrows its law without cloning it: the hot
    /// path does not allocate).
    phases: std::sync::Arc<[LawCfg]>,
    phase: Option<PhaseStart>,
    lambda_hat: f64,
    landing: land::LandState,
    /// Stage of a fall-back take-off (reset at every phase start).
    fall_back: takeoff::FallBackStage,
    failsafe_t0: Option<f64>,
    /// The actuation delay the take-off's flap release leads by (`[link]`, 0 without it).
    lead_s: f64,
}

impl Controller {
    /// A controller for `scenario` (its `[vehicle]`, `[motor]`, `model.controller` variant and phases).
    pub fn new(scenario: &Scenario) -> Result<Self, ControllerError> {
        let params = scenario.params();
        params.validate()?;
        let variant = scenario.model.controller.variant();
        Ok(Controller {
            params,
            motor: scenario.motor.model(),
            wall: WallModel::new(&params, variant.j_c(&params)),
            phases: scenario
                .phases
                .iter()
                .map(|p| p.law.clone())
                .collect::<Vec<_>>()
                .into(),
            phase: None,
            lambda_hat: 0.0,
            landing: land::LandState::default(),
            fall_back: takeoff::FallBackStage::default(),
            failsafe_t0: None,
            lead_s: scenario.link.actuation_lead(),
        })
    }

    /// The thrust `lead_s` from now while the motor rises towards `u_c` (its rate now, held):
    /// `u_m` itself without a link.
    fn thrust_ahead(&self, u_m: f64, u_c: f64) -> f64 {
        if self.lead_s == 0.0 {
            return u_m;
        }
        u_m + self.lead_s * self.motor.rate(u_c, u_m).max(0.0)
    }

    /// The current adaptive estimate λ̂ (0 before any adaptive phase ran).
    pub fn lambda_hat(&self) -> f64 {
        self.lambda_hat
    }

    /// Command for step k: the law of `decision` evaluated at `state` (the step start); `h` is
    /// the step over which the plant holds it (used to integrate λ̂ of (23)).
    pub fn compute(&mut self, state: &PlantOutput, decision: &Decision, h: f64) -> Actuation {
        self.enter_phase(state, decision);
        let phases = std::sync::Arc::clone(&self.phases);
        let fallback;
        let cfg = match phases.get(decision.phase as usize) {
            Some(cfg) if cfg.law() == decision.law => Some(cfg),
            _ => {
                fallback = LawCfg::default_for(decision.law);
                fallback.as_ref()
            }
        };
        let raw = self.evaluate(state, decision, cfg, h);
        let adaptive = decision.law == Law::Adaptive;
        self.saturate(
            raw,
            decision.law,
            if adaptive { self.lambda_hat } else { 0.0 },
        )
    }

    /// Re-initialises the phase-relative state (φ*, λ̂(0), landing latch) at a phase change.
    fn enter_phase(&mut self, state: &PlantOutput, decision: &Decision) {
        if self.phase.map(|p| p.index) == Some(decision.phase) {
            return;
        }
        self.phase = Some(PhaseStart {
            index: decision.phase,
            phi: state.pose.phi,
        });
        self.landing = land::LandState::default();
        self.fall_back = takeoff::FallBackStage::default();
        if let Some(LawCfg::Adaptive { lambda_hat0, .. }) = self.phases.get(decision.phase as usize)
        {
            self.lambda_hat = *lambda_hat0;
        }
    }

    /// The phase's configuration if it runs the selected law, else that law's defaults.
    fn evaluate(
        &mut self,
        state: &PlantOutput,
        decision: &Decision,
        cfg: Option<&LawCfg>,
        h: f64,
    ) -> RawCommand {
        let phi_star = self.phase.map(|s| s.phi).unwrap_or(state.pose.phi);
        if let (
            Law::HybridTakeoff,
            Some(LawCfg::HybridTakeoff {
                fall_back: Some(fb),
                ..
            }),
        ) = (decision.law, cfg)
        {
            if decision.est_mode != PlantMode::FF {
                self.fall_back = takeoff::fall_back_stage(
                    self.fall_back,
                    fb,
                    phi_star,
                    state.pose.phi,
                    state.pose.phid,
                );
            }
        }
        let p = &self.params;
        let t_phase = state.t - decision.phase_t0;
        let flap_thrust = self.flap_thrust(state);
        if decision.law != Law::Failsafe {
            self.failsafe_t0 = None;
        }
        match (decision.law, cfg) {
            (Law::NaiveRamp, Some(LawCfg::NaiveRamp { rate, max, u_f })) => {
                takeoff::naive_ramp(*rate, *max, *u_f, t_phase)
            }
            (Law::ThrustStep, Some(LawCfg::ThrustStep { u_c, kappa, u_f })) => {
                takeoff::thrust_step(
                    u_c.unwrap_or_else(|| takeoff::u_m_star(p, *kappa, phi_star)),
                    *u_f,
                )
            }
            (
                Law::HybridTakeoff,
                Some(LawCfg::HybridTakeoff {
                    kappa,
                    release_flap,
                    fall_back,
                    ..
                }),
            ) => match (decision.est_mode, fall_back) {
                // The flap is released on the thrust the motor will have when the release
                // arrives (`lead_s` after now; the thrust itself without a link).
                (PlantMode::FF, _) => {
                    takeoff::climb_out(p, *kappa, phi_star, &state.pose, flap_thrust)
                }
                (_, Some(fb)) => takeoff::fall_back(
                    p,
                    *kappa,
                    fb,
                    self.fall_back,
                    phi_star,
                    state.pose.phi,
                    self.thrust_ahead(state.u_m, takeoff::u_m_star(p, *kappa, phi_star)),
                ),
                _ if *release_flap => takeoff::hybrid_releasing(
                    p,
                    *kappa,
                    phi_star,
                    state.pose.phi,
                    self.thrust_ahead(state.u_m, takeoff::u_m_star(p, *kappa, phi_star)),
                ),
                _ => takeoff::hybrid(p, *kappa, phi_star),
            },
            (
                Law::FreeFlight,
                Some(LawCfg::FreeFlight {
                    kp,
                    kd,
                    k_phi,
                    k_phid,
                    ..
                }),
            ) => {
                let gains = free_flight::FfGains {
                    kp: *kp,
                    kd: *kd,
                    k_phi: *k_phi,
                    k_phid: *k_phid,
                };
                free_flight::track(p, &state.pose, &decision.reference, &gains, flap_thrust)
            }
            (Law::Wall, Some(cfg @ LawCfg::Wall { .. })) => wall::tracking(
                &self.wall,
                p,
                state,
                &decision.reference,
                &wall::gains(cfg),
                flap_thrust,
            ),
            (Law::Adaptive, Some(LawCfg::Adaptive { k1, k2, gamma, .. })) => {
                let a = wall::AdaptiveCfg {
                    k1: *k1,
                    k2: *k2,
                    gamma: *gamma,
                };
                let (raw, rate) = wall::adaptive(
                    &self.wall,
                    state,
                    &decision.reference,
                    &a,
                    self.lambda_hat,
                    flap_thrust,
                );
                self.lambda_hat += h * rate; // (23), explicit Euler over the held step
                raw
            }
            (
                Law::Land,
                Some(LawCfg::Land {
                    descent_speed,
                    phi_land,
                }),
            ) => {
                let cfg = land::LandCfg {
                    descent_speed: *descent_speed,
                    phi_land: *phi_land,
                    ..land::LandCfg::default()
                };
                land::land(p, state, decision, &cfg, &mut self.landing, flap_thrust)
            }
            (Law::Failsafe, _) => {
                let t0 = *self.failsafe_t0.get_or_insert(state.t);
                let (u_m, u_f) = failsafe::failsafe(p, &state.pose, state.t - t0);
                RawCommand::inputs(u_m, u_f)
            }
            _ => RawCommand::default(), // Off (and any law without a configuration)
        }
    }

    /// Thrust that the flap force scales with in the free-flight laws: the command itself for an
    /// instantaneous motor, the actual u_M for a first-order motor (None: use the command).
    fn flap_thrust(&self, state: &PlantOutput) -> Option<f64> {
        match self.motor {
            MotorModel::Instant => None,
            MotorModel::FirstOrder { .. } => {
                (state.u_m > 0.1 * self.params.weight()).then_some(state.u_m)
            }
        }
    }

    /// Saturates to [0, ū_M] × [−ū_F, ū_F] and flags what was clipped.
    fn saturate(&self, raw: RawCommand, law: Law, lambda_hat: f64) -> Actuation {
        let p = &self.params;
        let mut flags = raw.sat;
        let u_m = if raw.u_m.is_finite() { raw.u_m } else { 0.0 };
        let u_f = if raw.u_f.is_finite() { raw.u_f } else { 0.0 };
        if u_m < 0.0 {
            flags |= sat::U_M_LOW;
        }
        if u_m > p.u_M_max {
            flags |= sat::U_M_HIGH;
        }
        if u_f.abs() > p.u_F_max {
            flags |= sat::U_F;
        }
        Actuation {
            u_m_cmd: p.clamp_thrust(u_m),
            u_f: p.clamp_flap(u_f),
            law,
            f1: raw.f1,
            f2: raw.f2,
            lambda_hat,
            err: raw.err,
            sat: flags,
        }
    }
}
