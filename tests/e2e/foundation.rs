//! Foundation: four real processes over iceoryx2 in both timing modes, the outputs of a run,
//! determinism, errors and a killed peer.

use crate::common::*;
use std::time::{Duration, Instant};

/// The hover-then-step scenario holds its target: the free-flight law (kp = kd = 4, attitude
/// loop 100/20) follows a septic rest-to-rest move; docs/model.md's W3-C golden number bounds its
/// tracking error during such a move by 3.1e-3 m, and 2 s after the move ends the error has
/// decayed further, so 1e-2 m (3x the golden) for the position and 1e-2 rad for the attitude.
#[test]
fn hover_step_lockstep_completes_and_holds_position() {
    let out = out_dir("hover_step");
    let r = run_ok(&out, &[&scenario("hover-step.toml"), "--mode", "lockstep"]);
    assert!(r.completed);
    assert_eq!(r.timing_mode, "lockstep");
    assert_eq!(r.steps, 5001, "5 s at 1 kHz plus the final state");
    assert_eq!(mode_sequence(&r), vec!["FF"]);
    let f = r.final_state.as_ref().unwrap();
    let (header, rows) = trace(&out);
    assert_eq!(rows.len(), 5001);
    let x_r = column(&header, &rows, "x_r");
    let x = column(&header, &rows, "x");
    let last = rows.len() - 2;
    assert!(
        (x[last] - x_r[last]).abs() < 1e-2,
        "x {} vs x_r {}",
        x[last],
        x_r[last]
    );
    assert!((f.x - (x_r[0] + 0.5)).abs() < 1e-2, "final x {}", f.x);
    assert!(f.phi.abs() < 1e-2);
    assert!(out.join("recording.rrd").exists());
    for col in [
        "t", "seq", "mode", "x", "z", "phi", "xd", "zd", "phid", "u_M", "u_M_cmd", "u_F", "F_X",
        "F_Z", "x_r", "z_r",
    ] {
        assert!(header.iter().any(|h| h == col), "trace lacks {col}");
    }
    let lat = &r.timing.latency_us["closed_loop"];
    assert_eq!(lat.count, 5000);
}

#[test]
fn two_lockstep_runs_give_identical_traces() {
    let a = out_dir("determinism_a");
    let b = out_dir("determinism_b");
    for out in [&a, &b] {
        run_ok(
            out,
            &[
                &scenario("hover-step.toml"),
                "--duration",
                "2",
                "--no-bridge",
            ],
        );
    }
    let ta = std::fs::read(a.join("trace.csv")).unwrap();
    let tb = std::fs::read(b.join("trace.csv")).unwrap();
    assert_eq!(ta.len(), tb.len());
    assert!(ta == tb, "lockstep traces differ");
}

#[test]
fn recording_passes_rerun_verification() {
    let out = out_dir("recording_verify");
    run_ok(&out, &[&scenario("hover-step.toml"), "--duration", "1"]);
    let Some(rerun) = rerun_cli() else { return };
    let o = std::process::Command::new(&rerun)
        .args(["rrd", "verify"])
        .arg(out.join("recording.rrd"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rerun rrd verify: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let o = std::process::Command::new(&rerun)
        .args(["rrd", "stats"])
        .arg(out.join("recording.rrd"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "rerun rrd stats: {text}");
}

#[test]
fn realtime_run_reports_timing_percentiles() {
    let out = out_dir("realtime");
    let r = run_ok(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--mode",
            "realtime",
            "--rate",
            "1000",
            "--duration",
            "2",
        ],
    );
    assert_eq!(r.timing_mode, "realtime");
    assert_eq!(r.steps, 2001);
    let lat = &r.timing.latency_us;
    for q in [
        "closed_loop",
        "hop_state_to_supervisor",
        "hop_mode_to_controller",
        "hop_command_to_plant",
        "period_jitter",
    ] {
        let p = &lat[q];
        // Timed steps only: a step whose command missed its deadline has no chain latency.
        assert!(p.count > 0, "{q}: {p}");
        for k in ["p50_us", "p90_us", "p99_us", "p99_9_us", "max_us"] {
            assert!(p.get(k).unwrap() >= 0.0, "{q}.{k}");
        }
        assert!(p.p50_us <= p.max_us);
    }
    // A count: reading report.json as a Report checked that it is an unsigned integer.
    let _misses: u64 = r.timing.deadline_misses;
}

fn expect_error(args: &[&str], needle: &str) {
    let out = out_dir("errors");
    let o = dfav().args(args).arg("--out").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(
        err.contains(needle),
        "{args:?}: expected `{needle}` in: {err}"
    );
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("dfav: error"))
        .collect();
    assert_eq!(lines.len(), 1, "one-line reason expected: {err}");
}

#[test]
fn bad_input_gives_one_line_errors() {
    expect_error(
        &["run", "/nonexistent/scenario.toml"],
        "cannot read scenario file",
    );
    let dir = out_dir("bad_toml_file");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n[vehicle]\nm = = 3\n").unwrap();
    expect_error(&["run", bad.to_str().unwrap()], "line 3, column");
    expect_error(
        &[
            "run",
            &scenario("hover-step.toml"),
            "--set",
            "vehicle.mass=1",
        ],
        "vehicle.mass",
    );
    expect_error(
        &[
            "run",
            &scenario("hover-step.toml"),
            "--set",
            "vehicle.m=heavy",
        ],
        "vehicle.m",
    );
    expect_error(
        &["run", &scenario("hover-step.toml"), "--set", "vehicle.m=-1"],
        "vehicle.m",
    );
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, "[vehicle]\nmasss = 1.0\n").unwrap();
    expect_error(&["run", unknown.to_str().unwrap()], "masss");
}

