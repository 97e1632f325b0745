//! Every scenario of docs/model.md section 6 through the real processes in lockstep: golden
//! numbers of docs/model.md section 7 within the "digital (ZOH) control at 1 kHz" tolerance classes of section 8, and
//! exact mode sequences.

use crate::common::*;
use dfav_report::Report;
use serde_json::Value;

/// docs/model.md section 8, digital (ZOH) control at 1 kHz.
const T: f64 = 5e-3;
const S: f64 = 5e-2;
const E: f64 = 3e-3;
const F: f64 = 5e-2;

fn run_scenario(test: &str, file: &str, extra: &[&str]) -> Report {
    let out = out_dir(test);
    let mut args = vec![scenario(file)];
    args.extend(
        ["--mode", "lockstep", "--no-bridge"]
            .iter()
            .map(|s| s.to_string()),
    );
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run_ok(&out, &args)
}

/// Key figure `name` (report.json `figures` is a map by figure name).
fn fig(r: &Report, name: &str) -> f64 {
    r.figures
        .get(name)
        .copied()
        .flatten()
        .unwrap_or_else(|| panic!("figure {name} missing: {:?}", r.figures))
}

fn close(r: &Report, name: &str, golden: f64, tol: f64) {
    let v = fig(r, name);
    assert!(
        (v - golden).abs() <= tol,
        "{name}: {v} vs golden {golden} (tol {tol}), diff {}",
        v - golden
    );
}

fn modes(r: &Report) -> Vec<String> {
    mode_sequence(r)
}

fn variant(v: &str) -> [String; 2] {
    [
        format!("--set=model.plant={v}"),
        format!("--set=model.controller={v}"),
    ]
}

#[test]
fn to1_naive_overturns_p_and_c() {
    for (v, t_over, phid) in [("P", 1.627267, 4.112520), ("C", 1.652491, 3.855184)] {
        let [a, b] = variant(v);
        let r = run_scenario(&format!("to1_naive_{v}"), "to1-naive.toml", &[&a, &b]);
        assert_eq!(modes(&r), ["L", "ToL", "Fault"], "{v}");
        close(&r, "t_turn", 1.191858, T);
        close(&r, "t_overturn", t_over, T);
        close(&r, "phid_at_overturn", phid, S);
    }
}

#[test]
fn to1_step_overturns_p_and_c() {
    for (v, t_over) in [("P", 1.074713), ("C", 1.097832)] {
        let [a, b] = variant(v);
        let r = run_scenario(&format!("to1_step_{v}"), "to1-step.toml", &[&a, &b]);
        assert_eq!(modes(&r), ["L", "ToL", "Fault"], "{v}");
        close(&r, "t_overturn", t_over, T);
    }
}

#[test]
fn to1_hybrid_aborts_and_lands_p_and_c() {
    let cases = [
        (
            "P", 0.951725, 1.378222, 0.327501, 1.041296, 7.613796, 0.501096,
        ),
        (
            "C", 0.955490, 1.339586, 0.318671, 0.900602, 7.643924, 0.453618,
        ),
    ];
    for (v, t_abort, t_land, phi_a, phid_a, um_a, phi_max) in cases {
        let [a, b] = variant(v);
        let r = run_scenario(&format!("to1_hybrid_{v}"), "to1-hybrid.toml", &[&a, &b]);
        assert_eq!(modes(&r), ["L", "ToL", "L"], "{v}");
        assert!(
            r.events.iter().any(|e| e.kind == "abort"),
            "{v}: no abort event"
        );
        close(&r, "t_turn", 0.710425, T);
        close(&r, "t_abort", t_abort, T);
        close(&r, "t_landed", t_land, T);
        close(&r, "phi_at_abort", phi_a, S);
        close(&r, "phid_at_abort", phid_a, S);
        close(&r, "u_M_at_abort", um_a, S);
        close(&r, "phi_max", phi_max, S);
    }
}

#[test]
fn to2_hybrid_lifts_off() {
    let r = run_scenario("to2_hybrid", "to2-hybrid.toml", &[]);
    assert_eq!(modes(&r), ["L", "ToL", "FF"]);
    assert!(
        fig(&r, "t_liftoff") < 1.0,
        "lift-off within a fraction of a second"
    );
}

#[test]
fn d1_drop_lands() {
    let r = run_scenario("d1", "d1.toml", &[]);
    assert_eq!(modes(&r), ["FF", "ToL", "L"]);
}

