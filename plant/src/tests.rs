//! Open-loop scenarios of docs/model.md sections 6/7 at h = 1 ms (command computed at each step start
//! and held), and property tests of the integrator.

use crate::config::{GroundModel, InitialCondition, InitialState, ModeSet, PlantConfig};
use crate::hybrid::HybridPlant;
use crate::step_protocol::{advance, Inputs};
use model::dynamics::ContactModel;
use model::params::{Guard, MotorModel, Params, Variant};
use model::signals::{Event, EventKind, Foot, PlantMode, PlantOutput, Pose};
use model::thresholds::{limit_angular_velocity, u_tn, u_to};

const H: f64 = 1e-3;
const PHI_STAR: f64 = 0.25;

/// What a run produced: all events, the mode after each step, and the outputs.
struct Trace {
    events: Vec<Event>,
    modes: Vec<PlantMode>,
    outputs: Vec<PlantOutput>,
}

impl Trace {
    fn mode_sequence(&self) -> Vec<PlantMode> {
        let mut seq: Vec<PlantMode> = Vec::new();
        for &m in &self.modes {
            if seq.last() != Some(&m) {
                seq.push(m);
            }
        }
        seq
    }
    fn event(&self, kind: EventKind) -> Option<Event> {
        self.events.iter().copied().find(|e| e.kind == kind)
    }
    fn kinds(&self) -> Vec<EventKind> {
        self.events.iter().map(|e| e.kind).collect()
    }
}

/// Runs until the plant is finished or `horizon`; `law(output)` gives (u_c, u_F) held for a step.
fn run(
    mut plant: HybridPlant,
    horizon: f64,
    h: f64,
    mut law: impl FnMut(&PlantOutput) -> (f64, f64),
) -> Trace {
    let first = plant.output();
    let mut trace = Trace {
        events: first.events.iter().flatten().copied().collect(),
        modes: vec![first.mode],
        outputs: vec![first],
    };
    let steps = (horizon / h).round() as usize;
    for _ in 0..steps {
        let out = plant.output();
        let (u_c, u_f) = law(&out);
        plant.step(u_c, u_f, h);
        let out = plant.output();
        trace
            .events
            .extend(out.events.iter().take(out.n_events as usize).flatten());
        trace.modes.push(out.mode);
        trace.outputs.push(out);
        if plant.finished() {
            break;
        }
    }
    trace
}

fn takeoff_plant(variant: Variant, motor: MotorModel, params: Params) -> HybridPlant {
    let cfg = PlantConfig {
        params,
        variant,
        motor,
        end_on: ModeSet::of(&[PlantMode::L, PlantMode::FF]),
        ..PlantConfig::default()
    };
    let init = InitialState {
        condition: InitialCondition::Rest {
            alpha: 0.0,
            phi: PHI_STAR,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    HybridPlant::new(cfg, init).expect("valid take-off plant")
}

fn u_m_star(p: &Params) -> f64 {
    p.u_M_max.min(1.3 * u_to(p, PHI_STAR, -p.u_F_max))
}

fn report(what: &str, got: f64, want: f64, tol: f64) {
    println!(
        "{what:<32} golden {want:>12.7}  plant {got:>12.7}  diff {:+.2e}",
        got - want
    );
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got} vs {want} (tol {tol})"
    );
}

/// First time (linear interpolation on the output grid) where N_g crosses 0 from above.
fn ground_reaction_zero(trace: &Trace) -> Option<f64> {
    trace.outputs.windows(2).find_map(|w| {
        let (a, b) = (&w[0], &w[1]);
        (a.mode == PlantMode::ToL
            && b.mode == PlantMode::ToL
            && a.n_ground > 0.0
            && b.n_ground <= 0.0)
            .then(|| a.t + (b.t - a.t) * a.n_ground / (a.n_ground - b.n_ground))
    })
}

