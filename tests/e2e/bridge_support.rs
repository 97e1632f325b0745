//! Helpers of the viewer-bridge tests (tests/e2e/bridge.rs, tests/e2e/bridge_viewer.rs): the fake
//! publisher over real iceoryx2 shared memory, the bridge process, the Rerun CLI and SDK of
//! `.venv` (scripts/setup-venv.sh).

#![allow(dead_code)]
// The fake publisher fills messages field by field, like a process would.
#![allow(clippy::field_reassign_with_default)]

// The names the bridge tests use, re-exported so each test file needs only `use bridge_support::*`.
pub use crate::common::free_port;
pub use bus::{
    clock, life, state_flags, Bus, CommandMsg, EventMsg, Header, ModeMsg, Role, StateMsg,
    StepTiming,
};
pub use model::signals::{flags, EventKind, Law, PlantMode};
pub use serde_json::Value;
pub use std::io::Read;
pub use std::path::{Path, PathBuf};
pub use std::process::{Child, Command, Stdio};
pub use std::time::{Duration, Instant};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn venv_bin(name: &str) -> PathBuf {
    repo().join(".venv").join("bin").join(name)
}

/// The venv's Python, or None (test skipped) when it is missing and CI is unset.
pub fn rerun_venv(test: &str) -> Option<PathBuf> {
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
pub fn rerun_binary(py: &Path) -> PathBuf {
    let out = Command::new(py)
        .args(["-c", "import rerun_cli, os; print(os.path.join(os.path.dirname(rerun_cli.__file__), 'rerun'))"])
        .output()
        .expect("python runs");
    let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    assert!(p.exists(), "rerun binary not found at {}", p.display());
    p
}

pub fn bridge_exe() -> PathBuf {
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

pub fn out_dir(test: &str) -> PathBuf {
    let dir = repo().join("target").join("bridge-tests").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn run_id(test: &str) -> String {
    format!("bt{}-{test}", std::process::id())
}

pub const WALL_X: f64 = 0.6;
pub const LAMBDA_V: f64 = 1.5;

pub fn write_scenario(dir: &Path) -> PathBuf {
    let mut s = scenario::Scenario::default();
    s.name = "bridge-test".into();
    s.world.wall_x = Some(WALL_X);
    s.vehicle.lambda_V = LAMBDA_V;
    let path = dir.join("scenario.toml");
    std::fs::write(&path, s.to_toml()).unwrap();
    path
}

pub fn spawn_bridge(id: &str, scenario: &Path, extra: &[&str]) -> Child {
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
pub fn wait_ready(id: &str, bridge: &mut Child) {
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

pub fn outputs(child: &mut Child) -> (String, String) {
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
pub fn finish(mut bridge: Child, timeout: Duration) -> dfav_report::BridgeSummary {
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
    // The same type as report.json `bridge`, which the launcher copies this line into (it
    // refuses a key it does not know).
    let v: dfav_report::BridgeSummary = serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("summary `{line}` is not the bridge's summary: {e}"));
    for (key, present) in [
        ("bridge_drops", v.bridge_drops.is_some()),
        ("bus_gaps", v.bus_gaps.is_some()),
        ("steps_logged", v.steps_logged.is_some()),
        ("cpu_s", v.cpu_s.is_some()),
    ] {
        assert!(present, "summary lacks {key}: {line}");
    }
    eprintln!("bridge summary: {line}");
    v
}

/// The fake run: a plant node publishing the log services (State/Mode/Command k) as a run's plant
/// does once it has Command k.
pub struct FakeRun {
    plant: Bus,
}

/// Plant modes and events of the fake run, by step.
pub fn script(k: u64, n: u64) -> (PlantMode, Law, u32, Option<EventKind>) {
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
    pub fn join(id: &str) -> FakeRun {
        FakeRun {
            plant: Bus::join(id, Role::Plant).unwrap(),
        }
    }

    /// Publish `n` steps at `rate` Hz; the last State is TERMINAL when `terminal`.
    pub fn publish(&self, n: u64, rate: f64, terminal: bool) {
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
pub const INSPECT: &str = r#"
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

pub fn inspect(py: &Path, rrd: &Path) -> Value {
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

pub fn verify(py: &Path, rrd: &Path) {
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

pub fn rows(v: &Value, path: &str) -> u64 {
    v["rows"][format!("/{path}")].as_u64().unwrap_or(0)
}

pub fn texts(v: &Value) -> Vec<(String, String, String)> {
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

/// A rerun CLI process started by a test, stopped on drop: SIGTERM, then SIGKILL after 3 s.
/// Never SIGINT: the rerun CLI does not catch it, so under a parent that ignores SIGINT (a script's
/// background job, as `cargo test` run with `&` is) it would never exit.
pub struct RerunProcess(pub Child);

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
