//! Mode estimate from the paper's guards (II-G), with docs/model.md's fix that ToL is *exactly one*
//! foot on the ground (guard 2 used ∨, which overlaps guard 1):
//! 1) L ⇔ P1 ∈ C_h ∧ P2 ∈ C_h ∧ F_Z < 0;  2) ToL ⇔ (P1 ∈ C_h ⊕ P2 ∈ C_h) ∧ F_Z < 0;
//! 3) SS ⇔ P1' ∈ C_v ∧ (F_X > 0, or N > 0 with guard = "N");  4) FF otherwise.
//!
//! With guard = "N" the ground guard is likewise the reaction N_g > 0 instead of F_Z < 0.
//! Contacts are decided from the reported pose and the scenario's geometry.

use model::params::{ContactGeom, Guard, Params};
use model::signals::{PlantMode, PlantOutput, Pose};

/// A point this close to a surface counts as touching it (m): the paper's tolerance, which the
/// guards' filter falls back to with exact sensors.
pub const CONTACT_TOL: f64 = scenario::imperfect::PAPER_CONTACT_TOL;
/// Horizontal half-width of the take-off bump that P2 rests on (m).
pub const BUMP_HALF_WIDTH: f64 = 0.05;

/// The surfaces the vehicle can touch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    pub foot: ContactGeom,
    pub bumper: ContactGeom,
    /// The wall x = wall_x on the +x side, if any.
    pub wall_x: Option<f64>,
    /// Top (x, z) of the bump P2 rests on in a tilted "Lb" start, if any.
    pub bump: Option<(f64, f64)>,
    pub guard: Guard,
    /// A point touches a surface once within `contact_in` of it, and leaves it once farther
    /// than `contact_out` (hysteresis for a measured pose; both CONTACT_TOL for the exact one).
    pub contact_in: f64,
    pub contact_out: f64,
}

/// Which contacts hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Contacts {
    pub p1_ground: bool,
    pub p2_ground: bool,
    pub bumper_wall: bool,
}

/// The contacts of a measured pose, with hysteresis and confirmation (`[guards]`): a point
/// that does not touch starts touching once within `contact_in` for `confirm` States in a row;
/// one that touches stops once beyond `contact_out` for `confirm` States in a row. With
/// `confirm` = 0 and both distances CONTACT_TOL this is [`World::contacts`], the paper's.
#[derive(Clone, Debug, Default)]
pub struct ContactFilter {
    held: Option<Contacts>,
    /// Consecutive States against the held contact, per point (p1, p2, bumper).
    against: [u32; 3],
    confirm: u32,
}

impl ContactFilter {
    pub fn new(confirm_steps: u32) -> ContactFilter {
        ContactFilter {
            confirm: confirm_steps,
            ..ContactFilter::default()
        }
    }

    /// The contacts after one more State at `pose`.
    pub fn update(&mut self, w: &World, pose: &Pose) -> Contacts {
        let Some(held) = self.held else {
            // The first State: a point within contact_out touches.
            let first = w.contacts_within(pose, w.contact_out);
            self.held = Some(first);
            return first;
        };
        let inside = w.contacts_within(pose, w.contact_in);
        let within_out = w.contacts_within(pose, w.contact_out);
        let mut next = held;
        let points = [
            (held.p1_ground, inside.p1_ground, within_out.p1_ground),
            (held.p2_ground, inside.p2_ground, within_out.p2_ground),
            (held.bumper_wall, inside.bumper_wall, within_out.bumper_wall),
        ];
        let mut flipped = [false; 3];
        for (i, (was, enter, stay)) in points.into_iter().enumerate() {
            let against = if was { !stay } else { enter };
            self.against[i] = if against { self.against[i] + 1 } else { 0 };
            if against && self.against[i] >= self.confirm.max(1) {
                self.against[i] = 0;
                flipped[i] = true;
            }
        }
        next.p1_ground ^= flipped[0];
        next.p2_ground ^= flipped[1];
        next.bumper_wall ^= flipped[2];
        self.held = Some(next);
        next
    }
}

/// Positions of the feet P1 = (x + l cos(φ+γ), z − l sin(φ+γ)), P2 = (x − l cos(γ−φ), z − l sin(γ−φ))
/// and of the bumper P1' (section 1).
pub fn points(w: &World, pose: &Pose) -> [(f64, f64); 3] {
    let f = &w.foot;
    let b = &w.bumper;
    let p1 = (
        pose.x + f.l * (pose.phi + f.gamma).cos(),
        pose.z - f.l * (pose.phi + f.gamma).sin(),
    );
    let p2 = (
        pose.x - f.l * (f.gamma - pose.phi).cos(),
        pose.z - f.l * (f.gamma - pose.phi).sin(),
    );
    let bumper = (
        pose.x + b.l * (pose.phi + b.gamma).cos(),
        pose.z - b.l * (pose.phi + b.gamma).sin(),
    );
    [p1, p2, bumper]
}

