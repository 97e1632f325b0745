//! The viewer-bridge against a publisher written here over real iceoryx2 shared memory, checked
//! with the real Rerun CLI and Python SDK of `.venv` (scripts/setup-venv.sh).
//!
//! Without the venv these tests print why and pass, unless CI is set (then they fail).
//! The bridge binary is target/<profile>/dfav-viewer-bridge: `cargo test --workspace` builds it;
//! otherwise this test builds it with `cargo build -p viewer-bridge`.

// The fake publisher fills messages field by field, like a process would.
#![allow(clippy::field_reassign_with_default)]

use crate::bridge_support::*;

#[test]
fn bridge_records_every_step_of_a_1khz_run_to_rrd() {
    let Some(py) = rerun_venv("bridge_records_every_step_of_a_1khz_run_to_rrd") else {
        return;
    };
    let dir = out_dir("rrd");
    let id = run_id("rrd");
    let scenario = write_scenario(&dir);
    let rrd = dir.join("recording.rrd");
    let fake = FakeRun::join(&id);
    let mut bridge = spawn_bridge(&id, &scenario, &["--save", rrd.to_str().unwrap()]);
    wait_ready(&id, &mut bridge);
    let n = 3000;
    fake.publish(n, 1000.0, true);
    let summary = finish(bridge, Duration::from_secs(60));
    assert_eq!(summary.end.as_deref(), Some("terminal"));
    assert_eq!(summary.steps_logged, Some(n), "{summary}");
    assert_eq!(summary.bridge_drops, Some(0), "{summary}");
    assert_eq!(summary.bus_gaps, Some(0), "{summary}");
    assert_eq!(summary.mode_gaps, Some(0), "{summary}");
    assert_eq!(summary.command_gaps, Some(0), "{summary}");

    verify(&py, &rrd);
    let v = inspect(&py, &rrd);
    for path in [
        "scene/vehicle/body",
        "scene/vehicle/com",
        "scene/vehicle/feet",
        "scene/vehicle/bumper",
        "scene/contacts",
        "scene/forces/thrust",
        "scene/forces/flap",
        "scene/forces/wall",
        "scene/forces/ground",
        "plots/states/position",
        "plots/states/attitude",
        "plots/states/contact",
        "plots/inputs/thrust",
        "plots/inputs/flap",
        "plots/inputs/virtual",
        "plots/forces/guards",
        "plots/forces/reactions",
        "plots/tracking/position",
        "plots/adaptive/lambda",
        "plots/timing/hop_state_us",
        "plots/timing/loop_us",
        "plots/timing/period_jitter_us",
    ] {
        let expect = if path == "plots/timing/period_jitter_us" {
            n - 1
        } else {
            n
        };
        assert_eq!(rows(&v, path), expect, "rows of {path}: {}", v["rows"]);
    }
    let trail = rows(&v, "scene/trail");
    assert!((50..=62).contains(&trail), "trail rows {trail}");
    // Deadline misses: the counter rises at k = 500, 1000, ... 2500.
    assert_eq!(rows(&v, "plots/timing/deadline_misses"), 5);

    let t = texts(&v);
    let has = |entity: &str, level: &str, needle: &str| {
        t.iter()
            .any(|(e, l, s)| e == &format!("/{entity}") && l == level && s.contains(needle))
    };
    assert!(
        has("events/plant", "INFO", "plant mode L at start"),
        "{t:?}"
    );
    assert!(has("events/plant", "INFO", "turn at t"), "{t:?}");
    assert!(has("events/plant", "INFO", "plant mode L -> ToL"), "{t:?}");
    assert!(has("events/plant", "INFO", "liftoff"), "{t:?}");
    assert!(has("events/plant", "INFO", "impact"), "{t:?}");
    assert!(has("events/plant", "ERROR", "overturn"), "{t:?}");
    assert!(
        has("events/plant", "ERROR", "plant mode SS -> Fault"),
        "{t:?}"
    );
    assert!(has("events/plant", "INFO", "terminal state"), "{t:?}");
    assert!(
        has(
            "events/supervisor",
            "INFO",
            "law thrust_step -> hybrid_takeoff"
        ),
        "{t:?}"
    );
    assert!(has("events/supervisor", "INFO", "phase 0 -> 1"), "{t:?}");
    assert!(
        has("events/supervisor", "INFO", "estimated mode FF -> SS"),
        "{t:?}"
    );
    assert!(has("events/supervisor", "WARN", "abort"), "{t:?}");
    // Each change is logged once.
    assert_eq!(
        t.iter()
            .filter(|(_, _, s)| s.contains("plant mode FF -> SS"))
            .count(),
        1,
        "{t:?}"
    );
    for tl in ["sim_time", "step"] {
        assert!(
            v["timelines"].as_array().unwrap().iter().any(|x| x == tl),
            "timeline {tl}: {}",
            v["timelines"]
        );
    }
}

