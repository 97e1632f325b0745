//! Helpers of the end-to-end tests: run the real `dfav` binary (which starts the real processes
//! over real iceoryx2 shared memory) and read what it wrote.

#![allow(dead_code)]

use dfav_report::Report;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The heavy realtime tests (the watchdog's and the remote seat's) run one at a time: each is a
/// soft real-time loop of several processes (over zenoh: a gateway, an attach and their
/// sessions too) on a 2-core machine, and two at once would only measure each other.
static REALTIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub fn realtime_slot() -> std::sync::MutexGuard<'static, ()> {
    REALTIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub fn dfav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dfav"))
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario(name: &str) -> String {
    repo().join("scenarios").join(name).display().to_string()
}

/// A fresh output folder for one test.
pub fn out_dir(test: &str) -> PathBuf {
    let dir = repo().join("target").join("e2e").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `dfav run ARGS --out DIR`; panics with the output if it fails.
pub fn run_ok(out: &Path, args: &[&str]) -> Report {
    let o = run(out, args);
    assert!(
        o.status.success(),
        "dfav run {args:?} failed: {}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    report(out)
}

pub fn run(out: &Path, args: &[&str]) -> Output {
    dfav()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("dfav runs")
}

/// The run folder's report.json, read as the launcher wrote it (`dfav_report::Report`).
pub fn report(out: &Path) -> Report {
    Report::read(&out.join("report.json")).unwrap_or_else(|e| panic!("report.json: {e}"))
}

/// Plant mode names of report.modes, in order.
pub fn mode_sequence(report: &Report) -> Vec<String> {
    report.modes.iter().map(|m| m.mode.clone()).collect()
}

/// The trace as rows of named columns.
pub fn trace(out: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    csv_rows(&out.join("trace.csv"))
}

/// Header and rows of a CSV file without quoted fields (trace.csv, timing.csv).
pub fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// The columns `names` of a run folder's trace, one string per row, exactly as written (cells
/// joined by commas); panics naming a column the trace lacks.
pub fn trace_columns(out: &Path, names: &[&str]) -> Vec<String> {
    let (header, rows) = trace(out);
    let keep: Vec<usize> = names
        .iter()
        .map(|c| {
            header
                .iter()
                .position(|h| h == c)
                .unwrap_or_else(|| panic!("no column {c} in {}", out.display()))
        })
        .collect();
    rows.iter()
        .map(|r| {
            keep.iter()
                .map(|&i| r[i].as_str())
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

/// The cell of column `name` in `row` (panics naming the column if there is none).
pub fn cell<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    &row[i]
}

pub fn column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    rows.iter()
        .map(|r| r[i].parse::<f64>().unwrap_or(f64::NAN))
        .collect()
}

/// The real Rerun CLI from the project's venv (scripts/setup-venv.sh), if installed.
pub fn rerun_cli() -> Option<PathBuf> {
    let p = repo().join(".venv").join("bin").join("rerun");
    if p.exists() {
        Some(p)
    } else if std::env::var("CI").is_ok() {
        panic!("CI: the Rerun CLI is missing: run scripts/setup-venv.sh");
    } else {
        eprintln!("skipping the Rerun CLI check: .venv missing (run scripts/setup-venv.sh)");
        None
    }
}

/// Live processes whose command line mentions `needle` (to find orphans); zombies (ended,
/// not yet reaped by their parent) are not counted.
pub fn processes_with(needle: &str) -> Vec<String> {
    let mut found = vec![];
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            let stat = std::fs::read_to_string(entry.path().join("stat")).unwrap_or_default();
            let zombie = stat
                .rsplit_once(')')
                .is_some_and(|(_, rest)| rest.trim_start().starts_with('Z'));
            if cmd.contains(needle) && !cmd.contains("cargo") && !zombie {
                found.push(cmd);
            }
        }
    }
    found
}

/// SIGINT to `child` (a dfav run or sweep), then its exit and output; the stderr as text.
pub fn interrupt(child: std::process::Child) -> (Output, String) {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    (o, err)
}

/// `dfav sweep` with iceoryx2's log at Error and `DFAV_IOX2_CONFIG` = `iox2` if given.
fn sweep_command(iox2: Option<&Path>) -> Command {
    let mut c = dfav();
    c.arg("sweep").env("IOX2_LOG_LEVEL", "Error");
    if let Some(config) = iox2 {
        c.env("DFAV_IOX2_CONFIG", config);
    }
    c
}

/// Write the sweep file DIR/NAME over scenarios/to1-hybrid.toml: its `scenario` line, then
/// `body`.
pub fn to1_sweep_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let file = dir.join(name);
    let text = format!("scenario = \"{}\"\n{body}", scenario("to1-hybrid.toml"));
    std::fs::write(&file, text).unwrap();
    file
}

