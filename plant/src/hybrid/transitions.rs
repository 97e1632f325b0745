//! Mode switches of the hybrid plant: events, impact maps, and the penetration invariant
//! (docs/contact.md).

use super::{foot_sign, free_state, HybridPlant, Layout, Pivot, Trigger, U_M, Y};
use crate::config::GroundModel;
use crate::contact::{self, TouchdownKind, Violation};
use model::dynamics::GroundCoords;
use model::impact;
use model::signals::{Event, EventKind, Foot, PlantMode, Pose, MAX_EVENTS_PER_STEP};

impl HybridPlant {
    /// Records the event at the current time and applies the transition, then the entry checks
    /// (after a wall impact: once the control is resampled at the contact, `resume`).
    pub(super) fn fire(&mut self, trig: Trigger, y: Y) {
        self.fire_now(trig, y);
        if trig == Trigger::Impact && !self.frozen {
            self.paused = true;
            return;
        }
        self.run_entry_checks();
    }

    /// Applies one transition at the current time, then checks the penetration invariant at
    /// the state it produced.
    pub(super) fn fire_now(&mut self, trig: Trigger, y: Y) {
        let pose = self.pose_of(&y);
        self.record(Event {
            kind: trig.kind(),
            t: self.t,
            pose,
        });
        let u_m = y[U_M];
        match trig {
            Trigger::Turn(foot) => self.turn(foot, u_m),
            Trigger::Liftoff => {
                self.y = free_state(&pose, u_m);
                self.enter(PlantMode::FF, Layout::Free);
            }
            Trigger::Overturn => {
                self.y = y;
                self.enter(PlantMode::Fault, self.layout);
            }
            Trigger::Landed => self.land(&y),
            Trigger::Touchdown(_) => self.touchdown(&pose, u_m),
            Trigger::Impact => {
                let w = impact::ff_to_wall(&self.bumper, &pose);
                self.y = [w.beta, w.theta, w.betad, w.thetad, 0.0, 0.0, u_m];
                self.enter(PlantMode::SS, Layout::Wall);
            }
            Trigger::Separation => {
                if self.cfg.end_on.contains(PlantMode::SEP) {
                    self.y = y;
                    self.enter(PlantMode::SEP, Layout::Wall);
                } else {
                    self.y = free_state(&pose, u_m);
                    self.enter(PlantMode::FF, Layout::Free);
                }
            }
            Trigger::Singular => {
                self.y = y;
                self.enter(PlantMode::SING, Layout::Wall);
            }
        }
        self.check_contacts();
    }

    /// The penetration invariant: no foot and no bumper point more than `CONTACT_TOL` below
    /// the ground or beyond the wall, in any mode. A violation ends the run in SING (event
    /// Singular at the current time, the violating state kept) and is kept for `violation()`.
    /// Allocation-free; the message is only formatted by whoever displays the violation.
    pub(super) fn check_contacts(&mut self) {
        if self.violation.is_some() {
            return;
        }
        let pose = self.pose_of(&self.y);
        let Some((point, surface, depth)) =
            contact::penetration(&self.foot, &self.bumper, self.cfg.wall_x, &pose)
        else {
            return;
        };
        self.violation = Some(Violation {
            t: self.t,
            mode: self.mode,
            point,
            surface,
            depth,
        });
        self.record(Event {
            kind: EventKind::Singular,
            t: self.t,
            pose,
        });
        self.enter(PlantMode::SING, self.layout);
    }

    /// L → ToL on `foot`, starting at rest at the rest angle.
    fn turn(&mut self, foot: Foot, u_m: f64) {
        let rest = self.rest_pose;
        let (alpha, height) = self.foot_point(foot, &rest);
        let sign = foot_sign(foot);
        self.pivot = Pivot {
            foot,
            sign,
            height,
            rest_phi: sign * rest.phi,
        };
        let theta = self.foot.geom.theta(sign * rest.phi);
        self.y = [sign * alpha, theta, 0.0, 0.0, 0.0, 0.0, u_m];
        self.enter(PlantMode::ToL, Layout::Pivot);
    }

