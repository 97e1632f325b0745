//! Open-loop take-off laws of docs/model.md section 6 (TO1, TO2) and III-A.
//!
//! The thresholds (9), (10) and the optimal flap u_F* = −ū_F are written for a take-off pivoting
//! on foot P1 (φ* > 0). A take-off tilted the other way (φ* < 0, pivot P2) is its mirror image
//! (x, φ, u_F → −x, −φ, −u_F): u_M* from |φ*| and the flap of the side, u_F = side · u_F*.

use crate::free_flight::attitude_flap;
use crate::RawCommand;
use model::params::Params;
use model::signals::Pose;
use model::thresholds::{optimal_takeoff_flap, u_to};
use scenario::FallBack;

/// Naive ramp: u_c(t) = min(max, rate · t_phase), constant flap u_F.
pub fn naive_ramp(rate: f64, max: f64, u_f: f64, t_phase: f64) -> RawCommand {
    RawCommand::inputs((rate * t_phase.max(0.0)).min(max), u_f)
}

/// Thrust step: u_c = u_c (u_M* by default), constant flap u_F.
pub fn thrust_step(u_c: f64, u_f: f64) -> RawCommand {
    RawCommand::inputs(u_c, u_f)
}

/// +1 for a take-off pivoting on P1 (φ* ≥ 0), −1 on P2 (φ* < 0).
pub fn side(phi_star: f64) -> f64 {
    if phi_star >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// u_M* = min(ū_M, κ u_to(|φ*|, u_F*)) with u_F* = −ū_F (III-A; u_M* > u_to needs κ > 1), (10).
pub fn u_m_star(p: &Params, kappa: f64, phi_star: f64) -> f64 {
    (kappa * u_to(p, phi_star.abs(), optimal_takeoff_flap(p))).min(p.u_M_max)
}

/// Hybrid take-off of III-A, continuous part, on the ground (L, ToL): u_c = u_M*, u_F = u_F* = −ū_F
/// (mirrored, +ū_F, for φ* < 0). The discrete part (abort on entering D_us) is the supervisor's:
/// it then selects `off`.
pub fn hybrid(p: &Params, kappa: f64, phi_star: f64) -> RawCommand {
    RawCommand::inputs(
        u_m_star(p, kappa, phi_star),
        side(phi_star) * optimal_takeoff_flap(p),
    )
}

/// Hybrid take-off with the flap released near lift-off: u_F = 0 once u_M ≥ 0.98 u_to(φ, −ū_F).
pub fn hybrid_releasing(
    p: &Params,
    kappa: f64,
    phi_star: f64,
    phi: f64,
    u_m_actual: f64,
) -> RawCommand {
    let mut c = hybrid(p, kappa, phi_star);
    if u_m_actual >= 0.98 * u_to(p, side(phi_star) * phi, optimal_takeoff_flap(p)) {
        c.u_f = 0.0;
    }
    c
}

/// Stage of the fall-back take-off ([`fall_back`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FallBackStage {
    /// Thrust between u_tn and u_to: the vehicle pivots up about the lower foot.
    #[default]
    Pivot,
    /// Thrust command 0: the vehicle falls back towards the bump (φ̇ < 0 in the pivot frame).
    Fall,
    /// Thrust command u_M*: the vehicle lifts off while still rotating back towards level.
    Rise,
}

/// The fall-back take-off's stage after a State at (φ, φ̇), all in the pivot frame of P1 (the
/// mirror image for φ* < 0): Pivot → Fall once φ ≥ |φ*| + `pivot`, Fall → Rise once φ̇ ≤
/// `rise_phid`. Stages only advance.
pub fn fall_back_stage(
    stage: FallBackStage,
    cfg: &FallBack,
    phi_star: f64,
    phi: f64,
    phid: f64,
) -> FallBackStage {
    let s = side(phi_star);
    let mut next = stage;
    if next == FallBackStage::Pivot && s * phi >= phi_star.abs() + cfg.pivot {
        next = FallBackStage::Fall;
    }
    if next == FallBackStage::Fall && s * phid <= cfg.rise_phid {
        next = FallBackStage::Rise;
    }
    next
}

/// Fall-back take-off (our variant of III-A for the mission; `law.fall_back`): pivot up about the
/// lower foot at u_c = `pivot_thrust` · u_to(|φ*|, −ū_F) (between u_tn and u_to, (8)-(10)), cut
/// the thrust so that the vehicle falls back towards the bump, and raise it to u_M* while it
/// falls: F_Z reaches 0 with φ̇ < 0, so the vehicle leaves the ground already turning back
/// towards level. The flap is side · (−ū_F), released once u_M ≥ 0.98 u_to(φ, −ū_F) as in
/// [`hybrid_releasing`].
pub fn fall_back(
    p: &Params,
    kappa: f64,
    cfg: &FallBack,
    stage: FallBackStage,
    phi_star: f64,
    phi: f64,
    u_m_actual: f64,
) -> RawCommand {
    let mut c = hybrid_releasing(p, kappa, phi_star, phi, u_m_actual);
    c.u_m = match stage {
        FallBackStage::Pivot => cfg.pivot_thrust * u_to(p, phi_star.abs(), optimal_takeoff_flap(p)),
        FallBackStage::Fall => 0.0,
        FallBackStage::Rise => c.u_m,
    };
    c
}

