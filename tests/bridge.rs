//! The viewer-bridge against a publisher written here over real iceoryx2 shared memory, checked
//! with the real Rerun CLI and Python SDK of `.venv` (scripts/setup-venv.sh).
//!
//! Without the venv these tests print why and pass, unless CI is set (then they fail).
//! The bridge binary is target/<profile>/dfav-viewer-bridge: `cargo test --workspace` builds it;
//! otherwise this test builds it with `cargo build -p viewer-bridge`.

// The fake publisher fills messages field by field, like a process would.
#![allow(clippy::field_reassign_with_default)]

use bus::{
    clock, life, state_flags, Bus, CommandMsg, EventMsg, Header, ModeMsg, Role, StateMsg,
    StepTiming,
};
use model::signals::{flags, EventKind, Law, PlantMode};
use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn venv_bin(name: &str) -> PathBuf {
    repo().join(".venv").join("bin").join(name)
}

/// The venv's Python, or None (test skipped) when it is missing and CI is unset.
fn rerun_venv(test: &str) -> Option<PathBuf> {
    let py = venv_bin("python");
    let ok = py.exists()
        && Command::new(&py)
            .args(["-c", "import rerun"])
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
    if ok {
        return Some(py);
    }
    if std::env::var_os("CI").is_some() {
        panic!("{test}: CI is set but the Rerun venv is missing: run scripts/setup-venv.sh");
    }
    eprintln!("SKIPPED {test}: no Rerun venv (.venv with rerun-sdk==0.36.3); run scripts/setup-venv.sh to enable it");
    None
}

/// The real `rerun` binary inside the pip package (the venv's `rerun` is a Python wrapper).
fn rerun_binary(py: &Path) -> PathBuf {
    let out = Command::new(py)
        .args(["-c", "import rerun_cli, os; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))"])
        .output()
        .expect("python runs");
    let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    assert!(p.exists(), "rerun binary not found at {}", p.display());
    p
}

fn bridge_exe() -> PathBuf {
    let test_exe = std::env::current_exe().unwrap();
    let profile_dir = test_exe.parent().unwrap().parent().unwrap().to_path_buf();
    let exe = profile_dir.join("dfav-viewer-bridge");
    if !exe.exists() {
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let mut cmd = Command::new(env!("CARGO"));
        cmd.args([
            "build",
            "-p",
            "viewer-bridge",
            "--bin",
            "dfav-viewer-bridge",
        ]);
        if release {
            cmd.arg("--release");
        }
        let status = cmd.current_dir(repo()).status().expect("cargo runs");
        assert!(
            status.success() && exe.exists(),
            "could not build {}",
            exe.display()
        );
    }
    exe
}

