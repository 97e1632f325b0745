//! Contact rules shared by the hybrid plant's modes (docs/contact.md): which contact a
//! touchdown makes, and the penetration invariant that every accepted state must satisfy.
//!
//! Pure geometry and decisions, no I/O and no allocation.

use model::dynamics::{self, ContactModel};
use model::signals::{Foot, PlantMode, Pose};
use std::fmt;

/// Contact tolerance (m). A point at most this far below the ground (or beyond the wall) is on
/// it; both feet within it of the ground at a touchdown make a two-contact (level) touchdown.
/// For the feet of one rigid body, a height tolerance is an angle tolerance as well: the feet
/// differ in height by 2 l cos γ sin φ, so a level touchdown has |φ| ≤ 3.6e-6 rad here.
pub const CONTACT_TOL: f64 = 1e-6;

/// Rate tolerance (rad/s) of a level touchdown: a single-foot impact that would start the
/// pivot turning the other foot up no faster than this is no pivot (both feet stop). Rounding
/// in the impact maps is ~1e-15 rad/s; at 1e-6 rad/s the other foot would rise by
/// (m l² + J_c) ω² / (m g − u_M) ≈ 5e-15 m (u_M = 0), far below `CONTACT_TOL`.
pub const LIFT_RATE_TOL: f64 = 1e-6;

/// A point of the vehicle that can touch the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactPointId {
    /// Landing-gear foot P1 (on the +x side).
    FootP1,
    /// Landing-gear foot P2 (mirror image of P1).
    FootP2,
    /// Wall bumper P1' (on the +x side, outboard of the feet).
    Bumper,
}

impl ContactPointId {
    pub fn name(self) -> &'static str {
        match self {
            ContactPointId::FootP1 => "foot P1",
            ContactPointId::FootP2 => "foot P2",
            ContactPointId::Bumper => "bumper P1'",
        }
    }
}

/// A surface of the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// The flat ground z = 0 (the take-off bump is a rest support only and lies above it).
    Ground,
    /// The wall plane x = ᾱ (on the +x side).
    Wall,
}

/// A point found below the ground or beyond the wall by more than `CONTACT_TOL`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// Simulation time of the state that violates the invariant (s).
    pub t: f64,
    /// Mode the plant was in when the violation was found.
    pub mode: PlantMode,
    pub point: ContactPointId,
    pub surface: Surface,
    /// How far the point is on the wrong side of the surface (m, > `CONTACT_TOL`).
    pub depth: f64,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let side = match self.surface {
            Surface::Ground => "below the ground",
            Surface::Wall => "behind the wall",
        };
        if self.depth >= 1e-3 {
            write!(f, "{} is {:.4} m {side}", self.point.name(), self.depth)?;
        } else {
            write!(f, "{} is {:.3e} m {side}", self.point.name(), self.depth)?;
        }
        write!(f, " (in {})", self.mode.name())
    }
}

impl std::error::Error for Violation {}

/// (x, z) of foot P1 or P2 for a free-flight pose (P2 through the mirror image).
pub fn foot_point(foot_model: &ContactModel, foot: Foot, pose: &Pose) -> (f64, f64) {
    match foot {
        Foot::P1 => foot_model.contact_point(pose),
        Foot::P2 => {
            let (x, z) = foot_model.contact_point(&dynamics::mirror(pose));
            (-x, z)
        }
    }
}

/// The deepest penetration of the pose, if any point is more than `CONTACT_TOL` below the
/// ground or beyond the wall: (point, surface, depth). Checks feet P1, P2 and the bumper P1'
/// against the ground, and against the wall when there is one.
pub fn penetration(
    foot_model: &ContactModel,
    bumper_model: &ContactModel,
    wall_x: Option<f64>,
    pose: &Pose,
) -> Option<(ContactPointId, Surface, f64)> {
    let points = [
        (
            ContactPointId::FootP1,
            foot_point(foot_model, Foot::P1, pose),
        ),
        (
            ContactPointId::FootP2,
            foot_point(foot_model, Foot::P2, pose),
        ),
        (ContactPointId::Bumper, bumper_model.contact_point(pose)),
    ];
    let mut worst: Option<(ContactPointId, Surface, f64)> = None;
    let mut consider = |id, surface, depth: f64| {
        // NaN compares false: a non-finite pose is reported as a violation of its own.
        let deeper = worst.is_none_or(|(_, _, d)| depth > d);
        if (depth > CONTACT_TOL || depth.is_nan()) && deeper {
            worst = Some((id, surface, depth));
        }
    };
    for (id, (x, z)) in points {
        consider(id, Surface::Ground, -z);
        if let Some(wall) = wall_x {
            consider(id, Surface::Wall, x - wall);
        }
    }
    worst
}

