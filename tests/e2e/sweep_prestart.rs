//! Pre-started runs end to end (real `dfav run --prestart`s, real processes over real
//! iceoryx2): a sweep's rows with resident runs equal its rows with cold runs
//! (`--no-prestart`) with `--jobs` 1 and 2, each point's trace.csv equals a single
//! `dfav run --set` of the point, and a pre-started run that never gets its point (its stdin
//! closed, a signal, an interrupted sweep) ends with nothing left: no process, no iceoryx2
//! file, no run folder.

use crate::common::{
    assert_sweep_ok, dfav, interrupt, out_dir, points_kept, processes_with, scenario, spawn_sweep,
    sweep_results, to1_sweep_file, wall_pids,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

/// The line a held process writes to its log (bus::process::HELD_LINE).
const HELD: &str = "ports open, held at the start gate";
/// The line a resident process writes to a run's log when it is back at its gate after it.
const BACK_AT_GATE: &str = "back at the start gate, held for the next run";

/// TO1 hybrid at 200 Hz for 1.2 s over two tilts and two motor time constants.
fn to1_sweep(dir: &Path) -> PathBuf {
    to1_sweep_file(dir, "to1.toml", "set = [\"duration=1.2\", \"sim.rate=200.0\"]\n[grid]\n\"initial.phi\" = [0.2, 0.25]\n\"motor.tau_up\" = [0.15, 0.25]\n")
}

/// An iceoryx2 location of the test's own (root on tmpfs, a prefix of its own), so that what
/// is left in it is the test's: (config file, root, prefix).
fn own_iceoryx2(dir: &Path, name: &str) -> (PathBuf, PathBuf, String) {
    let root = PathBuf::from(format!("/dev/shm/dfav-test-{name}-{}", std::process::id()));
    // A prefix per test: the tests of this file run at once.
    let prefix = format!("iox2t{}{name}_", std::process::id());
    remove_location(&root, &prefix);
    let file = dir.join("iceoryx2.toml");
    std::fs::write(
        &file,
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"{prefix}\"\n",
            root.display()
        ),
    )
    .unwrap();
    (file, root, prefix)
}

/// Files left under `root` (iceoryx2 keeps empty `nodes/` and `services/` folders) and shared
/// memory segments of `prefix` in /dev/shm, but for iceoryx2's node-management segment of the
/// location (`*.global_mgmt`, made by the location's first node and kept for every later one).
fn iceoryx2_leftovers(root: &Path, prefix: &str) -> Vec<String> {
    fn files(dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            if e.path().is_dir() {
                files(&e.path(), out);
            } else {
                out.push(e.path().display().to_string());
            }
        }
    }
    let mut left = vec![];
    files(root, &mut left);
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(prefix) && !name.ends_with(".global_mgmt") {
            left.push(e.path().display().to_string());
        }
    }
    left
}

