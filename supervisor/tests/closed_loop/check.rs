//! `check` on the scenario files: derived design numbers of docs/model.md sections 4 and 5.

use crate::common::load;
use supervisor::check;

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} ± {tol}"
    );
}

#[test]
fn w1_prop2_golden_and_nominal_signs() {
    let r = check(&load("w1", &[]));
    assert!(r.ok(), "{:?}", r.violations);
    let w = r.wall.unwrap();
    let c = &w.prop2;
    assert_eq!(c.radii_from, "initial state");
    close("M", c.m, 0.02, 1e-12);
    close("N", c.n, 0.01, 1e-12);
    assert!(c.margin_18 > 0.0);
    close("(19) lhs", c.lhs_19, -6.84, 5e-3);
    close("(20) lhs", c.lhs_20, 10.91, 5e-3);
    assert!(w.f1_r < 0.0 && w.f2_r > 0.0);
    assert!(w.a1 > 0.0 && w.a2 <= 0.0);
    // docs/model.md section 4: wall equilibrium at φ = 0.05.
    close("û_M", w.u_m_hat, 7.8697, 1e-4);
    close("û_F", w.u_f_hat, 0.08638, 1e-5);
    close("F̂_X", w.f_x_hat, 0.63095, 1e-5);
}

#[test]
fn takeoff_derived_numbers() {
    let r = check(&load("to1-hybrid", &["model.controller=P"]));
    assert!(r.ok(), "{:?}", r.violations);
    let t = &r.takeoff;
    close("u_tn(φ*, 0)", t.u_tn, 5.3850, 1e-4);
    close("u_to(φ*, 0)", t.u_to, 8.0998, 1e-4);
    close("u_tn(φ*, −ū_F)", t.u_tn_opt, 5.6834, 1e-4);
    close("u_to(φ*, −ū_F)", t.u_to_opt, 7.8541, 1e-4);
    close("u_M*", t.u_m_star.unwrap(), 10.2104, 1e-4);
    close("φ^L", t.phi_limit, 0.718830, 1e-6);
    // φ̇^L(0.25) of the paper model lies between the LAV-P values at 0.2 and 0.4.
    assert!(t.phid_limit < 3.484921 && t.phid_limit > 2.156592);
    assert!(r.property1.foot_margin > 0.0 && (r.property1.k_f_u_f - 0.1225).abs() < 1e-12);
}

#[test]
fn violations_name_the_failing_check() {
    // A reference at rest: F₁^r = 0, so F₁^r < 0 and (19) fail (Prop. 2 cannot certify it).
    let r = check(&load("w1", &["phase.0.law.speed=0.0"]));
    assert!(!r.ok());
    let names: Vec<_> = r.violations.iter().map(|v| v.check.as_str()).collect();
    assert!(
        names.contains(&"F₁^r") && names.contains(&"Prop. 2 (19) lhs"),
        "{names:?}"
    );
    let f1 = r.violations.iter().find(|v| v.check == "F₁^r").unwrap();
    assert!(f1.by >= 0.0 && f1.to_string().contains("F₁^r"));
}

#[test]
fn every_scenario_file_loads_and_the_good_ones_pass() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let s = scenario::Scenario::load(&path).unwrap();
        supervisor::Supervisor::new(&s).unwrap();
        controller::Controller::new(&s).unwrap();
        let r = check(&s);
        if !s.name.contains("paper-gains") {
            assert!(r.ok(), "{}: {:?}", s.name, r.violations);
        }
    }
}
