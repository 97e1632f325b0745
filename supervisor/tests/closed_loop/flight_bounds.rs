//! The mission's flight-quality bounds on the in-process chain, with the default parameters and
//! parameter variations: the full mode sequence; in free flight |φ| never above the lift-off tilt
//! plus 0.02 rad and |φ| ≤ 0.15 rad from 0.5 s after lift-off; lateral excursion ≤ 0.1 m in the
//! 2 s after lift-off; no foot within 2 cm of the ground while airborne (from 0.2 s after
//! lift-off to 0.5 s before the final touchdown); final touchdown |ż| ≤ 0.35 m/s.

use crate::common::*;
use model::flight_quality::{FlightQuality, FlightSample, MissionFigures};
use model::signals::{Law, PlantMode};
use model::turn_back::least_turn_back_excursion;
use supervisor::StatePoint;

/// The mission figures of a chain run.
fn figures(r: &Run, s: &scenario::Scenario) -> MissionFigures {
    let mut q = FlightQuality::new(s.params(), s.step());
    for x in r.samples.iter().filter(|x| x.at == StatePoint::StepStart) {
        q.absorb(&FlightSample {
            t: x.out.t,
            mode: x.out.mode,
            phase: x.dec.phase,
            pose: x.out.pose,
            reference: (x.dec.law == Law::FreeFlight)
                .then_some((x.dec.reference.x[0], x.dec.reference.z[0])),
            u_f: x.act.u_f,
            sat: x.act.sat,
        });
    }
    q.mission()
}

/// Every bound but the lateral excursion (`lateral_excursion_after_liftoff`).
fn mission_within_bounds(sets: &[&str]) -> MissionFigures {
    let s = load("mission", sets);
    let r = run(&s);
    let f = figures(&r, &s);
    println!("{sets:?}: {f:?}");
    assert_eq!(
        r.mode_names(),
        ["L", "ToL", "FF", "SS", "FF", "ToL", "L"],
        "{sets:?}: {:?}",
        r.modes
    );
    assert!(r.mission_done && r.last.mode == PlantMode::L, "{sets:?}");
    let (_, tilt) = f.liftoff.expect("lifts off");
    assert!(f.max_abs_phi_ff <= tilt + 0.02, "{sets:?}: {f:?}");
    assert!(
        f.max_abs_phi_ff_after_half_second <= 0.15,
        "{sets:?}: {f:?}"
    );
    assert!(
        f.min_foot_clearance.expect("airborne") >= 0.02,
        "{sets:?}: {f:?}"
    );
    let (_, zd) = f.final_touchdown.expect("touches down");
    assert!(zd <= 0.35, "{sets:?}: {f:?}");
    f
}

/// The mission's fall-back take-off (`law.fall_back`) lifts off rotating back towards level, so
/// the lateral drift after lift-off stays within 0.1 m.
#[test]
fn lateral_excursion_after_liftoff() {
    for sets in [&[][..], &["vehicle.m=0.88"], &["vehicle.m=0.72"]] {
        let f = mission_within_bounds(sets);
        assert!(f.lateral_excursion_2s <= 0.1, "{sets:?}: {f:?}");
    }
}

/// The lift-off state of the fall-back take-off: the vehicle leaves the ground rotating back
/// towards level (φ̇ < 0 at φ > 0), above the bump's tilt (it never fell back onto it), and
/// the best bang-bang turn-back (model::turn_back, full thrust, brake tilt up to the lift-off
/// tilt + 0.02 rad) from there needs less than 0.1 m.
#[test]
fn lift_off_rotating_back_towards_level() {
    for sets in [&[][..], &["vehicle.m=0.88"], &["vehicle.m=0.72"]] {
        let s = load("mission", sets);
        let r = run(&s);
        let p = s.params();
        let lo = r
            .samples
            .iter()
            .filter(|x| x.at == StatePoint::StepStart)
            .find(|x| x.out.mode == PlantMode::FF)
            .expect("lifts off");
        let least = least_turn_back_excursion(
            &p,
            &s.motor.model(),
            &lo.out.pose,
            lo.out.u_m,
            lo.out.pose.phi.abs() + 0.02,
        );
        let flown = figures(&r, &s).lateral_excursion_2s;
        println!(
            "{sets:?}: lift-off phi {:.4} rad, phid {:.4} rad/s, xd {:.4} m/s; least {least:.4} m, flown {flown:.4} m",
            lo.out.pose.phi, lo.out.pose.phid, lo.out.pose.xd
        );
        assert!(
            lo.out.pose.phi > 0.25 && lo.out.pose.phid < 0.0,
            "{sets:?}: {:?}",
            lo.out.pose
        );
        assert!(least < 0.1, "{sets:?}: {least} vs {flown}");
    }
}

#[test]
fn mission_default_parameters() {
    mission_within_bounds(&[]);
}

#[test]
fn mission_mass_plus_and_minus_ten_percent() {
    mission_within_bounds(&["vehicle.m=0.88"]);
    mission_within_bounds(&["vehicle.m=0.72"]);
}

#[test]
fn mission_other_variations() {
    for sets in [
        &["vehicle.m=0.84"][..],
        &["vehicle.m=0.76"],
        &["vehicle.J=0.0066"],
        &["vehicle.J=0.0054"],
        // Not the P variant: with J_c = 0 the wall impact bounces the vehicle off (W3-P separates
        // at impact) and the mission ends in SING at the wall, with or without the hand-overs.
    ] {
        mission_within_bounds(sets);
    }
}