    /// ToL → L (the other foot reaches its support): plastic with both feet held, every
    /// velocity removed, φ at the rest angle, the pivot where it is at the event state `y`.
    fn land(&mut self, y: &Y) {
        let g = GroundCoords {
            alpha: y[0],
            theta: self.foot.geom.theta(self.pivot.rest_phi),
            alphad: 0.0,
            thetad: 0.0,
        };
        self.rest_pose = self.unmirror(
            self.pivot.sign,
            self.foot.ground_pose(&g, self.pivot.height),
        );
        self.y = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, y[U_M]];
        self.enter(PlantMode::L, Layout::Rest);
    }

    /// FF → ToL or FF → L at the located touchdown (pre-impact free-flight `pose`): a
    /// single-foot impact on the lower foot, or at a level touchdown (both feet on the ground)
    /// the contact the impulses select (`contact::resolve_touchdown`).
    fn touchdown(&mut self, pose: &Pose, u_m: f64) {
        let heights = [
            self.foot_point(Foot::P1, pose).1,
            self.foot_point(Foot::P2, pose).1,
        ];
        let maps = [
            self.foot_impact(Foot::P1, pose),
            self.foot_impact(Foot::P2, pose),
        ];
        match contact::resolve_touchdown(heights, [maps[0].thetad, maps[1].thetad]) {
            TouchdownKind::Pivot(foot) => self.pivot_on(foot, &maps[foot as usize], u_m),
            TouchdownKind::Both => self.land_on_both_feet(pose, u_m),
        }
    }

    /// Single-foot impact map on `foot` (pinned or sliding), in that foot's pivot frame.
    fn foot_impact(&self, foot: Foot, pose: &Pose) -> GroundCoords {
        let pose_m = self.unmirror(foot_sign(foot), *pose);
        match self.cfg.ground {
            GroundModel::Pinned => impact::ff_to_pinned(&self.foot, &pose_m),
            GroundModel::Sliding => impact::ff_to_sliding(&self.foot, &pose_m),
        }
    }

    /// FF → ToL on `foot` with its post-impact coordinates `g` (pivot frame). The pivot is put
    /// on z = 0 (at a level touchdown it may have been up to `CONTACT_TOL` above or below).
    fn pivot_on(&mut self, foot: Foot, g: &GroundCoords, u_m: f64) {
        let sign = foot_sign(foot);
        self.pivot = Pivot {
            foot,
            sign,
            height: 0.0,
            rest_phi: self.rest_angle(foot, sign * g.alpha),
        };
        self.y = [g.alpha, g.theta, g.alphad, g.thetad, 0.0, 0.0, u_m];
        self.enter(PlantMode::ToL, Layout::Pivot);
    }

    /// FF → L through a plastic impact with both feet: the vehicle stops with the pose it had
    /// (x and φ unchanged, z shifted by the lower foot's residual depth, ≤ the event
    /// tolerance, so that foot stands on z = 0). On flat ground the two feet remove the
    /// vertical velocity and the rotation; horizontal velocity is removed too, by the pinned
    /// feet, or in the sliding model because L has no sliding state (docs/contact.md).
    /// Recorded as a Landed event right after the Touchdown.
    fn land_on_both_feet(&mut self, pose: &Pose, u_m: f64) {
        let foot = contact::level_rest_foot(pose.phi);
        let sign = foot_sign(foot);
        let rest = Pose {
            x: pose.x,
            z: pose.z - self.foot_point(foot, pose).1,
            phi: pose.phi,
            xd: 0.0,
            zd: 0.0,
            phid: 0.0,
        };
        self.pivot = Pivot {
            foot,
            sign,
            height: 0.0,
            rest_phi: sign * pose.phi,
        };
        self.rest_pose = rest;
        self.y = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, u_m];
        self.record(Event {
            kind: EventKind::Landed,
            t: self.t,
            pose: rest,
        });
        self.enter(PlantMode::L, Layout::Rest);
    }

    pub(super) fn enter(&mut self, mode: PlantMode, layout: Layout) {
        self.mode = mode;
        self.layout = layout;
        let terminal = matches!(mode, PlantMode::Fault | PlantMode::SING);
        if terminal || self.cfg.end_on.contains(mode) {
            self.frozen = true;
        }
    }

    pub(super) fn record(&mut self, e: Event) {
        self.events_this_step += 1;
        if self.n_events < MAX_EVENTS_PER_STEP {
            self.events[self.n_events] = Some(e);
            self.n_events += 1;
        } else {
            self.dropped_events += 1;
        }
    }
}
