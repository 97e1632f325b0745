//! Wall (set-stand, SS) control of section IV-B, in docs/model.md section 2's corrected, J_c-aware form.
//!
//! Coordinates (β, θ) of (5)-(7): β = z of the bumper P1', θ = φ + γ' (γ, l, d_l, γ_F below are the
//! bumper's primed values). ρ := J_c/(m l²); ρ = 0 is the paper ("P"), J_c = J the corrected model
//! ("C").
//!
//! * virtual controls (14): [F_β + λ_V β̇ ; F_θ] = M(θ) [F₂ ; F₁], M = [[m, m l cos θ], [m l cos θ, m l² + J_c]];
//! * the resulting dynamics (15): θ̈ = F₁ + d_θ, β̈ = F₂ + d_β (drift terms below);
//! * nominal virtual inputs F₁^r, F₂^r ((θ̇^r)² where the paper prints θ̇^r);
//! * tracking law (17) for any gains, adaptive law (22)-(23) (corrected reading);
//! * the allocation (F₁, F₂) → (u_M, u_F) with singularity detection (Remark 1);
//! * the wall force (16) and Proposition 2's conditions (18)-(20) (corrected reading).

use crate::dynamics::ContactModel;
use crate::equilibria;
use crate::params::{ContactGeom, Params};

/// The constrained wall model that a controller inverts: vehicle constants, bumper geometry and
/// the inertia J_c kept in the contact model (a [`ContactModel`] of the bumper P1').
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallModel {
    pub m: f64,
    pub g: f64,
    pub k_f: f64,
    pub j_c: f64,
    pub geom: ContactGeom,
    pub contact: ContactModel,
}

/// Wall-contact state (β, β̇, θ, θ̇).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallState {
    pub beta: f64,
    pub betad: f64,
    pub theta: f64,
    pub thetad: f64,
}

/// Wall reference θ^r, β^r with derivatives 0..=2.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallRef {
    pub theta: [f64; 3],
    pub beta: [f64; 3],
}

/// Virtual inputs (F₁, F₂) of (14): F₁ acts on θ̈, F₂ on β̈.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Virtual {
    pub f1: f64,
    pub f2: f64,
}

/// Gains of the tracking law (17); the paper uses 1 everywhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallGains {
    pub kp_theta: f64,
    pub kd_theta: f64,
    pub kp_beta: f64,
    pub kd_beta: f64,
}

impl WallGains {
    /// The paper's (17): all gains 1.
    pub const PAPER: WallGains = WallGains {
        kp_theta: 1.0,
        kd_theta: 1.0,
        kp_beta: 1.0,
        kd_beta: 1.0,
    };

    /// Gains that make (17) the adaptive law (22): k_p = k² + k + 1, k_d = k + 1.
    pub fn adaptive(k1: f64, k2: f64) -> WallGains {
        WallGains {
            kp_theta: k1 * k1 + k1 + 1.0,
            kd_theta: k1 + 1.0,
            kp_beta: k2 * k2 + k2 + 1.0,
            kd_beta: k2 + 1.0,
        }
    }
}

/// Actual inputs from the allocation of (F₁, F₂).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation {
    pub u_m: f64,
    pub u_f: f64,
    /// The flap force F = k_F u_M u_F.
    pub flap_force: f64,
}

/// Why (F₁, F₂) cannot be allocated (Remark 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AllocError {
    /// sin(φ + γ_F) ≈ 0, i.e. φ = |γ_F|: the thrust and flap columns are parallel.
    Singular { sin_phi_gamma_f: f64 },
    /// u_M ≤ 0: u_F = F/(k_F u_M) is undefined (Property 2).
    NoThrust { u_m: f64 },
}

/// |sin(φ + γ_F)| below this is reported as a singular allocation.
pub const SINGULAR_TOL: f64 = 1e-3;

/// Tracking errors θ̃, θ̃̇, β̃, β̃̇.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallErrors {
    pub theta: f64,
    pub thetad: f64,
    pub beta: f64,
    pub betad: f64,
}

