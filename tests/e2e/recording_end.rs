//! A run cut short keeps a complete recording: after SIGTERM of the launcher, or Ctrl-C (SIGINT
//! to the whole process group, as a terminal sends it), the viewer-bridge logs the steps it still
//! holds (up to one file batch, `--batch-secs`) and closes the .rrd with its footer before the
//! launcher gives up on it. Real processes, real iceoryx2, the real Rerun CLI and SDK of the
//! project's venv (scripts/setup-venv.sh). No wall-clock thresholds: the waits below only guard
//! against a hang.

use crate::common::*;
use dfav_report::BridgeSummary;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const HOVER: &str = "hover-step.toml";
const POSITION: &str = "plots/states/position";

/// Python: rows of one entity and the smallest, largest and distinct values of its `step`
/// timeline.
const STEPS: &str = r#"
import json, sys
from rerun.experimental import RrdReader
rows, steps = 0, []
for chunk in RrdReader(sys.argv[1]).stream().to_chunks():
    if chunk.is_static or str(chunk.entity_path) != "/" + sys.argv[2]:
        continue
    tbl = chunk.to_record_batch()
    names = [f.name for f in tbl.schema]
    steps.extend(tbl.column(names.index("step")).to_pylist())
    rows += chunk.num_rows
print(json.dumps({"rows": rows, "min": min(steps, default=None), "max": max(steps, default=None),
                  "distinct": len(set(steps))}))
"#;

/// The venv's Python with the Rerun SDK; without it the test fails (CI) or says it cannot run.
fn venv_python(test: &str) -> Option<std::path::PathBuf> {
    let py = repo().join(".venv").join("bin").join("python");
    if py.exists() {
        return Some(py);
    }
    if std::env::var_os("CI").is_some() {
        panic!("{test}: CI is set but the Rerun venv is missing: run scripts/setup-venv.sh");
    }
    eprintln!("SKIPPED {test}: no .venv (run scripts/setup-venv.sh to enable it)");
    None
}

