//! The imperfect loop over the real processes: `[link]` delays, jitters and loses Commands on
//! their way to the plant's actuators, `[sensors]` adds noise and delay to the pose the seats
//! see. Checked here from trace.csv (the true and the measured columns, `applied_seq`,
//! `applied_arrival_t`, `arrivals`) and report.json's `link` and `sensors`; runs are repeated
//! to show they are byte-identical, and another seed to show it is not.

use crate::common::*;
use dfav_report::Report;
use std::path::Path;

/// `dfav run ARGS` into `out` (lockstep, no bridge); panics with the output on failure.
fn fly(out: &Path, args: &[&str]) -> Report {
    let mut all = vec!["--no-bridge"];
    all.extend_from_slice(args);
    let o = run(out, &all);
    assert!(
        o.status.success(),
        "dfav run {args:?}: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    Report::read(&out.join("report.json")).expect("a typed report")
}

fn trace_text(out: &Path) -> String {
    std::fs::read_to_string(out.join("trace.csv")).expect("trace.csv")
}

/// A pure delay of a whole number of steps: the Command in force over step k is the one issued
/// d/h steps earlier, in force from t_k exactly (never an ulp after), and nothing arrives inside
/// a step. A delay of 2.5 steps: at t_k the Command of ⌈d/h⌉ = 3 steps earlier is in force, and
/// the next one arrives at t_k + h/2, which splits the step.
#[test]
fn a_pure_delay_applies_the_command_issued_ceil_d_over_h_steps_earlier() {
    let hover = scenario("hover-step.toml");
    let out = out_dir("imperfect_delay_3ms");
    let report = fly(&out, &[&hover, "--set", "link.delay=0.003"]);
    let (h, rows) = trace(&out);
    let mut checked = 0;
    for row in rows.iter().take(rows.len() - 1) {
        let k: u64 = cell(&h, row, "seq").parse().unwrap();
        let seq = cell(&h, row, "applied_seq");
        let arrival = cell(&h, row, "applied_arrival_t");
        assert_eq!(
            cell(&h, row, "arrivals"),
            "",
            "step {k}: an arrival inside it"
        );
        if k < 3 {
            assert_eq!((seq, arrival), ("", ""), "step {k}: the initial hold");
            continue;
        }
        assert_eq!(seq.parse::<u64>().unwrap(), k - 3, "step {k}");
        let t: f64 = cell(&h, row, "t").parse().unwrap();
        let a: f64 = arrival.parse().unwrap();
        assert!(
            (a - k as f64 * 1e-3).abs() < 1e-12 && a <= t + 1e-12,
            "step {k}: {a} vs {t}"
        );
        checked += 1;
    }
    assert!(checked > 4000, "{checked} steps checked");
    let link = report.link.expect("report.link");
    assert_eq!(link.lost + link.overtaken, 0);
    assert_eq!(link.realised_delay_min_s, 0.003);
    assert_eq!(link.realised_delay_max_s, 0.003);
    assert_eq!(link.realised_jitter_std_s, 0.0);

    let out = out_dir("imperfect_delay_2_5ms");
    fly(&out, &[&hover, "--set", "link.delay=0.0025"]);
    let (h, rows) = trace(&out);
    for row in rows.iter().skip(3).take(rows.len() - 5) {
        let k: u64 = cell(&h, row, "seq").parse().unwrap();
        // In force at the step's end: Command k-2, arrived at t_k + 0.5 ms, listed as an arrival.
        assert_eq!(
            cell(&h, row, "applied_seq"),
            (k - 2).to_string(),
            "step {k}"
        );
        let arrivals = cell(&h, row, "arrivals");
        let parts: Vec<&str> = arrivals.split(':').collect();
        assert_eq!(parts.len(), 4, "step {k}: one arrival, got `{arrivals}`");
        let t: f64 = parts[0].parse().unwrap();
        assert!((t - (k as f64 + 0.5) * 1e-3).abs() < 1e-9, "step {k}: {t}");
        assert_eq!(parts[1], (k - 2).to_string());
    }
}

/// 10 % loss over 5 000 Commands: the lost fraction lies within binomial bounds (5 sd), the
/// trace never applies a lost Command, and what it applies is never older than what it applied.
#[test]
fn the_loss_fraction_lies_within_binomial_bounds_and_lost_commands_are_never_applied() {
    let out = out_dir("imperfect_loss");
    let report = fly(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--set",
            "link.loss=0.1",
            "--set",
            "link.seed=7",
        ],
    );
    let link = report.link.expect("report.link");
    let n = link.sent as f64;
    assert!(link.sent >= 5000, "{link:?}");
    let sd = (n * 0.1 * 0.9).sqrt();
    assert!(
        (link.lost as f64 - 0.1 * n).abs() < 5.0 * sd,
        "lost {} of {}",
        link.lost,
        link.sent
    );
    assert_eq!(link.realised_loss, link.lost as f64 / n);
    // No delay: a Command that arrives takes effect at once, so applied_seq = k or held.
    let (h, rows) = trace(&out);
    let mut held = 0u64;
    let mut last = None;
    for row in rows.iter().take(rows.len() - 1) {
        let k: u64 = cell(&h, row, "seq").parse().unwrap();
        let Ok(seq) = cell(&h, row, "applied_seq").parse::<u64>() else {
            held += 1; // Command 0 lost: the initial hold
            continue;
        };
        assert!(seq <= k && last.is_none_or(|l| seq >= l), "step {k}: {seq}");
        held += u64::from(seq != k);
        last = Some(seq);
    }
    assert_eq!(held, link.lost, "held steps = lost Commands");
}

