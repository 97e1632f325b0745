//! Property tests of the plant's contact rules (docs/contact.md), the plant alone: level and
//! near-level landings over a deterministic grid, and the penetration invariant.
//!
//! Grid: φ ∈ {0, ±1e-15, ±1e-12, ±1e-9, ±1e-6, ±1e-3}, lateral velocity ẋ ∈ {−0.3 … 0.3} m/s,
//! descent speed v ∈ {0, 0.25, 0.5, 1} m/s with the lower foot released at 0 or 2 mm above
//! the ground (v = 0 at 0 mm: released at touchdown height at rest), variants P and C, inputs
//! off or a thrust of 0.6 m g (below the weight), pinned ground; a sliding-ground subset.
//!
//! Asserted for every run:
//! * it ends in L and stays there, with no Fault, no SING, no violation;
//! * after every step no foot and no bumper point is below the ground by more than 1e-6 m
//!   (the plant's own invariant checks every sub-step);
//! * a two-contact landing (Touchdown and Landed at the same instant) leaves φ equal to its
//!   initial value in every output, and happens exactly when the impulses say both feet stay
//!   down;
//! * a pivot landing never raises |φ| above |φ0| + Δ, where Δ is the rise the energy allows:
//!   the kinetic energy the foot impact leaves turning the other foot up, spent against the
//!   pivot potential W(θ) = m g l sin θ − l cos γ u_M θ (gravity and the constant thrust torque
//!   about the foot, u_F = 0), from θ = γ + |φ0| (W is concave, so the highest start gives
//!   the largest rise for a given energy; a pivot starts within ±|φ0| of level). Pinned: ½ (m l² + J_c) θ̇⁺² with θ̇⁺ from the
//!   angular momentum about the foot (0 when θ̇⁺ ≤ 0: the net torque about a foot at φ ≈ 0
//!   is l cos γ (u_M − m g) < 0, so the pivot only turns down). Sliding: the whole pre-impact
//!   kinetic energy (inputs off, friction only takes energy away);
//! * mirror symmetry: (φ, ẋ) and (−φ, −ẋ) give the same event times and mirrored poses.

use model::dynamics::{self, ContactModel};
use model::params::{Params, Variant};
use model::signals::{Event, EventKind, Foot, PlantMode, Pose};
use plant::contact::{ContactPointId, Surface, CONTACT_TOL};
use plant::{GroundModel, HybridPlant, InitialCondition, InitialState, ModeSet, PlantConfig};

const H: f64 = 1e-3;
const PHIS: [f64; 11] = [
    0.0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3,
];
const XDS: [f64; 5] = [-0.3, -0.15, 0.0, 0.15, 0.3];
const DESCENTS: [f64; 4] = [0.0, 0.25, 0.5, 1.0];
const DROPS: [f64; 2] = [0.0, 0.002];
/// Time in L after the landing that the run goes on for, to check L holds.
const AFTER_LANDING: f64 = 0.2;
const HORIZON: f64 = 3.0;

#[derive(Clone, Copy, Debug)]
struct Case {
    phi: f64,
    xd: f64,
    descent: f64,
    drop: f64,
    variant: Variant,
    thrust: f64,
    ground: GroundModel,
}

struct Outcome {
    events: Vec<Event>,
    modes: Vec<PlantMode>,
    max_abs_phi: f64,
    phi_unchanged: bool,
    last_pivot: Foot,
    last_phi: f64,
    two_contact: bool,
}

fn foot_heights(foot: &ContactModel, pose: &Pose) -> [f64; 2] {
    let z1 = foot.contact_point(pose).1;
    let z2 = foot.contact_point(&dynamics::mirror(pose)).1;
    [z1, z2]
}

fn lowest_point(foot: &ContactModel, bumper: &ContactModel, pose: &Pose) -> f64 {
    let [z1, z2] = foot_heights(foot, pose);
    z1.min(z2).min(bumper.contact_point(pose).1)
}

fn initial_pose(c: &Case) -> Pose {
    let g = Params::default().foot_geom();
    Pose {
        x: 0.0,
        // The lower foot (θ = γ + |φ|) exactly `drop` above the ground, the other one higher.
        z: c.drop + g.l * (g.gamma + c.phi.abs()).sin(),
        phi: c.phi,
        xd: c.xd,
        zd: -c.descent,
        phid: 0.0,
    }
}

