//! docs/model.md section 7 golden numbers that need a controller, closed loop at 1 kHz with the
//! command held over each step (ZOH), against section 8's "Digital (ZOH) control" tolerances.

use crate::common::*;
use model::dynamics::{resultant_forces, ContactModel};
use model::impact::ff_to_wall;
use model::params::Variant;
use model::signals::{EventKind, Law, PlantMode, Pose};

const T: f64 = 5e-3;
const S: f64 = 5e-2;
const E: f64 = 3e-3;
const F: f64 = 5e-2;

fn close(what: &str, got: f64, want: f64, tol: f64) {
    eprintln!(
        "GOLDEN {what} | {want} | {got:.7} | {:+.2e} | ±{tol:.0e}",
        got - want
    );
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} ± {tol} (diff {:.3e})",
        got - want
    );
}

const P: &[&str] = &["model.plant=P", "model.controller=P"];
const C: &[&str] = &["model.plant=C", "model.controller=C"];

fn at(r: &Run, t: f64) -> &Sample {
    r.samples
        .iter()
        .min_by(|a, b| (a.out.t - t).abs().total_cmp(&(b.out.t - t).abs()))
        .unwrap()
}

/// Kinetic energy ½m(ẋ² + ż²) + ½J φ̇² of a free-flight pose.
fn kinetic(p: &model::params::Params, pose: &Pose) -> f64 {
    0.5 * p.m * (pose.xd * pose.xd + pose.zd * pose.zd) + 0.5 * p.J * pose.phid * pose.phid
}

// ------------------------------------------------------------------------------------ TO1

fn to1_naive(sets: &[&str], t_turn: f64, t_over: f64, phid_over: f64, t_ng0: f64) {
    let r = run(&load("to1-naive", sets));
    assert_eq!(r.mode_names(), ["L", "ToL", "Fault"]);
    close(
        "t_turn",
        r.plant_event(EventKind::Turn).unwrap().t,
        t_turn,
        T,
    );
    let over = r.plant_event(EventKind::Overturn).unwrap();
    close("t_overturn", over.t, t_over, T);
    close("φ̇ at overturn", over.pose.phid, phid_over, S);
    let ng0 = r
        .samples
        .iter()
        .find(|s| s.out.mode == PlantMode::ToL && s.out.n_ground <= 0.0)
        .unwrap();
    close("t(N_ground = 0)", ng0.out.t, t_ng0, T);
    assert!(
        r.sup_event("fault").is_some(),
        "supervisor latches the fault"
    );
}

#[test]
fn to1_naive_p_overturns() {
    to1_naive(P, 1.191858, 1.627267, 4.112520, 1.600883);
}

#[test]
fn to1_naive_c_overturns() {
    to1_naive(C, 1.191858, 1.652491, 3.855184, 1.626827);
}

#[test]
fn to1_step_overturns() {
    for (sets, t_over) in [(P, 1.074713), (C, 1.097832)] {
        let r = run(&load("to1-step", sets));
        assert_eq!(r.mode_names(), ["L", "ToL", "Fault"]);
        close(
            "t_overturn",
            r.plant_event(EventKind::Overturn).unwrap().t,
            t_over,
            T,
        );
    }
}

struct Hybrid {
    t_turn: f64,
    t_abort: f64,
    t_land: f64,
    phi: f64,
    phid: f64,
    u_m: f64,
    phi_max: f64,
}

fn to1_hybrid(sets: &[&str], g: Hybrid) {
    let r = run(&load("to1-hybrid", sets));
    assert_eq!(r.mode_names(), ["L", "ToL", "L"], "aborts and lands");
    close(
        "t_turn",
        r.plant_event(EventKind::Turn).unwrap().t,
        g.t_turn,
        T,
    );
    let (t_abort, phi, phid, u_m) = r.abort().expect("abort");
    close("t_abort", t_abort, g.t_abort, T);
    close("φ at abort", phi, g.phi, S);
    close("φ̇ at abort", phid, g.phid, S);
    close("u_M at abort", u_m, g.u_m, S);
    close(
        "t_land",
        r.plant_event(EventKind::Landed).unwrap().t,
        g.t_land,
        T,
    );
    let phi_max = r
        .samples
        .iter()
        .map(|s| s.out.pose.phi)
        .fold(f64::MIN, f64::max);
    close("φ_max", phi_max, g.phi_max, S);
    assert!(r
        .samples
        .iter()
        .filter(|s| s.out.t > t_abort)
        .all(|s| s.dec.law == Law::Off && s.act.u_m_cmd == 0.0));
}

#[test]
fn to1_hybrid_p_aborts_and_lands() {
    let g = Hybrid {
        t_turn: 0.710425,
        t_abort: 0.951725,
        t_land: 1.378222,
        phi: 0.327501,
        phid: 1.041296,
        u_m: 7.613796,
        phi_max: 0.501096,
    };
    to1_hybrid(P, g);
}