/// Remove the test's iceoryx2 location (its root and its node-management segment).
fn remove_location(root: &Path, prefix: &str) {
    let _ = std::fs::remove_dir_all(root);
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        if e.file_name().to_string_lossy().starts_with(prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

fn sweep(args: &[&dyn AsRef<std::ffi::OsStr>], iox2: &Path) -> Output {
    crate::common::sweep(args, Some(iox2))
}

/// results.csv without the `wall_` columns, the header first.
fn results(dir: &Path) -> Vec<Vec<String>> {
    let (header, rows) = sweep_results(dir);
    std::iter::once(header).chain(rows).collect()
}

#[test]
fn prestarted_rows_equal_cold_rows_and_single_runs_with_one_and_two_jobs() {
    let dir = out_dir("sweep_prestart_rows");
    let (iox2, root, prefix) = own_iceoryx2(&dir, "rows");
    let file = to1_sweep(&dir);
    let (cold, pre1, pre2) = (dir.join("cold"), dir.join("pre1"), dir.join("pre2"));
    let o = sweep(
        &[&file, &"--out", &cold, &"--jobs", &"1", &"--no-prestart"],
        &iox2,
    );
    assert_sweep_ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("(--no-prestart)"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = sweep(&[&file, &"--out", &pre1, &"--jobs", &"1"], &iox2);
    assert_sweep_ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("one resident run"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_sweep_ok(&sweep(
        &[&file, &"--out", &pre2, &"--jobs", &"2", &"--keep-runs"],
        &iox2,
    ));
    let rows = results(&cold);
    assert_eq!(rows.len(), 5, "a header and 4 points: {rows:?}");
    assert_eq!(results(&pre1), rows, "resident --jobs 1 vs cold");
    assert_eq!(results(&pre2), rows, "resident --jobs 2 vs cold");
    let mode = rows[0].iter().position(|h| h == "final_mode").unwrap();
    let modes: Vec<&str> = rows[1..].iter().map(|r| r[mode].as_str()).collect();
    assert_eq!(
        modes,
        ["FF", "FF", "ToL", "ToL"],
        "phi 0.2 lifts off, 0.25 aborts"
    );

    // Each kept run's trace.csv is byte for byte a single `dfav run --set` of its point's.
    for (i, row) in rows[1..].iter().enumerate() {
        let single = dir.join(format!("single-{i}"));
        let o = dfav()
            .env("IOX2_LOG_LEVEL", "Error")
            .env("DFAV_IOX2_CONFIG", &iox2)
            .args(["run", &scenario("to1-hybrid.toml"), "--no-bridge"])
            .args(["--set", "duration=1.2", "--set", "sim.rate=200.0"])
            .args(["--set", &format!("initial.phi={}", row[1])])
            .args(["--set", &format!("motor.tau_up={}", row[2])])
            .arg("--out")
            .arg(&single)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let kept = pre2.join("runs").join(format!("{i:06}"));
        let a = std::fs::read(kept.join("trace.csv")).expect("--keep-runs kept the run");
        let b = std::fs::read(single.join("trace.csv")).unwrap();
        assert!(a == b, "point {i}: trace.csv differs from the single run's");
        // The run's own log: from its release to the plant's return to its gate.
        let log = std::fs::read_to_string(kept.join("logs").join("plant.log")).unwrap();
        assert!(log.contains(BACK_AT_GATE), "point {i} ran resident: {log}");
        assert!(
            !log.contains(HELD),
            "point {i}: only its own run's lines: {log}"
        );
        assert_eq!(log.matches("run ended: ").count(), 1, "point {i}: {log}");
    }
    // --jobs 1: one resident run (one launcher) made every point; --jobs 2: two.
    for (out, launchers) in [(&pre1, 1), (&pre2, 2)] {
        let mut pids = wall_pids(out);
        pids.sort();
        pids.dedup();
        assert_eq!(
            pids.len(),
            launchers,
            "{}: launchers {pids:?}",
            out.display()
        );
    }
    let left = iceoryx2_leftovers(&root, &prefix);
    remove_location(&root, &prefix);
    assert!(left.is_empty(), "iceoryx2 files left: {left:?}");
}

/// `dfav run --prestart` of the TO1 scenario with its own iceoryx2 location, stdin piped.
fn prestarted(dir: &Path, iox2: &Path, run_id: &str) -> Child {
    dfav()
        .env("IOX2_LOG_LEVEL", "Error")
        .env("DFAV_IOX2_CONFIG", iox2)
        .args([
            "run",
            &scenario("to1-hybrid.toml"),
            "--prestart",
            "--no-bridge",
        ])
        .args(["--wait", "event", "--run-id", run_id, "--out"])
        .arg(dir)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait until the plant, the supervisor and the controller of the run in `dir` are held.
fn wait_held(dir: &Path, child: &mut Child) {
    let t0 = Instant::now();
    let held = |name: &str| {
        std::fs::read_to_string(dir.join("logs").join(format!("{name}.log")))
            .is_ok_and(|t| t.contains(HELD))
    };
    while !["plant", "supervisor", "controller"]
        .iter()
        .all(|n| held(n))
    {
        assert!(t0.elapsed() < Duration::from_secs(120), "not held in 120 s");
        assert!(child.try_wait().unwrap().is_none(), "dfav run ended early");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_prestarted_run_without_its_point_ends_with_nothing_left() {
    let dir = out_dir("prestart_no_point");
    let (iox2, root, prefix) = own_iceoryx2(&dir, "nopt");
    let id = format!("pnp{}", std::process::id());

    // stdin closed without `go`: nothing ran, exit 0.
    let run = dir.join("closed");
    let mut child = prestarted(&run, &iox2, &format!("{id}-a"));
    wait_held(&run, &mut child);
    assert!(
        !iceoryx2_leftovers(&root, &prefix).is_empty(),
        "the held run's nodes and services are in the test's iceoryx2 root"
    );
    drop(child.stdin.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("no point came; nothing ran"), "{err}");
    assert!(!run.join("trace.csv").exists() && !run.join("report.json").exists());
    let plant = std::fs::read_to_string(run.join("logs").join("plant.log")).unwrap();
    assert!(plant.contains("not released"), "{plant}");
    assert_eq!(processes_with(&format!("{id}-a")), Vec::<String>::new());
    assert_eq!(iceoryx2_leftovers(&root, &prefix), Vec::<String>::new());

    // SIGINT while held: nothing ran, exit 1.
    let run = dir.join("signal");
    let mut child = prestarted(&run, &iox2, &format!("{id}-b"));
    wait_held(&run, &mut child);
    // stdin stays open: only the signal ends the wait.
    let stdin = child.stdin.take();
    let (o, err) = interrupt(child);
    drop(stdin);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("stopped by a signal before its point"),
        "{err}"
    );
    assert_eq!(processes_with(&format!("{id}-b")), Vec::<String>::new());
    assert_eq!(iceoryx2_leftovers(&root, &prefix), Vec::<String>::new());

    // A point the plan refuses: exit 2 with the error, the held processes ended.
    let run = dir.join("refused");
    let mut child = prestarted(&run, &iox2, &format!("{id}-c"));
    wait_held(&run, &mut child);
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"set vehicle.m=-1.0\ngo\n").unwrap();
    drop(stdin);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("dfav: error:") && err.contains("vehicle.m"),
        "{err}"
    );
    assert_eq!(processes_with(&format!("{id}-c")), Vec::<String>::new());
    let left = iceoryx2_leftovers(&root, &prefix);
    remove_location(&root, &prefix);
    assert_eq!(left, Vec::<String>::new());
}

#[test]
fn an_interrupted_prestarted_sweep_leaves_no_process_file_or_run_folder() {
    let dir = out_dir("sweep_prestart_interrupt");
    let (iox2, root, prefix) = own_iceoryx2(&dir, "intr");
    // Whole TO1 runs at 1 kHz: long enough that the next point's run is held for a while.
    let file = to1_sweep_file(&dir, "long.toml", "set = [\"duration=1.0\"]\n[grid]\n\"initial.phi\" = [0.2, 0.21, 0.22, 0.23, 0.24, 0.25, 0.26, 0.27]\n");
    let out = dir.join("out");
    let mut child = spawn_sweep(&file, &out, "1", Some(&iox2));
    let tag = format!("sw{}-", child.id());
    // Interrupt once a point is kept and the run of a later point is held at its gate.
    let t0 = Instant::now();
    let held_run = || {
        std::fs::read_dir(out.join("runs"))
            .into_iter()
            .flatten()
            .flatten()
            .any(|e| {
                !e.path().join("trace.csv").exists()
                    && std::fs::read_to_string(e.path().join("logs").join("plant.log"))
                        .is_ok_and(|t| t.contains(HELD))
            })
    };
    let kept = || points_kept(&out);
    while kept() == 0 || !held_run() {
        assert!(t0.elapsed() < Duration::from_secs(300), "no held run seen");
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended early");
        std::thread::sleep(Duration::from_millis(5));
    }
    let (o, err) = interrupt(child);
    assert_eq!(o.status.code(), Some(130), "interrupted: {err}");
    assert!(kept() < 8, "the sweep stopped part-way");
    let runs: Vec<_> = std::fs::read_dir(out.join("runs"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    assert_eq!(runs, Vec::<PathBuf>::new(), "run folders left");
    assert_eq!(processes_with(&tag), Vec::<String>::new(), "processes left");
    let left = iceoryx2_leftovers(&root, &prefix);
    remove_location(&root, &prefix);
    assert_eq!(left, Vec::<String>::new(), "iceoryx2 files left");
}

/// The pid of the process whose command line holds every one of `needles`.
fn pid_of(needles: &[&str]) -> Option<i32> {
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        let pid = e.file_name().to_string_lossy().parse().ok()?;
        needles.iter().all(|n| cmd.contains(n)).then_some(pid)
    })
}

#[test]
fn a_resident_run_whose_plant_is_killed_costs_one_point_and_is_replaced() {
    let dir = out_dir("sweep_resident_killed");
    let (iox2, root, prefix) = own_iceoryx2(&dir, "kill");
    let file = to1_sweep_file(&dir, "ten.toml", "set = [\"duration=1.0\"]\n[grid]\n\"initial.phi\" = [0.2, 0.205, 0.21, 0.215, 0.22, 0.225, 0.23, 0.235, 0.24, 0.245]\n");
    let cold = dir.join("cold");
    assert_sweep_ok(&sweep(
        &[&file, &"--out", &cold, &"--jobs", &"1", &"--no-prestart"],
        &iox2,
    ));
    let out = dir.join("out");
    let child = spawn_sweep(&file, &out, "1", Some(&iox2));
    let tag = format!("sw{}-", child.id());
    let kept = || points_kept(&out);
    let t0 = Instant::now();
    while kept() < 2 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no point kept");
        std::thread::sleep(Duration::from_millis(1));
    }
    let plant = pid_of(&["dfav-plant", &format!("{tag}w0-1")]).expect("the resident plant");
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(plant),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let o = child.wait_with_output().unwrap();
    assert_sweep_ok(&o);
    let (header, rows) = sweep_results(&out);
    let (_, cold_rows) = sweep_results(&cold);
    assert_eq!(rows.len(), 10, "every point has its row");
    let exit = header.iter().position(|h| h == "exit").unwrap();
    let failed: Vec<&Vec<String>> = rows.iter().filter(|r| r[exit] != "ok").collect();
    assert_eq!(
        failed.len(),
        1,
        "the point the plant died in, alone: {failed:?}"
    );
    assert!(failed[0][exit].contains("plant"), "{:?}", failed[0]);
    for (row, cold_row) in rows.iter().zip(&cold_rows) {
        if row[exit] == "ok" {
            assert_eq!(row, cold_row, "a point after the kill equals its cold run");
        }
    }
    // The worker's next resident run took the points after the failed one.
    let mut launchers = wall_pids(&out);
    launchers.dedup();
    assert_eq!(
        launchers.len(),
        2,
        "two resident runs, one after the other: {launchers:?}"
    );
    assert_eq!(processes_with(&tag), Vec::<String>::new(), "processes left");
    let left = iceoryx2_leftovers(&root, &prefix);
    remove_location(&root, &prefix);
    assert_eq!(left, Vec::<String>::new(), "iceoryx2 files left");
}
