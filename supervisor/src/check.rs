//! Pre-run design checks of a scenario (what a launcher prints and enforces): take-off thresholds
//! (9), (10) at φ*, φ^L and φ̇^L(φ*), Property 1, the wall equilibrium (12), (13) at the wall
//! reference φ^r, the signs of ā₁, ā₂ of (16), the nominal virtual inputs F₁^r < 0, F₂^r > 0 and
//! Proposition 2's (18)-(20) (corrected reading, docs/model.md section 2).

use model::dynamics::ContactModel;
use model::equilibria::wall_equilibrium;
use model::params::{prop1_margin, Params};
use model::thresholds::{limit_angle, limit_angular_velocity, optimal_takeoff_flap, u_tn, u_to};
use model::wall_control::{WallGains, WallModel, WallRef};
use scenario::{LawCfg, Scenario};
use serde::Serialize;
use std::fmt;

/// Everything `check` derives, and the violations found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckReport {
    pub scenario: String,
    /// Variant of the model the controller inverts ("P" or "C"), which fixes J_c below.
    pub controller_variant: String,
    pub takeoff: TakeoffCheck,
    pub property1: Property1Check,
    /// The first wall or adaptive phase, if any.
    pub wall: Option<WallCheck>,
    /// The guards' filter on a measured pose (`[guards]`, sized from `[sensors]`), with the
    /// flap release's lead on the command link's delay; None with exact sensors and no link.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imperfect_loop: Option<ImperfectCheck>,
    pub violations: Vec<Violation>,
    /// Parameter warnings of `Params::validate`.
    pub warnings: Vec<String>,
}

impl CheckReport {
    /// No violation.
    pub fn ok(&self) -> bool {
        self.violations.is_empty()
    }
}

/// What the stock seats make of `[link]` and `[sensors]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImperfectCheck {
    /// Contact hysteresis (m) and confirmation (steps) of the supervisor's guards.
    pub contact_in_m: f64,
    pub contact_out_m: f64,
    pub confirm_steps: u32,
    /// How far ahead (s) the take-off's flap release looks.
    pub release_lead_s: f64,
}

/// Take-off quantities at φ* = initial φ (foot P1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TakeoffCheck {
    pub phi_star: f64,
    /// (9) and (10) with u_F = 0.
    pub u_tn: f64,
    pub u_to: f64,
    /// (9) and (10) with u_F* = −ū_F.
    pub u_tn_opt: f64,
    pub u_to_opt: f64,
    /// φ^L = π/2 − γ.
    pub phi_limit: f64,
    /// φ̇^L(φ*) (closed form, controller J_c).
    pub phid_limit: f64,
    /// u_M* = min(ū_M, κ u_to(φ*, −ū_F)) of the first hybrid or step phase.
    pub u_m_star: Option<f64>,
    /// ε_φ of the first hybrid phase, and φ̇^L(φ*) − ε_φ (the D_us threshold at rest).
    pub eps_phi: Option<f64>,
    pub abort_threshold: Option<f64>,
}

/// Property 1 (small body forces) and the binding Prop. 1 inequality.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Property1Check {
    /// k_F ū_F (≪ 1).
    pub k_f_u_f: f64,
    /// l cos γ − k_F d_l |sin γ_F| ū_F for the foot and the bumper (> 0).
    pub foot_margin: f64,
    pub bumper_margin: f64,
}

/// Wall quantities at the reference of the first wall phase.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WallCheck {
    pub phase: usize,
    pub phi_r: f64,
    pub theta_r: f64,
    pub speed: f64,
    /// (12), (13) at φ^r.
    pub u_m_hat: f64,
    pub u_f_hat: f64,
    pub f_x_hat: f64,
    /// ā₁ (> 0 wanted), ā₂ (≤ 0 wanted) of (16) at φ^r.
    pub a1: f64,
    pub a2: f64,
    /// Nominal virtual inputs along the reference (F₁^r < 0, F₂^r > 0 wanted).
    pub f1_r: f64,
    pub f2_r: f64,
    pub prop2: Prop2Check,
}

/// Proposition 2's (18)-(20).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Prop2Check {
    /// Level-set radii M, N and where they come from: "initial state" (a run that starts in SS)
    /// or "nominal" (M = N = 0: the contact state is only known after the impact).
    pub m: f64,
    pub n: f64,
    pub radii_from: String,
    /// Gains used: the wall law's, or k_p = k² + k + 1, k_d = k + 1 for the adaptive law.
    pub gains: [f64; 4],
    pub margin_18: f64,
    pub lhs_19: f64,
    pub lhs_20: f64,
    pub friction_bound_valid: bool,
    /// Prop. 2 is stated for the tracking law (17). For the adaptive law (22)-(23) it is reported
    /// for information only (with the equivalent gains and the true λ_V) and not enforced.
    pub enforced: bool,
}