#[test]
fn to1_naive_ramp_overturns() {
    let golden = [
        (Variant::P, 1.191858, 1.627267, 4.112520, 1.600883),
        (Variant::C, 1.191858, 1.652491, 3.855184, 1.626827),
    ];
    for (variant, t_turn, t_over, phid_over, t_ng0) in golden {
        let plant = takeoff_plant(variant, MotorModel::SLOW, Params::default());
        let trace = run(plant, 6.0, H, |o| ((6.0 * o.t).min(13.0), 0.0));
        println!("TO1-naive-{variant:?}");
        assert_eq!(
            trace.mode_sequence(),
            vec![PlantMode::L, PlantMode::ToL, PlantMode::Fault]
        );
        assert_eq!(trace.kinds(), vec![EventKind::Turn, EventKind::Overturn]);
        let over = trace.event(EventKind::Overturn).unwrap();
        report(
            "t_turn",
            trace.event(EventKind::Turn).unwrap().t,
            t_turn,
            1e-3,
        );
        report("t_overturn", over.t, t_over, 1e-3);
        report("phid at overturn", over.pose.phid, phid_over, 5e-3);
        report(
            "t(N_g = 0)",
            ground_reaction_zero(&trace).unwrap(),
            t_ng0,
            2e-3,
        );
        // The only systematic error is the ZOH of the ramp: a delay of h/2.
        report("t_overturn - h/2", over.t - 0.5 * H, t_over, 2e-6);
    }
}

#[test]
fn to1_naive_ramp_with_the_reaction_guard_hops_when_n_g_vanishes() {
    let golden = [(Variant::P, 1.600883), (Variant::C, 1.626827)];
    for (variant, t_ng0) in golden {
        let cfg = PlantConfig {
            variant,
            guard: Guard::Reaction,
            motor: MotorModel::SLOW,
            end_on: ModeSet::of(&[PlantMode::L, PlantMode::FF]),
            ..PlantConfig::default()
        };
        let init = InitialState {
            condition: InitialCondition::Rest {
                alpha: 0.0,
                phi: PHI_STAR,
            },
            u_m: 0.0,
            t0: 0.0,
        };
        let plant = HybridPlant::new(cfg, init).unwrap();
        let trace = run(plant, 6.0, H, |o| ((6.0 * o.t).min(13.0), 0.0));
        assert_eq!(
            trace.mode_sequence(),
            vec![PlantMode::L, PlantMode::ToL, PlantMode::FF]
        );
        let lift = trace.event(EventKind::Liftoff).unwrap();
        report(
            &format!("TO1-naive-{variant:?} N_g=0 - h/2"),
            lift.t - 0.5 * H,
            t_ng0,
            2e-6,
        );
    }
}

#[test]
fn to1_naive_ramp_converges_with_the_control_period() {
    // With h = 0.1 ms the ZOH sampling error of the ramp shrinks tenfold.
    let plant = takeoff_plant(Variant::P, MotorModel::SLOW, Params::default());
    let trace = run(plant, 6.0, 1e-4, |o| ((6.0 * o.t).min(13.0), 0.0));
    let over = trace.event(EventKind::Overturn).unwrap();
    report(
        "t_turn (h=0.1ms)",
        trace.event(EventKind::Turn).unwrap().t,
        1.191858,
        1e-4,
    );
    report("t_overturn (h=0.1ms)", over.t, 1.627267, 1e-4);
    report("phid at overturn (h=0.1ms)", over.pose.phid, 4.112520, 5e-4);
}

#[test]
fn to1_thrust_step_overturns() {
    for (variant, t_over) in [(Variant::P, 1.074713), (Variant::C, 1.097832)] {
        let p = Params::default();
        let u = u_m_star(&p);
        let plant = takeoff_plant(variant, MotorModel::SLOW, p);
        let trace = run(plant, 6.0, H, |_| (u, 0.0));
        assert_eq!(
            trace.mode_sequence(),
            vec![PlantMode::L, PlantMode::ToL, PlantMode::Fault]
        );
        // Slew-limited spin-up u_M = 8 t is exact for RK4: the turn is at u_tn/8.
        let t_turn = u_tn(&p, &p.foot_geom(), PHI_STAR, 0.0) / 8.0;
        let turn = trace.event(EventKind::Turn).unwrap();
        assert!(
            (turn.t - t_turn).abs() < 1e-11,
            "t_turn {} vs {}",
            turn.t,
            t_turn
        );
        report(
            &format!("TO1-step-{variant:?} t_overturn"),
            trace.event(EventKind::Overturn).unwrap().t,
            t_over,
            1e-5,
        );
    }
}

