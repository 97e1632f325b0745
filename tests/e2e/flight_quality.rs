//! report.json "flight_quality" of the mission through the real processes in lockstep: one entry
//! per phase flown and the run-wide mission figures (lift-off tilt, max |phi| in free flight,
//! lateral excursion in the 2 s after lift-off, lowest foot while airborne, final touchdown
//! speed), equal to those this test computes from trace.csv's columns, and one printed line per
//! phase plus one for the mission on stdout.

use crate::common::*;

/// A trace column as strings (mode, law).
fn text_column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<String> {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[i].clone()).collect()
}

/// A figure that must be there (and finite: the report writes a non-finite one null).
fn figure(v: Option<f64>, key: &str, q: &dyn std::fmt::Display) -> f64 {
    v.unwrap_or_else(|| panic!("{key} missing or not a number: {q}"))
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
    let h = 1.0 / r.rate_hz;

    let (header, rows) = trace(&out);
    let t = column(&header, &rows, "t");
    let phase = column(&header, &rows, "phase");
    let x = column(&header, &rows, "x");
    let z = column(&header, &rows, "z");
    let phi = column(&header, &rows, "phi");
    let zd = column(&header, &rows, "zd");
    let u_f = column(&header, &rows, "u_F_cmd");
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

    let fq = &r.flight_quality.phases;
    let phases = &r.phases;
    assert_eq!(fq.len(), phases.len(), "one entry per phase: {fq:?}");
    assert_eq!(fq.len(), expected.len(), "phases in the trace");
    assert!(fq.len() >= 5, "the mission flies its phases: {fq:?}");
    let mut free_flight_phases = 0;
    for ((q, entry), (p, e)) in fq.iter().zip(phases).zip(&expected) {
        assert_eq!(q.phase, *p, "{q}");
        assert_eq!(q.phase, entry.phase, "{q}");
        assert_eq!(q.name.as_ref(), Some(&entry.name), "{q}");
        assert_eq!(q.law.as_ref(), Some(&entry.law), "{q}");
        let max_abs_phi = figure(q.max_abs_phi_rad, "max_abs_phi_rad", q);
        let max_abs_u_f = figure(q.max_abs_u_f_n, "max_abs_u_f_n", q);
        let saturation = figure(q.saturation_s, "saturation_s", q);
        for (key, v) in [
            ("t_start", q.t_start),
            ("t_end", q.t_end),
            ("max_abs_phi_rad", max_abs_phi),
            ("max_abs_u_f_n", max_abs_u_f),
            ("saturation_s", saturation),
        ] {
            assert!(v.is_finite(), "{key}: {q}");
        }
        // 1e-12, not exact: serde_json's parser may round the last digit of report.json.
        assert!((q.t_start - e.t_start).abs() <= 1e-12, "{q}");
        assert!((q.t_end - e.t_end).abs() <= 1e-12, "{q}");
        assert!(
            (max_abs_phi - e.max_abs_phi).abs() <= 1e-12,
            "max |phi| of phase {p}: report {q}, trace {}",
            e.max_abs_phi
        );
        assert!(
            (max_abs_u_f - e.max_abs_u_f).abs() <= 1e-12,
            "max |u_F| of phase {p}: report {q}, trace {}",
            e.max_abs_u_f
        );
        assert!(
            (saturation - e.saturated_steps as f64 * h).abs() <= 1e-9,
            "saturation of phase {p}: report {q}, trace {} steps",
            e.saturated_steps
        );
        match e.max_position_error {
            Some(err) => {
                free_flight_phases += 1;
                let v = figure(q.max_position_error_m, "max_position_error_m", q);
                assert!(v.is_finite() && (v - err).abs() <= 1e-12, "{q} vs {err}");
            }
            None => assert!(q.max_position_error_m.is_none(), "{q}"),
        }
        match e.touchdown_speed {
            Some(v) => assert!(
                (figure(q.touchdown_speed_m_s, "touchdown_speed_m_s", q) - v).abs() <= 1e-12,
                "{q} vs {v}"
            ),
            None => assert!(q.touchdown_speed_m_s.is_none(), "{q}"),
        }
        // The printed line of this phase.
        let name = q.name.as_deref().unwrap_or("");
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
        .filter(|q| q.touchdown_speed_m_s.is_some())
        .count();
    assert!(touchdowns >= 1, "the mission lands: {fq:?}");

    // The run-wide figures, from the columns: lift-off is the first FF row after L or ToL;
    // airborne rows are the FF rows from it on.
    let m = &r.flight_quality.mission;
    let lo = (1..rows.len())
        .find(|&i| mode[i] == "FF" && (mode[i - 1] == "L" || mode[i - 1] == "ToL"))
        .expect("the mission lifts off");
    let last_touchdown = (1..rows.len())
        .rev()
        .find(|&i| mode[i - 1] == "FF" && (mode[i] == "ToL" || mode[i] == "L"))
        .expect("the mission touches down");
    // Feet P1, P2 at (∓lateral, −below) in the body frame: z − l sin(φ ± γ).
    let params = scenario::Scenario::load(std::path::Path::new(&scenario("mission.toml")))
        .expect("mission.toml")
        .params();
    let (lat, below) = (params.foot.lateral, params.foot.below);
    let (l, gamma) = (lat.hypot(below), below.atan2(lat));
    let (mut max_phi, mut lateral, mut lowest) = (0.0f64, 0.0f64, f64::INFINITY);
    for i in (lo..rows.len()).filter(|&i| mode[i] == "FF") {
        max_phi = max_phi.max(phi[i].abs());
        if t[i] <= t[lo] + 2.0 + 1e-9 {
            lateral = lateral.max((x[i] - x[lo]).abs());
        }
        if t[i] >= t[lo] + 0.2 - 1e-9 && t[i] <= t[last_touchdown] - 0.5 + 1e-9 {
            let foot = (z[i] - l * (phi[i] + gamma).sin()).min(z[i] - l * (gamma - phi[i]).sin());
            lowest = lowest.min(foot);
        }
    }
    let close = |key: &str, v: Option<f64>, want: f64| {
        let got = figure(v, key, m);
        assert!(
            (got - want).abs() <= 1e-12,
            "{key}: report {got}, trace {want}: {m}"
        );
    };
    close("liftoff_t_s", m.liftoff_t_s, t[lo]);
    close("liftoff_tilt_rad", m.liftoff_tilt_rad, phi[lo].abs());
    close("max_abs_phi_ff_rad", m.max_abs_phi_ff_rad, max_phi);
    close("lateral_excursion_2s_m", m.lateral_excursion_2s_m, lateral);
    close("min_foot_clearance_m", m.min_foot_clearance_m, lowest);
    close(
        "final_touchdown_t_s",
        m.final_touchdown_t_s,
        t[last_touchdown],
    );
    close(
        "final_touchdown_speed_m_s",
        m.final_touchdown_speed_m_s,
        zd[last_touchdown].abs(),
    );
    // The mission's flight bounds, on the trace of the real processes (supervisor/tests/
    // flight_bounds.rs asserts them with parameter variations on the in-process chain).
    assert!(
        max_phi <= phi[lo].abs() + 0.02,
        "max |phi| in FF {max_phi} vs lift-off {}",
        phi[lo]
    );
    assert!(
        lateral <= 0.1,
        "lateral excursion in the 2 s after lift-off: {lateral} m"
    );
    assert!(
        lowest >= 0.02,
        "a foot within 2 cm of the ground while airborne: {lowest} m"
    );
    assert!(
        zd[last_touchdown].abs() <= 0.35,
        "final touchdown at {} m/s",
        zd[last_touchdown]
    );
    let late_phi = (lo..rows.len())
        .filter(|&i| mode[i] == "FF" && t[i] >= t[lo] + 0.5 - 1e-9)
        .map(|i| phi[i].abs())
        .fold(0.0f64, f64::max);
    assert!(
        late_phi <= 0.15,
        "|phi| {late_phi} rad from 0.5 s after lift-off on"
    );
    let line = format!(
        "  mission: lift-off {:.3} s at {:.3} rad, max |phi| in FF {max_phi:.3} rad, lateral 2 s \
         {lateral:.3} m, lowest foot {lowest:.3} m, final touchdown {:.3} m/s",
        t[lo],
        phi[lo].abs(),
        zd[last_touchdown].abs()
    );
    assert!(
        stdout.lines().any(|l| l == line),
        "no line `{line}` in stdout:\n{stdout}"
    );
}