/// `dfav sweep ARGS` (iceoryx2's log at Error), with `DFAV_IOX2_CONFIG` = `iox2` if given.
pub fn sweep(args: &[&dyn AsRef<std::ffi::OsStr>], iox2: Option<&Path>) -> Output {
    let mut c = sweep_command(iox2);
    for a in args {
        c.arg(a);
    }
    c.output().expect("dfav sweep runs")
}

/// Start `dfav sweep FILE --out OUT --jobs JOBS` in the background (iceoryx2's log at Error,
/// stderr piped), with `DFAV_IOX2_CONFIG` = `iox2` if given.
pub fn spawn_sweep(
    file: &Path,
    out: &Path,
    jobs: &str,
    iox2: Option<&Path>,
) -> std::process::Child {
    sweep_command(iox2)
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["--jobs", jobs])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("dfav sweep starts")
}

/// How many points a sweep writing into `out` has kept so far (points/ holds finished ones).
pub fn points_kept(out: &Path) -> usize {
    std::fs::read_dir(out.join("points"))
        .map(|d| d.count())
        .unwrap_or(0)
}

/// The `wall_pid` column of a sweep's results.csv, in point order: the launcher of each point.
pub fn wall_pids(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("results.csv")).expect("results.csv written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let pid = header.iter().position(|h| *h == "wall_pid").unwrap();
    lines
        .map(|l| l.split(',').nth(pid).unwrap().to_string())
        .collect()
}

/// Panics with the sweep's stderr unless it succeeded.
pub fn assert_sweep_ok(o: &Output) {
    assert!(
        o.status.success(),
        "dfav sweep failed: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A sweep's results.csv as (header, rows) without the `wall_` columns.
pub fn sweep_results(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("results.csv")).expect("results.csv written");
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|i| !header[*i].starts_with("wall_"))
        .collect();
    let rows = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "unquoted row: {l}");
            keep.iter().map(|i| cells[*i].to_string()).collect()
        })
        .collect();
    (keep.iter().map(|i| header[*i].clone()).collect(), rows)
}

/// Start `dfav run ARGS --run-id ID --out DIR` in the background (output discarded).
pub fn spawn_run(out: &Path, run_id: &str, args: &[&str]) -> std::process::Child {
    dfav()
        .arg("run")
        .args(args)
        .args(["--run-id", run_id, "--out"])
        .arg(out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("dfav starts")
}

/// Wait (up to 10 s) until no process mentions `run_id`, then assert there is none.
pub fn assert_no_processes_of(run_id: &str) {
    let t0 = std::time::Instant::now();
    while !processes_with(run_id).is_empty() && t0.elapsed() < std::time::Duration::from_secs(10) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(
        processes_with(run_id).is_empty(),
        "orphans: {:?}",
        processes_with(run_id)
    );
}

/// No process and no iceoryx2 node (alive or dead) of the run is left.
pub fn assert_left_nothing(run_id: &str) {
    assert_no_processes_of(run_id);
    assert_eq!(
        bus::nodes_of_run(run_id),
        (0, 0),
        "iceoryx2 nodes left behind"
    );
}

/// A TCP port on loopback that was free a moment ago (the OS's pick).
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1:0");
    l.local_addr().unwrap().port()
}

/// The venv's Python (scripts/setup-venv.sh) if it imports `modules` (e.g. "dfav, zenoh");
/// fails loudly otherwise, naming what to run.
pub fn venv_python(modules: &str) -> PathBuf {
    let p = repo().join(".venv").join("bin").join("python");
    let ok = p.exists()
        && Command::new(&p)
            .args(["-c", &format!("import {modules}")])
            .output()
            .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "{} cannot import {modules}: run scripts/setup-venv.sh (it installs ./python and eclipse-zenoh)",
        p.display()
    );
    p
}
