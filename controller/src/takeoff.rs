//! Open-loop take-off laws of MODEL.md section 5 (TO1, TO2) and III-A.

use crate::RawCommand;
use model::params::Params;
use model::thresholds::{optimal_takeoff_flap, u_to};

/// Naive ramp: u_c(t) = min(max, rate · t_phase), constant flap u_F.
pub fn naive_ramp(rate: f64, max: f64, u_f: f64, t_phase: f64) -> RawCommand {
    RawCommand::inputs((rate * t_phase.max(0.0)).min(max), u_f)
}

/// Thrust step: u_c = u_c (u_M* by default), constant flap u_F.
pub fn thrust_step(u_c: f64, u_f: f64) -> RawCommand {
    RawCommand::inputs(u_c, u_f)
}

/// u_M* = min(ū_M, κ u_to(φ*, u_F*)) with u_F* = −ū_F (III-A; u_M* > u_to needs κ > 1), (10).
pub fn u_m_star(p: &Params, kappa: f64, phi_star: f64) -> f64 {
    (kappa * u_to(p, phi_star, optimal_takeoff_flap(p))).min(p.u_M_max)
}

/// Hybrid take-off of III-A, continuous part: u_c = u_M*, u_F = u_F* = −ū_F. The discrete part
/// (abort on entering D_us) is the supervisor's: it then selects `off`.
pub fn hybrid(p: &Params, kappa: f64, phi_star: f64) -> RawCommand {
    RawCommand::inputs(u_m_star(p, kappa, phi_star), optimal_takeoff_flap(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hybrid_thrust_is_model_value() {
        // MODEL.md section 5: u_M* = min(ū_M, 1.3 u_to(φ* = 0.25, −ū_F)) = 10.2104 N.
        let p = Params::default();
        let c = hybrid(&p, 1.3, 0.25);
        assert!((c.u_m - 10.2104).abs() < 1e-4, "{}", c.u_m);
        assert_eq!(c.u_f, -p.u_F_max);
    }

    #[test]
    fn ramp_saturates_at_max() {
        assert_eq!(naive_ramp(6.0, 13.0, 0.0, 1.0).u_m, 6.0);
        assert_eq!(naive_ramp(6.0, 13.0, 0.0, 3.0).u_m, 13.0);
        assert_eq!(naive_ramp(6.0, 13.0, 0.0, -1.0).u_m, 0.0);
    }
}