/// One failed check: what, the value, what it must satisfy, and by how much it misses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    pub check: String,
    pub value: f64,
    pub required: String,
    pub by: f64,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {:.6} violates {} (by {:.6})",
            self.check, self.value, self.required, self.by
        )
    }
}

/// Collects violations of simple sign conditions.
#[derive(Default)]
struct Violations(Vec<Violation>);

impl Violations {
    fn need_positive(&mut self, check: &str, value: f64) {
        if value <= 0.0 || value.is_nan() {
            self.0.push(Violation {
                check: check.into(),
                value,
                required: "> 0".into(),
                by: -value,
            });
        }
    }
    fn need_negative(&mut self, check: &str, value: f64) {
        if value >= 0.0 || value.is_nan() {
            self.0.push(Violation {
                check: check.into(),
                value,
                required: "< 0".into(),
                by: value,
            });
        }
    }
    fn need_at_most(&mut self, check: &str, value: f64, limit: f64) {
        if value > limit || value.is_nan() {
            self.0.push(Violation {
                check: check.into(),
                value,
                required: format!("<= {limit}"),
                by: value - limit,
            });
        }
    }
}

/// Derives the design quantities of `s` and lists what violates the model's conditions.
pub fn check(s: &Scenario) -> CheckReport {
    let p = s.params();
    let warnings = match p.validate() {
        Ok(w) => w.iter().map(|w| w.to_string()).collect(),
        Err(e) => vec![format!("error: {e}")],
    };
    let variant = s.model.controller.variant();
    let mut v = Violations::default();
    let takeoff = takeoff_check(s, &p, &mut v);
    let property1 = property1_check(&p, &mut v);
    let wall = wall_check(s, &p, variant.j_c(&p), &mut v);
    let imperfect_loop = (s.link.is_on() || s.sensors.is_on()).then(|| {
        let f = s.guard_filter();
        ImperfectCheck {
            contact_in_m: f.contact_in,
            contact_out_m: f.contact_out,
            confirm_steps: f.confirm_steps,
            release_lead_s: s.link.actuation_lead(),
        }
    });
    CheckReport {
        scenario: s.name.clone(),
        controller_variant: format!("{:?}", variant),
        takeoff,
        property1,
        wall,
        imperfect_loop,
        violations: v.0,
        warnings,
    }
}

fn takeoff_check(s: &Scenario, p: &Params, v: &mut Violations) -> TakeoffCheck {
    let foot = ContactModel::foot(p, s.model.controller.variant());
    let phi = s.initial.phi;
    let flap = optimal_takeoff_flap(p);
    let mut out = TakeoffCheck {
        phi_star: phi,
        u_tn: u_tn(p, &foot.geom, phi, 0.0),
        u_to: u_to(p, phi, 0.0),
        u_tn_opt: u_tn(p, &foot.geom, phi, flap),
        u_to_opt: u_to(p, phi, flap),
        phi_limit: limit_angle(&foot.geom),
        phid_limit: limit_angular_velocity(&foot, phi),
        u_m_star: None,
        eps_phi: None,
        abort_threshold: None,
    };
    for phase in &s.phases {
        match phase.law {
            LawCfg::HybridTakeoff { kappa, eps_phi, .. } if out.u_m_star.is_none() => {
                let u_star = (kappa * out.u_to_opt).min(p.u_M_max);
                out.u_m_star = Some(u_star);
                out.eps_phi = Some(eps_phi);
                out.abort_threshold = Some(out.phid_limit - eps_phi);
                v.need_positive(
                    "hybrid take-off: u_M* − u_to(φ*, −ū_F)",
                    u_star - out.u_to_opt,
                );
                v.need_positive("hybrid take-off: ε_φ", eps_phi);
            }
            LawCfg::ThrustStep { u_c, kappa, .. } if out.u_m_star.is_none() => {
                out.u_m_star = Some(u_c.unwrap_or((kappa * out.u_to_opt).min(p.u_M_max)));
            }
            _ => {}
        }
    }
    out
}

fn property1_check(p: &Params, v: &mut Violations) -> Property1Check {
    let out = Property1Check {
        k_f_u_f: p.k_F * p.u_F_max,
        foot_margin: prop1_margin(p, &p.foot_geom()),
        bumper_margin: prop1_margin(p, &p.bumper_geom()),
    };
    v.need_positive("Property 1: 1 − k_F ū_F", 1.0 - out.k_f_u_f);
    v.need_positive(
        "Prop. 1: l cos γ − k_F d_l |sin γ_F| ū_F (foot)",
        out.foot_margin,
    );
    out
}