impl WallErrors {
    pub fn new(s: &WallState, r: &WallRef) -> WallErrors {
        WallErrors {
            theta: s.theta - r.theta[0],
            thetad: s.thetad - r.theta[1],
            beta: s.beta - r.beta[0],
            betad: s.betad - r.beta[1],
        }
    }
}

impl WallModel {
    /// The bumper P1' model of `p` with contact inertia `j_c` (0 for P, J for C).
    pub fn new(p: &Params, j_c: f64) -> WallModel {
        let contact = ContactModel::new(p, p.bumper_geom(), j_c);
        WallModel {
            m: p.m,
            g: p.g,
            k_f: p.k_F,
            j_c,
            geom: contact.geom,
            contact,
        }
    }

    /// ρ = J_c/(m l²).
    pub fn rho(&self) -> f64 {
        self.j_c / (self.m * self.geom.l * self.geom.l)
    }

    /// sin²θ + ρ, the normalised determinant of the mass matrix (det M = m² l² (sin²θ + ρ)).
    fn den(&self, theta: f64) -> f64 {
        theta.sin().powi(2) + self.rho()
    }

    /// Drift of (15): θ̈ = F₁ + d_θ, β̈ = F₂ + d_β with friction coefficient `lambda`:
    /// d_θ = −sinθ cosθ θ̇²/(s²+ρ) + λ β̇ cosθ/(m l (s²+ρ)),
    /// d_β = −g + (1+ρ) l sinθ θ̇²/(s²+ρ) − (1+ρ) λ β̇/(m (s²+ρ)).
    pub fn drift(&self, s: &WallState, lambda: f64) -> (f64, f64) {
        let (sin, cos) = s.theta.sin_cos();
        let (den, rho, l, m) = (self.den(s.theta), self.rho(), self.geom.l, self.m);
        let w2 = s.thetad * s.thetad;
        let d_theta = -sin * cos * w2 / den + lambda * s.betad * cos / (m * l * den);
        let d_beta =
            -self.g + (1.0 + rho) * l * sin * w2 / den - (1.0 + rho) * lambda * s.betad / (m * den);
        (d_theta, d_beta)
    }

    /// (15): (θ̈, β̈) for virtual inputs `v` and friction `lambda`.
    pub fn accelerations(&self, s: &WallState, v: Virtual, lambda: f64) -> (f64, f64) {
        let (d_theta, d_beta) = self.drift(s, lambda);
        (v.f1 + d_theta, v.f2 + d_beta)
    }

    /// (14): generalised forces (F_β + λ_V β̇, F_θ) = M(θ) (F₂, F₁).
    pub fn generalised_forces(&self, theta: f64, v: Virtual) -> (f64, f64) {
        let (m, l) = (self.m, self.geom.l);
        let q_beta = m * l * theta.cos() * v.f1 + m * v.f2;
        let q_theta = (m * l * l + self.j_c) * v.f1 + m * l * theta.cos() * v.f2;
        (q_beta, q_theta)
    }

    /// Inverse of (14): (F₁, F₂) from the generalised forces (F_β + λ_V β̇, F_θ).
    pub fn virtual_from_forces(&self, theta: f64, q_beta: f64, q_theta: f64) -> Virtual {
        let (m, l) = (self.m, self.geom.l);
        let det = m * m * l * l * self.den(theta);
        let c = m * l * theta.cos();
        Virtual {
            f1: (m * q_theta - c * q_beta) / det,
            f2: ((m * l * l + self.j_c) * q_beta - c * q_theta) / det,
        }
    }

    /// Nominal virtual inputs along the reference, with friction `lambda` (corrected: (θ̇^r)²):
    /// F₁^r = θ̈^r + cosθ^r (θ̇^r)²/sinθ^r − λ β̇^r cosθ^r/(m l sin²θ^r) (ρ = 0; (s²+ρ) in general),
    /// F₂^r = β̈^r + g − l (θ̇^r)²/sinθ^r + λ β̇^r/(m sin²θ^r).
    pub fn nominal(&self, r: &WallRef, lambda: f64) -> Virtual {
        let at_ref = WallState {
            beta: r.beta[0],
            betad: r.beta[1],
            theta: r.theta[0],
            thetad: r.theta[1],
        };
        let (d_theta, d_beta) = self.drift(&at_ref, lambda);
        Virtual {
            f1: r.theta[2] - d_theta,
            f2: r.beta[2] - d_beta,
        }
    }

