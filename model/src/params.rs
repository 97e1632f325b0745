//! Vehicle parameters (docs/model.md section 4), contact geometry (section 1) and validation.
//!
//! Geometry conventions (docs/model.md section 1): body coordinates are (lateral along e, axial along b).
//! A contact point sits at (+lateral, −below), the flap-force point P_F at (0, −d).

use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;
use std::fmt;

/// Position of a contact point in body coordinates: `lateral` along e (towards +x at phi = 0),
/// `below` the CoM along -b. Both in metres, positive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPoint {
    pub lateral: f64,
    pub below: f64,
}

/// Physical parameters of the DFAV, SI units. Defaults are docs/model.md section 4. A scenario
/// file's `[vehicle]` table is this struct: every field optional, its default here.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(non_snake_case)]
pub struct Params {
    pub m: f64,
    pub J: f64,
    pub g: f64,
    /// Flap-force point below the CoM.
    pub d: f64,
    pub k_F: f64,
    pub u_F_max: f64,
    pub u_M_max: f64,
    /// Landing-gear foot P1 (ground contact); P2 is its mirror image.
    pub foot: ContactPoint,
    /// Bumper P1' (wall contact).
    pub bumper: ContactPoint,
    /// Viscous friction of the bumper sliding on the wall, N s/m.
    pub lambda_V: f64,
    /// Viscous friction of a sliding foot on the ground, N s/m (only for the sliding model (4)).
    pub lambda_H: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            m: 0.80,
            J: 6.0e-3,
            g: 9.81,
            d: 0.10,
            k_F: 0.35,
            u_F_max: 0.35,
            u_M_max: 13.0,
            foot: ContactPoint {
                lateral: 0.14,
                below: 0.16,
            },
            bumper: ContactPoint {
                lateral: 0.155,
                below: 0.03,
            },
            lambda_V: 1.5,
            lambda_H: 20.0,
        }
    }
}

/// Model variant: P = paper (J_c = 0 in the constrained models), C = corrected (J_c = J).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Variant {
    P,
    #[default]
    C,
}

impl Variant {
    /// The inertia kept in the constrained (contact) models.
    pub fn j_c(self, p: &Params) -> f64 {
        match self {
            Variant::P => 0.0,
            Variant::C => p.J,
        }
    }
}

/// Which quantity the contact guards use: the paper's static resultants (F_X, F_Z) or the true
/// contact reactions (N, N_g).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Guard {
    #[default]
    Paper,
    Reaction,
}

/// First-order motor of docs/model.md section 4, or an instantaneous input (wall scenarios).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotorModel {
    Instant,
    FirstOrder {
        tau_up: f64,
        slew_up: f64,
        tau_down: f64,
    },
}

impl MotorModel {
    /// docs/model.md section 4, nominal motor: tau_up = 0.06 s, slew 80 N/s, tau_down = 0.06 s.
    pub const NOMINAL: MotorModel = MotorModel::FirstOrder {
        tau_up: 0.06,
        slew_up: 80.0,
        tau_down: 0.06,
    };
    /// docs/model.md section 4, slow motor: tau_up = 0.30 s, slew 8 N/s, tau_down = 0.06 s.
    pub const SLOW: MotorModel = MotorModel::FirstOrder {
        tau_up: 0.30,
        slew_up: 8.0,
        tau_down: 0.06,
    };

    /// Thrust rate du_M/dt for command `u_c` and actual thrust `u_m` (docs/model.md section 4):
    /// min((u_c − u_M)/τ_up, slew_up) if u_c ≥ u_M, else (u_c − u_M)/τ_down.
    /// `Instant` has no dynamics (returns 0; the caller sets u_M = u_c).
    pub fn rate(&self, u_c: f64, u_m: f64) -> f64 {
        match *self {
            MotorModel::Instant => 0.0,
            MotorModel::FirstOrder {
                tau_up,
                slew_up,
                tau_down,
            } => {
                if u_c >= u_m {
                    ((u_c - u_m) / tau_up).min(slew_up)
                } else {
                    (u_c - u_m) / tau_down
                }
            }
        }
    }

    /// Checks the time constants and the slew limit.
    pub fn validate(&self) -> Result<(), ParamError> {
        if let MotorModel::FirstOrder {
            tau_up,
            slew_up,
            tau_down,
        } = *self
        {
            positive("motor.tau_up", tau_up)?;
            positive("motor.slew_up", slew_up)?;
            positive("motor.tau_down", tau_down)?;
        }
        Ok(())
    }
}

/// Derived polar geometry of one contact point (docs/model.md section 1).
///
/// `l`, `gamma`: CoM → contact point, γ below the lateral axis. `d_l`, `gamma_F`: contact point →
/// flap point P_F, with d_l cos γ_F = l cos γ and d_l sin γ_F = l sin γ − d (P_F on the symmetry
/// axis, d below the CoM; the paper never writes these down).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct ContactGeom {
    pub l: f64,
    pub gamma: f64,
    pub d_l: f64,
    pub gamma_F: f64,
}

