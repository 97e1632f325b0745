//! One run of each side of a comparison: the raw chain (three `dfav chain-node` processes, and the
//! observer with `--floor-observer`) and the full loop (`dfav run`, sampled in /proc).

use super::error::BenchError;
use super::exceedance::exceedance_of_csv_column;
use super::procfs::{sampler, ProcSeen};
use super::setup::Setup;
use bus::clock;
use bus::process::TimingMode;
use dfav_report::Report;
use serde_json::Value;
use std::io::Read;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The repository (the workspace's root): its scenarios and examples.
pub(super) fn repo() -> PathBuf {
    let bench = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    bench.parent().unwrap_or(bench).to_path_buf()
}

fn unique_id(tag: &str) -> String {
    format!(
        "bench{tag}{}-{}",
        std::process::id(),
        clock::now_ns() % 1_000_000_000
    )
}

pub(super) fn raw_chain(
    setup: &Setup,
    rate: f64,
    steps: u64,
    lockstep: bool,
) -> Result<Value, BenchError> {
    let exe = std::env::current_exe().map_err(BenchError::Executable)?;
    let run_id = unique_id("chain");
    // Realtime: the same PM QoS as the loop's run holds (held here, as `dfav run` does).
    let _pm_qos = if lockstep {
        None
    } else {
        // Not permitted (not root): measured without, as the loop's run will be (it warns too).
        setup.hold_pm_qos().unwrap_or_else(|e| {
            eprintln!("dfav bench: warning: {e}; the chain runs without it");
            None
        })
    };
    // A chain node's arguments, with its real-time `options`.
    let common = |role: &str, options: Vec<String>| -> Vec<String> {
        let mut v: Vec<String> = [
            "chain-node",
            "--run-id",
            &run_id,
            "--role",
            role,
            "--wait",
            &setup.wait,
            "--rate",
            &rate.to_string(),
            "--steps",
            &steps.to_string(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if lockstep {
            v.push("--lockstep".into());
        }
        v.extend(options);
        v
    };
    let mut relays: Vec<Child> = vec![];
    if setup.observer {
        // Where the recorder runs: the launcher's core, no real-time options.
        let cpu = setup.cpus.map(|[p, _, _]| Setup::launcher_core(p));
        let options = cpu.map_or(vec![], |c| vec!["--cpu".into(), c.to_string()]);
        relays.push(
            Command::new(&exe)
                .args(common("observer", options))
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .map_err(BenchError::Process)?,
        );
    }
    for (role, index) in [("relay-state", 1), ("relay-mode", 2)] {
        relays.push(
            Command::new(&exe)
                .args(common(role, setup.chain_args(index)))
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .map_err(BenchError::Process)?,
        );
    }
    let mut source_args = setup.chain_args(0);
    if setup.observer {
        source_args.push("--log".into());
    }
    let out = Command::new(&exe)
        .args(common("source", source_args))
        .output()
        .map_err(BenchError::Process)?;
    let mut relay_outcomes = vec![];
    for mut r in relays {
        let t0 = Instant::now();
        while r.try_wait().ok().flatten().is_none() && t0.elapsed() < Duration::from_secs(3) {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = r.kill();
        let _ = r.wait();
        let mut text = String::new();
        if let Some(mut so) = r.stdout.take() {
            let _ = so.read_to_string(&mut text);
        }
        if let Some(v) = text
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str::<Value>(l).ok())
        {
            relay_outcomes.push(v);
        }
    }
    bus::cleanup_all_dead_nodes();
    let text = String::from_utf8_lossy(&out.stdout);
    let mut v: Value = text
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l).ok())
        .ok_or_else(|| BenchError::RawChain {
            wait: setup.wait.clone(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        })?;
    if let Some(o) = relay_outcomes.iter().find(|r| r["role"] == "observer") {
        v["observer_reads"] = o["read"].clone();
    }
    v["relays"] = Value::Array(relay_outcomes);
    Ok(v)
}

/// A realtime run whose controller is an external Python seat (`dfav run --external controller`
/// and examples/python/hover.py started by `python`, pinned to the controller's core): its report.
pub(super) fn loop_with_external_seat(
    setup: &Setup,
    python: &std::path::Path,
    rate: f64,
    duration: f64,
) -> Result<Report, BenchError> {
    let exe = std::env::current_exe().map_err(BenchError::Executable)?;
    let run_id = unique_id("seat");
    let out = std::env::temp_dir().join(unique_id("-seat"));
    let repo = repo();
    let mut run = Command::new(&exe)
        .arg("run")
        .arg(repo.join("scenarios").join("hover-step.toml"))
        .args(["--no-bridge", "--mode", "realtime", "--wait", &setup.wait])
        .args([
            "--rate",
            &rate.to_string(),
            "--duration",
            &duration.to_string(),
        ])
        .args(["--external", "controller", "--external-timeout", "30"])
        .args(["--run-id", &run_id, "--json", "--out"])
        .arg(&out)
        .args(setup.run_args())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(BenchError::Process)?;
    // The seat gets the loop's SCHED_FIFO priority as the built-in controller does (chrt).
    let mut seat = match setup.fifo {
        Some(p) => {
            let mut c = Command::new("chrt");
            c.args(["-f", &p.to_string()]).arg(python);
            c
        }
        None => Command::new(python),
    };
    let seat = seat
        .arg(repo.join("examples").join("python").join("hover.py"))
        .arg(&run_id)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| BenchError::Start {
            program: python.display().to_string(),
            source,
        })?;
    if let Some([_, _, c]) = setup.cpus {
        let mut set = nix::sched::CpuSet::new();
        if set.set(c).is_ok() {
            let pid = nix::unistd::Pid::from_raw(seat.id() as i32);
            let _ = nix::sched::sched_setaffinity(pid, &set);
        }
    }
    let seat = seat.wait_with_output().map_err(BenchError::Process)?;
    let mut stderr = String::new();
    if let Some(mut e) = run.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    let _ = run.wait();
    let text = std::fs::read_to_string(out.join("report.json")).map_err(|source| {
        BenchError::NoReport {
            run: "Python seat run".into(),
            source,
            stderr: format!(
                "{} / {}",
                stderr.trim(),
                String::from_utf8_lossy(&seat.stderr).trim()
            ),
        }
    })?;
    let _ = std::fs::remove_dir_all(&out);
    Report::parse(&text).map_err(BenchError::Report)
}

pub(super) struct LoopRun {
    pub(super) report: Report,
    /// The run's closed-loop latency distribution (1 µs buckets), for the plots.
    pub(super) exceedance: Value,
    pub(super) procs: Vec<ProcSeen>,
}

pub(super) fn full_loop(
    setup: &Setup,
    mode: TimingMode,
    rate: f64,
    duration: f64,
    bridge: bool,
) -> Result<LoopRun, BenchError> {
    let exe = std::env::current_exe().map_err(BenchError::Executable)?;
    let out = std::env::temp_dir().join(unique_id("-run"));
    let scenario = repo().join("scenarios").join("hover-step.toml");
    let mut cmd = Command::new(&exe);
    cmd.args(["run"]).arg(&scenario);
    if !bridge {
        cmd.arg("--no-bridge");
    }
    cmd.args([
        "--mode",
        mode.name(),
        "--wait",
        &setup.wait,
        "--rate",
        &rate.to_string(),
        "--duration",
        &duration.to_string(),
        "--json",
        "--out",
    ])
    .arg(&out)
    .args(setup.run_args())
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    let mut child = cmd.spawn().map_err(BenchError::Process)?;
    let done = Arc::new(AtomicBool::new(false));
    let seen = sampler(child.id(), Arc::clone(&done));
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    let _ = child.wait();
    done.store(true, Ordering::Relaxed);
    let text = std::fs::read_to_string(out.join("report.json")).map_err(|source| {
        BenchError::NoReport {
            run: "full loop".into(),
            source,
            stderr: stderr.trim().to_string(),
        }
    })?;
    let histogram = std::fs::read_to_string(out.join("latency_histogram.csv")).unwrap_or_default();
    let _ = std::fs::remove_dir_all(&out);
    let report = Report::parse(&text).map_err(BenchError::Report)?;
    let exceedance = serde_json::json!(exceedance_of_csv_column(&histogram, "closed_loop"));
    let procs = seen
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .values()
        .cloned()
        .collect();
    Ok(LoopRun {
        report,
        exceedance,
        procs,
    })
}