/// How a touchdown from free flight continues.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TouchdownKind {
    /// One foot takes the impact and the vehicle pivots on it (FF → ToL).
    Pivot(Foot),
    /// Both feet take the impact and stop (FF → L, plastic two-contact impact).
    Both,
}

/// Decides a touchdown at the located instant.
///
/// * `heights`: z of P1 and P2. If either is above `CONTACT_TOL`, the touchdown is a
///   single-foot one on the lower foot (the one that reached the ground).
/// * Otherwise both feet are on the ground (a level touchdown). `lift_rate[i]` is θ̇⁺ of the
///   single-foot impact map on foot i, in that foot's pivot frame: > 0 means that impact alone
///   turns the other foot up, away from the ground (its normal impulse would be tensile in the
///   two-contact impact). A foot whose lift rate exceeds `LIFT_RATE_TOL` pivots; if both do,
///   the faster one, and an exact tie is a two-contact landing; if neither does, both feet stop.
///
/// The rule is mirror-symmetric: swapping the feet (and their numbers) swaps the answer.
pub fn resolve_touchdown(heights: [f64; 2], lift_rate: [f64; 2]) -> TouchdownKind {
    let [z1, z2] = heights;
    if z1.max(z2) > CONTACT_TOL {
        return TouchdownKind::Pivot(if z2 < z1 { Foot::P2 } else { Foot::P1 });
    }
    let [r1, r2] = lift_rate;
    match (r1 > LIFT_RATE_TOL, r2 > LIFT_RATE_TOL) {
        (false, false) => TouchdownKind::Both,
        (true, false) => TouchdownKind::Pivot(Foot::P1),
        (false, true) => TouchdownKind::Pivot(Foot::P2),
        (true, true) if r1 > r2 => TouchdownKind::Pivot(Foot::P1),
        (true, true) if r2 > r1 => TouchdownKind::Pivot(Foot::P2),
        (true, true) => TouchdownKind::Both,
    }
}