fn run_case(c: &Case) -> Outcome {
    let p = Params::default();
    let cfg = PlantConfig {
        variant: c.variant,
        ground: c.ground,
        end_on: ModeSet::EMPTY,
        ..PlantConfig::default()
    };
    let init = InitialState {
        condition: InitialCondition::Free {
            pose: initial_pose(c),
            foot_height: None,
        },
        u_m: c.thrust,
        t0: 0.0,
    };
    let mut plant = HybridPlant::new(cfg, init).unwrap_or_else(|e| panic!("{c:?}: {e}"));
    let foot = ContactModel::foot(&p, c.variant);
    let bumper = ContactModel::bumper(&p, c.variant);
    let mut out = Outcome {
        events: Vec::new(),
        modes: vec![plant.mode()],
        max_abs_phi: c.phi.abs(),
        phi_unchanged: true,
        last_pivot: Foot::P1,
        last_phi: c.phi,
        two_contact: false,
    };
    let mut landed_at: Option<f64> = None;
    let steps = (HORIZON / H).round() as usize;
    for _ in 0..steps {
        plant.step(c.thrust, 0.0, H);
        let o = plant.output();
        out.events
            .extend(o.events.iter().take(o.n_events as usize).flatten());
        if out.modes.last() != Some(&o.mode) {
            out.modes.push(o.mode);
        }
        assert!(
            plant.violation().is_none(),
            "{c:?}: {}",
            plant.violation().unwrap()
        );
        assert!(
            !matches!(o.mode, PlantMode::SING | PlantMode::Fault),
            "{c:?}: mode {:?}, events {:?}",
            o.mode,
            out.events
        );
        let low = lowest_point(&foot, &bumper, &o.pose);
        assert!(
            low >= -CONTACT_TOL,
            "{c:?}: a point {low:e} m below the ground at t = {}",
            o.t
        );
        out.max_abs_phi = out.max_abs_phi.max(o.pose.phi.abs());
        // Numeric equality: free flight turns φ = −0.0 into +0.0 (−0.0 + 0.0 φ̇ dt).
        out.phi_unchanged &= o.pose.phi == c.phi;
        out.last_pivot = o.pivot;
        out.last_phi = o.pose.phi;
        if o.mode == PlantMode::L {
            let t_l = *landed_at.get_or_insert(o.t);
            if o.t - t_l >= AFTER_LANDING {
                break;
            }
        } else {
            assert!(
                landed_at.is_none(),
                "{c:?}: left L at {}: {:?}",
                o.t,
                out.modes
            );
        }
    }
    assert_eq!(
        out.modes.last(),
        Some(&PlantMode::L),
        "{c:?}: {:?}",
        out.modes
    );
    out
}