    /// Tracking law (17) for any gains: exact linearisation, so that
    /// θ̃̈ + k_dθ θ̃̇ + k_pθ θ̃ = 0 and β̃̈ + k_dβ β̃̇ + k_pβ β̃ = 0 when `lambda` is the true λ_V.
    pub fn tracking(&self, s: &WallState, r: &WallRef, k: &WallGains, lambda: f64) -> Virtual {
        let e = WallErrors::new(s, r);
        let (d_theta, d_beta) = self.drift(s, lambda);
        Virtual {
            f1: -d_theta + r.theta[2] - k.kp_theta * e.theta - k.kd_theta * e.thetad,
            f2: -d_beta + r.beta[2] - k.kp_beta * e.beta - k.kd_beta * e.betad,
        }
    }

    /// Adaptive law (22), corrected reading: (17) with the estimate λ̂ and the gains
    /// k_p = k² + k + 1, k_d = k + 1.
    pub fn adaptive(
        &self,
        s: &WallState,
        r: &WallRef,
        k1: f64,
        k2: f64,
        lambda_hat: f64,
    ) -> Virtual {
        self.tracking(s, r, &WallGains::adaptive(k1, k2), lambda_hat)
    }

    /// Update law (23), corrected reading (θ̃̇ + k₁θ̃, β̃̇ + k₂β̃), J_c version:
    /// dλ̂/dt = Γ [(θ̃̇ + k₁θ̃) β̇ cosθ/(m l (s²+ρ)) − (β̃̇ + k₂β̃)(1+ρ) β̇/(m (s²+ρ))].
    pub fn adaptive_rate(&self, s: &WallState, r: &WallRef, k1: f64, k2: f64, gamma: f64) -> f64 {
        let e = WallErrors::new(s, r);
        let (den, m, l) = (self.den(s.theta), self.m, self.geom.l);
        let regressor_theta = s.betad * s.theta.cos() / (m * l * den);
        let regressor_beta = (1.0 + self.rho()) * s.betad / (m * den);
        gamma
            * ((e.thetad + k1 * e.theta) * regressor_theta
                - (e.betad + k2 * e.beta) * regressor_beta)
    }

    /// Determinant of the allocation matrix [cos φ, −sin φ; l cos γ, d_l sin γ_F]:
    /// l cos γ sin(φ + γ_F)/cos γ_F.
    pub fn allocation_det(&self, phi: f64) -> f64 {
        let g = &self.geom;
        phi.cos() * g.d_l * g.gamma_F.sin() + phi.sin() * g.l * g.gamma.cos()
    }

    /// Allocation (docs/model.md section 2): solve
    /// [cos φ, −sin φ; l cos γ, d_l sin γ_F] [u_M; F] = [m l cosθ F₁ + m F₂; (m l² + J_c) F₁ + m l cosθ F₂],
    /// then u_F = F/(k_F u_M). No saturation is applied here.
    pub fn allocate(&self, phi: f64, theta: f64, v: Virtual) -> Result<Allocation, AllocError> {
        let g = &self.geom;
        let sin_phi_gamma_f = (phi + g.gamma_F).sin();
        if sin_phi_gamma_f.abs() < SINGULAR_TOL {
            return Err(AllocError::Singular { sin_phi_gamma_f });
        }
        let (q_beta, q_theta) = self.generalised_forces(theta, v);
        let det = self.allocation_det(phi);
        let (s, c) = phi.sin_cos();
        let (a21, a22) = (g.l * g.gamma.cos(), g.d_l * g.gamma_F.sin());
        let u_m = (a22 * q_beta + s * q_theta) / det;
        let flap_force = (c * q_theta - a21 * q_beta) / det;
        if u_m <= 0.0 {
            return Err(AllocError::NoThrust { u_m });
        }
        Ok(Allocation {
            u_m,
            u_f: flap_force / (self.k_f * u_m),
            flap_force,
        })
    }