/// The foot that carries the label of the pivot in L after a two-contact landing: the lower one
/// by geometry (P1 for φ > 0, P2 for φ < 0), P1 when the vehicle is exactly level (φ = ±0), the
/// same rule as an "Lb" start.
pub fn level_rest_foot(phi: f64) -> Foot {
    if phi >= 0.0 {
        Foot::P1
    } else {
        Foot::P2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::params::{Params, Variant};

    #[test]
    fn a_foot_above_the_tolerance_makes_a_single_foot_touchdown_on_the_lower_foot() {
        let r = [-1.0, -1.0];
        assert_eq!(
            resolve_touchdown([0.0, 2e-6], r),
            TouchdownKind::Pivot(Foot::P1)
        );
        assert_eq!(
            resolve_touchdown([2e-6, 0.0], r),
            TouchdownKind::Pivot(Foot::P2)
        );
        // The lower foot pivots even when its impact would not lift the other one.
        assert_eq!(
            resolve_touchdown([-1e-13, 5e-3], [-3.0, 3.0]),
            TouchdownKind::Pivot(Foot::P1)
        );
    }

    #[test]
    fn a_level_touchdown_is_decided_by_the_impulses_not_by_rounding() {
        // Both feet within the tolerance: the heights' order does not matter.
        for heights in [[0.0, 1e-9], [1e-9, 0.0], [-1e-13, 0.0], [0.0, 0.0]] {
            assert_eq!(
                resolve_touchdown(heights, [-0.5, -0.5]),
                TouchdownKind::Both
            );
            assert_eq!(
                resolve_touchdown(heights, [1e-15, -1e-15]),
                TouchdownKind::Both
            );
            assert_eq!(
                resolve_touchdown(heights, [0.9, -2.0]),
                TouchdownKind::Pivot(Foot::P1)
            );
            assert_eq!(
                resolve_touchdown(heights, [-2.0, 0.9]),
                TouchdownKind::Pivot(Foot::P2)
            );
            assert_eq!(
                resolve_touchdown(heights, [0.2, 0.3]),
                TouchdownKind::Pivot(Foot::P2)
            );
            assert_eq!(resolve_touchdown(heights, [0.3, 0.3]), TouchdownKind::Both);
        }
    }

    #[test]
    fn resolving_is_mirror_symmetric() {
        let swap = |k| match k {
            TouchdownKind::Pivot(Foot::P1) => TouchdownKind::Pivot(Foot::P2),
            TouchdownKind::Pivot(Foot::P2) => TouchdownKind::Pivot(Foot::P1),
            TouchdownKind::Both => TouchdownKind::Both,
        };
        let hs = [0.0, 1e-7, 1e-6, 1.5e-6, 1e-3];
        let rs = [-1.0, 0.0, 1e-6, 2e-6, 0.5];
        for &a in &hs {
            for &b in &hs {
                for &r1 in &rs {
                    for &r2 in &rs {
                        let k = resolve_touchdown([a, b], [r1, r2]);
                        if !(a == b && a > CONTACT_TOL) {
                            // Exactly equal heights above the tolerance cannot come from a
                            // touchdown (one of them fired); they resolve to P1 by convention.
                            assert_eq!(swap(k), resolve_touchdown([b, a], [r2, r1]));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn penetration_names_the_deepest_point() {
        let p = Params::default();
        let foot = ContactModel::foot(&p, Variant::C);
        let bumper = ContactModel::bumper(&p, Variant::C);
        let g = p.foot_geom();
        // Level, both feet exactly on the ground.
        let level = Pose {
            z: g.l * g.gamma.sin(),
            ..Pose::default()
        };
        assert_eq!(penetration(&foot, &bumper, None, &level), None);
        // Within the tolerance.
        let z = level.z - 0.9e-6;
        assert_eq!(
            penetration(&foot, &bumper, None, &Pose { z, ..level }),
            None
        );
        // Tilted towards −x: P2 is the lower foot.
        let tilted = Pose { phi: -0.1, ..level };
        let (id, s, d) = penetration(&foot, &bumper, None, &tilted).unwrap();
        assert_eq!((id, s), (ContactPointId::FootP2, Surface::Ground));
        let want = g.l * ((g.gamma + 0.1).sin() - g.gamma.sin());
        assert!((d - want).abs() < 1e-15, "{d} vs {want}");
        // The bumper is the outermost point on the +x side at φ = 0.
        let (bx, _) = bumper.contact_point(&Pose {
            z: 1.0,
            ..Pose::default()
        });
        let at_wall = Pose {
            z: 1.0,
            x: 0.01 - bx,
            ..Pose::default()
        };
        let (id, s, d) = penetration(&foot, &bumper, Some(0.0), &at_wall).unwrap();
        assert_eq!((id, s), (ContactPointId::Bumper, Surface::Wall));
        assert!((d - 0.01).abs() < 1e-12);
        let nan = Pose {
            z: f64::NAN,
            ..level
        };
        assert!(penetration(&foot, &bumper, None, &nan).is_some());
    }

    #[test]
    fn the_violation_message_names_point_depth_and_mode() {
        let v = Violation {
            t: 0.5,
            mode: PlantMode::ToL,
            point: ContactPointId::FootP2,
            surface: Surface::Ground,
            depth: 0.0123,
        };
        assert_eq!(
            v.to_string(),
            "foot P2 is 0.0123 m below the ground (in ToL)"
        );
        let w = Violation {
            point: ContactPointId::Bumper,
            surface: Surface::Wall,
            depth: 2.5e-5,
            mode: PlantMode::FF,
            ..v
        };
        assert_eq!(
            w.to_string(),
            "bumper P1' is 2.500e-5 m behind the wall (in FF)"
        );
    }
}