fn out_dir(test: &str) -> PathBuf {
    let dir = repo().join("target").join("bridge-tests").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_id(test: &str) -> String {
    format!("bt{}-{test}", std::process::id())
}

const WALL_X: f64 = 0.6;
const LAMBDA_V: f64 = 1.5;

fn write_scenario(dir: &Path) -> PathBuf {
    let mut s = scenario::Scenario::default();
    s.name = "bridge-test".into();
    s.world.wall_x = Some(WALL_X);
    s.vehicle.lambda_V = LAMBDA_V;
    let path = dir.join("scenario.toml");
    std::fs::write(&path, s.to_toml()).unwrap();
    path
}

fn spawn_bridge(id: &str, scenario: &Path, extra: &[&str]) -> Child {
    Command::new(bridge_exe())
        .args(["--run-id", id, "--scenario"])
        .arg(scenario)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the bridge starts")
}

/// Wait for the bridge's READY heartbeat (it has subscribed).
fn wait_ready(id: &str, bridge: &mut Child) {
    let bus = Bus::join(id, Role::Recorder).unwrap();
    let rx = bus.heartbeat(Role::Bridge).unwrap().receiver(16).unwrap();
    let t0 = Instant::now();
    loop {
        while let Some(hb) = rx.try_recv().unwrap() {
            if hb.life >= life::READY {
                return;
            }
        }
        if let Some(status) = bridge.try_wait().unwrap() {
            let (out, err) = outputs(bridge);
            panic!("the bridge exited early ({status}): {out} {err}");
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no READY heartbeat from the bridge"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn outputs(child: &mut Child) -> (String, String) {
    let (mut out, mut err) = (String::new(), String::new());
    if let Some(mut s) = child.stdout.take() {
        let _ = s.read_to_string(&mut out);
    }
    if let Some(mut s) = child.stderr.take() {
        let _ = s.read_to_string(&mut err);
    }
    (out, err)
}

/// Wait for the bridge to exit; its JSON summary line.
fn finish(mut bridge: Child, timeout: Duration) -> Value {
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = bridge.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > timeout {
            let _ = bridge.kill();
            let (out, err) = outputs(&mut bridge);
            panic!("the bridge did not exit within {timeout:?}: {out} {err}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let (out, err) = outputs(&mut bridge);
    assert!(
        status.success(),
        "bridge failed ({status}): stdout {out} stderr {err}"
    );
    let line = out
        .lines()
        .last()
        .unwrap_or_else(|| panic!("no summary line; stderr: {err}"));
    let v: Value =
        serde_json::from_str(line).unwrap_or_else(|e| panic!("summary `{line}` is not JSON: {e}"));
    for key in ["bridge_drops", "bus_gaps", "steps_logged", "cpu_s"] {
        assert!(v.get(key).is_some(), "summary lacks {key}: {line}");
    }
    eprintln!("bridge summary: {line}");
    v
}

/// The fake run: a plant node publishing the log services (State/Mode/Command k) as a run's plant
/// does once it has Command k.
struct FakeRun {
    plant: Bus,
}

/// Plant modes and events of the fake run, by step.
fn script(k: u64, n: u64) -> (PlantMode, Law, u32, Option<EventKind>) {
    let f = |x: f64| (x * n as f64) as u64;
    if k + 1 == n {
        (
            PlantMode::Fault,
            Law::Adaptive,
            2,
            Some(EventKind::Overturn),
        )
    } else if k < f(0.15) {
        (PlantMode::L, Law::ThrustStep, 0, None)
    } else if k < f(0.3) {
        (
            PlantMode::ToL,
            Law::HybridTakeoff,
            0,
            (k == f(0.15)).then_some(EventKind::Turn),
        )
    } else if k < f(0.6) {
        (
            PlantMode::FF,
            Law::FreeFlight,
            1,
            (k == f(0.3)).then_some(EventKind::Liftoff),
        )
    } else {
        (
            PlantMode::SS,
            Law::Adaptive,
            2,
            (k == f(0.6)).then_some(EventKind::Impact),
        )
    }
}

impl FakeRun {
    fn join(id: &str) -> FakeRun {
        FakeRun {
            plant: Bus::join(id, Role::Plant).unwrap(),
        }
    }

    /// Publish `n` steps at `rate` Hz; the last State is TERMINAL when `terminal`.
    fn publish(&self, n: u64, rate: f64, terminal: bool) {
        // The bridge reads the log services, which the plant alone publishes in a run.
        let states = self.plant.log_state().unwrap().sender().unwrap();
        let modes = self.plant.log_mode().unwrap().sender().unwrap();
        let commands = self.plant.log_command().unwrap().sender().unwrap();
        let h = 1.0 / rate;
        let t0 = clock::now_ns() + 1_000_000;
        for k in 0..n {
            clock::sleep_until(t0 + (k as f64 * h * 1e9) as u64);
            let (mode, law, phase, event) = script(k, n);
            let t = k as f64 * h;
            let mut s = StateMsg::default();
            s.header = Header::new(k, clock::now_ns());
            s.t = t;
            s.mode = mode as u32;
            s.pose = [
                0.1 * t,
                0.5 + 0.1 * (3.0 * t).sin(),
                0.2 * (2.0 * t).sin(),
                0.1,
                0.3 * (3.0 * t).cos(),
                0.4 * (2.0 * t).cos(),
            ];
            s.u_m = 7.0 + (5.0 * t).sin();
            s.u_m_cmd = 7.5;
            s.u_f = 0.1 * (4.0 * t).sin();
            s.f_x = 1.0;
            s.f_z = -2.0;
            match mode {
                PlantMode::SS => s.n_wall = 2.0,
                PlantMode::L | PlantMode::ToL => s.n_ground = 7.8,
                _ => {}
            }
            if let Some(e) = event {
                s.n_events = 1;
                s.events[0] = EventMsg {
                    kind: e as u32,
                    _pad: 0,
                    t: t - 0.3 * h,
                    pose: s.pose,
                };
            }
            if terminal && k + 1 == n {
                s.flags |= state_flags::TERMINAL;
            }
            s.timing = StepTiming {
                hop_state_ns: 20_000,
                supervisor_compute_ns: 5_000,
                hop_mode_ns: 21_000,
                controller_compute_ns: 6_000,
                hop_command_ns: 22_000,
                loop_ns: 80_000,
                wake_jitter_ns: 3_000,
                plant_compute_ns: 9_000,
            };
            s.deadline_misses = k / 500;
            states.send(&s).unwrap();

            let mut m = ModeMsg::default();
            m.header = Header::new(k, clock::now_ns());
            m.est_mode = mode as u32;
            m.law = law as u32;
            m.phase = phase;
            if mode == PlantMode::SS && k as f64 > 0.8 * n as f64 {
                m.flags |= flags::ABORT;
            }
            modes.send(&m).unwrap();

            let mut c = CommandMsg::default();
            c.header = Header::new(k, clock::now_ns());
            c.u_m_cmd = 7.5;
            c.u_f = s.u_f;
            c.law = law as u32;
            c.lambda_hat = LAMBDA_V * (1.0 - (-t).exp());
            c.err = [0.01, -0.02, 0.0, 0.0];
            commands.send(&c).unwrap();
        }
    }
}

/// Python: per entity path the row count, and the text log entries as (entity, level, text).
const INSPECT: &str = r#"
import json, sys
import rerun as rr
from rerun.experimental import RrdReader

rows, texts, timelines, statics = {}, [], set(), set()
for chunk in RrdReader(sys.argv[1]).stream().to_chunks():
    path = str(chunk.entity_path)
    if chunk.is_static:
        statics.add(path)
        continue
    n = chunk.num_rows
    rows[path] = rows.get(path, 0) + n
    tbl = chunk.to_record_batch() if hasattr(chunk, "to_record_batch") else None
    for name in chunk.timeline_names if hasattr(chunk, "timeline_names") else []:
        timelines.add(name)
    if path.startswith("/events") and tbl is not None:
        cols = {f.name: i for i, f in enumerate(tbl.schema)}
        tcol = [c for c in cols if c.endswith("TextLog:text")]
        lcol = [c for c in cols if c.endswith("TextLog:level")]
        for i in range(tbl.num_rows):
            t = tbl.column(cols[tcol[0]])[i].as_py() if tcol else None
            l = tbl.column(cols[lcol[0]])[i].as_py() if lcol else None
            t = t[0] if isinstance(t, list) and t else t
            l = l[0] if isinstance(l, list) and l else l
            texts.append([path, l, t])
print(json.dumps({"rows": rows, "texts": texts, "timelines": sorted(timelines), "statics": sorted(statics)}))
"#;

fn inspect(py: &Path, rrd: &Path) -> Value {
    let out = Command::new(py)
        .arg("-c")
        .arg(INSPECT)
        .arg(rrd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "inspect {}: {}",
        rrd.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn verify(py: &Path, rrd: &Path) {
    let out = Command::new(rerun_binary(py))
        .args(["rrd", "verify"])
        .arg(rrd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rerun rrd verify {}: {}{}",
        rrd.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn rows(v: &Value, path: &str) -> u64 {
    v["rows"][format!("/{path}")].as_u64().unwrap_or(0)
}

fn texts(v: &Value) -> Vec<(String, String, String)> {
    v["texts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let s = |i: usize| t[i].as_str().unwrap_or("").to_string();
            (s(0), s(1), s(2))
        })
        .collect()
}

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
    assert_eq!(summary["end"], "terminal");
    assert_eq!(summary["steps_logged"], n, "{summary}");
    assert_eq!(summary["bridge_drops"], 0, "{summary}");
    assert_eq!(summary["bus_gaps"], 0, "{summary}");
    assert_eq!(summary["mode_gaps"], 0, "{summary}");
    assert_eq!(summary["command_gaps"], 0, "{summary}");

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
    assert_eq!(summary["end"], "signal");
    assert_eq!(summary["steps_logged"], 0);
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
    assert_eq!(summary["end"], "plant_gone");
    assert_eq!(summary["steps_logged"], 300);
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

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A rerun CLI process started by a test, stopped on drop: SIGTERM, then SIGKILL after 3 s.
/// Never SIGINT: the rerun CLI does not catch it, so under a parent that ignores SIGINT (a script's
/// background job, as `cargo test` run with `&` is) it would never exit.
struct RerunProcess(Child);

impl Drop for RerunProcess {
    fn drop(&mut self) {
        let pid = nix::unistd::Pid::from_raw(self.0.id() as i32);
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(3) {
            if self.0.try_wait().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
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
    assert_eq!(summary["steps_logged"], n, "{summary}");
    assert_eq!(summary["live_drops"], 0, "{summary}");
    let live = summary["live_steps_logged"].as_u64().unwrap();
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
    assert_eq!(summary["steps_logged"], n, "{summary}");
    assert_eq!(summary["bridge_drops"], 0, "{summary}");
    assert_eq!(summary["file_segments"], 3, "{summary}");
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

/// Processes whose command line contains `needle`: (pid, argv).
fn processes_with(needle: &str) -> Vec<(u32, Vec<String>)> {
    let mut found = vec![];
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(raw) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let argv: Vec<String> = raw
            .split(|b| *b == 0)
            .filter(|a| !a.is_empty())
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        if argv.iter().any(|a| a == needle) {
            found.push((pid, argv));
        }
    }
    found
}

/// Local addresses (hex, as in /proc/net/tcp*) of the sockets listening on `port`.
fn listeners(port: u16) -> Vec<String> {
    let mut v = vec![];
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            // local_address is ADDR:PORT in hex; state 0A is LISTEN.
            if f.len() > 3 && f[3] == "0A" {
                if let Some((addr, p)) = f[1].split_once(':') {
                    if u16::from_str_radix(p, 16) == Ok(port) {
                        v.push(addr.to_string());
                    }
                }
            }
        }
    }
    v
}

/// Start a bridge with `--spawn` (the venv's rerun on PATH) on a free port; the argv of the
/// viewer it started and the listening sockets seen on that port while it ran.
fn spawned_viewer(test: &str, extra: &[&str]) -> (Vec<String>, Vec<String>) {
    let dir = out_dir(test);
    let id = run_id(test);
    let scenario = write_scenario(&dir);
    let port = free_port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let path = format!(
        "{}:{}",
        venv_bin("rerun").parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let fake = FakeRun::join(&id);
    let rrd = dir.join("recording.rrd");
    let mut bridge = Command::new(bridge_exe())
        .args(["--run-id", &id, "--scenario"])
        .arg(&scenario)
        .args([
            "--save",
            rrd.to_str().unwrap(),
            "--connect",
            &url,
            "--spawn",
        ])
        .args(extra)
        .env("PATH", path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the bridge starts");
    // The viewer is the process given `--port=<port>`; it may exit soon (no display), so a
    // thread watches closely from before the spawn until the bridge is done.
    let needle = format!("--port={port}");
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watch = {
        let done = done.clone();
        std::thread::spawn(move || {
            let (mut viewers, mut socks): (Vec<(u32, Vec<String>)>, Vec<String>) = (vec![], vec![]);
            let t0 = Instant::now();
            while !done.load(std::sync::atomic::Ordering::Relaxed)
                && t0.elapsed() < Duration::from_secs(60)
            {
                for p in processes_with(&needle) {
                    if !viewers.iter().any(|(pid, _)| *pid == p.0) {
                        viewers.push(p);
                    }
                }
                socks.extend(listeners(port));
                std::thread::sleep(Duration::from_millis(2));
            }
            (viewers, socks)
        })
    };
    wait_ready(&id, &mut bridge);
    fake.publish(200, 1000.0, true);
    let summary = finish(bridge, Duration::from_secs(60));
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    let (viewers, socks) = watch.join().unwrap();
    assert_eq!(summary["steps_logged"], 200, "{summary}");
    for (pid, _) in &viewers {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(*pid as i32),
            nix::sys::signal::Signal::SIGTERM,
        );
    }
    assert!(
        !viewers.is_empty(),
        "no process with --port={port} appeared: the bridge did not spawn a viewer"
    );
    // The real viewer binary is the one that got the --bind (a Python launcher passes it on).
    let bin = viewers
        .iter()
        .find(|(_, argv)| argv.iter().any(|a| a.starts_with("--bind")))
        .unwrap_or_else(|| panic!("no spawned viewer has --bind: {viewers:?}"));
    (bin.1.clone(), socks)
}

#[test]
fn spawned_viewer_listens_on_loopback_unless_asked() {
    if rerun_venv("spawned_viewer_listens_on_loopback_unless_asked").is_none() {
        return;
    }
    let (argv, socks) = spawned_viewer("bind-default", &[]);
    let binds: Vec<&String> = argv.iter().filter(|a| a.starts_with("--bind")).collect();
    assert_eq!(binds, ["--bind=127.0.0.1"], "{argv:?}");
    // Where the viewer could start (a display and a GPU), its socket: 127.0.0.1 only.
    assert!(
        socks.iter().all(|a| a == "0100007F"),
        "listening on {socks:?}"
    );

    let (argv, socks) = spawned_viewer("bind-asked", &["--viewer-bind", "127.0.0.2"]);
    let binds: Vec<&String> = argv.iter().filter(|a| a.starts_with("--bind")).collect();
    assert_eq!(binds, ["--bind=127.0.0.2"], "{argv:?}");
    assert!(
        socks.iter().all(|a| a == "0200007F"),
        "listening on {socks:?}"
    );
}
