//! `dfav sweep` end to end: real `dfav run`s (real processes over real iceoryx2) per point.
//! Rows equal single runs of the same point, shards merged equal the whole sweep, `--jobs`
//! changes no result, bad sweep files are refused before any run, a failing point is a row,
//! and an interrupted sweep resumes without redoing finished points.

use crate::common::{
    assert_sweep_ok, cell, dfav, interrupt, out_dir, points_kept, report, scenario, spawn_sweep,
    sweep_results, to1_sweep_file,
};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

/// TO1 hybrid at 200 Hz for 1.2 s: phi = 0.2 lifts off (FF), phi = 0.25 aborts (ToL at the
/// horizon). The motor time constant is drawn at random (two samples).
fn to1_sweep(dir: &Path) -> PathBuf {
    to1_sweep_file(dir, "to1.toml", "set = [\"duration=1.2\", \"sim.rate=200.0\"]\n[grid]\n\"initial.phi\" = [0.2, 0.25]\n[random]\nsamples = 2\nseed = 11\n\"motor.tau_up\" = { dist = \"uniform\", min = 0.1, max = 0.3 }\n")
}

fn sweep(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    crate::common::sweep(args, None)
}

#[test]
fn rows_equal_single_runs_shards_merge_to_the_whole_and_jobs_change_nothing() {
    let dir = out_dir("sweep_whole");
    let file = to1_sweep(&dir);
    let (whole, one_job) = (dir.join("whole"), dir.join("one-job"));
    assert_sweep_ok(&sweep(&[&file, &"--out", &whole, &"--jobs", &"2"]));
    assert_sweep_ok(&sweep(&[&file, &"--out", &one_job, &"--jobs", &"1"]));
    let (s0, s1, merged) = (dir.join("s0"), dir.join("s1"), dir.join("merged"));
    assert_sweep_ok(&sweep(&[
        &file, &"--out", &s0, &"--shard", &"0/2", &"--jobs", &"1",
    ]));
    assert_sweep_ok(&sweep(&[
        &file, &"--out", &s1, &"--shard", &"1/2", &"--jobs", &"1",
    ]));
    assert_sweep_ok(&sweep(&[&"merge", &merged, &s0, &s1]));

    let (header, rows) = sweep_results(&whole);
    assert_eq!(rows.len(), 4);
    assert_eq!(
        sweep_results(&one_job),
        (header.clone(), rows.clone()),
        "--jobs 1 vs 2"
    );
    assert_eq!(
        sweep_results(&merged),
        (header.clone(), rows.clone()),
        "shards merged vs whole"
    );
    assert_eq!(
        sweep_results(&s0).1.len(),
        2,
        "shard 0/2 has points 0 and 2"
    );
    assert!(whole.join("outcome.png").exists() && merged.join("outcome.png").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["points_done"], 4);
    assert_eq!(summary["failures"], 0);

    // Each row is what one `dfav run --set` of the same point gives.
    let modes: Vec<&str> = rows
        .iter()
        .map(|r| cell(&header, r, "final_mode"))
        .collect();
    assert_eq!(
        modes,
        ["FF", "FF", "ToL", "ToL"],
        "phi 0.2 lifts off, 0.25 aborts"
    );
    for row in &rows {
        let run = cell(&header, row, "run");
        let single = dir.join(format!("single-{run}"));
        // The same iceoryx2 location as the sweep's runs (tmpfs): where the bus lives is not
        // part of the result, and on a loaded disk iceoryx2's fsyncs can outlast its creation
        // timeout (HangsInCreation).
        let o = dfav()
            .env("IOX2_LOG_LEVEL", "Error")
            .env("DFAV_IOX2_CONFIG", whole.join("iceoryx2.toml"))
            .args(["run", &scenario("to1-hybrid.toml"), "--no-bridge"])
            .args(["--set", "duration=1.2", "--set", "sim.rate=200.0"])
            .args([
                "--set",
                &format!("initial.phi={}", cell(&header, row, "initial.phi")),
            ])
            .args([
                "--set",
                &format!("motor.tau_up={}", cell(&header, row, "motor.tau_up")),
            ])
            .arg("--out")
            .arg(&single)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r = report(&single);
        assert_eq!(
            cell(&header, row, "final_mode"),
            r.final_state.as_ref().unwrap().mode
        );
        assert_eq!(
            cell(&header, row, "t_end").parse::<f64>().unwrap(),
            r.sim_time_s
        );
        let mut seen = vec![];
        for e in &r.events {
            let kind = e.kind.as_str();
            if seen.contains(&kind) {
                continue;
            }
            seen.push(kind);
            let t: f64 = cell(&header, row, &format!("t_{kind}")).parse().unwrap();
            // serde_json's reader may be one ulp off the shortest text both were written from.
            let single_t = e.t;
            assert!(
                (t - single_t).abs() <= single_t.abs() * 1e-15,
                "t_{kind}: {t} vs {single_t}"
            );
        }
        assert!(!seen.is_empty(), "run {run} had events");
        for kind in ["turn", "abort", "liftoff", "landed", "overturn"] {
            if !seen.contains(&kind) {
                assert_eq!(cell(&header, row, &format!("t_{kind}")), "", "t_{kind}");
            }
        }
    }
}