/// Energy bound on a pivot's rise: the Δ ≥ 0 with W(θs + Δ) − W(θs) = ke, θs = γ + |φ0|
/// (the rise up to W's peak, where m g l cos θ = l cos γ u_M, if ke reaches it).
fn allowed_rise(c: &Case, ke: f64) -> f64 {
    let p = Params::default();
    let g = p.foot_geom();
    let w = |th: f64| p.weight() * g.l * th.sin() - g.l * g.gamma.cos() * c.thrust * th;
    let ts = g.gamma + c.phi.abs();
    let peak = (c.thrust * g.gamma.cos() / p.weight())
        .acos()
        .min(std::f64::consts::FRAC_PI_2);
    if w(peak) - w(ts) <= ke {
        return peak - ts;
    }
    let (mut lo, mut hi) = (ts, peak);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if w(mid) - w(ts) < ke {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi - ts
}

/// Does the two-contact impact hold (both normal impulses compressive)? From the pre-impact
/// velocity at φ = 0, independent of the plant: pinned, |ẋ| tan γ ≤ −ż; sliding, always.
/// None near the boundary, where either answer is right.
fn expect_two_contact(c: &Case, td: &Pose) -> Option<bool> {
    if c.ground == GroundModel::Sliding {
        return Some(true);
    }
    let g = Params::default().foot_geom();
    let margin = -td.zd - td.xd.abs() * g.gamma.tan();
    if margin.abs() < 1e-3 {
        None
    } else {
        Some(margin >= 0.0)
    }
}

fn check_case(c: &Case) -> Outcome {
    let p = Params::default();
    let mut out = run_case(c);
    let td = out
        .events
        .iter()
        .find(|e| e.kind == EventKind::Touchdown)
        .unwrap_or_else(|| panic!("{c:?}: no touchdown: {:?}", out.events));
    let kinds: Vec<EventKind> = out.events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        vec![EventKind::Touchdown, EventKind::Landed],
        "{c:?}"
    );
    // Both feet stop at the touchdown instant; a pivot lands later (possibly within the same
    // step, so the per-step modes may skip ToL).
    let two_contact = out.events[1].t == td.t;
    out.two_contact = two_contact;
    let level = c.phi.abs() <= 1e-6;
    if level {
        if let Some(want) = expect_two_contact(c, &td.pose) {
            assert_eq!(
                two_contact, want,
                "{c:?}: touchdown {:?}, modes {:?}",
                td.pose, out.modes
            );
        }
    } else {
        assert!(
            !two_contact,
            "{c:?}: a 1e-3 rad touchdown is a single-foot one"
        );
    }
    if two_contact {
        let landed = out.events[1];
        assert_eq!(out.modes, vec![PlantMode::FF, PlantMode::L], "{c:?}");
        assert!(
            out.phi_unchanged,
            "{c:?}: φ changed in a two-contact landing"
        );
        assert_eq!(landed.pose.x, td.pose.x, "{c:?}");
        assert!((landed.pose.z - td.pose.z).abs() < 1e-12, "{c:?}");
        let want_foot = if c.phi >= 0.0 { Foot::P1 } else { Foot::P2 };
        assert_eq!(out.last_pivot, want_foot, "{c:?}");
    } else {
        assert!(
            out.modes == vec![PlantMode::FF, PlantMode::ToL, PlantMode::L]
                || out.modes == vec![PlantMode::FF, PlantMode::L],
            "{c:?}: {:?}",
            out.modes
        );
        let ke = match c.ground {
            GroundModel::Sliding => 0.5 * p.m * (td.pose.xd.powi(2) + td.pose.zd.powi(2)),
            GroundModel::Pinned => {
                // θ̇⁺ about the pivot foot, in its frame (mirror for P2): angular momentum
                // about the foot, J_c φ̇ + m l (sin θ ẋ + cos θ ż), over m l² + J_c.
                let g = p.foot_geom();
                let j_c = c.variant.j_c(&p);
                let pose = match out.last_pivot {
                    Foot::P1 => td.pose,
                    Foot::P2 => dynamics::mirror(&td.pose),
                };
                let (s, co) = g.theta(pose.phi).sin_cos();
                let inertia = p.m * g.l * g.l + j_c;
                let w = (j_c * pose.phid + p.m * g.l * (s * pose.xd + co * pose.zd)) / inertia;
                0.5 * inertia * w.max(0.0).powi(2)
            }
        };
        // 1e-9 rad: RK4's energy error over the pivot (measured ~1e-12).
        let bound = c.phi.abs() + allowed_rise(c, ke) + 1e-9;
        let rise = allowed_rise(c, ke);
        if rise > 0.0 {
            let used = (out.max_abs_phi - c.phi.abs()) / rise;
            USED.with(|m| m.set(m.get().max(used)));
        }
        assert!(
            out.max_abs_phi <= bound,
            "{c:?}: |φ| reached {} > {bound}",
            out.max_abs_phi
        );
        // A pivot lands flat.
        assert!(
            out.last_phi.abs() < 1e-12,
            "{c:?}: rests at φ = {}",
            out.last_phi
        );
        if !level {
            let lower = if c.phi > 0.0 { Foot::P1 } else { Foot::P2 };
            assert_eq!(out.last_pivot, lower, "{c:?}: the lower foot pivots");
        }
    }
    out
}