    /// ā₁ of (16) at attitude φ (θ = φ + γ): [`ContactGeom::a1`](crate::params::ContactGeom::a1).
    pub fn a1(&self, phi: f64) -> f64 {
        self.geom.a1(phi)
    }

    /// ā₂ of (16) = −sin φ sin(γ − γ_F) (≤ 0 for φ ≥ 0): [`equilibria::a2`].
    pub fn a2(&self, phi: f64) -> f64 {
        equilibria::a2(&self.geom, phi)
    }

    /// (16) with the J_c term, F_X = (m l F₁ (ā₁ + ρ cos γ_F) + m F₂ ā₂)/(sin(φ+γ_F) cos γ):
    /// [`equilibria::wall_force_from_virtual`].
    pub fn wall_force(&self, phi: f64, v: Virtual) -> f64 {
        equilibria::wall_force_from_virtual(&self.contact, phi, v.f1, v.f2)
    }
}

/// Proposition 2 (corrected reading) for a constant-rate reference sample. M and N are the radii
/// of the Lyapunov level sets of the θ̃ and β̃ error dynamics: with V = ½k_p θ̃² + ½θ̃̇²,
/// M = sqrt(k_p θ̃(0)² + θ̃̇(0)²), which gives |θ̃| ≤ M/√k_p, |θ̃̇| ≤ M and
/// |k_p θ̃ + k_d θ̃̇| ≤ (√k_p + k_d) M. For k = 1 this is the paper's M and its 2M, 2N terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prop2 {
    /// (18): min{θ^r − γ, |γ_F| − θ^r + γ} − M/√k_pθ (> 0 required).
    pub margin_18: f64,
    /// Left-hand side of (19) (< 0 required).
    pub lhs_19: f64,
    /// Left-hand side of (20) (> 0 required).
    pub lhs_20: f64,
    /// The worst-case bounds on the λ-terms assume β̇ ≥ β̇^r − N ≥ 0, i.e. β̇^r ≥ N.
    pub friction_bound_valid: bool,
}

impl Prop2 {
    /// All three conditions hold and the friction bound is valid.
    pub fn holds(&self) -> bool {
        self.margin_18 > 0.0 && self.lhs_19 < 0.0 && self.lhs_20 > 0.0 && self.friction_bound_valid
    }
}

impl WallModel {
    /// Radius M (or N) of the error level set through the initial error (e, ė) for gain k_p.
    pub fn level_radius(kp: f64, e: f64, ed: f64) -> f64 {
        (kp * e * e + ed * ed).sqrt()
    }

    /// Maximum of s c/(s² + ρ) over θ ∈ [lo, hi] ⊂ ]0, π/2[: the endpoints and the stationary point
    /// sin²θ = ρ/(1 + 2ρ).
    fn max_cot_like(&self, lo: f64, hi: f64) -> f64 {
        let f = |t: f64| t.sin() * t.cos() / self.den(t);
        let rho = self.rho();
        let stationary = (rho / (1.0 + 2.0 * rho)).sqrt().asin();
        let mut best = f(lo).max(f(hi));
        if stationary > lo && stationary < hi {
            best = best.max(f(stationary));
        }
        best
    }

    /// Maximum of sin θ/(s² + ρ) over [lo, hi]: the endpoints and sin θ = √ρ.
    fn max_inv_sin_like(&self, lo: f64, hi: f64) -> f64 {
        let f = |t: f64| t.sin() / self.den(t);
        let stationary = self.rho().sqrt().min(1.0).asin();
        let mut best = f(lo).max(f(hi));
        if stationary > lo && stationary < hi {
            best = best.max(f(stationary));
        }
        best
    }