/// The first wall-type phase.
struct WallPhase {
    index: usize,
    phi_r: f64,
    speed: f64,
    beta0: Option<f64>,
    gains: WallGains,
    tracking_law: bool,
}

fn first_wall_phase(s: &Scenario) -> Option<WallPhase> {
    s.phases
        .iter()
        .enumerate()
        .find_map(|(index, ph)| match ph.law {
            LawCfg::Wall {
                kp_theta,
                kd_theta,
                kp_beta,
                kd_beta,
                phi_r,
                speed,
                beta0,
            } => Some(WallPhase {
                index,
                phi_r,
                speed,
                beta0,
                gains: WallGains {
                    kp_theta,
                    kd_theta,
                    kp_beta,
                    kd_beta,
                },
                tracking_law: true,
            }),
            LawCfg::Adaptive {
                k1,
                k2,
                phi_r,
                speed,
                beta0,
                ..
            } => Some(WallPhase {
                index,
                phi_r,
                speed,
                beta0,
                gains: WallGains::adaptive(k1, k2),
                tracking_law: false,
            }),
            _ => None,
        })
}

fn wall_check(s: &Scenario, p: &Params, j_c: f64, v: &mut Violations) -> Option<WallCheck> {
    let WallPhase {
        index: phase,
        phi_r,
        speed,
        beta0,
        gains,
        tracking_law,
    } = first_wall_phase(s)?;
    let w = WallModel::new(p, j_c);
    let eq = wall_equilibrium(p, &w.geom, phi_r);
    let theta_r = w.geom.gamma + phi_r;
    let starts_in_ss = phase == 0 && s.initial.mode.eq_ignore_ascii_case("SS");
    let beta_r0 = beta0.unwrap_or(if starts_in_ss { s.initial.beta } else { 0.0 });
    let r = WallRef {
        theta: [theta_r, 0.0, 0.0],
        beta: [beta_r0, speed, 0.0],
    };
    let nominal = w.nominal(&r, p.lambda_V);
    let (m, n, radii_from) = if starts_in_ss {
        let i = &s.initial;
        let m = WallModel::level_radius(gains.kp_theta, i.theta - theta_r, i.thetad);
        let n = WallModel::level_radius(gains.kp_beta, i.beta - beta_r0, i.betad - speed);
        (m, n, "initial state")
    } else {
        (0.0, 0.0, "nominal")
    };
    let c = w.prop2(&r, &gains, p.lambda_V, m, n);
    let out = WallCheck {
        phase,
        phi_r,
        theta_r,
        speed,
        u_m_hat: eq.u_m,
        u_f_hat: eq.u_f,
        f_x_hat: eq.f_x,
        a1: w.a1(phi_r),
        a2: w.a2(phi_r),
        f1_r: nominal.f1,
        f2_r: nominal.f2,
        prop2: Prop2Check {
            m,
            n,
            radii_from: radii_from.into(),
            gains: [gains.kp_theta, gains.kd_theta, gains.kp_beta, gains.kd_beta],
            margin_18: c.margin_18,
            lhs_19: c.lhs_19,
            lhs_20: c.lhs_20,
            friction_bound_valid: c.friction_bound_valid,
            enforced: tracking_law,
        },
    };
    wall_violations(&out, p, v);
    Some(out)
}

fn wall_violations(w: &WallCheck, p: &Params, v: &mut Violations) {
    v.need_positive("wall equilibrium F̂_X (13)", w.f_x_hat);
    v.need_at_most("wall equilibrium |û_F| (12)", w.u_f_hat.abs(), p.u_F_max);
    v.need_at_most("wall equilibrium û_M (12)", w.u_m_hat, p.u_M_max);
    v.need_positive("ā₁ (16)", w.a1);
    v.need_at_most("ā₂ (16)", w.a2, 0.0);
    v.need_negative("F₁^r", w.f1_r);
    v.need_positive("F₂^r", w.f2_r);
    let c = &w.prop2;
    if !c.enforced {
        return;
    }
    v.need_positive("Prop. 2 (18) margin", c.margin_18);
    v.need_negative("Prop. 2 (19) lhs", c.lhs_19);
    v.need_positive("Prop. 2 (20) lhs", c.lhs_20);
    if !c.friction_bound_valid {
        v.need_positive(
            "Prop. 2: β̇^r − N (friction bounds need β̇^r ≥ N)",
            w.speed - c.n,
        );
    }
}