thread_local! {
    /// Largest share of the energy-allowed rise a pivot used, over the runs of a test.
    static USED: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

fn mirrored(c: &Case) -> Case {
    Case {
        phi: -c.phi,
        xd: -c.xd,
        ..*c
    }
}

fn grid(variant: Variant, thrust: f64, ground: GroundModel) -> Vec<Case> {
    let mut cases = Vec::new();
    for &phi in &PHIS {
        for &xd in &XDS {
            for &descent in &DESCENTS {
                for &drop in &DROPS {
                    cases.push(Case {
                        phi,
                        xd,
                        descent,
                        drop,
                        variant,
                        thrust,
                        ground,
                    });
                }
            }
        }
    }
    cases
}

fn check_grid(cases: &[Case]) -> (usize, usize) {
    let mut two = 0;
    for c in cases {
        let out = check_case(c);
        if out.two_contact {
            two += 1;
        }
        // Mirror symmetry (each pair once, φ > 0 or φ = +0 with ẋ > 0).
        let first = c.phi > 0.0 || (c.phi.to_bits() == 0 && c.xd > 0.0);
        if first {
            let m = check_case(&mirrored(c));
            assert_eq!(out.modes, m.modes, "{c:?}");
            for (a, b) in out.events.iter().zip(&m.events) {
                assert_eq!(a.kind, b.kind, "{c:?}");
                assert!((a.t - b.t).abs() < 1e-12, "{c:?}: {} vs {}", a.t, b.t);
                assert!((a.pose.x + b.pose.x).abs() < 1e-12, "{c:?}");
                assert!((a.pose.phi + b.pose.phi).abs() < 1e-12, "{c:?}");
                assert!((a.pose.z - b.pose.z).abs() < 1e-12, "{c:?}");
            }
        }
    }
    (two, cases.len())
}

#[test]
fn level_and_near_level_landings_end_in_l_without_penetration_pinned() {
    let p = Params::default();
    for variant in [Variant::P, Variant::C] {
        for thrust in [0.0, 0.6 * p.weight()] {
            let (two, n) = check_grid(&grid(variant, thrust, GroundModel::Pinned));
            println!(
                "{variant:?}, u_M = {thrust:.3} N: {two} of {n} landings on both feet; \
                 a rising pivot used at most {:.9} of the energy-allowed rise",
                USED.with(|m| m.replace(0.0))
            );
            // The grid holds both kinds of landing.
            assert!(two > 0 && two < n, "{two} of {n}");
        }
    }
}

#[test]
fn level_and_near_level_landings_end_in_l_without_penetration_sliding() {
    let cases: Vec<Case> = grid(Variant::C, 0.0, GroundModel::Sliding)
        .into_iter()
        .filter(|c| c.drop == 0.0)
        .collect();
    let (two, n) = check_grid(&cases);
    println!("sliding: {two} of {n} landings on both feet");
}

/// The defect this guards against: a level drop (D1 at φ = 0 or −1e-15) pivoted on a foot
/// chosen by rounding and sank the other one through the ground.
#[test]
fn d1_level_drop_lands_on_both_feet_at_the_touchdown() {
    for phi in [0.0, -0.0, 1e-15, -1e-15] {
        for variant in [Variant::P, Variant::C] {
            let c = Case {
                phi,
                xd: 0.2,
                descent: 0.0,
                drop: 0.05,
                variant,
                thrust: 0.0,
                ground: GroundModel::Pinned,
            };
            let out = check_case(&c);
            assert_eq!(out.modes, vec![PlantMode::FF, PlantMode::L], "{c:?}");
            let t = (2.0 * 0.05 / Params::default().g).sqrt();
            assert!((out.events[0].t - t).abs() < 1e-11, "{}", out.events[0].t);
        }
    }
}

fn wall_run(
    init: InitialCondition,
    (u_m, u_f): (f64, f64),
    wall_x: Option<f64>,
) -> (HybridPlant, Vec<Event>) {
    let cfg = PlantConfig {
        variant: Variant::C,
        wall_x,
        ..PlantConfig::default()
    };
    let mut plant = HybridPlant::new(
        cfg,
        InitialState {
            condition: init,
            u_m,
            t0: 0.0,
        },
    )
    .unwrap();
    let mut events = Vec::new();
    for _ in 0..3000 {
        plant.step(u_m, u_f, H);
        let o = plant.output();
        events.extend(o.events.iter().take(o.n_events as usize).flatten());
        if plant.finished() {
            break;
        }
    }
    (plant, events)
}

/// Tilted away from the wall (φ = −0.3), foot P1 sticks out beyond the bumper, and no guard
/// watches a foot against the wall: the invariant ends the run in SING and names the foot.
#[test]
fn a_foot_through_the_wall_ends_in_sing_with_its_name_and_depth() {
    let pose = Pose {
        x: -0.25,
        z: 1.0,
        phi: -0.3,
        xd: 0.5,
        zd: 0.0,
        phid: 0.0,
    };
    let init = InitialCondition::Free {
        pose,
        foot_height: None,
    };
    let (plant, events) = wall_run(init, (0.0, 0.0), Some(0.0));
    assert_eq!(plant.mode(), PlantMode::SING);
    let v = plant.violation().expect("a violation");
    assert_eq!(
        (v.point, v.surface, v.mode),
        (ContactPointId::FootP1, Surface::Wall, PlantMode::FF)
    );
    // Found at the end of the sub-step that crossed: deeper than the tolerance, by at most one
    // sub-step of travel (0.1 ms at < 1 m/s).
    assert!(v.depth > CONTACT_TOL && v.depth < 1e-4, "{}", v.depth);
    assert_eq!(events.last().map(|e| e.kind), Some(EventKind::Singular));
    assert_eq!(events.last().unwrap().t, v.t);
    assert_eq!(plant.output().t, plant.time());
    let msg = v.to_string();
    assert!(
        msg.starts_with("foot P1 is ") && msg.ends_with(" m behind the wall (in FF)"),
        "{msg}"
    );
}

/// Sliding down the wall at 0.5 m/s, 1 cm above the ground, with the equilibrium inputs
/// reaches the ground in SS, which has no ground guard: the invariant ends the run in SING and
/// names the foot below the ground.
#[test]
fn sliding_down_the_wall_into_the_ground_ends_in_sing() {
    let p = Params::default();
    let b = p.bumper_geom();
    let g = p.foot_geom();
    let theta = b.gamma + 0.05;
    // Foot P1 (the lower one at φ = 0.05) 1 cm above the ground.
    let beta = 0.01 + g.l * (0.05 + g.gamma).sin() - b.l * theta.sin();
    let init = InitialCondition::Wall {
        beta,
        theta,
        betad: -0.5,
        thetad: 0.0,
    };
    let eq = model::equilibria::wall_equilibrium(&p, &b, 0.05);
    let (plant, events) = wall_run(init, (eq.u_m, eq.u_f), Some(0.0));
    let v = plant.violation().expect("a violation");
    assert_eq!(plant.mode(), PlantMode::SING);
    assert_eq!(v.mode, PlantMode::SS, "{v}");
    assert_eq!(v.surface, Surface::Ground, "{v}");
    assert!(matches!(
        v.point,
        ContactPointId::FootP1 | ContactPointId::FootP2
    ));
    assert!(v.depth > CONTACT_TOL && v.depth < 1e-3, "{}", v.depth);
    assert_eq!(events.last().map(|e| e.kind), Some(EventKind::Singular));
    // The frozen state is the one that violated the invariant.
    let foot = ContactModel::foot(&p, Variant::C);
    let low = foot_heights(&foot, &plant.pose());
    assert!((low[0].min(low[1]) + v.depth).abs() < 1e-15);
}

/// Legitimate contacts do not trip the invariant: resting in "Lb" on the bump, pivoting on a
/// foot (exactly on the ground) up to the overturn, the bumper on the wall in SS.
#[test]
fn legitimate_contacts_are_no_violation() {
    let p = Params::default();
    let cfg = PlantConfig::default();
    let rest = InitialState {
        condition: InitialCondition::Rest {
            alpha: 0.0,
            phi: 0.25,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    let mut plant = HybridPlant::new(cfg, rest).unwrap();
    // Ramp the thrust: Lb → ToL → Fault (overturn) with the naive ramp of TO1 (instant motor).
    let mut k = 0;
    while !plant.finished() && k < 6000 {
        let t = plant.time();
        plant.step((6.0 * t).min(p.weight() * 0.99), 0.0, H);
        assert!(
            plant.violation().is_none(),
            "{}",
            plant.violation().unwrap()
        );
        k += 1;
    }
    assert_eq!(plant.mode(), PlantMode::Fault);
    let b = p.bumper_geom();
    let eq = model::equilibria::wall_equilibrium(&p, &b, 0.05);
    let init = InitialCondition::Wall {
        beta: 1.0,
        theta: b.gamma + 0.05,
        betad: 0.0,
        thetad: 0.0,
    };
    let cfg = PlantConfig {
        wall_x: Some(0.0),
        ..PlantConfig::default()
    };
    let mut plant = HybridPlant::new(
        cfg,
        InitialState {
            condition: init,
            u_m: eq.u_m,
            t0: 0.0,
        },
    )
    .unwrap();
    for _ in 0..2000 {
        plant.step(eq.u_m, eq.u_f, H);
        assert_eq!(plant.mode(), PlantMode::SS);
    }
    assert!(plant.violation().is_none());
}

#[test]
fn an_initial_state_through_the_ground_is_refused() {
    let g = Params::default().foot_geom();
    let sunk = Pose {
        z: g.l * g.gamma.sin() - 2e-6,
        ..Pose::default()
    };
    let init = InitialState {
        condition: InitialCondition::Free {
            pose: sunk,
            foot_height: None,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    let e = HybridPlant::new(PlantConfig::default(), init)
        .unwrap_err()
        .to_string();
    assert!(e.contains("below the ground"), "{e}");
    // Within the tolerance it is on the ground: the touchdown fires at once.
    let on = Pose {
        z: g.l * g.gamma.sin() - 0.5e-6,
        ..Pose::default()
    };
    let init = InitialState {
        condition: InitialCondition::Free {
            pose: on,
            foot_height: None,
        },
        ..init
    };
    let mut plant = HybridPlant::new(PlantConfig::default(), init).unwrap();
    plant.step(0.0, 0.0, H);
    assert_eq!(plant.mode(), PlantMode::L);
}