impl ContactGeom {
    /// Geometry of `point` for a flap-force point `d` below the CoM.
    #[allow(non_snake_case)]
    pub fn new(point: ContactPoint, d: f64) -> Self {
        let l = point.lateral.hypot(point.below);
        let gamma = point.below.atan2(point.lateral);
        let axial_to_flap = point.below - d; // d_l sin γ_F = l sin γ − d
        let d_l = point.lateral.hypot(axial_to_flap); // d_l cos γ_F = l cos γ
        let gamma_F = axial_to_flap.atan2(point.lateral);
        ContactGeom {
            l,
            gamma,
            d_l,
            gamma_F,
        }
    }

    /// Limit (overturn) angle φ^L = π/2 − γ: the CoM passes over the contact point (θ = π/2).
    pub fn limit_angle(&self) -> f64 {
        FRAC_PI_2 - self.gamma
    }

    /// θ = φ + γ, the inertial angle of CoM → contact point below the horizontal.
    pub fn theta(&self, phi: f64) -> f64 {
        phi + self.gamma
    }

    /// φ = θ − γ.
    pub fn phi(&self, theta: f64) -> f64 {
        theta - self.gamma
    }

    /// d̂_l = d_l / l, used in (12), (13).
    pub fn d_l_hat(&self) -> f64 {
        self.d_l / self.l
    }

    /// ā₁ of (16): cos γ_F − cos γ cos(φ+γ_F) cos θ.
    pub fn a1(&self, phi: f64) -> f64 {
        self.gamma_F.cos() - self.gamma.cos() * (phi + self.gamma_F).cos() * self.theta(phi).cos()
    }

    /// Minimum of ā₁ over the open interval ]0, |γ_F|[, sampled on `n` interior points:
    /// returns (φ at the minimum, min ā₁).
    pub fn min_a1(&self, n: usize) -> (f64, f64) {
        let hi = self.gamma_F.abs();
        let n = n.max(1);
        let mut best = (f64::NAN, f64::INFINITY);
        for i in 1..=n {
            let phi = hi * i as f64 / (n + 1) as f64;
            let v = self.a1(phi);
            if v < best.1 {
                best = (phi, v);
            }
        }
        best
    }
}

impl Params {
    /// Geometry of the landing-gear foot P1 (ground contact).
    pub fn foot_geom(&self) -> ContactGeom {
        ContactGeom::new(self.foot, self.d)
    }

    /// Geometry of the bumper P1' (wall contact).
    pub fn bumper_geom(&self) -> ContactGeom {
        ContactGeom::new(self.bumper, self.d)
    }

    /// k_τ = d k_F, the flap torque coefficient of (1).
    pub fn k_tau(&self) -> f64 {
        self.d * self.k_F
    }

    /// Weight m g.
    pub fn weight(&self) -> f64 {
        self.m * self.g
    }

    /// Saturates a thrust command to [0, ū_M].
    pub fn clamp_thrust(&self, u_m: f64) -> f64 {
        u_m.clamp(0.0, self.u_M_max)
    }

    /// Saturates a flap command to [−ū_F, ū_F].
    pub fn clamp_flap(&self, u_f: f64) -> f64 {
        u_f.clamp(-self.u_F_max, self.u_F_max)
    }

    /// Checks the parameter set. Errors make the model ill-defined or contradict an assumption the
    /// equations need; warnings flag a design that the equations accept but the paper's
    /// arguments do not cover.
    ///
    /// Errors: non-finite values; m, J, g, d, k_F, ū_F, ū_M, contact lateral/below not > 0;
    /// λ_V, λ_H < 0; Property 1 k_F ū_F ≥ 1; ū_M ≤ m g (cannot lift off); the binding Prop. 1
    /// inequality l cos γ − k_F d_l |sin γ_F| ū_F ≤ 0 for the foot (u_tn of (9) undefined for some
    /// admissible u_F); bumper γ_F' ≥ 0 (the wall equilibria (13) need F below the bumper:
    /// F̂_X > 0 on ]0, |γ_F'|[ only for γ_F' < 0, docs/model.md section 2).
    ///
    /// Warnings: k_F ū_F > 0.2 ("≪ 1" of Property 1 is stretched); foot γ_F ≤ 0 (u_F* = −ū_F is then
    /// no longer the optimal take-off flap, section 2); ā₁ ≤ 0 somewhere on ]0, |γ_F'|[ (the exact
    /// form of "γ_F' > −3γ'", (16)); the binding Prop. 1 inequality for the bumper.
    pub fn validate(&self) -> Result<Vec<Warning>, ParamError> {
        self.check_finite()?;
        self.check_positive()?;
        self.check_property_1()?;
        if self.u_M_max <= self.weight() {
            return Err(ParamError::new(
                "vehicle.u_M_max",
                format!(
                    "maximum thrust {} N must exceed the weight m g = {} N",
                    self.u_M_max,
                    self.weight()
                ),
            ));
        }
        let foot = self.foot_geom();
        let bumper = self.bumper_geom();
        if prop1_margin(self, &foot) <= 0.0 {
            return Err(ParamError::new(
                "vehicle.foot",
                format!(
                    "binding Prop. 1 inequality l cos γ − k_F d_l |sin γ_F| ū_F = {:.6} must be > 0",
                    prop1_margin(self, &foot)
                ),
            ));
        }
        if bumper.gamma_F >= 0.0 {
            return Err(ParamError::new(
                "vehicle.bumper",
                format!(
                    "γ_F' = {:.6} rad must be < 0 (flap point below the bumper, below > d), \
                     else no wall equilibrium with F_X > 0 at φ > 0",
                    bumper.gamma_F
                ),
            ));
        }
        Ok(self.warnings(&foot, &bumper))
    }

