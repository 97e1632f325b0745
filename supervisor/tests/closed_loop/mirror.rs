//! Mirror symmetry of the take-offs: `--set initial.phi=-0.25` on every take-off scenario, both
//! variants, is the mirror image (x, φ, u_F → −x, −φ, −u_F about the pivot at x = α = 0) of the
//! φ* = +0.25 run: the same mode sequence, plant events and supervisor events at the same times
//! (≤ 1e-6 s), with x, φ and u_F mirrored at every step.

use crate::common::*;

const TAKEOFFS: [&str; 6] = [
    "to1-hybrid",
    "to1-naive",
    "to1-step",
    "to2-hybrid",
    "to2-naive",
    "to2-step",
];

fn check_mirror(name: &str, variant: &[&str]) {
    let mut sets = variant.to_vec();
    let plus = run(&load(name, &sets));
    sets.push("initial.phi=-0.25");
    let minus = run(&load(name, &sets));
    check_mirrored_runs(&plus, &minus, &format!("{name} {variant:?}"));
}

/// `minus` is the mirror image of `plus`.
fn check_mirrored_runs(plus: &Run, minus: &Run, what: &str) {
    assert_eq!(plus.mode_names(), minus.mode_names(), "{what}");
    for (a, b) in plus.modes.iter().zip(&minus.modes) {
        assert!(
            (a.1 - b.1).abs() <= 1e-6,
            "{what}: mode {:?} at {} vs {}",
            a.0,
            a.1,
            b.1
        );
    }
    assert_eq!(plus.plant_events.len(), minus.plant_events.len(), "{what}");
    for (a, b) in plus.plant_events.iter().zip(&minus.plant_events) {
        assert_eq!(a.kind, b.kind, "{what}");
        assert!(
            (a.t - b.t).abs() <= 1e-6,
            "{what}: {:?} at {} vs {}",
            a.kind,
            a.t,
            b.t
        );
    }
    let kinds = |r: &Run| {
        r.sup_events
            .iter()
            .map(|e| (e.kind.name(), e.t))
            .collect::<Vec<_>>()
    };
    let (ka, kb) = (kinds(plus), kinds(minus));
    assert_eq!(ka.len(), kb.len(), "{what}: {ka:?} vs {kb:?}");
    for (a, b) in ka.iter().zip(&kb) {
        assert!(
            a.0 == b.0 && (a.1 - b.1).abs() <= 1e-6,
            "{what}: {a:?} vs {b:?}"
        );
    }
    assert_eq!(plus.samples.len(), minus.samples.len(), "{what}");
    for (a, b) in plus.samples.iter().zip(&minus.samples) {
        let (p, m) = (&a.out.pose, &b.out.pose);
        let t = a.out.t;
        assert!(
            (p.x + m.x).abs() < 1e-9,
            "{what} t={t}: x {} vs {}",
            p.x,
            m.x
        );
        assert!(
            (p.phi + m.phi).abs() < 1e-9,
            "{what} t={t}: phi {} vs {}",
            p.phi,
            m.phi
        );
        assert!(
            (p.z - m.z).abs() < 1e-9,
            "{what} t={t}: z {} vs {}",
            p.z,
            m.z
        );
        assert!(
            (a.act.u_f + b.act.u_f).abs() < 1e-9,
            "{what} t={t}: u_F {} vs {}",
            a.act.u_f,
            b.act.u_f
        );
        assert!((a.act.u_m_cmd - b.act.u_m_cmd).abs() < 1e-9, "{what} t={t}");
    }
}

#[test]
fn take_offs_mirrored_variant_c() {
    for name in TAKEOFFS {
        check_mirror(name, &[]);
    }
}

#[test]
fn take_offs_mirrored_variant_p() {
    for name in TAKEOFFS {
        check_mirror(name, &["model.plant=P", "model.controller=P"]);
    }
}

/// The mission's fall-back take-off (`law.fall_back`) on TO2 hybrid, both variants: mirrored with
/// `initial.phi = -0.25`, and it lifts off (L, ToL, FF) rotating back towards level.
#[test]
fn fall_back_take_off_mirrored() {
    for variant in [&[][..], &["model.plant=P", "model.controller=P"]] {
        let mut sets = variant.to_vec();
        let with_fall_back = |sets: &[&str]| {
            let mut s = load("to2-hybrid", sets);
            match &mut s.phases[0].law {
                scenario::LawCfg::HybridTakeoff {
                    fall_back,
                    release_flap,
                    ..
                } => {
                    *release_flap = true;
                    *fall_back = Some(scenario::FallBack {
                        pivot_thrust: 0.88,
                        pivot: 0.04,
                        rise_phid: -0.4,
                    });
                }
                other => panic!("to2-hybrid's first phase is {other:?}"),
            }
            s.validate().expect("valid");
            run(&s)
        };
        let plus = with_fall_back(&sets);
        sets.push("initial.phi=-0.25");
        let minus = with_fall_back(&sets);
        let what = format!("to2-hybrid fall-back {variant:?}");
        assert_eq!(
            plus.mode_names(),
            ["L", "ToL", "FF"],
            "{what}: {:?}",
            plus.modes
        );
        let lo = plus
            .samples
            .iter()
            .find(|x| x.out.mode == model::signals::PlantMode::FF)
            .expect("lifts off");
        assert!(lo.out.pose.phid < 0.0, "{what}: {:?}", lo.out.pose);
        check_mirrored_runs(&plus, &minus, &what);
    }
}

#[test]
fn to1_hybrid_mirrored_aborts_and_lands() {
    let r = run(&load("to1-hybrid", &["initial.phi=-0.25"]));
    assert_eq!(r.mode_names(), ["L", "ToL", "L"], "{:?}", r.modes);
    let (t, phi, phid, _) = r.abort().expect("aborts");
    // docs/model.md section 7, TO1-C hybrid: t_abort 0.955490 s, phi 0.318671 rad, mirrored (ZOH at
    // 1 kHz: T ± 5e-3 s, S ± 5e-2).
    assert!((t - 0.955490).abs() < 5e-3, "{t}");
    assert!((phi + 0.318671).abs() < 5e-2 && phid < 0.0, "{phi} {phid}");
}