/// Noise of known std on every measured field: the std measured here from the trace (meas_f −
/// f) is within 5 % of the configured one and agrees with report.json's; a field without a
/// model is exact; the plant integrates the truth (the true columns differ from the measured).
#[test]
fn the_noise_std_measured_from_the_trace_is_the_configured_one() {
    let out = out_dir("imperfect_noise");
    let stds = [
        ("x", 0.001),
        ("z", 0.002),
        ("phi", 0.002),
        ("xd", 0.01),
        ("zd", 0.01),
        ("phid", 0.02),
    ];
    let mut args = vec![scenario("hover-step.toml")];
    for (f, s) in stds {
        args.push("--set".into());
        args.push(format!("sensors.{f}.std={s}"));
    }
    args.extend(["--set".into(), "sensors.z.bias=0.005".into()]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let report = fly(&out, &refs);
    let sensors = report.sensors.expect("report.sensors");
    let (h, rows) = trace(&out);
    for (f, std) in stds {
        let truth = column(&h, &rows, f);
        let meas = column(&h, &rows, &format!("meas_{f}"));
        let e: Vec<f64> = meas.iter().zip(&truth).map(|(m, t)| m - t).collect();
        let n = e.len() as f64;
        let mean = e.iter().sum::<f64>() / n;
        let sd = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!((sd / std - 1.0).abs() < 0.05, "{f}: std {sd} vs {std}");
        let bias = if f == "z" { 0.005 } else { 0.0 };
        assert!(
            (mean - bias).abs() < 5.0 * std / n.sqrt(),
            "{f}: bias {mean}"
        );
        let r = &sensors.fields[f];
        assert!(
            (r.realised_std - sd).abs() < 1e-9 * std.max(sd),
            "{f}: {r:?} vs {sd}"
        );
    }

    // A sensor delay of 3 steps with no noise: meas_x at k is x at k − 3.
    let out = out_dir("imperfect_sensor_delay");
    fly(
        &out,
        &[&scenario("hover-step.toml"), "--set", "sensors.delay=0.003"],
    );
    let (h, rows) = trace(&out);
    let x = column(&h, &rows, "x");
    let mx = column(&h, &rows, "meas_x");
    for k in 3..x.len() {
        assert_eq!(mx[k].to_bits(), x[k - 3].to_bits(), "step {k}");
    }
}

/// The full bench profile: two runs are byte-identical (and so with another wait strategy);
/// another seed gives another run.
#[test]
fn runs_with_models_on_are_byte_identical_and_another_seed_differs() {
    let args = [
        scenario("hover-step.toml"),
        "--set".into(),
        "link.delay=0.002".into(),
        "--set".into(),
        "link.jitter={ dist = \"normal\", std = 0.001 }".into(),
        "--set".into(),
        "link.loss=0.05".into(),
        "--set".into(),
        "sensors.x.std=0.001".into(),
        "--set".into(),
        "sensors.phid.std=0.02".into(),
    ];
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let a = out_dir("imperfect_same_a");
    let b = out_dir("imperfect_same_b");
    let c = out_dir("imperfect_other_seed");
    fly(&a, &refs);
    let mut with_wait = refs.clone();
    with_wait.extend(["--wait", "event"]);
    fly(&b, &with_wait);
    let mut other = refs.clone();
    other.extend(["--set", "link.seed=2", "--set", "sensors.seed=2"]);
    fly(&c, &other);
    let (ta, tb, tc) = (trace_text(&a), trace_text(&b), trace_text(&c));
    assert!(ta.contains("meas_x") && ta.contains("arrivals"));
    assert!(ta == tb, "two runs of one seed differ");
    assert!(ta != tc, "another seed gave the same run");
    let overtaken = Report::read(&a.join("report.json"))
        .unwrap()
        .link
        .unwrap()
        .overtaken;
    assert!(
        overtaken > 0,
        "a normal jitter of 1 ms at 1 kHz reorders Commands"
    );
}

/// With everything off, a run writes the trace it wrote before the models existed: the same
/// columns, and explicitly-off models change nothing.
#[test]
fn models_off_change_nothing() {
    let a = out_dir("imperfect_off_default");
    let b = out_dir("imperfect_off_explicit");
    fly(&a, &[&scenario("w3.toml")]);
    fly(
        &b,
        &[
            &scenario("w3.toml"),
            "--set",
            "link.delay=0",
            "--set",
            "link.loss=0",
            "--set",
            "sensors.x.std=0",
            "--set",
            "sensors.delay=0",
        ],
    );
    let text = trace_text(&a);
    assert!(text == trace_text(&b));
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(",flags,resample_inputs"), "{header}");
    let r = Report::read(&a.join("report.json")).unwrap();
    assert!(r.link.is_none() && r.sensors.is_none());
}