#[test]
fn killed_controller_ends_the_run_with_a_report_naming_it() {
    let out = out_dir("kill_controller");
    let run_id = format!("killtest{}", std::process::id());
    let mut child = spawn_run(
        &out,
        &run_id,
        &[
            &scenario("hover-step.toml"),
            "--mode",
            "realtime",
            "--duration",
            "20",
            "--no-bridge",
        ],
    );
    // Wait until the run is stepping (a trace row below the header), then kill -9 the controller.
    let t0 = Instant::now();
    let controller_pid = loop {
        assert!(t0.elapsed() < Duration::from_secs(60), "run did not start");
        let running = std::fs::read_to_string(out.join("trace.csv"))
            .map(|t| t.lines().count() > 1)
            .unwrap_or(false);
        let pids: Vec<i32> = std::fs::read_dir("/proc")
            .unwrap()
            .flatten()
            .filter_map(|e| {
                let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
                let cmd = String::from_utf8_lossy(&cmd).to_string();
                (cmd.contains("dfav-controller") && cmd.contains(&run_id))
                    .then(|| e.file_name().to_str()?.parse().ok())?
            })
            .collect();
        if running && !pids.is_empty() {
            std::thread::sleep(Duration::from_millis(500));
            break pids[0];
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(controller_pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    // The failsafe lands the vehicle and the run ends there (sim time is asserted below; the
    // wall-clock bound only keeps a hang from blocking the suite).
    let killed_at = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if killed_at.elapsed() > Duration::from_secs(180) {
            let _ = child.kill();
            panic!("the run did not end after its controller was killed");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(
        status.code(),
        Some(1),
        "a run whose controller died must exit 1"
    );
    let r = report(&out);
    assert!(!r.completed);
    let landed = r.reliability.failures[0]
        .landed_t
        .expect("the failsafe landed the vehicle");
    let end = r.sim_time_s;
    assert!(end - landed < 1.0, "ended at {end} s, landed at {landed} s");
    let failure = r.failure.as_deref().unwrap();
    assert!(
        failure.contains("controller") && failure.contains("SIGKILL"),
        "{failure}"
    );
    assert_left_nothing(&run_id);
    // A rerun right after works with no manual cleanup.
    let again = out_dir("kill_controller_rerun");
    run_ok(
        &again,
        &[
            &scenario("hover-step.toml"),
            "--duration",
            "0.5",
            "--no-bridge",
            "--run-id",
            &run_id,
        ],
    );
}

#[test]
fn a_controller_killed_at_start_up_ends_the_run_at_once_with_a_report_naming_it() {
    let out = out_dir("kill_controller_at_start");
    let run_id = format!("killstart{}", std::process::id());
    let mut child = spawn_run(
        &out,
        &run_id,
        &[
            &scenario("hover-step.toml"),
            "--duration",
            "2",
            "--no-bridge",
        ],
    );
    // SIGKILL the controller the moment it exists: usually before the plant's first step (the
    // launcher then ends the run: the plant would only wait for a peer that never gets ready),
    // sometimes just after (the failsafe flies). Either way: exit 1, a report naming it, no
    // start-up timeout.
    let t0 = Instant::now();
    let pid = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no controller started"
        );
        let pid = std::fs::read_dir("/proc").unwrap().flatten().find_map(|e| {
            let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
            let cmd = String::from_utf8_lossy(&cmd).to_string();
            (cmd.contains("dfav-controller") && cmd.contains(&run_id))
                .then(|| e.file_name().to_str()?.parse::<i32>().ok())?
        });
        if let Some(pid) = pid {
            break pid;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1));
    let r = report(&out);
    let failure = r.failure.as_deref().unwrap();
    assert!(failure.contains("controller"), "{failure}");
    assert!(!failure.contains("not ready"), "{failure}");
    assert_left_nothing(&run_id);
}