/// Attitude gains of the climb-out.
const CLIMB_OUT_K_PHI: f64 = 100.0;
const CLIMB_OUT_K_PHID: f64 = 20.0;

/// Climb-out after lift-off (our addition; the paper stops at FF): keep u_c = u_M* and hold the
/// lift-off attitude φ* with the free-flight attitude loop. The open-loop u_F = −ū_F would spin the
/// vehicle up in FF (J φ̈ = −k_τ u_M u_F > 0), and leveling at once would swing the upper foot down
/// onto the ground; with u_M* > u_to(φ*) the vehicle climbs away at φ* until the next phase starts.
///
pub fn climb_out(
    p: &Params,
    kappa: f64,
    phi_star: f64,
    pose: &Pose,
    flap_thrust: Option<f64>,
) -> RawCommand {
    let u_m = u_m_star(p, kappa, phi_star);
    let flap_u_m = flap_thrust.unwrap_or(u_m);
    let u_f = attitude_flap(
        p,
        flap_u_m,
        phi_star,
        pose,
        (0.0, 0.0),
        CLIMB_OUT_K_PHI,
        CLIMB_OUT_K_PHID,
    );
    RawCommand::inputs(u_m, u_f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hybrid_thrust_is_model_value() {
        // docs/model.md section 5: u_M* = min(ū_M, 1.3 u_to(φ* = 0.25, −ū_F)) = 10.2104 N.
        let p = Params::default();
        let c = hybrid(&p, 1.3, 0.25);
        assert!((c.u_m - 10.2104).abs() < 1e-4, "{}", c.u_m);
        assert_eq!(c.u_f, -p.u_F_max);
    }

    #[test]
    fn hybrid_is_mirrored_for_a_take_off_on_p2() {
        let p = Params::default();
        let (c, m) = (hybrid(&p, 1.3, 0.25), hybrid(&p, 1.3, -0.25));
        assert_eq!((m.u_m, m.u_f), (c.u_m, -c.u_f));
        for phi in [0.25, 0.27, 0.3] {
            for u in [7.0, 7.9, 8.5] {
                let (c, m) = (
                    hybrid_releasing(&p, 1.3, 0.25, phi, u),
                    hybrid_releasing(&p, 1.3, -0.25, -phi, u),
                );
                assert_eq!((m.u_m, m.u_f), (c.u_m, -c.u_f), "phi {phi} u {u}");
            }
        }
    }

    const FB: FallBack = FallBack {
        pivot_thrust: 0.88,
        pivot: 0.04,
        rise_phid: -0.4,
    };

    #[test]
    fn fall_back_pivots_falls_and_rises_mirrored() {
        use FallBackStage::*;
        let p = Params::default();
        // (φ, φ̇) on P1 and the stage each one leads to from the previous.
        let path = [
            (0.25, 0.0, Pivot),
            (0.289, 0.5, Pivot),
            (0.29, 0.6, Fall),
            (0.29, -0.39, Fall),
            (0.28, -0.4, Rise),
            (0.30, 0.5, Rise),
        ];
        for s in [1.0, -1.0] {
            let mut stage = Pivot;
            for (phi, phid, want) in path {
                stage = fall_back_stage(stage, &FB, s * 0.25, s * phi, s * phid);
                assert_eq!(stage, want, "side {s} phi {phi} phid {phid}");
            }
        }
        // Pivot thrust 0.88 u_to(0.25, −ū_F) = 0.88 · 7.8541 N; Fall 0; Rise u_M*.
        let c = fall_back(&p, 1.6, &FB, Pivot, 0.25, 0.25, 0.0);
        assert!((c.u_m - 0.88 * 7.8541).abs() < 1e-3, "{}", c.u_m);
        assert_eq!(c.u_f, -p.u_F_max);
        assert_eq!(fall_back(&p, 1.6, &FB, Fall, 0.25, 0.27, 3.0).u_m, 0.0);
        let rise = fall_back(&p, 1.6, &FB, Rise, 0.25, 0.26, 5.0);
        assert_eq!(rise.u_m, u_m_star(&p, 1.6, 0.25));
        for stage in [Pivot, Fall, Rise] {
            for u in [5.0, 7.9] {
                let (c, m) = (
                    fall_back(&p, 1.6, &FB, stage, 0.25, 0.26, u),
                    fall_back(&p, 1.6, &FB, stage, -0.25, -0.26, u),
                );
                assert_eq!((m.u_m, m.u_f), (c.u_m, -c.u_f), "{stage:?} u {u}");
            }
        }
    }

    #[test]
    fn ramp_saturates_at_max() {
        assert_eq!(naive_ramp(6.0, 13.0, 0.0, 1.0).u_m, 6.0);
        assert_eq!(naive_ramp(6.0, 13.0, 0.0, 3.0).u_m, 13.0);
        assert_eq!(naive_ramp(6.0, 13.0, 0.0, -1.0).u_m, 0.0);
    }
}