/// The bench profile (scenarios/bench-profile.toml: 2 ms delay, 1 ms jitter, 1 % loss and
/// sensor noise on the mission): the mission completes L, ToL, FF, SS, FF, ToL, L within its
/// flight-quality bounds, and the supervisor's estimate changes exactly as often as the plant's
/// mode (no chatter).
#[test]
fn the_mission_completes_on_the_bench_profile_without_chatter() {
    let out = out_dir("imperfect_bench_profile");
    let report = fly(&out, &[&scenario("bench-profile.toml")]);
    let modes: Vec<&str> = report.modes.iter().map(|m| m.mode.as_str()).collect();
    assert_eq!(modes, ["L", "ToL", "FF", "SS", "FF", "ToL", "L"]);
    assert_eq!(report.exit_reason, "mission done");
    let est: Vec<&str> = report
        .estimated_modes
        .iter()
        .map(|m| m.mode.as_str())
        .collect();
    assert_eq!(est, modes, "the estimate chattered");
    let m = &report.flight_quality.mission;
    let tilt = m.liftoff_tilt_rad.expect("lifts off");
    assert!(m.max_abs_phi_ff_rad.unwrap() <= tilt + 0.02, "{m:?}");
    assert!(
        m.max_abs_phi_ff_after_half_second_rad.unwrap() <= 0.15,
        "{m:?}"
    );
    assert!(m.lateral_excursion_2s_m.unwrap() <= 0.1, "{m:?}");
    assert!(m.min_foot_clearance_m.unwrap() >= 0.02, "{m:?}");
    assert!(m.final_touchdown_speed_m_s.unwrap() <= 0.35, "{m:?}");
    let link = report.link.expect("link");
    assert!(link.lost > 0 && link.applied > 0);
    assert!(
        (link.realised_delay_mean_s - 0.0025).abs() < 1e-4,
        "{link:?}"
    );
}