#[test]
fn bridge_exits_cleanly_on_sigterm_and_when_the_plant_is_gone() {
    let Some(py) = rerun_venv("bridge_exits_cleanly_on_sigterm_and_when_the_plant_is_gone") else {
        return;
    };
    let dir = out_dir("exits");
    let scenario = write_scenario(&dir);

    // SIGTERM while waiting for a plant that never comes.
    let id = run_id("sigterm");
    let rrd = dir.join("sigterm.rrd");
    let mut bridge = spawn_bridge(&id, &scenario, &["--save", rrd.to_str().unwrap()]);
    wait_ready(&id, &mut bridge);
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(bridge.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let summary = finish(bridge, Duration::from_secs(20));
    assert_eq!(summary.end.as_deref(), Some("signal"));
    assert_eq!(summary.steps_logged, Some(0));
    verify(&py, &rrd);

    // The plant publishes 300 steps (no TERMINAL state) and goes away.
    let id = run_id("gone");
    let rrd = dir.join("gone.rrd");
    let mut bridge = spawn_bridge(
        &id,
        &scenario,
        &["--save", rrd.to_str().unwrap(), "--plant-timeout", "0.5"],
    );
    wait_ready(&id, &mut bridge);
    {
        let fake = FakeRun::join(&id);
        fake.publish(300, 1000.0, false);
    }
    let summary = finish(bridge, Duration::from_secs(20));
    assert_eq!(summary.end.as_deref(), Some("plant_gone"));
    assert_eq!(summary.steps_logged, Some(300));
    verify(&py, &rrd);
    assert_eq!(rows(&inspect(&py, &rrd), "plots/states/position"), 300);
}

#[test]
fn bridge_start_errors_exit_2_with_one_line() {
    let dir = out_dir("errors");
    let scenario = write_scenario(&dir);
    let id = run_id("err");
    let out = Command::new(bridge_exe())
        .args(["--run-id", &id, "--scenario"])
        .arg(&scenario)
        .arg("--spawn")
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--spawn: no `rerun` executable on PATH"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let out = Command::new(bridge_exe())
        .args(["--run-id", &id, "--scenario", "/nonexistent.toml", "--save"])
        .arg(dir.join("x.rrd"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.toml"));
}

#[test]
fn bridge_streams_live_decimated_while_saving_every_step() {
    let Some(py) = rerun_venv("bridge_streams_live_decimated_while_saving_every_step") else {
        return;
    };
    let rerun = rerun_binary(&py);
    let dir = out_dir("live");
    let scenario = write_scenario(&dir);
    let port = free_port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let server = RerunProcess(
        Command::new(&rerun)
            .args([
                "--serve-grpc",
                "--bind",
                "127.0.0.1",
                "--port",
                &port.to_string(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    // Wait for the server to listen.
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "rerun --serve-grpc did not listen on {port}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }

    let id = run_id("live");
    let rrd = dir.join("recording.rrd");
    let fake = FakeRun::join(&id);
    let mut bridge = spawn_bridge(
        &id,
        &scenario,
        &[
            "--save",
            rrd.to_str().unwrap(),
            "--connect",
            &url,
            "--live-every",
            "10",
        ],
    );
    wait_ready(&id, &mut bridge);
    let n = 2000;
    fake.publish(n, 1000.0, true);
    let summary = finish(bridge, Duration::from_secs(60));
    assert_eq!(summary.steps_logged, Some(n), "{summary}");
    assert_eq!(summary.live_drops, Some(0), "{summary}");
    let live = summary.live_steps_logged.unwrap();
    // Every 10th step plus the steps where something discrete happened.
    assert!((n / 10..n / 10 + 20).contains(&live), "live steps {live}");

    // Pull what the server holds into a file and check it.
    let pulled = dir.join("pulled.rrd");
    let pull = RerunProcess(
        Command::new(&rerun)
            .arg("--save")
            .arg(&pulled)
            .arg(&url)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    // The pull streams forever: stop it once the file stopped growing.
    let (t0, mut last_len, mut stable_since) = (Instant::now(), 0, Instant::now());
    while t0.elapsed() < Duration::from_secs(20) {
        let len = std::fs::metadata(&pulled).map(|m| m.len()).unwrap_or(0);
        if len != last_len {
            (last_len, stable_since) = (len, Instant::now());
        } else if len > 100_000 && stable_since.elapsed() > Duration::from_secs(3) {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(pull);
    drop(server);
    // (A pulled stream has no footer, so `rrd verify` does not apply; the reader scans it.)
    let v = inspect(&py, &pulled);
    assert_eq!(rows(&v, "plots/states/position"), live, "{}", v["rows"]);
    assert!(
        texts(&v)
            .iter()
            .any(|(_, l, s)| l == "ERROR" && s.contains("overturn")),
        "{:?}",
        texts(&v)
    );
    // The file got every step meanwhile.
    assert_eq!(rows(&inspect(&py, &rrd), "plots/states/position"), n);
}

#[test]
fn bridge_cuts_a_long_recording_into_verified_segments() {
    let Some(py) = rerun_venv("bridge_cuts_a_long_recording_into_verified_segments") else {
        return;
    };
    let dir = out_dir("segments");
    let id = run_id("segments");
    let scenario = write_scenario(&dir);
    let rrd = dir.join("recording.rrd");
    let fake = FakeRun::join(&id);
    // 1 s segments of at most 100-step batches at 1 kHz: each segment holds 1000..=1099 steps,
    // so 3000 steps make exactly three files.
    let mut bridge = spawn_bridge(
        &id,
        &scenario,
        &[
            "--save",
            rrd.to_str().unwrap(),
            "--segment-secs",
            "1",
            "--batch",
            "100",
        ],
    );
    wait_ready(&id, &mut bridge);
    let n = 3000;
    fake.publish(n, 1000.0, true);
    let summary = finish(bridge, Duration::from_secs(60));
    assert_eq!(summary.steps_logged, Some(n), "{summary}");
    assert_eq!(summary.bridge_drops, Some(0), "{summary}");
    assert_eq!(summary.file_segments, Some(3), "{summary}");
    let files = [
        rrd.clone(),
        dir.join("recording-001.rrd"),
        dir.join("recording-002.rrd"),
    ];
    assert!(!dir.join("recording-003.rrd").exists());
    let mut total = 0;
    for f in &files {
        verify(&py, f);
        let v = inspect(&py, f);
        let steps = rows(&v, "plots/states/position");
        assert!(
            (900..=1099).contains(&steps),
            "{}: {steps} steps",
            f.display()
        );
        // Every segment opens on its own: the static scene is in each.
        let statics = v["statics"].as_array().unwrap();
        assert!(
            statics.iter().any(|p| p == "/scene/ground"),
            "{}: statics {statics:?}",
            f.display()
        );
        total += steps;
    }
    assert_eq!(total, n);
}
