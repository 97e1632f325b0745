//! Take-off thresholds (9), (10), limit angle, limit angular velocity (closed form), and the
//! linearisation at the limit angle (11). All for the pinned take-off model (8).

use crate::dynamics::ContactModel;
use crate::params::{ContactGeom, Params};

/// (9) Turning thrust: (8) has φ̈ > 0 iff u_M > u_tn,
/// u_tn = m g l cos(φ+γ) / (l cos γ + k_F d_l sin γ_F u_F).
/// The denominator is > 0 for every |u_F| ≤ ū_F when Params::validate passes; returns +∞ if not.
pub fn u_tn(p: &Params, foot: &ContactGeom, phi: f64, u_f: f64) -> f64 {
    let den = foot.l * foot.gamma.cos() + p.k_F * foot.d_l * foot.gamma_F.sin() * u_f;
    if den <= 0.0 {
        return f64::INFINITY;
    }
    p.weight() * foot.l * (phi + foot.gamma).cos() / den
}

/// (10) Take-off thrust: F_Z ≥ 0 iff u_M ≥ u_to = m g / (cos φ − k_F u_F sin φ).
pub fn u_to(p: &Params, phi: f64, u_f: f64) -> f64 {
    p.weight() / (phi.cos() - p.k_F * u_f * phi.sin())
}

/// The flap that minimises u_to + 1/u_tn for φ > 0 and γ_F > 0: u_F* = −ū_F (section 2).
pub fn optimal_takeoff_flap(p: &Params) -> f64 {
    -p.u_F_max
}

/// Limit angle φ^L = π/2 − γ (θ = π/2: CoM above the pivot).
pub fn limit_angle(foot: &ContactGeom) -> f64 {
    foot.limit_angle()
}

/// Limit angular velocity of (8) with u = 0 (closed form from energy conservation):
/// φ̇^L(φ') = sqrt(2 m g l (1 − sin(φ'+γ)) / (m l² + J_c)). Returns 0 at or beyond φ^L.
pub fn limit_angular_velocity(c: &ContactModel, phi: f64) -> f64 {
    if phi >= c.geom.limit_angle() {
        return 0.0;
    }
    let drop = 1.0 - (phi + c.geom.gamma).sin();
    let num = 2.0 * c.params.weight() * c.geom.l * drop;
    (num / c.inertia_about_contact()).sqrt()
}

/// Positive eigenvalue of the linearisation of (8) with u = 0 at φ^L (the corrected (11)):
/// eigenvalues ±sqrt(m g l / (m l² + J_c)); ±sqrt(g/l) for J_c = 0.
pub fn limit_eigenvalue(c: &ContactModel) -> f64 {
    (c.params.weight() * c.geom.l / c.inertia_about_contact()).sqrt()
}

/// Both eigenvalues (−λ, +λ) of the linearisation at φ^L.
pub fn limit_eigenvalues(c: &ContactModel) -> (f64, f64) {
    let lam = limit_eigenvalue(c);
    (-lam, lam)
}