/// Lowest z of feet P1 and P2 in the trace (feet 0.14 m lateral, 0.16 m below the CoM).
fn lowest_foot(out: &std::path::Path) -> f64 {
    let (h, rows) = trace(out);
    let (z, phi) = (column(&h, &rows, "z"), column(&h, &rows, "phi"));
    z.iter()
        .zip(&phi)
        .map(|(z, p)| z - 0.16 * p.cos() - 0.14 * p.sin().abs())
        .fold(f64::INFINITY, f64::min)
}

/// A level drop (φ = 0, or the −1e-15 a level descent leaves) stops on both feet at the
/// touchdown: FF → L with φ unchanged, no foot through the ground (docs/contact.md).
#[test]
fn d1_level_drop_lands_on_both_feet() {
    for phi in ["0", "-1e-15"] {
        let out = out_dir(&format!("d1_level_{phi}"));
        let set = format!("--set=initial.phi={phi}");
        let r = run_ok(
            &out,
            &[
                &scenario("d1.toml"),
                "--mode",
                "lockstep",
                "--no-bridge",
                &set,
            ],
        );
        assert_eq!(modes(&r), ["FF", "L"], "phi {phi}");
        let (h, rows) = trace(&out);
        let want: f64 = phi.parse().unwrap();
        for p in column(&h, &rows, "phi") {
            assert_eq!(p, want, "phi {phi}: φ changed to {p}");
        }
        let low = lowest_foot(&out);
        assert!(low >= -1e-6, "phi {phi}: a foot {low} m below the ground");
    }
}

/// Tilted away from a wall, foot P1 reaches the wall before the bumper does: the plant's
/// penetration invariant ends the run in SING and dfav-plant names the point on stderr.
#[test]
fn a_foot_through_the_wall_is_a_named_sing() {
    let out = out_dir("d1_foot_through_wall");
    let r = run_ok(
        &out,
        &[
            &scenario("d1.toml"),
            "--mode",
            "lockstep",
            "--no-bridge",
            "--set=world.wall_x=0.19",
            "--set=initial.phi=-0.3",
            "--set=initial.foot_height=0.3",
        ],
    );
    assert_eq!(modes(&r), ["FF", "SING"]);
    let log = std::fs::read_to_string(out.join("logs/plant.log")).expect("plant.log");
    let line = log
        .lines()
        .find(|l| l.starts_with("dfav-plant: SING at t = "))
        .unwrap_or_else(|| panic!("no SING line in plant.log:\n{log}"));
    assert!(
        line.contains(": foot P1 is ") && line.ends_with(" m behind the wall (in FF)"),
        "{line}"
    );
}

#[test]
fn w1_paper_tracks_the_wall_reference() {
    let [a, b] = variant("P");
    let r = run_scenario(
        "w1_p",
        "w1.toml",
        &[&a, &b, "--set=report.marks=[5.0, 10.0]"],
    );
    assert_eq!(modes(&r), ["SS"]);
    close(&r, "beta_end", 1.7499936, S);
    close(&r, "theta_end", 0.2411972, S);
    close(&r, "u_M_end", 7.954200, S);
    close(&r, "e_theta_at_5", -1.49181e-3, E);
    close(&r, "e_beta_at_5", 7.45906e-4, E);
    close(&r, "max_abs_e_theta_after_10", 8.6668e-5, E);
    close(&r, "min_F_X", 0.773677, F);
    close(&r, "min_N", 0.773591, F);
    close(&r, "max_abs_u_F", 0.207754, S);
}

#[test]
fn w2_adaptive_estimate_converges_and_paper_gains_fail() {
    let r = run_scenario("w2", "w2.toml", &[]);
    assert_eq!(modes(&r), ["SS"]);
    let lambda = fig(&r, "lambda_hat_final");
    assert!(
        (lambda - 1.5).abs() < 0.015,
        "lambda_hat {lambda} not within 1 % of 1.5"
    );
    let r = run_scenario("w2_paper_gains", "w2-paper-gains.toml", &[]);
    assert_eq!(modes(&r), ["SS", "SING"]);
}