#[test]
fn to1_hybrid_with_abort_in_the_loop_lands_back_on_the_bump() {
    // The supervisor's abort emulated at each step start: D_us = {φ̇ > φ̇^L(φ) − 1.6}.
    let golden = [
        (
            Variant::P,
            0.710425,
            0.951725,
            1.378222,
            0.501096,
            0.327501,
            1.041296,
            7.613796,
        ),
        (
            Variant::C,
            0.710425,
            0.955490,
            1.339586,
            0.453618,
            0.318671,
            0.900602,
            7.643924,
        ),
    ];
    for (variant, t_turn, t_abort, t_land, phi_max, phi_ab, phid_ab, um_ab) in golden {
        let p = Params::default();
        let u = u_m_star(&p);
        let c = ContactModel::foot(&p, variant);
        let plant = takeoff_plant(variant, MotorModel::SLOW, p);
        let mut abort: Option<PlantOutput> = None;
        let trace = run(plant, 6.0, H, |o| {
            let unsafe_now = o.mode == PlantMode::ToL
                && o.pose.phid > limit_angular_velocity(&c, o.pose.phi) - 1.6;
            if abort.is_none() && unsafe_now {
                abort = Some(*o);
            }
            if abort.is_some() {
                (0.0, 0.0)
            } else {
                (u, -p.u_F_max)
            }
        });
        println!("TO1-hybrid-{variant:?}");
        assert_eq!(
            trace.mode_sequence(),
            vec![PlantMode::L, PlantMode::ToL, PlantMode::L]
        );
        let a = abort.unwrap();
        report(
            "t_turn",
            trace.event(EventKind::Turn).unwrap().t,
            t_turn,
            1e-6,
        );
        report("t_abort (1 ms grid)", a.t, t_abort, 1e-3);
        report("phi at abort", a.pose.phi, phi_ab, 5e-3);
        report("phid at abort", a.pose.phid, phid_ab, 1e-2);
        report("u_M at abort", a.u_m, um_ab, 1e-2);
        let phi_peak = trace
            .outputs
            .iter()
            .map(|o| o.pose.phi)
            .fold(f64::MIN, f64::max);
        report("phi_max (1 ms grid)", phi_peak, phi_max, 5e-3);
        report(
            "t_land",
            trace.event(EventKind::Landed).unwrap().t,
            t_land,
            5e-3,
        );
        let last = trace.outputs.last().unwrap();
        assert!((last.pose.phi - PHI_STAR).abs() < 1e-12 && last.pose.phid == 0.0);
    }
}

#[test]
fn to2_hybrid_nominal_motor_lifts_off() {
    let p = Params::default();
    let u = u_m_star(&p);
    for variant in [Variant::P, Variant::C] {
        let plant = takeoff_plant(variant, MotorModel::NOMINAL, p);
        let trace = run(plant, 6.0, H, |_| (u, -p.u_F_max));
        assert_eq!(
            trace.mode_sequence(),
            vec![PlantMode::L, PlantMode::ToL, PlantMode::FF]
        );
        let lift = trace.event(EventKind::Liftoff).unwrap();
        let fz = model::dynamics::resultant_forces(
            &p,
            lift.pose.phi,
            trace.outputs.last().unwrap().u_m,
            -p.u_F_max,
        )
        .1;
        assert!(fz.abs() < 1e-8, "F_Z at lift-off {fz}");
        assert!(lift.t < 0.5 && lift.pose.phi < PHI_STAR + 0.1, "{lift:?}");
    }
}

