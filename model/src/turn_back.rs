//! How far a vehicle that lifts off tilted must drift sideways before it can stop, whatever the
//! free-flight law does: the lateral excursion of the best bang-bang turn-back from a lift-off
//! state, in the free-flight model (1) with the flap force in translation and the motor's lag.
//!
//! At lift-off the thrust pushes the vehicle sideways (u_M sin φ) until the attitude is turned
//! back, and the only torque is the flap's, J φ̈ = −k_τ u_M u_F with |u_F| ≤ ū_F (1). Turning back
//! (u_F of the sign of φ) adds the flap force k_F u_M u_F cos φ in the direction of the drift.
//! The manoeuvre tried here, for each brake tilt φ_b in (0, φ_max]:
//! 1. full thrust command (u_M follows the motor model);
//! 2. full flap towards level until the remaining angle to −φ_b equals the stopping angle
//!    φ̇²/(2 k_τ u_M ū_F / J), then full flap the other way until φ̇ = 0 (time-optimal turn of
//!    the double integrator φ̈ = ±k_τ u_M ū_F / J);
//! 3. φ held at −φ_b with no flap until the lateral velocity is zero.
//!
//! The least excursion over φ_b is what this family of manoeuvres achieves; a law that tracks a
//! smooth reference does no better than the bang-bang limits its flap allows. Pure math.

use crate::dynamics::ff_accel;
use crate::params::{MotorModel, Params};
use crate::signals::Pose;

/// Integration step of the manoeuvre (s).
const DT: f64 = 1e-5;
/// Longest manoeuvre simulated (s).
const HORIZON: f64 = 3.0;

/// Largest |x − x₀| until the vehicle, starting at `pose` with thrust `u_m`, has turned to
/// −sign(φ₀) φ_b and stopped sideways by the manoeuvre of the module docs. `phi_b` > 0.
pub fn turn_back_excursion(
    p: &Params,
    motor: &MotorModel,
    pose: &Pose,
    u_m: f64,
    phi_b: f64,
) -> f64 {
    // Mirror to φ₀ ≥ 0: x, φ and u_F change sign together.
    let side = if pose.phi < 0.0 { -1.0 } else { 1.0 };
    let (mut v, mut phi, mut w) = (side * pose.xd, side * pose.phi, side * pose.phid);
    let (mut x, mut u) = (0.0, u_m);
    let mut far = 0.0f64;
    let mut braking = false;
    let mut held = false;
    let mut t = 0.0;
    while t < HORIZON {
        let authority = p.k_tau() * u * p.u_F_max / p.J;
        if !held && !braking && w < 0.0 && w * w / (2.0 * authority) >= phi + phi_b {
            braking = true;
        }
        let u_f = if held {
            0.0
        } else if braking {
            -p.u_F_max
        } else {
            p.u_F_max
        };
        let [ax, _, aphi] = ff_accel(p, phi, u, u_f);
        v += ax * DT;
        x += v * DT;
        if !held {
            w += aphi * DT;
            phi += w * DT;
            if braking && w >= 0.0 {
                held = true;
                w = 0.0;
            }
        }
        far = far.max(x.abs());
        if held && v <= 0.0 {
            break;
        }
        u = match motor {
            MotorModel::Instant => p.u_M_max,
            m => u + m.rate(p.u_M_max, u) * DT,
        };
        t += DT;
    }
    far
}

/// The least `turn_back_excursion` over brake tilts φ_b in (0, `phi_max`] (20 values).
pub fn least_turn_back_excursion(
    p: &Params,
    motor: &MotorModel,
    pose: &Pose,
    u_m: f64,
    phi_max: f64,
) -> f64 {
    (1..=20)
        .map(|k| turn_back_excursion(p, motor, pose, u_m, phi_max * k as f64 / 20.0))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn liftoff(phi: f64, xd: f64, phid: f64) -> Pose {
        Pose {
            x: -0.0954,
            z: 0.19,
            phi,
            xd,
            zd: 0.02,
            phid,
        }
    }

    #[test]
    fn a_smaller_tilt_drifts_less() {
        let p = Params::default();
        let e = |phi: f64| {
            least_turn_back_excursion(&p, &MotorModel::NOMINAL, &liftoff(phi, 0.0, 0.0), 8.0, 0.2)
        };
        let (a, b, c) = (e(0.05), e(0.15), e(0.25));
        assert!(0.0 < a && a < b && b < c, "{a} {b} {c}");
    }

    #[test]
    fn mirrored_lift_off_drifts_as_far() {
        let p = Params::default();
        let s = liftoff(0.2535, 0.0427, 0.213);
        let m = liftoff(-0.2535, -0.0427, -0.213);
        let (a, b) = (
            least_turn_back_excursion(&p, &MotorModel::NOMINAL, &s, 8.137, 0.2735),
            least_turn_back_excursion(&p, &MotorModel::NOMINAL, &m, 8.137, 0.2735),
        );
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }

    #[test]
    fn a_quarter_radian_lift_off_drifts_more_than_a_decimetre() {
        // The lift-off state of the plain hybrid take-off (mission, κ = 1.3, no fall_back, default
        // parameters): φ = 0.2535 rad, φ̇ = 0.213 rad/s, ẋ = 0.043 m/s, u_M = 8.137 N; the bound
        // allows |φ| ≤ 0.2735 rad.
        let p = Params::default();
        let s = liftoff(0.2535, 0.0427, 0.213);
        let e = least_turn_back_excursion(&p, &MotorModel::NOMINAL, &s, 8.137, 0.2735);
        println!("mission lift-off: {e}");
        assert!(e > 0.12 && e < 0.135, "{e}");
        // The same tilt from rest, and an instant motor at full thrust: still about 0.1 m.
        let rest = liftoff(0.2535, 0.0, 0.0);
        let e = least_turn_back_excursion(&p, &MotorModel::Instant, &rest, p.u_M_max, 0.2735);
        println!("from rest, instant full thrust: {e}");
        assert!(e > 0.095, "{e}");
        // Half the tilt: well inside.
        let half = liftoff(0.125, 0.0427, 0.213);
        let e = least_turn_back_excursion(&p, &MotorModel::NOMINAL, &half, 8.137, 0.145);
        println!("half the tilt: {e}");
        assert!(e < 0.08, "{e}");
    }
}