    fn check_finite(&self) -> Result<(), ParamError> {
        for (field, v) in self.named_values() {
            if !v.is_finite() {
                return Err(ParamError::new(field, format!("{v} is not finite")));
            }
        }
        Ok(())
    }

    fn check_positive(&self) -> Result<(), ParamError> {
        for (field, v) in self.named_values() {
            match field {
                "vehicle.lambda_V" | "vehicle.lambda_H" => {
                    if v < 0.0 {
                        return Err(ParamError::new(field, format!("{v} must be >= 0")));
                    }
                }
                _ => positive(field, v)?,
            }
        }
        Ok(())
    }

    fn check_property_1(&self) -> Result<(), ParamError> {
        let k = self.k_F * self.u_F_max;
        if k >= 1.0 {
            return Err(ParamError::new(
                "vehicle.k_F",
                format!("Property 1 needs k_F ū_F < 1, got {k}"),
            ));
        }
        Ok(())
    }

    fn warnings(&self, foot: &ContactGeom, bumper: &ContactGeom) -> Vec<Warning> {
        let mut w = Vec::new();
        let k = self.k_F * self.u_F_max;
        if k > 0.2 {
            w.push(Warning::new(
                "vehicle.k_F",
                format!("Property 1: k_F ū_F = {k:.4} > 0.2 is not ≪ 1"),
            ));
        }
        if foot.gamma_F <= 0.0 {
            w.push(Warning::new(
                "vehicle.foot",
                format!(
                    "foot γ_F = {:.6} rad <= 0 (Fig. 2 has γ_F > 0): u_F* = −ū_F is no longer the optimal take-off flap",
                    foot.gamma_F
                ),
            ));
        }
        let (phi_min, a1_min) = bumper.min_a1(2000);
        if a1_min <= 0.0 {
            w.push(Warning::new(
                "vehicle.bumper",
                format!(
                    "ā₁ = {a1_min:.6} <= 0 at φ = {phi_min:.4} inside ]0, |γ_F'|[ (needs γ_F' > −3γ' roughly): \
                     F_X > 0 no longer follows from F₁ < 0"
                ),
            ));
        }
        if prop1_margin(self, bumper) <= 0.0 {
            w.push(Warning::new(
                "vehicle.bumper",
                "l' cos γ' − k_F d_l' |sin γ_F'| ū_F <= 0: the bumper torque can reverse"
                    .to_string(),
            ));
        }
        w
    }

    fn named_values(&self) -> [(&'static str, f64); 13] {
        [
            ("vehicle.m", self.m),
            ("vehicle.J", self.J),
            ("vehicle.g", self.g),
            ("vehicle.d", self.d),
            ("vehicle.k_F", self.k_F),
            ("vehicle.u_F_max", self.u_F_max),
            ("vehicle.u_M_max", self.u_M_max),
            ("vehicle.foot.lateral", self.foot.lateral),
            ("vehicle.foot.below", self.foot.below),
            ("vehicle.bumper.lateral", self.bumper.lateral),
            ("vehicle.bumper.below", self.bumper.below),
            ("vehicle.lambda_V", self.lambda_V),
            ("vehicle.lambda_H", self.lambda_H),
        ]
    }
}

/// Binding Prop. 1 inequality (docs/model.md section 3 item 4): l cos γ − k_F d_l |sin γ_F| ū_F, which
/// must be > 0 so that the denominator of (9) stays positive for every admissible u_F.
pub fn prop1_margin(p: &Params, geom: &ContactGeom) -> f64 {
    geom.l * geom.gamma.cos() - p.k_F * geom.d_l * geom.gamma_F.sin().abs() * p.u_F_max
}

fn positive(field: &'static str, v: f64) -> Result<(), ParamError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("{v} must be finite and > 0"),
        ))
    }
}

/// A parameter set the model cannot use. `field` names the offending field ("vehicle.m").
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    pub field: &'static str,
    pub reason: String,
}

impl ParamError {
    pub fn new(field: &'static str, reason: String) -> Self {
        ParamError { field, reason }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.reason)
    }
}

impl std::error::Error for ParamError {}

/// A parameter set the model accepts but that violates a design assumption of the paper.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    pub field: &'static str,
    pub reason: String,
}

impl Warning {
    pub fn new(field: &'static str, reason: String) -> Self {
        Warning { field, reason }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "warning: {}: {}", self.field, self.reason)
    }
}