fn d1_plant(variant: Variant, sign: f64, ground: GroundModel) -> HybridPlant {
    let cfg = PlantConfig {
        variant,
        ground,
        end_on: ModeSet::of(&[PlantMode::L]),
        ..PlantConfig::default()
    };
    let pose = Pose {
        x: 0.0,
        z: 0.0,
        phi: sign * 0.15,
        xd: sign * 0.2,
        zd: 0.0,
        phid: 0.0,
    };
    // The lower foot 5 cm above the ground (P1 for sign > 0, P2 by mirror symmetry).
    let g = Params::default().foot_geom();
    let z = 0.05 + g.l * (0.15 + g.gamma).sin();
    let init = InitialState {
        condition: InitialCondition::Free {
            pose: Pose { z, ..pose },
            foot_height: None,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    HybridPlant::new(cfg, init).unwrap()
}

#[test]
fn d1_drop_lands_via_pivot_either_foot() {
    for variant in [Variant::P, Variant::C] {
        let right = run(d1_plant(variant, 1.0, GroundModel::Pinned), 3.0, H, |_| {
            (0.0, 0.0)
        });
        let left = run(d1_plant(variant, -1.0, GroundModel::Pinned), 3.0, H, |_| {
            (0.0, 0.0)
        });
        for (trace, foot) in [(&right, Foot::P1), (&left, Foot::P2)] {
            assert_eq!(
                trace.mode_sequence(),
                vec![PlantMode::FF, PlantMode::ToL, PlantMode::L]
            );
            assert_eq!(trace.kinds(), vec![EventKind::Touchdown, EventKind::Landed]);
            let last = trace.outputs.last().unwrap();
            assert_eq!(last.pivot, foot);
            assert!(last.pose.phi.abs() < 1e-12, "lands flat: {}", last.pose.phi);
        }
        // Mirror symmetry: same times, mirrored poses.
        for (a, b) in right.events.iter().zip(&left.events) {
            assert!((a.t - b.t).abs() < 1e-12);
            assert!((a.pose.x + b.pose.x).abs() < 1e-12 && (a.pose.phi + b.pose.phi).abs() < 1e-12);
            assert!((a.pose.z - b.pose.z).abs() < 1e-12);
        }
        let td = right.event(EventKind::Touchdown).unwrap();
        let drop_time = (2.0 * 0.05 / 9.81f64).sqrt();
        assert!(
            (td.t - drop_time).abs() < 1e-11,
            "touchdown {} vs {}",
            td.t,
            drop_time
        );
        println!(
            "D1-{variant:?}: touchdown {:.6} s, landed {:.6} s",
            td.t,
            right.event(EventKind::Landed).unwrap().t
        );
    }
}

#[test]
fn d1_drop_with_sliding_foot_also_lands() {
    let trace = run(
        d1_plant(Variant::C, 1.0, GroundModel::Sliding),
        3.0,
        H,
        |_| (0.0, 0.0),
    );
    assert_eq!(
        trace.mode_sequence(),
        vec![PlantMode::FF, PlantMode::ToL, PlantMode::L]
    );
}

#[test]
fn unforced_free_flight_conserves_energy() {
    let p = Params::default();
    let cfg = PlantConfig::default();
    let pose = Pose {
        x: 0.0,
        z: 50.0,
        phi: 0.3,
        xd: 1.0,
        zd: 3.0,
        phid: 2.0,
    };
    let init = InitialState {
        condition: InitialCondition::Free {
            pose,
            foot_height: None,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    let trace = run(HybridPlant::new(cfg, init).unwrap(), 2.0, H, |_| (0.0, 0.0));
    let e0 = model::dynamics::ff_energy(&p, &trace.outputs[0].pose);
    for o in &trace.outputs {
        assert!((model::dynamics::ff_energy(&p, &o.pose) - e0).abs() < 1e-9 * e0);
    }
}

fn pivot_plant(variant: Variant, phi: f64, phid: f64) -> HybridPlant {
    let cfg = PlantConfig {
        variant,
        end_on: ModeSet::of(&[PlantMode::L, PlantMode::FF]),
        ..PlantConfig::default()
    };
    let init = InitialState {
        condition: InitialCondition::Pivot {
            foot: Foot::P1,
            alpha: 0.0,
            phi,
            phid,
            alphad: 0.0,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    HybridPlant::new(cfg, init).unwrap()
}

#[test]
fn pinned_pivot_with_zero_input_conserves_energy() {
    for variant in [Variant::P, Variant::C] {
        let c = ContactModel::foot(&Params::default(), variant);
        let trace = run(pivot_plant(variant, 0.2, 2.0), 5.0, H, |_| (0.0, 0.0));
        let tol = trace
            .outputs
            .iter()
            .filter(|o| o.mode == PlantMode::ToL)
            .map(|o| c.pinned_energy(o.theta, o.thetad))
            .fold((f64::MAX, f64::MIN), |(lo, hi), e| (lo.min(e), hi.max(e)));
        assert!(tol.1 - tol.0 < 1e-10, "energy drift {:e}", tol.1 - tol.0);
        assert_eq!(trace.kinds(), vec![EventKind::Landed]);
    }
}

/// Bisection on φ̇(0) between "returns to rest" and "overturns".
fn numeric_limit_velocity(variant: Variant, phi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 8.0);
    while hi - lo > 1e-9 {
        let mid = 0.5 * (lo + hi);
        let trace = run(pivot_plant(variant, phi, mid), 30.0, H, |_| (0.0, 0.0));
        match trace.modes.last() {
            Some(PlantMode::Fault) => hi = mid,
            Some(PlantMode::L) => lo = mid,
            m => panic!("undecided at phid {mid}: {m:?}"),
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn limit_angular_velocity_closed_form_equals_plant_bisection() {
    let p = Params::default();
    for variant in [Variant::P, Variant::C] {
        let c = ContactModel::foot(&p, variant);
        for phi in [0.0, 0.2, 0.4, 0.6] {
            let num = numeric_limit_velocity(variant, phi);
            let closed = limit_angular_velocity(&c, phi);
            println!(
                "LAV-{variant:?}({phi}): plant {num:.9}, closed form {closed:.9}, diff {:+.2e}",
                num - closed
            );
            assert!((num - closed).abs() < 1e-6);
        }
    }
}

#[test]
fn p_and_c_agree_when_j_goes_to_zero() {
    let p = Params {
        J: 1e-10,
        ..Params::default()
    };
    let u = u_m_star(&p);
    let t = |variant| {
        let trace = run(takeoff_plant(variant, MotorModel::SLOW, p), 6.0, H, |_| {
            (u, 0.0)
        });
        trace.event(EventKind::Overturn).unwrap()
    };
    let (a, b) = (t(Variant::P), t(Variant::C));
    assert!((a.t - b.t).abs() < 1e-7, "{} vs {}", a.t, b.t);
    assert!((a.pose.phid - b.pose.phid).abs() < 1e-6);
}

#[test]
fn runs_are_bit_identical() {
    let go = || {
        let plant = takeoff_plant(Variant::C, MotorModel::SLOW, Params::default());
        run(plant, 3.0, H, |o| ((6.0 * o.t).min(13.0), 0.1)).outputs
    };
    assert_eq!(go(), go());
}

fn wall_plant(
    variant: Variant,
    guard: Guard,
    end_on: ModeSet,
    init: InitialCondition,
) -> HybridPlant {
    let cfg = PlantConfig {
        variant,
        guard,
        wall_x: Some(0.0),
        end_on,
        ..PlantConfig::default()
    };
    HybridPlant::new(
        cfg,
        InitialState {
            condition: init,
            u_m: 7.9,
            t0: 0.0,
        },
    )
    .unwrap()
}

#[test]
fn wall_equilibrium_holds_in_ss() {
    let p = Params::default();
    let b = p.bumper_geom();
    let eq = model::equilibria::wall_equilibrium(&p, &b, 0.05);
    for variant in [Variant::P, Variant::C] {
        let init = InitialCondition::Wall {
            beta: 1.0,
            theta: b.gamma + 0.05,
            betad: 0.0,
            thetad: 0.0,
        };
        let plant = wall_plant(variant, Guard::Reaction, ModeSet::EMPTY, init);
        let trace = run(plant, 1.0, H, |_| (eq.u_m, eq.u_f));
        let last = trace.outputs.last().unwrap();
        assert_eq!(trace.mode_sequence(), vec![PlantMode::SS]);
        assert!((last.beta - 1.0).abs() < 1e-9 && (last.theta - b.gamma - 0.05).abs() < 1e-9);
        assert!((last.n_wall - eq.f_x).abs() < 1e-9 && (last.f_x - eq.f_x).abs() < 1e-9);
        assert!((last.pose.x + b.l * last.theta.cos()).abs() < 1e-15);
    }
}

fn approach_pose() -> Pose {
    let g = Params::default().bumper_geom();
    let phi = 0.0437669;
    Pose {
        x: -g.l * (phi + g.gamma).cos() - 0.0005,
        z: 1.0,
        phi,
        xd: 0.0843934,
        zd: 0.0,
        phid: 0.0,
    }
}

#[test]
fn impact_applies_the_map_and_checks_the_guard_at_the_post_impact_state() {
    let p = Params::default();
    let free = InitialCondition::Free {
        pose: approach_pose(),
        foot_height: None,
    };
    // Hover-like inputs with the flap pushing away from the wall: F_X < 0 right after the hit.
    let (u_m, u_f) = (p.weight(), -0.3);
    for variant in [Variant::P, Variant::C] {
        let plant = wall_plant(variant, Guard::Paper, ModeSet::of(&[PlantMode::SEP]), free);
        let trace = run(plant, 0.1, H, |_| (u_m, u_f));
        assert_eq!(
            trace.kinds(),
            vec![EventKind::Impact, EventKind::Separation]
        );
        let (hit, sep) = (trace.events[0], trace.events[1]);
        assert_eq!(hit.t, sep.t, "separation at the impact instant");
        assert_eq!(*trace.modes.last().unwrap(), PlantMode::SEP);
        // The separation pose carries the impact map.
        let c = ContactModel::bumper(&p, variant);
        let w = model::impact::ff_to_wall(&c, &hit.pose);
        assert!((sep.pose.phid - w.thetad).abs() < 1e-12);
        assert!(
            (c.contact_point(&hit.pose).0).abs() < 1e-9,
            "bumper on the wall at the hit"
        );
    }
    // With flap towards the wall the contact holds and SS continues.
    let plant = wall_plant(
        Variant::C,
        Guard::Paper,
        ModeSet::of(&[PlantMode::SEP]),
        free,
    );
    let trace = run(plant, 0.1, H, |_| (u_m, 0.1));
    assert_eq!(trace.kinds(), vec![EventKind::Impact]);
    assert_eq!(*trace.modes.last().unwrap(), PlantMode::SS);
}

/// The step protocol pauses right after a wall impact, before the separation guard; the inputs
/// resampled there decide it: pulling away separates at the impact instant, pressing on keeps
/// SS. Answering with the step's own inputs is `step` exactly.
#[test]
fn a_step_pauses_at_a_wall_impact_for_resampled_inputs() {
    let p = Params::default();
    let free = InitialCondition::Free {
        pose: approach_pose(),
        foot_height: None,
    };
    let pressing = (p.weight(), 0.1);
    let pulling = (p.weight(), -0.3);
    let end = ModeSet::of(&[PlantMode::SEP]);
    // Steps pressing on the wall until one meets the hit; the contact is answered with `at_hit`.
    // Returns the step index and the outputs the protocol showed at the contacts.
    let to_hit = |plant: &mut HybridPlant, at_hit: (f64, f64)| -> (u32, Vec<PlantOutput>) {
        let mut seen = Vec::new();
        for k in 0..100 {
            let inputs = Inputs::new(pressing.0, pressing.1);
            let r: Result<(), ()> = advance(plant, inputs, H, |at| {
                seen.push(*at);
                Ok(Inputs::new(at_hit.0, at_hit.1))
            });
            assert_eq!(r, Ok(()));
            if !seen.is_empty() {
                return (k, seen);
            }
        }
        panic!("no wall impact in 0.1 s");
    };
    // Pressing on the wall until the hit, then the resampled command pulls away: SEP at t_e.
    let mut plant = wall_plant(Variant::P, Guard::Paper, end, free);
    let (_, seen) = to_hit(&mut plant, pulling);
    assert_eq!(seen.len(), 1, "one contact");
    let at = seen[0];
    assert_eq!(at.mode, PlantMode::SS, "paused after the impact map");
    let t_e = at.t;
    assert!(!plant.is_paused());
    assert_eq!(plant.mode(), PlantMode::SEP);
    let o = plant.output();
    let sep = o
        .events
        .iter()
        .flatten()
        .find(|e| e.kind == EventKind::Separation);
    assert_eq!(
        sep.map(|e| e.t),
        Some(t_e),
        "separation at the impact instant"
    );
    // The same inputs after the pause as before it: identical to an uninterrupted step.
    let mut a = wall_plant(Variant::C, Guard::Paper, end, free);
    let mut b = wall_plant(Variant::C, Guard::Paper, end, free);
    let (k, _) = to_hit(&mut a, pressing);
    for _ in 0..=k {
        b.step(pressing.0, pressing.1, H);
    }
    assert_eq!(a.output(), b.output());
    assert_eq!(a.mode(), PlantMode::SS);
}

/// F_X and N right after a control instant's inputs took effect (`start_f_x`, `start_n_wall`):
/// at a step's start in SS, the pose there with the step's saturated inputs; at a wall contact,
/// the post-impact pose with the inputs resampled there; in flight, N is 0.
#[test]
fn the_wall_forces_after_each_control_instant_are_reported() {
    let p = Params::default();
    let forces_at = |o: &PlantOutput, u_c: f64, u_f: f64| {
        let (u_m, u_f) = (p.clamp_thrust(u_c), p.clamp_flap(u_f));
        let (f_x, _) = model::dynamics::resultant_forces(&p, o.pose.phi, u_m, u_f);
        let wall = model::dynamics::WallCoords {
            beta: o.beta,
            theta: o.theta,
            betad: o.betad,
            thetad: o.thetad,
        };
        let n = ContactModel::bumper(&p, Variant::C).wall_reaction(&wall, u_m, u_f);
        (f_x, n)
    };
    // In SS from the start: every step's start, with inputs beyond the flap's limit.
    let b = p.bumper_geom();
    let init = InitialCondition::Wall {
        beta: 1.0,
        theta: b.gamma + 0.05,
        betad: 0.0,
        thetad: 0.02,
    };
    let mut plant = wall_plant(Variant::C, Guard::Reaction, ModeSet::EMPTY, init);
    assert_eq!(
        (plant.output().start_f_x, plant.output().start_n_wall),
        (0.0, 0.0),
        "nothing applied before the first step"
    );
    for k in 0..20 {
        let (u_c, u_f) = (7.9 + 0.01 * k as f64, 0.05 + 0.2 * k as f64);
        let before = plant.output();
        plant.step(u_c, u_f, H);
        let after = plant.output();
        assert_eq!(before.mode, PlantMode::SS);
        assert_eq!(
            (after.start_f_x, after.start_n_wall),
            forces_at(&before, u_c, u_f)
        );
        assert_ne!(after.start_f_x, after.f_x, "t_k+, not t_(k+1)-");
    }
    // A contact inside a step: the State there reports the step's start (in flight, N 0), the
    // State after it the contact's, with the resampled inputs.
    let free = InitialCondition::Free {
        pose: approach_pose(),
        foot_height: None,
    };
    let mut plant = wall_plant(
        Variant::C,
        Guard::Paper,
        ModeSet::of(&[PlantMode::SEP]),
        free,
    );
    let (pressing, resampled) = ((p.weight(), 0.1), (p.weight() + 0.5, 0.2));
    for _ in 0..100 {
        let before = plant.output();
        let mut contact = None;
        let r: Result<(), ()> = advance(&mut plant, Inputs::new(pressing.0, pressing.1), H, |at| {
            contact = Some(*at);
            Ok(Inputs::new(resampled.0, resampled.1))
        });
        assert_eq!(r, Ok(()));
        let Some(at) = contact else {
            continue;
        };
        assert_eq!(before.mode, PlantMode::FF);
        let (f_x, _) =
            model::dynamics::resultant_forces(&p, before.pose.phi, pressing.0, pressing.1);
        assert_eq!((at.start_f_x, at.start_n_wall), (f_x, 0.0));
        let after = plant.output();
        assert_eq!(after.mode, PlantMode::SS);
        assert_eq!(
            (after.start_f_x, after.start_n_wall),
            forces_at(&at, resampled.0, resampled.1)
        );
        return;
    }
    panic!("no wall impact in 0.1 s");
}

#[test]
fn separation_without_end_continues_in_free_flight() {
    let p = Params::default();
    let b = p.bumper_geom();
    let init = InitialCondition::Wall {
        beta: 1.0,
        theta: b.gamma + 0.05,
        betad: 0.0,
        thetad: 0.0,
    };
    let plant = wall_plant(Variant::C, Guard::Paper, ModeSet::EMPTY, init);
    let trace = run(plant, 0.3, H, |o| {
        if o.t < 0.1 {
            (7.87, 0.086)
        } else {
            (p.weight(), -0.3)
        }
    });
    assert_eq!(trace.mode_sequence(), vec![PlantMode::SS, PlantMode::FF]);
    let sep = trace.event(EventKind::Separation).unwrap();
    assert!(
        (sep.t - 0.1).abs() < 1e-12,
        "input jump fires at the step start"
    );
    assert!(trace.outputs.last().unwrap().pose.x < -b.l * (b.gamma + 0.05).cos());
}

#[test]
fn rolling_into_the_wall_is_singular() {
    let p = Params::default();
    let b = p.bumper_geom();
    let init = InitialCondition::Wall {
        beta: 1.0,
        theta: b.gamma + 0.05,
        betad: 0.0,
        thetad: 0.5,
    };
    let plant = wall_plant(Variant::C, Guard::Paper, ModeSet::EMPTY, init);
    let trace = run(plant, 3.0, H, |_| (10.0, 0.0));
    assert_eq!(trace.kinds(), vec![EventKind::Singular]);
    assert_eq!(*trace.modes.last().unwrap(), PlantMode::SING);
    let e = trace.event(EventKind::Singular).unwrap();
    assert!(
        (e.pose.phi - b.gamma_F.abs()).abs() < 1e-9,
        "{}",
        e.pose.phi
    );
}

#[test]
fn invalid_inputs_are_refused() {
    let bad = PlantConfig {
        params: Params {
            m: 0.0,
            ..Params::default()
        },
        ..PlantConfig::default()
    };
    let init = InitialState {
        condition: InitialCondition::Rest {
            alpha: 0.0,
            phi: 0.0,
        },
        u_m: 0.0,
        t0: 0.0,
    };
    assert!(HybridPlant::new(bad, init)
        .unwrap_err()
        .to_string()
        .contains("vehicle.m"));
    let wall = InitialState {
        condition: InitialCondition::Wall {
            beta: 1.0,
            theta: 0.2,
            betad: 0.0,
            thetad: 0.0,
        },
        ..init
    };
    assert!(HybridPlant::new(PlantConfig::default(), wall).is_err());
    let sunk = InitialState {
        condition: InitialCondition::Free {
            pose: Pose::default(),
            foot_height: None,
        },
        ..init
    };
    assert!(HybridPlant::new(PlantConfig::default(), sunk).is_err());
}

/// Cost of one 1 ms step with 10 sub-steps (run with --release --ignored --nocapture).
#[test]
#[ignore]
fn step_cost() {
    let p = Params::default();
    let b = p.bumper_geom();
    let eq = model::equilibria::wall_equilibrium(&p, &b, 0.05);
    let init = InitialCondition::Wall {
        beta: 1.0,
        theta: b.gamma + 0.05,
        betad: 0.0,
        thetad: 0.0,
    };
    let mut plant = wall_plant(Variant::C, Guard::Reaction, ModeSet::EMPTY, init);
    let n = 200_000;
    let start = std::time::Instant::now();
    for _ in 0..n {
        plant.step(eq.u_m, eq.u_f, H);
        std::hint::black_box(plant.output());
    }
    let per = start.elapsed().as_secs_f64() / n as f64;
    println!("SS step + output, 10 sub-steps: {:.2} us", per * 1e6);
    let plant = takeoff_plant(Variant::C, MotorModel::SLOW, p);
    let start = std::time::Instant::now();
    let trace = run(plant, 6.0, H, |o| ((6.0 * o.t).min(13.0), 0.0));
    let per = start.elapsed().as_secs_f64() / trace.outputs.len() as f64;
    println!("TO1-naive step incl. events: {:.2} us", per * 1e6);
}
