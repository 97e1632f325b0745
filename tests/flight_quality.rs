//! report.json "flight_quality" of the mission through the real processes in lockstep: one entry
//! per phase flown, its figures equal to those this test computes from trace.csv's columns, and
//! one printed line per phase on stdout.

mod common;

use common::*;
use serde_json::Value;

/// A trace column as strings (mode, law).
fn text_column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<String> {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[i].clone()).collect()
}

fn figure(q: &Value, key: &str) -> f64 {
    q[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing or not a number: {q}"))
}

/// The figures of one phase from the trace rows `rows` (indices into the columns).
struct FromTrace {
    t_start: f64,
    t_end: f64,
    max_abs_phi: f64,
    max_abs_u_f: f64,
    saturated_steps: usize,
    max_position_error: Option<f64>,
    touchdown_speed: Option<f64>,
}

#[test]
fn mission_flight_quality_matches_the_trace_and_is_printed() {
    let out = out_dir("flight_quality_mission");
    let args = [
        scenario("mission.toml"),
        "--mode".into(),
        "lockstep".into(),
        "--no-bridge".into(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run(&out, &args);
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "dfav run failed: {}\nstdout: {stdout}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let r = report(&out);
    assert_eq!(
        mode_sequence(&r),
        ["L", "ToL", "FF", "SS", "FF", "ToL", "L"]
    );
    let h = 1.0 / r["rate_hz"].as_f64().expect("rate_hz");

    let (header, rows) = trace(&out);
    let t = column(&header, &rows, "t");
    let phase = column(&header, &rows, "phase");
    let x = column(&header, &rows, "x");
    let z = column(&header, &rows, "z");
    let phi = column(&header, &rows, "phi");
    let zd = column(&header, &rows, "zd");
    let u_f = column(&header, &rows, "u_F");
    let sat = column(&header, &rows, "sat");
    let x_r = column(&header, &rows, "x_r");
    let z_r = column(&header, &rows, "z_r");
    let mode = text_column(&header, &rows, "mode");
    let law = text_column(&header, &rows, "law");
    assert!(
        phase.iter().all(|p| p.is_finite()),
        "a lockstep trace has the phase of every row"
    );

    // Per phase, in the order flown, from the columns.
    let mut expected: Vec<(u32, FromTrace)> = vec![];
    for i in 0..rows.len() {
        let p = phase[i] as u32;
        if expected.last().is_none_or(|(q, _)| *q != p) {
            expected.push((
                p,
                FromTrace {
                    t_start: t[i],
                    t_end: t[i],
                    max_abs_phi: 0.0,
                    max_abs_u_f: 0.0,
                    saturated_steps: 0,
                    max_position_error: None,
                    touchdown_speed: None,
                },
            ));
        }
        let f = &mut expected.last_mut().unwrap().1;
        f.t_end = t[i];
        f.max_abs_phi = f.max_abs_phi.max(phi[i].abs());
        f.max_abs_u_f = f.max_abs_u_f.max(u_f[i].abs());
        f.saturated_steps += usize::from(sat[i] != 0.0);
        if law[i] == "free_flight" {
            let e = (x[i] - x_r[i]).hypot(z[i] - z_r[i]);
            f.max_position_error = Some(f.max_position_error.map_or(e, |m: f64| m.max(e)));
        }
        let touchdown = i > 0 && mode[i - 1] == "FF" && (mode[i] == "ToL" || mode[i] == "L");
        if touchdown && f.touchdown_speed.is_none() {
            f.touchdown_speed = Some(zd[i].abs());
        }
    }

    let fq = r["flight_quality"]
        .as_array()
        .unwrap_or_else(|| panic!("report.json has no flight_quality array: {r}"));
    let phases = r["phases"].as_array().expect("phases");
    assert_eq!(fq.len(), phases.len(), "one entry per phase: {fq:?}");
    assert_eq!(fq.len(), expected.len(), "phases in the trace");
    assert!(fq.len() >= 5, "the mission flies its phases: {fq:?}");
    let mut free_flight_phases = 0;
    for ((q, entry), (p, e)) in fq.iter().zip(phases).zip(&expected) {
        assert_eq!(q["phase"].as_u64(), Some(u64::from(*p)), "{q}");
        assert_eq!(q["phase"], entry["phase"], "{q}");
        assert_eq!(q["name"], entry["name"], "{q}");
        assert_eq!(q["law"], entry["law"], "{q}");
        for key in [
            "t_start",
            "t_end",
            "max_abs_phi_rad",
            "max_abs_u_f_n",
            "saturation_s",
        ] {
            assert!(figure(q, key).is_finite(), "{key}: {q}");
        }
        // 1e-12, not exact: serde_json's parser may round the last digit of report.json.
        assert!((figure(q, "t_start") - e.t_start).abs() <= 1e-12, "{q}");
        assert!((figure(q, "t_end") - e.t_end).abs() <= 1e-12, "{q}");
        assert!(
            (figure(q, "max_abs_phi_rad") - e.max_abs_phi).abs() <= 1e-12,
            "max |phi| of phase {p}: report {q}, trace {}",
            e.max_abs_phi
        );
        assert!(
            (figure(q, "max_abs_u_f_n") - e.max_abs_u_f).abs() <= 1e-12,
            "max |u_F| of phase {p}: report {q}, trace {}",
            e.max_abs_u_f
        );
        assert!(
            (figure(q, "saturation_s") - e.saturated_steps as f64 * h).abs() <= 1e-9,
            "saturation of phase {p}: report {q}, trace {} steps",
            e.saturated_steps
        );
        match e.max_position_error {
            Some(err) => {
                free_flight_phases += 1;
                let v = figure(q, "max_position_error_m");
                assert!(v.is_finite() && (v - err).abs() <= 1e-12, "{q} vs {err}");
            }
            None => assert!(q["max_position_error_m"].is_null(), "{q}"),
        }
        match e.touchdown_speed {
            Some(v) => assert!(
                (figure(q, "touchdown_speed_m_s") - v).abs() <= 1e-12,
                "{q} vs {v}"
            ),
            None => assert!(q["touchdown_speed_m_s"].is_null(), "{q}"),
        }
        // The printed line of this phase.
        let name = q["name"].as_str().unwrap_or("");
        let start = format!("  phase {p} {name} {:.3}-{:.3} s:", e.t_start, e.t_end);
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&start))
            .unwrap_or_else(|| panic!("no line `{start}` in stdout:\n{stdout}"));
        let phi_text = format!("max |phi| {:.3} rad", e.max_abs_phi);
        let u_f_text = format!("max |u_F| {:.2} N", e.max_abs_u_f);
        assert!(
            line.contains(&phi_text) && line.contains(&u_f_text),
            "{line}"
        );
    }
    assert!(free_flight_phases >= 2, "the mission flies free twice");
    let touchdowns = fq
        .iter()
        .filter(|q| !q["touchdown_speed_m_s"].is_null())
        .count();
    assert!(touchdowns >= 1, "the mission lands: {fq:?}");
}