    /// Proposition 2's (18)-(20), corrected reading ((M + |θ̇^r|)², no stray "+ −", 0 < φ < |γ_F|),
    /// generalised to any gains (see [`Prop2`]) and to J_c (s² → s² + ρ, regressor factor 1 + ρ).
    /// With ρ = 0 and unit gains these are the paper's conditions:
    /// (19) cot(θ^r−M)(M+|θ̇^r|)² − λ(β̇^r−N)cos(θ^r+M)/(m l sin²(θ^r+M)) + θ̈^r + 2M < 0,
    /// (20) g − l(M+|θ̇^r|)²/sin(θ^r−M) + λ(β̇^r−N)/(m sin²(θ^r+M)) + β̈^r − 2N > 0.
    pub fn prop2(
        &self,
        r: &WallRef,
        k: &WallGains,
        lambda: f64,
        m_radius: f64,
        n_radius: f64,
    ) -> Prop2 {
        let g = &self.geom;
        let theta_r = r.theta[0];
        let theta_spread = m_radius / k.kp_theta.sqrt();
        let (lo, hi) = (theta_r - theta_spread, theta_r + theta_spread);
        let margin_18 = (theta_r - g.gamma).min(g.gamma_F.abs() - theta_r + g.gamma) - theta_spread;
        let rate_bound = (m_radius + r.theta[1].abs()).powi(2);
        let slide_low = r.beta[1] - n_radius;
        let (rho, l, m) = (self.rho(), g.l, self.m);
        let friction_theta = lambda * slide_low * hi.cos() / (m * l * self.den(hi));
        let lhs_19 = self.max_cot_like(lo, hi) * rate_bound - friction_theta
            + r.theta[2]
            + (k.kp_theta.sqrt() + k.kd_theta) * m_radius;
        let friction_beta = (1.0 + rho) * lambda * slide_low / (m * self.den(hi));
        let lhs_20 = self.g - (1.0 + rho) * l * self.max_inv_sin_like(lo, hi) * rate_bound
            + friction_beta
            + r.beta[2]
            - (k.kp_beta.sqrt() + k.kd_beta) * n_radius;
        Prop2 {
            margin_18,
            lhs_19,
            lhs_20,
            friction_bound_valid: slide_low >= 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(j_c: f64) -> WallModel {
        WallModel::new(&Params::default(), j_c)
    }

    /// θ^r = γ' + 0.05, β^r = 1 + 0.05 t (W1).
    fn w1_ref(m: &WallModel, t: f64) -> WallRef {
        WallRef {
            theta: [m.geom.gamma + 0.05, 0.0, 0.0],
            beta: [1.0 + 0.05 * t, 0.05, 0.0],
        }
    }

    fn some_state(m: &WallModel) -> WallState {
        WallState {
            beta: 0.99,
            betad: 0.07,
            theta: m.geom.gamma + 0.07,
            thetad: -0.3,
        }
    }

    /// (7) solved for the accelerations: M(θ) [β̈; θ̈] = [F_β − m g + m l sinθ θ̇²; F_θ − m g l cosθ]
    /// (Lagrange equations (7a), (7b) with J_c).
    fn accelerations_from_7(
        m: &WallModel,
        s: &WallState,
        q_beta: f64,
        q_theta: f64,
        lambda: f64,
    ) -> (f64, f64) {
        let (l, mm, jc) = (m.geom.l, m.m, m.j_c);
        let f_beta = q_beta - lambda * s.betad;
        let r1 = f_beta - mm * m.g + mm * l * s.theta.sin() * s.thetad.powi(2);
        let r2 = q_theta - mm * m.g * l * s.theta.cos();
        let (a, b, d) = (mm, mm * l * s.theta.cos(), mm * l * l + jc);
        let det = a * d - b * b;
        let betadd = (d * r1 - b * r2) / det;
        let thetadd = (a * r2 - b * r1) / det;
        (thetadd, betadd)
    }

    #[test]
    fn eq15_equals_eq7_solved_for_accelerations() {
        for j_c in [0.0, 6.0e-3] {
            let m = model(j_c);
            let s = some_state(&m);
            let v = Virtual { f1: -8.7, f2: 11.3 };
            let (q_beta, q_theta) = m.generalised_forces(s.theta, v);
            let (tdd, bdd) = m.accelerations(&s, v, 1.5);
            let (tdd7, bdd7) = accelerations_from_7(&m, &s, q_beta, q_theta, 1.5);
            assert!((tdd - tdd7).abs() < 1e-9, "{tdd} {tdd7}");
            assert!((bdd - bdd7).abs() < 1e-9, "{bdd} {bdd7}");
        }
    }

    #[test]
    fn eq14_inverse_roundtrips() {
        let m = model(6.0e-3);
        let v = Virtual { f1: -3.0, f2: 9.0 };
        let (qb, qt) = m.generalised_forces(0.3, v);
        let back = m.virtual_from_forces(0.3, qb, qt);
        assert!((back.f1 - v.f1).abs() < 1e-10 && (back.f2 - v.f2).abs() < 1e-10);
    }

    #[test]
    fn tracking_linearises_exactly() {
        let k = WallGains {
            kp_theta: 25.0,
            kd_theta: 10.0,
            kp_beta: 4.0,
            kd_beta: 4.0,
        };
        for j_c in [0.0, 6.0e-3] {
            let m = model(j_c);
            let s = some_state(&m);
            let r = WallRef {
                theta: [m.geom.gamma + 0.05, 0.1, -0.2],
                beta: [1.0, 0.05, 0.3],
            };
            let (tdd, bdd) = m.accelerations(&s, m.tracking(&s, &r, &k, 1.5), 1.5);
            let e = WallErrors::new(&s, &r);
            assert!(
                (tdd - r.theta[2] + k.kp_theta * e.theta + k.kd_theta * e.thetad).abs() < 1e-10
            );
            assert!((bdd - r.beta[2] + k.kp_beta * e.beta + k.kd_beta * e.betad).abs() < 1e-10);
        }
    }

    #[test]
    fn adaptive_with_wrong_lambda_leaves_the_regressor_term() {
        let m = model(0.0);
        let s = some_state(&m);
        let r = w1_ref(&m, 0.0);
        let (lam, lam_hat) = (1.5, 0.75);
        let (tdd, _) = m.accelerations(&s, m.adaptive(&s, &r, 10.0, 10.0, lam_hat), lam);
        let e = WallErrors::new(&s, &r);
        let k = WallGains::adaptive(10.0, 10.0);
        let residual = tdd + k.kp_theta * e.theta + k.kd_theta * e.thetad;
        let regressor = s.betad * s.theta.cos() / (m.m * m.geom.l * s.theta.sin().powi(2));
        assert!((residual - (lam - lam_hat) * regressor).abs() < 1e-9);
    }

    /// V of docs/model.md's corrected (22)-(23) decreases: V̇ = −s₁² − k₁(k₁²+1)θ̃² − s₂² − k₂(k₂²+1)β̃².
    #[test]
    fn adaptive_lyapunov_derivative() {
        for j_c in [0.0, 6.0e-3] {
            let m = model(j_c);
            let s = some_state(&m);
            let r = w1_ref(&m, 0.0);
            let (k1, k2, gam, lam, lam_hat) = (3.0, 2.0, 5.0, 1.5, 0.9);
            let (tdd, bdd) = m.accelerations(&s, m.adaptive(&s, &r, k1, k2, lam_hat), lam);
            let e = WallErrors::new(&s, &r);
            let (etdd, ebdd) = (tdd - r.theta[2], bdd - r.beta[2]);
            let (s1, s2) = (e.thetad + k1 * e.theta, e.betad + k2 * e.beta);
            let lam_hat_d = m.adaptive_rate(&s, &r, k1, k2, gam);
            let vdot = s1 * (etdd + k1 * e.thetad)
                + (k1 * k1 + 1.0) * e.theta * e.thetad
                + s2 * (ebdd + k2 * e.betad)
                + (k2 * k2 + 1.0) * e.beta * e.betad
                - (lam - lam_hat) * lam_hat_d / gam;
            let expected = -s1 * s1
                - k1 * (k1 * k1 + 1.0) * e.theta.powi(2)
                - s2 * s2
                - k2 * (k2 * k2 + 1.0) * e.beta.powi(2);
            assert!((vdot - expected).abs() < 1e-9, "{vdot} {expected}");
        }
    }

    #[test]
    fn allocation_reproduces_generalised_forces_and_wall_force() {
        for j_c in [0.0, 6.0e-3] {
            let m = model(j_c);
            let p = Params::default();
            let phi = 0.05;
            let theta = m.geom.gamma + phi;
            let v = Virtual { f1: -8.6, f2: 11.2 };
            let a = m.allocate(phi, theta, v).unwrap();
            let (qb, qt) = m.generalised_forces(theta, v);
            let f = p.k_F * a.u_m * a.u_f;
            assert!((a.u_m * phi.cos() - f * phi.sin() - qb).abs() < 1e-10);
            assert!(
                (m.geom.l * m.geom.gamma.cos() * a.u_m + m.geom.d_l * m.geom.gamma_F.sin() * f
                    - qt)
                    .abs()
                    < 1e-10
            );
            let f_x = a.u_m * phi.sin() + f * phi.cos(); // (1)
            assert!((m.wall_force(phi, v) - f_x).abs() < 1e-10, "(16) vs (1)");
        }
    }

    #[test]
    fn allocation_singular_at_abs_gamma_f() {
        let m = model(0.0);
        let phi = -m.geom.gamma_F;
        let e = m
            .allocate(phi, m.geom.gamma + phi, Virtual { f1: -8.0, f2: 11.0 })
            .unwrap_err();
        assert!(matches!(e, AllocError::Singular { .. }));
        let det =
            m.geom.l * m.geom.gamma.cos() * (0.1 + m.geom.gamma_F).sin() / m.geom.gamma_F.cos();
        assert!((m.allocation_det(0.1) - det).abs() < 1e-14);
    }

    #[test]
    fn a2_closed_form() {
        let m = model(0.0);
        for phi in [0.01_f64, 0.05, 0.2] {
            let theta = m.geom.gamma + phi;
            let direct = theta.cos() * m.geom.gamma_F.cos()
                - m.geom.gamma.cos() * (phi + m.geom.gamma_F).cos();
            assert!((m.a2(phi) - direct).abs() < 1e-14);
        }
    }

    #[test]
    fn nominal_slide_up_signs() {
        let m = model(0.0);
        let r = w1_ref(&m, 0.0);
        let v = m.nominal(&r, 1.5);
        let th = r.theta[0];
        let f1 = -1.5 * 0.05 * th.cos() / (m.m * m.geom.l * th.sin().powi(2));
        assert!((v.f1 - f1).abs() < 1e-12 && v.f1 < 0.0);
        assert!(v.f2 > 0.0);
    }

    /// W1 golden: (18) ✓, (19) lhs = −6.84 < 0, (20) lhs = 10.91 > 0 (paper model, k = 1).
    #[test]
    fn prop2_w1_golden() {
        let m = model(0.0);
        let r = w1_ref(&m, 0.0);
        let c = m.prop2(&r, &WallGains::PAPER, 1.5, 0.02, 0.01);
        assert!(c.margin_18 > 0.0);
        assert!((c.lhs_19 - -6.84).abs() < 5e-3, "{}", c.lhs_19);
        assert!((c.lhs_20 - 10.91).abs() < 5e-3, "{}", c.lhs_20);
        assert!(c.holds());
    }

    #[test]
    fn prop2_rejects_a_reference_at_rest() {
        let m = model(0.0);
        let mut r = w1_ref(&m, 0.0);
        r.beta[1] = 0.0;
        let c = m.prop2(&r, &WallGains::PAPER, 1.5, 0.02, 0.01);
        assert!(c.lhs_19 > 0.0 && !c.holds());
    }
}