#[test]
fn to1_hybrid_c_aborts_and_lands() {
    let g = Hybrid {
        t_turn: 0.710425,
        t_abort: 0.955490,
        t_land: 1.339586,
        phi: 0.318671,
        phid: 0.900602,
        u_m: 7.643924,
        phi_max: 0.453618,
    };
    to1_hybrid(C, g);
}

#[test]
fn to2_hybrid_lifts_off_and_naive_still_overturns() {
    for sets in [P, C] {
        let r = run(&load("to2-hybrid", sets));
        assert_eq!(r.mode_names(), ["L", "ToL", "FF"]);
        assert!(r.abort().is_none());
        let lift = r.plant_event(EventKind::Liftoff).unwrap();
        assert!(
            lift.t < 0.5 && (lift.pose.phi - 0.25).abs() < 0.05,
            "lifts off near φ*: {lift:?}"
        );
        assert_eq!(
            run(&load("to2-naive", sets)).mode_names(),
            ["L", "ToL", "Fault"]
        );
    }
}

// ------------------------------------------------------------------------------------ W1, W2

#[test]
fn w1_p_golden() {
    let r = run(&load("w1", &[]));
    assert_eq!(r.mode_names(), ["SS"], "SS throughout");
    let end = &r.last;
    close("t_end", end.t, 15.0, 1e-9);
    close("β(15)", end.beta, 1.7499936, S);
    close("θ(15)", end.theta, 0.2411972, S);
    let last = r.samples.last().unwrap();
    close("u_M(15)", last.act.u_m_cmd, 7.954200, S);
    let s5 = at(&r, 5.0);
    close("θ̃(5)", s5.act.err[2], -1.49181e-3, E);
    close("β̃(5)", s5.act.err[3], 7.45906e-4, E);
    let max_theta_err = r
        .window(10.0, 15.0)
        .map(|s| s.act.err[2].abs())
        .fold(0.0, f64::max);
    close("max|θ̃| t ≥ 10", max_theta_err, 8.6668e-5, E);
    let after_first = || r.samples.iter().filter(|s| s.out.t > 0.0);
    close(
        "min F_X",
        after_first().map(|s| s.out.f_x).fold(f64::MAX, f64::min),
        0.773677,
        F,
    );
    close(
        "min N",
        after_first().map(|s| s.out.n_wall).fold(f64::MAX, f64::min),
        0.773591,
        F,
    );
    close(
        "max|u_F|",
        r.samples
            .iter()
            .map(|s| s.act.u_f.abs())
            .fold(0.0, f64::max),
        0.207754,
        S,
    );
    assert!(r.samples.iter().all(|s| s.act.sat == 0), "no saturation");
    assert!(
        r.samples.iter().all(|s| s.act.f1 < 0.0 && s.act.f2 > 0.0),
        "F₁ < 0, F₂ > 0"
    );
}

#[test]
fn w1_c_tracks_like_p() {
    let r = run(&load("w1", C));
    assert_eq!(r.mode_names(), ["SS"]);
    close("θ̃(5)", at(&r, 5.0).act.err[2], -1.49181e-3, E);
    close("β(15)", r.last.beta, 1.7499936, S);
}

#[test]
fn w1_mismatch_converges_slowly() {
    let r = run(&load("w1-mismatch", &[]));
    assert_eq!(r.mode_names(), ["SS"]);
    let late = r
        .window(10.0, 15.0)
        .map(|s| s.act.err[2].abs())
        .fold(0.0, f64::max);
    assert!(
        late > 1e-3 && late < 2e-2,
        "docs/model.md: |θ̃| up to 8e-3 after 10 s, got {late}"
    );
}

#[test]
fn w2_adaptive_estimate_converges() {
    for sets in [P, C] {
        let r = run(&load("w2", sets));
        assert_eq!(r.mode_names(), ["SS"]);
        let lam = r.samples.last().unwrap().act.lambda_hat;
        assert!(
            (lam - 1.5).abs() < 0.015,
            "λ̂(20) = {lam}, want 1.5 within 1 %"
        );
        assert!(r.last.t >= 20.0 - 1e-9);
    }
}

#[test]
fn w2_paper_gains_reach_sing() {
    let r = run(&load("w2-paper-gains", &[]));
    assert_eq!(r.mode_names(), ["SS", "SING"]);
    assert!(r.last.t < 2.0, "within about a second: {}", r.last.t);
    assert!(
        r.samples
            .iter()
            .any(|s| s.act.sat & model::signals::sat::U_F != 0),
        "the flap saturates"
    );
}

// ------------------------------------------------------------------------------------ W3

fn w3_contact(r: &Run) -> (f64, Pose) {
    let e = r.plant_event(EventKind::Impact).expect("impact");
    close("t_contact", e.t, 4.340462, T);
    close("φ⁻", e.pose.phi, 0.0437669, S);
    close("ẋ⁻", e.pose.xd, 0.0843934, S);
    (e.t, e.pose)
}