#[test]
fn w3_corrected_stays_on_the_wall() {
    let r = run_scenario("w3_c", "w3.toml", &["--set=report.contact_marks=[3.0]"]);
    assert_eq!(modes(&r), ["FF", "SS"]);
    close(&r, "t_impact", 4.340462, T);
    close(&r, "phi_at_impact", 0.0437669, S);
    close(&r, "xd_at_impact", 0.0843934, S);
    close(&r, "thetad_plus", 0.330154, S);
    close(&r, "betad_plus", -0.0513896, S);
    close(&r, "min_F_X", 0.691373, F);
    close(&r, "max_phi_in_SS", 0.0698207, S);
    close(&r, "max_abs_u_F_in_SS", 0.180787, S);
    close(&r, "ff_max_abs_x_err_before_contact", 3.1139e-3, E);
    close(&r, "max_abs_e_beta_after_contact_plus_3", 7.533e-4, E);
    close(&r, "beta_end", 1.346156, S);
}

/// W3-P bounces off at once (docs/model.md section 6: FF → SEP). The plant pauses the step at the wall impact
/// and the control is resampled there (a RESAMPLE State k at the contact): the separation guard
/// at the post-impact state sees the wall law's first command, F_X⁺ = −0.44 N < 0, so SS is
/// never entered for any time (with the free-flight command held over the step it pressed on the
/// wall, F_X > 0, and the plant reported SS for the rest of the impact step).
#[test]
fn w3_paper_bounces_off() {
    let [a, b] = variant("P");
    let r = run_scenario("w3_p", "w3.toml", &[&a, &b]);
    assert_eq!(modes(&r), ["FF", "SEP"]);
    close(&r, "t_impact", 4.340462, T);
    close(&r, "t_separation", 4.340462, T);
    assert_eq!(
        fig(&r, "t_separation"),
        fig(&r, "t_impact"),
        "separation at the impact instant"
    );
    close(&r, "F_X_plus_after_command", -0.44, F);
}

#[test]
fn mission_visits_every_mode_in_order_and_lands() {
    let out = out_dir("mission");
    let r = run_ok(&out, &["--mode", "lockstep"]);
    let seq = modes(&r);
    let wanted = ["L", "ToL", "FF", "SS", "FF", "ToL", "L"];
    let mut it = seq.iter();
    for w in wanted {
        assert!(
            it.any(|m| m == w),
            "mission modes {seq:?} do not visit {wanted:?} in order"
        );
    }
    assert_eq!(
        seq.last().map(String::as_str),
        Some("L"),
        "mission must end landed: {seq:?}"
    );
    assert_eq!(r.exit_reason, "mission done");
    assert!(out.join("recording.rrd").exists());
}

#[test]
fn check_reports_derived_quantities_and_prop2() {
    let o = dfav()
        .args(["check", &scenario("w1.toml"), "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c: Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = &c["wall"];
    let near = |v: &Value, golden: f64, tol: f64| {
        let v = v.as_f64().unwrap();
        assert!((v - golden).abs() <= tol, "{v} vs {golden}");
    };
    near(&w["u_m_hat"], 7.8697, 1e-4);
    near(&w["u_f_hat"], 0.08638, 1e-5);
    near(&w["f_x_hat"], 0.63095, 1e-5);
    near(&w["prop2"]["lhs_19"], -6.84, 5e-3);
    near(&w["prop2"]["lhs_20"], 10.91, 5e-3);
    assert!(w["f1_r"].as_f64().unwrap() < 0.0 && w["f2_r"].as_f64().unwrap() > 0.0);
    let o = dfav()
        .args(["check", &scenario("to1-hybrid.toml"), "--json"])
        .output()
        .unwrap();
    let c: Value = serde_json::from_slice(&o.stdout).unwrap();
    let t = &c["takeoff"];
    near(&t["u_tn"], 5.3850, 1e-4);
    near(&t["u_to"], 8.0998, 1e-4);
    near(&t["u_tn_opt"], 5.6834, 1e-4);
    near(&t["u_to_opt"], 7.8541, 1e-4);
    near(&t["u_m_star"], 10.2104, 1e-4);
    near(&t["phi_limit"], 0.718830, 1e-6);
}

/// Sliding down makes F1^r > 0: `dfav run` refuses it, names the condition and the margin, and
/// runs it with --force.
#[test]
fn run_refuses_a_wall_reference_violating_f1r_unless_forced() {
    let out = out_dir("refuse_f1r");
    let w1 = scenario("w1.toml");
    let sliding_down = [
        &w1,
        "--set",
        "phase.0.law.speed=-0.05",
        "--duration",
        "0.5",
        "--no-bridge",
    ];
    let o = run(&out, &sliding_down);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("F₁^r") && err.contains("--force"), "{err}");
    let r = run_ok(&out, &[&sliding_down[..], &["--force"]].concat());
    assert!(r.completed);
}