fn refused(dir: &Path, name: &str, body: &str, key: &str) {
    let file = to1_sweep_file(dir, &format!("{name}.toml"), body);
    let out = dir.join(name);
    let o = sweep(&[&file, &"--out", &out]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(err.contains(key), "{name}: the error names `{key}`: {err}");
    assert!(!out.join("points").exists(), "{name}: no run started");
}

#[test]
fn bad_sweep_files_are_refused_before_any_run_naming_the_key() {
    let dir = out_dir("sweep_refused");
    refused(
        &dir,
        "unknown-path",
        "[grid]\n\"vehicle.mass\" = [1.0]\n",
        "vehicle.mass",
    );
    refused(
        &dir,
        "empty-list",
        "[grid]\n\"vehicle.m\" = []\n",
        "grid.vehicle.m",
    );
    refused(
        &dir,
        "bad-dist",
        "[random]\nsamples = 3\n\"vehicle.m\" = { dist = \"gauss\", mean = 1.0 }\n",
        "random.vehicle.m",
    );
    refused(
        &dir,
        "bad-value",
        "[grid]\n\"vehicle.m\" = [1.0, \"heavy\"]\n",
        "grid.vehicle.m",
    );
    refused(
        &dir,
        "no-axes",
        "set = [\"duration=1.0\"]\n",
        "nothing to sweep",
    );
}

#[test]
fn a_failing_point_is_a_row_and_the_sweep_goes_on() {
    let dir = out_dir("sweep_failing_point");
    let file = to1_sweep_file(
        &dir,
        "f.toml",
        "set = [\"duration=0.2\", \"sim.rate=200.0\"]\n[grid]\n\"vehicle.m\" = [-1.0, 0.9]\n",
    );
    let out = dir.join("out");
    assert_sweep_ok(&sweep(&[&file, &"--out", &out, &"--jobs", &"1"]));
    let (header, rows) = sweep_results(&out);
    assert_eq!(rows.len(), 2);
    let exit = cell(&header, &rows[0], "exit");
    assert!(
        exit.starts_with("error:") && exit.contains("vehicle.m"),
        "{exit}"
    );
    assert_eq!(cell(&header, &rows[0], "final_mode"), "");
    assert_eq!(cell(&header, &rows[1], "exit"), "ok");
    assert_eq!(cell(&header, &rows[1], "final_mode"), "L");
}

/// The pids of the runs kept in points/ (a redone point would have another).
fn run_pids(out: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .flatten()
        .map(|e| {
            let text = std::fs::read_to_string(e.path()).unwrap();
            let pid = text
                .lines()
                .find(|l| l.starts_with("wall_pid"))
                .unwrap()
                .to_string();
            (e.file_name().to_string_lossy().into_owned(), pid)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn an_interrupted_sweep_stops_cleanly_and_resume_finishes_it() {
    let dir = out_dir("sweep_resume");
    let file = to1_sweep_file(&dir, "r.toml", "set = [\"duration=0.3\", \"sim.rate=200.0\"]\n[grid]\n\"initial.phi\" = [0.2, 0.21, 0.22, 0.23, 0.24, 0.25]\n");
    let out = dir.join("out");
    let mut child = spawn_sweep(&file, &out, "1", None);
    // Interrupt once the first point is kept (points are written only when finished).
    let t0 = Instant::now();
    while points_kept(&out) == 0 {
        assert!(t0.elapsed() < Duration::from_secs(300), "no point finished");
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    let (o, err) = interrupt(child);
    assert_eq!(o.status.code(), Some(130), "interrupted: {err}");
    assert!(err.contains("--resume"), "{err}");
    let kept = run_pids(&out);
    assert!(
        !kept.is_empty() && kept.len() < 6,
        "the sweep must stop part-way (kept {}); if a whole sweep of 6 points ran before the \
         interrupt arrived, make the test sweep longer",
        kept.len()
    );
    assert!(
        !out.join("runs").exists() || std::fs::read_dir(out.join("runs")).unwrap().count() <= 1,
        "no run folders left but the interrupted one"
    );

    let o = sweep(&[&file, &"--out", &out, &"--resume", &"--jobs", &"2"]);
    assert_sweep_ok(&o);
    let after = run_pids(&out);
    assert_eq!(after.len(), 6);
    for k in &kept {
        assert!(after.contains(k), "finished point {} was run again", k.0);
    }
    let (_, rows) = sweep_results(&out);
    assert_eq!(rows.len(), 6);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["wall_runs_made"], 6 - kept.len() as u64);
    assert_eq!(summary["complete"], true);

    // Without --resume the folder is not reused.
    let o = sweep(&[&file, &"--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
}