#[test]
fn w3_c_golden() {
    let s = load("w3", C);
    let r = run(&s);
    assert_eq!(r.mode_names(), ["FF", "SS"], "stays in SS");
    let (t_c, pre) = w3_contact(&r);
    let p = s.params();
    let bumper = ContactModel::bumper(&p, Variant::C);
    let post = ff_to_wall(&bumper, &pre);
    close("θ̇⁺", post.thetad, 0.330154, S);
    close("β̇⁺", post.betad, -0.0513896, S);
    let post_pose = bumper.wall_pose(&post, 0.0);
    close(
        "KE lost",
        kinetic(&p, &pre) - kinetic(&p, &post_pose),
        2.4647e-3,
        S,
    );
    let first_ss = r
        .samples
        .iter()
        .find(|s| s.out.mode == PlantMode::SS)
        .unwrap();
    close("θ̇ at the first SS state", first_ss.out.thetad, 0.330154, S);
    assert_eq!(
        first_ss.dec.law,
        Law::Wall,
        "the first SS state selects the wall law"
    );
    let ss = || r.samples.iter().filter(|s| s.out.mode == PlantMode::SS);
    // F_X of the first SS State still carries the free-flight inputs; from the next one on it is (17)'s.
    let min_fx = ss().skip(1).map(|s| s.out.f_x).fold(f64::MAX, f64::min);
    close("min F_X", min_fx, 0.691373, F);
    close(
        "max φ in SS",
        ss().map(|s| s.out.pose.phi).fold(f64::MIN, f64::max),
        0.0698207,
        S,
    );
    close(
        "max|u_F| in SS",
        ss().map(|s| s.act.u_f.abs()).fold(0.0, f64::max),
        0.180787,
        S,
    );
    let ff_err = r
        .samples
        .iter()
        .filter(|s| s.out.t < t_c)
        .map(|s| s.act.err[0].abs())
        .fold(0.0, f64::max);
    close("FF max|x − x_r|", ff_err, 3.1139e-3, E);
    let beta_err = r
        .window(t_c + 3.0, 12.0)
        .map(|s| s.act.err[3].abs())
        .fold(0.0, f64::max);
    close("max|β̃| t ≥ t_c + 3", beta_err, 7.533e-4, E);
    close("β(12)", r.last.beta, 1.346156, S);
    assert!(ss().all(|s| s.act.sat == 0), "no saturation in SS");
}

#[test]
fn w3_p_bounces() {
    let s = load("w3", P);
    let r = run(&s);
    let (t_c, _) = w3_contact(&r);
    let sep = r.plant_event(EventKind::Separation).expect("separation");
    // The control is resampled at the hit: the wall law's first command meets the post-impact
    // state, where the paper's guard (F_X) is already negative, so the vehicle bounces at the
    // impact instant (docs/model.md section 3 item 14: the guard is evaluated at the post-impact
    // state). No step starts in SS: FF -> SEP.
    assert!(
        (sep.t - t_c).abs() < 1e-9,
        "separates at the hit: t_sep = {}, t_c = {t_c}",
        sep.t
    );
    let names: Vec<_> = r.modes.iter().map(|m| m.0).collect();
    assert_eq!(names, [PlantMode::FF, PlantMode::SEP]);
    let contacts: Vec<_> = r.contacts().collect();
    assert_eq!(contacts.len(), 1, "one contact, answered once");
    let contact = contacts[0];
    assert_eq!(
        contact.out.mode,
        PlantMode::SS,
        "the contact State is post-impact"
    );
    assert_eq!(contact.dec.law, Law::Wall);
    let p = s.params();
    let (f_x_plus, _) = resultant_forces(
        &p,
        contact.out.pose.phi,
        contact.act.u_m_cmd,
        contact.act.u_f,
    );
    close("F_X⁺ (docs/model.md section 7, W3-P)", f_x_plus, -0.44, F);
    let (_, pre) = w3_contact(&r);
    let b = p.bumper_geom();
    let paper_map = pre.xd / (b.l * b.theta(pre.phi).sin()); // (21): θ̇⁺ = ẋ⁻/(l sin θ)
    close("θ̇⁺ (21), docs/model.md: 2.3 rad/s", paper_map, 2.3, S);
    close(
        "θ̇ of the first SS state vs (21)",
        contact.out.thetad,
        paper_map,
        S,
    );
    assert!(r.sup_event("separation").is_some());
}

// ------------------------------------------------------------------------------------ D1, hover

#[test]
fn d1_lands_on_p1_then_p2() {
    let r = run(&load("d1", &[]));
    assert_eq!(r.mode_names(), ["FF", "ToL", "L"]);
    assert!(
        r.plant_event(EventKind::Touchdown).is_some() && r.plant_event(EventKind::Landed).is_some()
    );
}

#[test]
fn hover_step_settles() {
    let r = run(&load("hover-step", &[]));
    assert_eq!(r.mode_names(), ["FF"]);
    assert!(
        (r.last.pose.x - 0.5).abs() < 5e-3 && (r.last.pose.z - 1.0).abs() < 5e-3,
        "{:?}",
        r.last.pose
    );
}