fn steps_of(py: &Path, rrd: &Path, entity: &str) -> Value {
    let o = Command::new(py)
        .arg("-c")
        .arg(STEPS)
        .arg(rrd)
        .arg(entity)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "reading {}: {}",
        rrd.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `rerun rrd verify` with the footer checked (a file closed by a SIGKILL has none).
fn verify_with_footer(rrd: &Path) {
    let rerun = rerun_cli().expect("the Rerun CLI of .venv");
    let o = Command::new(rerun)
        .args(["rrd", "verify", "--check-footers=true"])
        .arg(rrd)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rerun rrd verify {}: {}{}",
        rrd.display(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Whole rows of trace.csv (the recorder's progress): steps the plant has published.
fn trace_rows(out: &Path) -> u64 {
    let text = std::fs::read(out.join("trace.csv")).unwrap_or_default();
    let lines = text.iter().filter(|&&b| b == b'\n').count() as u64;
    lines.saturating_sub(1)
}

/// Start `dfav run HOVER ARGS` in its own process group; wait until the trace has `rows` rows.
/// The child goes back to the caller, which waits for it ([`wait_exit`]).
#[allow(clippy::zombie_processes)]
fn start_and_wait_for(out: &Path, id: &str, args: &[&str], rows: u64) -> (Child, u64) {
    use std::os::unix::process::CommandExt;
    let mut child = dfav()
        .arg("run")
        .arg(scenario(HOVER))
        .args(args)
        .args(["--run-id", id, "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .expect("dfav starts");
    let t0 = Instant::now();
    loop {
        let k = trace_rows(out);
        if k >= rows {
            return (child, k);
        }
        if t0.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the run did not get to {rows} steps (at {k})");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Wait for the launcher's exit (the guard only catches a hang: the bridge's own grace is 40 s).
fn wait_exit(mut child: Child) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if t0.elapsed() > Duration::from_secs(180) {
            let _ = child.kill();
            panic!("dfav did not end within 180 s of the signal");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The bridge ended on its own (never SIGKILLed), in one of the `ends` ("signal": its own
/// SIGINT/SIGTERM; "terminal": the plant's terminal State came first), and wrote its summary.
fn bridge_summary(out: &Path, ends: &[&str]) -> BridgeSummary {
    let r = report(out);
    let b = r.bridge_summary().expect("the bridge's summary");
    assert!(
        ends.iter().any(|e| b.end.as_deref() == Some(*e)),
        "bridge summary: {b}, expected an end in {ends:?}"
    );
    assert_eq!(b.errors.as_ref().map(Vec::len), Some(0), "{b}");
    assert_eq!(b.file_segments, Some(1), "{b}");
    let bridge = r
        .processes
        .iter()
        .find(|p| p.name == "viewer-bridge")
        .unwrap();
    assert!(!bridge.status.contains("SIGKILL"), "{bridge}");
    b
}

#[test]
fn sigterm_mid_lockstep_run_keeps_every_step_the_bridge_received_and_the_footer() {
    let test = "sigterm_mid_lockstep_run_keeps_every_step_the_bridge_received_and_the_footer";
    let Some(py) = venv_python(test) else { return };
    let out = out_dir("recording_end_sigterm");
    let id = format!("recend-term-{}", std::process::id());
    // 2500 steps: inside the first 10 000-step file batch, so nothing reached the file before
    // the signal but the static scene.
    let (child, seen) = start_and_wait_for(&out, &id, &["--duration", "60"], 2500);
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let status = wait_exit(child);
    assert!(!status.success(), "an interrupted run does not exit 0");
    assert_left_nothing(&id);

    // The launcher ends the plant too, which may send its terminal State before the bridge
    // handles its SIGTERM: either way the bridge closes the file itself.
    let b = bridge_summary(&out, &["signal", "terminal"]);
    let logged = b.steps_logged.unwrap();
    assert_eq!(b.bridge_drops, Some(0), "lockstep never drops: {b}");
    // In lockstep the plant never runs ahead of the bridge's file logger by more than its slack,
    // and at the signal the bridge drains the bus: every step the trace showed before the
    // signal is in the recording, and the run was cut short.
    assert!(
        logged >= seen,
        "logged {logged} < {seen} steps seen in the trace"
    );
    assert!(logged < 60_001, "the run was cut short: {logged}");

    let rrd = out.join("recording.rrd");
    verify_with_footer(&rrd);
    let s = steps_of(&py, &rrd, POSITION);
    assert_eq!(s["rows"], logged, "{s}");
    assert_eq!(s["distinct"], logged, "{s}");
    assert_eq!(s["min"], 0, "{s}");
    assert_eq!(
        s["max"],
        logged - 1,
        "the last step the bridge received: {s}"
    );
}

#[test]
fn ctrl_c_of_a_realtime_run_closes_the_recording_with_its_last_batch() {
    let test = "ctrl_c_of_a_realtime_run_closes_the_recording_with_its_last_batch";
    let Some(py) = venv_python(test) else { return };
    let out = out_dir("recording_end_ctrl_c");
    let id = format!("recend-int-{}", std::process::id());
    let (child, seen) =
        start_and_wait_for(&out, &id, &["--mode", "realtime", "--duration", "60"], 1500);
    // What a terminal's Ctrl-C does: SIGINT to every process of the foreground group.
    nix::sys::signal::killpg(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let status = wait_exit(child);
    assert!(!status.success(), "an interrupted run does not exit 0");
    assert_left_nothing(&id);

    // Ctrl-C reaches the plant too, which may end the run with its terminal State before the
    // bridge handles its own SIGINT: either way the bridge closes the file itself.
    let b = bridge_summary(&out, &["signal", "terminal"]);
    let logged = b.steps_logged.unwrap();
    let drops = b.bridge_drops.unwrap() + b.bus_gaps.unwrap();
    // Realtime under load may drop (counted); what was not dropped is in the file.
    assert!(
        logged + drops >= seen,
        "{b}, {seen} steps seen in the trace"
    );
    let rrd = out.join("recording.rrd");
    verify_with_footer(&rrd);
    let s = steps_of(&py, &rrd, POSITION);
    assert_eq!(s["rows"], logged, "{s}");
    assert_eq!(s["distinct"], logged, "{s}");
    assert!(s["max"].as_u64().unwrap() + 1 >= logged, "{s}");
}

#[test]
fn dfav_run_cuts_the_recording_into_segments_that_together_hold_every_step() {
    let test = "dfav_run_cuts_the_recording_into_segments_that_together_hold_every_step";
    let Some(py) = venv_python(test) else { return };
    let out = out_dir("recording_end_segments");
    let id = format!("recend-seg-{}", std::process::id());
    let r = run_ok(
        &out,
        &[
            &scenario(HOVER),
            "--duration",
            "25",
            "--segment-secs",
            "10",
            "--run-id",
            &id,
        ],
    );
    let b = r.bridge_summary().expect("the bridge's summary");
    assert_eq!(b.steps_logged, Some(25_001), "{b}");
    // A segment closes at the first batch boundary at or past 10 000 steps, and a batch holds
    // at most 10 000 steps: two closed segments and the rest, or one closed and the rest.
    let n = u64::from(b.file_segments.unwrap());
    assert!((2..=3).contains(&n), "{b}");
    let mut next = 0u64;
    for k in 0..n {
        let rrd = if k == 0 {
            out.join("recording.rrd")
        } else {
            out.join(format!("recording-{k:03}.rrd"))
        };
        verify_with_footer(&rrd);
        let s = steps_of(&py, &rrd, POSITION);
        let rows = s["rows"].as_u64().unwrap();
        assert_eq!(
            s["min"], next,
            "segment {k} starts where the one before ended: {s}"
        );
        assert_eq!(s["distinct"], rows, "{s}");
        assert_eq!(s["max"].as_u64().unwrap() + 1, next + rows, "{s}");
        if k + 1 < n {
            assert!(rows >= 10_000, "segment {k} closed early: {s}");
        }
        next += rows;
    }
    assert_eq!(next, 25_001);
    assert!(!out.join(format!("recording-{n:03}.rrd")).exists());
}

#[test]
fn dfav_run_rejects_a_bad_segment_length_with_exit_2() {
    for bad in ["-1", "x", "nan", "inf"] {
        let o = dfav()
            .args(["run", &scenario(HOVER), "--no-bridge"])
            .arg(format!("--segment-secs={bad}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--segment-secs"), "{bad}: {err}");
        assert!(err.contains(">= 0"), "{bad}: {err}");
    }
}
