//! Wall equilibria (12), (13) and the wall force in terms of the virtual inputs (16).

use crate::dynamics::ContactModel;
use crate::params::{ContactGeom, Params};

/// A resting wall equilibrium at attitude φ: thrust û_M, flap û_F, wall force F̂_X.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallEquilibrium {
    pub u_m: f64,
    pub u_f: f64,
    pub f_x: f64,
}

/// (12), (13) with d̂_l = d_l/l and θ = φ + γ:
/// û_M = m g (d̂_l sin γ_F + cos θ sin φ)/(d̂_l sin γ_F cos φ + cos γ sin φ),
/// û_F = −sin θ sin φ /(k_F (d̂_l sin γ_F + cos θ sin φ)),
/// F̂_X = m g sin φ sin(γ_F − γ)/(cos γ sin(γ_F + φ)).
/// Singular at φ = −γ_F (allocation, Remark 1). At equilibrium F̂_X equals the true reaction N.
pub fn wall_equilibrium(p: &Params, geom: &ContactGeom, phi: f64) -> WallEquilibrium {
    let g = geom;
    let theta = g.theta(phi);
    let a = g.d_l_hat() * g.gamma_F.sin();
    let (s_phi, c_phi) = phi.sin_cos();
    let num = a + theta.cos() * s_phi;
    WallEquilibrium {
        u_m: p.weight() * num / (a * c_phi + g.gamma.cos() * s_phi),
        u_f: -theta.sin() * s_phi / (p.k_F * num),
        f_x: p.weight() * s_phi * (g.gamma_F - g.gamma).sin()
            / (g.gamma.cos() * (g.gamma_F + phi).sin()),
    }
}

/// ā₂ of (16): cos θ cos γ_F − cos γ cos(φ+γ_F) = −sin φ sin(γ − γ_F).
pub fn a2(geom: &ContactGeom, phi: f64) -> f64 {
    -phi.sin() * (geom.gamma - geom.gamma_F).sin()
}

/// (16) with the J_c term: F_X = (m l F₁ (ā₁ + ρ cos γ_F) + m F₂ ā₂)/(sin(φ+γ_F) cos γ).
pub fn wall_force_from_virtual(c: &ContactModel, phi: f64, f1: f64, f2: f64) -> f64 {
    let g = &c.geom;
    let m = c.params.m;
    let num = m * g.l * f1 * (g.a1(phi) + c.rho() * g.gamma_F.cos()) + m * f2 * a2(g, phi);
    num / ((phi + g.gamma_F).sin() * g.gamma.cos())
}

/// Threshold on F₁ for F_X > 0 (ρ = 0, sin(φ+γ_F) < 0): F_X > 0 ⇔ F₁ < F₂ sin φ sin(γ−γ_F)/(l ā₁).
pub fn f1_threshold_paper(geom: &ContactGeom, phi: f64, f2: f64) -> f64 {
    f2 * phi.sin() * (geom.gamma - geom.gamma_F).sin() / (geom.l * geom.a1(phi))
}

/// Largest φ in ]0, |γ_F|[ whose equilibrium flap û_F(φ) stays within ±ū_F (found by bisection on
/// |û_F| − ū_F; û_F grows with φ there). docs/model.md: φ̂ ≤ 0.127 rad for the default parameters.
pub fn flap_limited_max_phi(p: &Params, geom: &ContactGeom) -> f64 {
    let excess = |phi: f64| wall_equilibrium(p, geom, phi).u_f.abs() - p.u_F_max;
    let (mut lo, mut hi) = (1e-9, geom.gamma_F.abs() * (1.0 - 1e-9));
    if excess(hi) <= 0.0 {
        return hi;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if excess(mid) <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}