impl World {
    /// Position of P2 when the vehicle rests with P1 at (alpha, 0) and attitude φ > 0 (the bump top).
    pub fn bump_under_p2(foot: &ContactGeom, alpha: f64, phi: f64) -> (f64, f64) {
        let theta = phi + foot.gamma;
        let pose = Pose {
            x: alpha - foot.l * theta.cos(),
            z: foot.l * theta.sin(),
            phi,
            ..Pose::default()
        };
        (
            pose.x - foot.l * (foot.gamma - phi).cos(),
            pose.z - foot.l * (foot.gamma - phi).sin(),
        )
    }

    pub fn new(p: &Params, wall_x: Option<f64>, bump: Option<(f64, f64)>, guard: Guard) -> World {
        World {
            foot: p.foot_geom(),
            bumper: p.bumper_geom(),
            wall_x,
            bump,
            guard,
            contact_in: CONTACT_TOL,
            contact_out: CONTACT_TOL,
        }
    }

    /// The same world with the contact hysteresis [`contact_in`](Self::contact_in),
    /// [`contact_out`](Self::contact_out).
    pub fn with_contact_band(self, contact_in: f64, contact_out: f64) -> World {
        World {
            contact_in,
            contact_out,
            ..self
        }
    }

    fn on_bump(&self, pt: (f64, f64), tol: f64) -> bool {
        self.bump
            .is_some_and(|(bx, bz)| (pt.0 - bx).abs() <= BUMP_HALF_WIDTH && pt.1 <= bz + tol)
    }

    /// Which contacts the pose shows, judged against `tol` (m).
    pub fn contacts_within(&self, pose: &Pose, tol: f64) -> Contacts {
        let [p1, p2, bumper] = points(self, pose);
        Contacts {
            p1_ground: p1.1 <= tol || self.on_bump(p1, tol),
            p2_ground: p2.1 <= tol || self.on_bump(p2, tol),
            bumper_wall: self.wall_x.is_some_and(|wx| bumper.0 >= wx - tol),
        }
    }

    /// Which contacts the exact pose shows (the paper's tolerance).
    pub fn contacts(&self, pose: &Pose) -> Contacts {
        self.contacts_within(pose, CONTACT_TOL)
    }

    /// The active wall guard: F_X (paper) or N (reaction).
    pub fn wall_guard(&self, s: &PlantOutput) -> f64 {
        match self.guard {
            Guard::Paper => s.f_x,
            Guard::Reaction => s.n_wall,
        }
    }

    /// The active ground guard: pressed onto the ground if F_Z < 0 (paper) or N_g > 0 (reaction).
    pub fn pressed_on_ground(&self, s: &PlantOutput) -> bool {
        match self.guard {
            Guard::Paper => s.f_z < 0.0,
            Guard::Reaction => s.n_ground > 0.0,
        }
    }

    /// Guards 1)-4) (continuous modes only; Fault, SEP and SING are the supervisor's latches).
    pub fn estimate(&self, s: &PlantOutput, c: &Contacts) -> PlantMode {
        let pressed = self.pressed_on_ground(s);
        if c.p1_ground && c.p2_ground && pressed {
            PlantMode::L
        } else if (c.p1_ground ^ c.p2_ground) && pressed {
            PlantMode::ToL
        } else if c.bumper_wall && self.wall_guard(s) > 0.0 {
            PlantMode::SS
        } else {
            PlantMode::FF
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        let p = Params::default();
        let foot = p.foot_geom();
        World::new(
            &p,
            Some(0.0),
            Some(World::bump_under_p2(&foot, 0.0, 0.25)),
            Guard::Paper,
        )
    }

    #[test]
    fn tilted_rest_on_bump_is_landed() {
        let w = world();
        let f = w.foot;
        let theta = 0.25 + f.gamma;
        let pose = Pose {
            x: -f.l * theta.cos(),
            z: f.l * theta.sin(),
            phi: 0.25,
            ..Pose::default()
        };
        let s = PlantOutput {
            pose,
            f_z: -7.8,
            ..PlantOutput::default()
        };
        let c = w.contacts(&pose);
        assert!(c.p1_ground && c.p2_ground);
        assert_eq!(w.estimate(&s, &c), PlantMode::L);
        let (_, bz) = w.bump.unwrap();
        assert!(
            (bz - 0.0693).abs() < 1e-3,
            "docs/model.md: 6.9 cm bump, got {bz}"
        );
    }

    #[test]
    fn one_foot_is_tol_and_thrust_makes_ff() {
        let w = world();
        let f = w.foot;
        let theta = 0.4 + f.gamma;
        let pose = Pose {
            x: -f.l * theta.cos(),
            z: f.l * theta.sin(),
            phi: 0.4,
            ..Pose::default()
        };
        let c = w.contacts(&pose);
        assert!(c.p1_ground && !c.p2_ground);
        let mut s = PlantOutput {
            pose,
            f_z: -1.0,
            ..PlantOutput::default()
        };
        assert_eq!(w.estimate(&s, &c), PlantMode::ToL);
        s.f_z = 0.0;
        assert_eq!(w.estimate(&s, &c), PlantMode::FF);
    }
}