/// Bad values: exit 2 with the key named.
#[test]
fn bad_link_and_sensor_values_name_their_key() {
    let out = out_dir("imperfect_bad");
    let empty = out_dir("imperfect_bad_measured");
    let measured = format!(
        "link.jitter={{ dist = \"measured\", run = \"{}\" }}",
        empty.display()
    );
    let cases: [(&str, &str); 6] = [
        ("link.delay=-0.001", "link.delay: -0.001"),
        (
            "link.loss=1.5",
            "link.loss: 1.5 is not a probability in [0, 1]",
        ),
        (
            "sensors.phi.std=-1",
            "sensors.phi.std: -1 is not a std >= 0",
        ),
        (
            "link.jitter={ dist = \"uniform\", low = 0.002, high = 0.001 }",
            "link.jitter.high",
        ),
        (&measured, "no column `loop_us`"),
        ("sensors.alpha.std=0.1", "alpha"),
    ];
    std::fs::write(empty.join("timing.csv"), "seq,t\n0,0\n").unwrap();
    for (set, needle) in cases {
        let o = run(
            &out,
            &[&scenario("hover-step.toml"), "--no-bridge", "--set", set],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(needle), "{set}: `{needle}` not in {err}");
    }
}

/// `dfav replay` stays exact with the models on: the record carries every applied input with
/// its instant (start inputs, arrivals inside steps, contacts inside steps), and the plant
/// integrates those rather than delay the replayed inputs again. Also in realtime, where the
/// link adds to the real latency; and a what-if from T, twice, is the same run twice.
#[test]
fn runs_with_models_on_replay_exactly() {
    let models = [
        "--set",
        "link.delay=0.0013",
        "--set",
        "link.jitter={ dist = \"normal\", std = 0.001 }",
        "--set",
        "link.loss=0.05",
        "--set",
        "sensors.x.std=0.001",
        "--set",
        "sensors.phi.std=0.002",
    ];
    let w3 = scenario("w3.toml");
    let out = out_dir("imperfect_replay_w3");
    let mut args = vec![w3.as_str()];
    args.extend(models);
    fly(&out, &args);
    let (h, rows) = trace(&out);
    let inside = |name: &str| {
        rows.iter()
            .filter(|r| !cell(&h, r, name).is_empty())
            .count()
    };
    assert!(inside("arrivals") > 100 && inside("resample_inputs") > 0);
    crate::replay::assert_replays_exactly(&out);

    let _slot = realtime_slot();
    let out = out_dir("imperfect_replay_realtime");
    let mut args = vec![w3.as_str(), "--mode", "realtime", "--duration", "6"];
    args.extend(models);
    fly(&out, &args);
    crate::replay::assert_replays_exactly(&out);
    drop(_slot);

    let a = out_dir("imperfect_whatif_a");
    let b = out_dir("imperfect_whatif_b");
    for what_if in [&a, &b] {
        let o = crate::replay::replay(
            &out,
            what_if,
            &["--from", "3", "--controller", "stock", "--no-bridge"],
        );
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert!(trace_text(&a) == trace_text(&b), "a what-if twice differs");
}

/// The recording shows what the seats saw beside the truth: with `[sensors]` on, the
/// viewer-bridge logs the measured pose every step (checked with the real Rerun tooling); with
/// them off it logs none.
#[test]
fn the_recording_has_the_measured_pose_beside_the_truth() {
    let Some(py) = crate::bridge_support::rerun_venv("imperfect_loop::recording") else {
        return;
    };
    for (tag, sets, expect) in [
        (
            "imperfect_rrd_on",
            &["--set", "sensors.phi.std=0.002"][..],
            1001,
        ),
        ("imperfect_rrd_off", &[][..], 0),
    ] {
        let out = out_dir(tag);
        let mut args = vec![scenario("hover-step.toml")];
        args.extend(["--duration", "1"].map(String::from));
        args.extend(sets.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&out, &refs);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v = crate::bridge_support::inspect(&py, &out.join("recording.rrd"));
        for path in ["plots/sensors/position", "plots/sensors/attitude"] {
            assert_eq!(
                crate::bridge_support::rows(&v, path),
                expect,
                "{tag} {path}"
            );
        }
        assert_eq!(
            crate::bridge_support::rows(&v, "plots/states/position"),
            1001
        );
    }
}
