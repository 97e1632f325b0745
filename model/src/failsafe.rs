//! Failsafe (a peer is dead, or the chain silent past the watchdog): the flap levels the attitude
//! (φ → 0) while the thrust holds a vertical speed, ż_des = 0 for [`FAILSAFE_HOLD`] s and then
//! −[`FAILSAFE_DESCENT`] m/s: u_M = m (g + K_V (ż_des − ż)) / cos φ, K_V = 4 s⁻¹, cos φ no less
//! than 0.2, saturated to [0, ū_M]; inputs off once a foot is on the ground. The thrust is hover
//! thrust only once the vehicle is level at ż_des: engaged in a climb it brakes with less (none
//! from ż ≥ g/K_V when level), engaged while sinking faster than ż_des it gives more. A pure
//! function of the pose and of the time since it engaged, so that the plant runs it without the
//! controller, and the controller's own failsafe law is the same one.
//!
//! With it the two helpers the controller's laws share with it: the attitude loop through the
//! flap ([`attitude_flap`]) and the heights of the feet ([`foot_heights`]).

use crate::params::Params;
use crate::signals::Pose;

/// Attitude loop through the flap, J φ̈ = −k_τ u_M u_F of (1):
/// u_F = −J [φ̈_ff + k_φ (φ_des − φ) + k_φ̇ (φ̇_ff − φ̇)]/(k_τ u_M); 0 without thrust (Property 2).
pub fn attitude_flap(
    p: &Params,
    u_m: f64,
    phi_des: f64,
    pose: &Pose,
    ff: (f64, f64),
    k_phi: f64,
    k_phid: f64,
) -> f64 {
    if u_m <= 1e-6 {
        return 0.0;
    }
    let phidd = ff.1 + k_phi * (phi_des - pose.phi) + k_phid * (ff.0 - pose.phid);
    -p.J * phidd / (p.k_tau() * u_m)
}

/// Heights of the feet P1 and P2 above the ground z = 0:
/// z_P1 = z − l sin(φ+γ), z_P2 = z − l sin(γ−φ).
pub fn foot_heights(p: &Params, pose: &Pose) -> (f64, f64) {
    let f = p.foot_geom();
    (
        pose.z - f.l * (pose.phi + f.gamma).sin(),
        pose.z - f.l * (f.gamma - pose.phi).sin(),
    )
}

/// Seconds during which the failsafe holds a vertical speed of 0 (it brakes to a hover) before
/// the descent starts.
pub const FAILSAFE_HOLD: f64 = 1.0;
/// Descent speed after the hold (m/s).
pub const FAILSAFE_DESCENT: f64 = 0.3;
/// Vertical-speed gain (1/s) and attitude gains.
const K_V: f64 = 4.0;
const K_PHI: f64 = 100.0;
const K_PHID: f64 = 20.0;
/// A foot this close to the ground counts as down (m).
const GROUND_TOL: f64 = 1e-3;

/// (u_M, u_F) of the failsafe, `t_since` seconds after it engaged, saturated.
pub fn failsafe(p: &Params, pose: &Pose, t_since: f64) -> (f64, f64) {
    let (h1, h2) = foot_heights(p, pose);
    if h1.min(h2) <= GROUND_TOL {
        return (0.0, 0.0);
    }
    let zd_des = if t_since < FAILSAFE_HOLD {
        0.0
    } else {
        -FAILSAFE_DESCENT
    };
    let t_z = p.m * (p.g + K_V * (zd_des - pose.zd));
    let u_m = p.clamp_thrust(t_z / pose.phi.cos().max(0.2));
    let u_f = attitude_flap(p, u_m, 0.0, pose, (0.0, 0.0), K_PHI, K_PHID);
    (u_m, p.clamp_flap(u_f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_hover_at_weight() {
        let p = Params::default();
        let (u_m, u_f) = failsafe(
            &p,
            &Pose {
                z: 1.0,
                ..Pose::default()
            },
            0.0,
        );
        assert!((u_m - p.weight()).abs() < 1e-12 && u_f == 0.0);
    }

    #[test]
    fn levels_a_tilted_vehicle_and_descends_later() {
        let p = Params::default();
        let pose = Pose {
            z: 1.0,
            phi: 0.2,
            ..Pose::default()
        };
        let (_, u_f) = failsafe(&p, &pose, 0.0);
        assert!(u_f > 0.0, "φ > 0 needs φ̈ < 0, i.e. u_F > 0");
        let (u_m, _) = failsafe(
            &p,
            &Pose {
                z: 1.0,
                ..Pose::default()
            },
            2.0,
        );
        assert!(u_m < p.weight());
    }

    #[test]
    fn off_on_the_ground() {
        let p = Params::default();
        assert_eq!(
            failsafe(
                &p,
                &Pose {
                    z: 0.16,
                    ..Pose::default()
                },
                5.0
            ),
            (0.0, 0.0)
        );
    }
}
