//! The controller's seat over zenoh (docs/remote.md), through the real processes: `dfav run
//! --remote controller --zenoh-listen` on 127.0.0.1 with a free port, and `dfav attach
//! controller`, whose law answers in its zenoh callbacks: zenoh is the only path between the two
//! sides. Lockstep over the link is byte-identical to a local run; the gateway's death and the
//! remote side's death fly the failsafe; a second attach rejoins.

use super::python;
use crate::common::*;
use dfav_report::{FailsafeSpan, Report};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A TCP port nothing listens on right now (the kernel's pick).
pub(crate) fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

fn run_id(test: &str) -> String {
    format!("rs-{test}-{}", std::process::id())
}

/// `dfav run ARGS --remote controller --zenoh-listen EP --run-id ID --out DIR`, in the background.
pub(crate) fn spawn_remote_run(out: &Path, id: &str, ep: &str, args: &[&str]) -> Child {
    dfav()
        .arg("run")
        .args(args)
        .args([
            "--remote",
            "controller",
            "--zenoh-listen",
            ep,
            "--run-id",
            id,
        ])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dfav run starts")
}

/// `dfav attach controller --zenoh-connect EP --run-id ID`, stderr to `log`.
fn spawn_attach(ep: &str, id: &str, log: &Path) -> Child {
    let err = std::fs::File::create(log).unwrap();
    dfav()
        .args([
            "attach",
            "controller",
            "--zenoh-connect",
            ep,
            "--run-id",
            id,
        ])
        .args(["--timeout", "60"])
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .expect("dfav attach starts")
}

/// Wait for a child (up to `limit`, then kill it and fail loudly).
pub(crate) fn wait_output(child: Child, limit: Duration, what: &str) -> Output {
    let pid = child.id();
    let t0 = Instant::now();
    let watchdog = std::thread::spawn(move || {
        while t0.elapsed() < limit {
            std::thread::sleep(Duration::from_millis(100));
            if !Path::new(&format!("/proc/{pid}")).exists() {
                return;
            }
        }
        let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
    });
    let o = child.wait_with_output().expect("wait");
    let _ = watchdog.join();
    assert!(
        t0.elapsed() < limit,
        "{what} did not end within {limit:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn wait_child(mut child: Child, limit: Duration, what: &str) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("{what} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// The same scenario locally and over zenoh, lockstep: trace.csv byte for byte.
fn lockstep_is_byte_identical(test: &str, file: &str) {
    let local = out_dir(&format!("remote_seat_{test}_local"));
    run_ok(&local, &[&scenario(file), "--no-bridge"]);
    let remote = out_dir(&format!("remote_seat_{test}_remote"));
    let (id, ep) = (run_id(test), endpoint(free_port()));
    let run = spawn_remote_run(&remote, &id, &ep, &[&scenario(file), "--no-bridge"]);
    let log = remote.join("attach.log");
    let attach = spawn_attach(&ep, &id, &log);
    let o = wait_output(run, Duration::from_secs(300), "the remote run");
    let a = wait_child(attach, Duration::from_secs(30), "dfav attach");
    assert!(
        o.status.success(),
        "dfav run --remote failed: {}\n{}\nattach: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr),
        text(&log)
    );
    assert!(a.success(), "dfav attach: {a}\n{}", text(&log));
    let r = report(&remote);
    let names: Vec<&str> = r.processes.iter().map(|p| p.name.as_str()).collect();
    assert!(names.contains(&"controller"), "{names:?}");
    let a = std::fs::read(local.join("trace.csv")).unwrap();
    let b = std::fs::read(remote.join("trace.csv")).unwrap();
    assert!(a.len() > 1000, "a real trace");
    assert!(
        a == b,
        "trace.csv differs between the local and the remote seat ({test})"
    );
    assert_no_processes_of(&id);
}

#[test]
fn lockstep_w3_over_zenoh_is_byte_identical_to_a_local_run() {
    let _one = realtime_slot();
    lockstep_is_byte_identical("w3", "w3.toml");
}

#[test]
fn lockstep_mission_over_zenoh_is_byte_identical_to_a_local_run() {
    let _one = realtime_slot();
    lockstep_is_byte_identical("mission", "mission.toml");
}

fn spans(r: &Report) -> Vec<FailsafeSpan> {
    r.reliability.failsafe.spans.clone()
}

#[test]
fn the_gateways_death_is_the_controllers_death_failsafe() {
    let _one = realtime_slot();
    let out = out_dir("remote_seat_gateway_killed");
    let (id, ep) = (run_id("gwkill"), endpoint(free_port()));
    let args = [
        scenario("hover-step.toml"),
        "--no-bridge".into(),
        "--inject".into(),
        "kill:controller@1".into(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = spawn_remote_run(&out, &id, &ep, &args);
    let log = out.join("attach.log");
    let attach = spawn_attach(&ep, &id, &log);
    let o = wait_output(run, Duration::from_secs(120), "the remote run");
    let a = wait_child(attach, Duration::from_secs(30), "dfav attach");
    assert!(
        !o.status.success(),
        "an unrecovered controller death exits non-zero"
    );
    let r = report(&out);
    let f = r
        .reliability
        .failures
        .iter()
        .find(|f| f.process == "controller")
        .unwrap_or_else(|| panic!("no failure of the controller seat: {}", r.reliability))
        .clone();
    assert!(f.status.contains("SIGKILL"), "{f}");
    assert_eq!(
        f.detected_by_plant.as_ref().unwrap().causes[0],
        dfav_report::FailsafeCause::ControllerDead,
        "{f}"
    );
    assert_eq!(
        f.detected_by_plant.as_ref().unwrap().delay_steps,
        Some(0),
        "{f}"
    );
    assert_eq!(spans(&r).len(), 1, "{}", r.reliability);
    // The remote side learns that the sim side went away and ends, with an error.
    assert!(!a.success(), "attach: {}", text(&log));
    assert!(text(&log).contains("went away"), "{}", text(&log));
    assert_no_processes_of(&id);
}

/// Wait until `log` contains `needle` (the remote seat is taken), or fail loudly.
fn wait_for_line(log: &Path, needle: &str, limit: Duration) {
    let t0 = Instant::now();
    while !text(log).contains(needle) {
        assert!(
            t0.elapsed() < limit,
            "no `{needle}` in {}: {}",
            log.display(),
            text(log)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The remote side killed mid-run: its seat is lost, which is the controller's failure (the
/// failsafe at once, a failure entry naming the remote seat); with `--restart-on-failure
/// controller` the launcher starts a new sim side, which a new attach claims, and the run
/// flies its Commands to the end.
#[test]
fn remote_side_killed_is_a_failure_and_a_new_attach_rejoins_a_restarted_seat() {
    let _one = realtime_slot();
    let out = out_dir("remote_seat_rejoin");
    let (id, ep) = (run_id("rejoin"), endpoint(free_port()));
    let args = [
        scenario("hover-step.toml"),
        "--no-bridge".into(),
        "--mode".into(),
        "realtime".into(),
        "--duration".into(),
        "6".into(),
        // 4 ms periods: room for the round trip over zenoh on a loaded machine (the semantics
        // under test, failsafe and rejoin, do not depend on the rate).
        "--rate".into(),
        "250".into(),
        "--restart-on-failure".into(),
        "controller".into(),
    ];
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = spawn_remote_run(&out, &id, &ep, &args);
    let first_log = out.join("attach-1.log");
    let mut first = spawn_attach(&ep, &id, &first_log);
    wait_for_line(&first_log, "seat of run", Duration::from_secs(60));
    // Let it fly a while (the order of events matters here, not their wall time).
    std::thread::sleep(Duration::from_millis(1200));
    first.kill().unwrap();
    first.wait().unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let second_log = out.join("attach-2.log");
    let second = spawn_attach(&ep, &id, &second_log);
    let o = wait_output(run, Duration::from_secs(120), "the remote run");
    let b = wait_child(second, Duration::from_secs(30), "the second dfav attach");
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stderr),
        text(&second_log)
    );
    assert!(b.success(), "second attach: {}", text(&second_log));
    let r = report(&out);
    assert!(r.completed, "{}", r.reliability);
    let f = &r.reliability.failures[0];
    assert_eq!(f.process, "controller", "{}", r.reliability);
    let why = f.last_error.as_deref().unwrap_or_default();
    assert!(
        why.contains("remote seat dfav attach") && why.contains("gone at step"),
        "{f}"
    );
    assert!(f.restarted_pid.is_some(), "{f}");
    let s = spans(&r);
    assert!(
        !s.is_empty(),
        "the lost seat flew the failsafe: {}",
        r.reliability
    );
    assert_eq!(
        s[0].causes[0],
        dfav_report::FailsafeCause::ControllerDead,
        "{s:?}"
    );
    let (header, rows) = csv_rows(&out.join("timing.csv"));
    let last_span_end = s.last().unwrap().to_step as usize;
    assert!(
        last_span_end + 200 < rows.len(),
        "commands again after the rejoin: {s:?}"
    );
    // From the end of the failsafe to the end the plant flies the rejoined seat's commands: no
    // failsafe on any step, and Commands applied up to the last steps. The terminal row has no
    // Command in any realtime run (the run ends at its State), so its cells are empty. How many
    // Commands are on time is the bench's business (docs/performance.md), not this test's.
    let failsafe = column(&header, &rows, "failsafe");
    let loop_us = column(&header, &rows, "loop_us");
    let terminal = rows.len() - 1;
    assert!(
        failsafe[terminal].is_nan() && loop_us[terminal].is_nan(),
        "the terminal step has no Command"
    );
    let after = last_span_end + 1..terminal;
    let failsafe_after: Vec<usize> = after.clone().filter(|&i| failsafe[i] != 0.0).collect();
    assert!(
        failsafe_after.is_empty(),
        "failsafe after the rejoin at steps {failsafe_after:?}"
    );
    assert!(
        loop_us[terminal - 100..terminal]
            .iter()
            .any(|l| l.is_finite()),
        "the rejoined seat's commands arrive up to the end"
    );
    assert_no_processes_of(&id);
}

#[test]
fn remote_without_zenoh_listen_is_refused_with_exit_2() {
    let out = out_dir("remote_seat_no_listen");
    let o = dfav()
        .args(["run", &scenario("hover-step.toml"), "--no-bridge"])
        .args(["--remote", "controller", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--remote controller needs --zenoh-listen ENDPOINT"),
        "{err}"
    );
}

/// The venv's Python with the packages these tests need; fails loudly without them.
/// A Python seat: `script` of the repository with `args`, its output kept.
fn spawn_python(script: &str, args: &[&str]) -> Child {
    Command::new(python())
        .arg(repo().join(script))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python starts")
}

/// The largest difference between two traces' numeric cells (same header, as many rows).
fn largest_difference(a: &Path, b: &Path) -> f64 {
    let (ha, ra) = trace(a);
    let (hb, rb) = trace(b);
    assert_eq!(ha, hb, "the same trace columns");
    assert_eq!(ra.len(), rb.len(), "as many rows");
    ra.iter()
        .zip(&rb)
        .flat_map(|(x, y)| x.iter().zip(y))
        .map(|(x, y)| match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(x), Ok(y)) if x == y || (x.is_nan() && y.is_nan()) => 0.0,
            (Ok(x), Ok(y)) => (x - y).abs(),
            _ if x == y => 0.0,
            _ => f64::INFINITY,
        })
        .fold(0.0, f64::max)
}

/// A Python client written only against `dfav.ZenohControllerSeat` and `reply`
/// (examples/python/hover_zenoh.py) flies hover-step in lockstep over zenoh exactly as the same
/// law in the local Python seat (examples/python/hover.py over iceoryx2): the traces are equal.
#[test]
fn python_zenoh_seat_flies_hover_step_as_the_local_python_seat() {
    let _one = realtime_slot();
    let local = out_dir("remote_seat_py_local");
    let local_id = run_id("pylocal");
    let run = dfav()
        .args(["run", &scenario("hover-step.toml"), "--no-bridge"])
        .args(["--external", "controller", "--run-id", &local_id, "--out"])
        .arg(&local)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dfav run starts");
    let seat = spawn_python("examples/python/hover.py", &[&local_id]);
    let seat = wait_output(seat, Duration::from_secs(300), "the local Python seat");
    let run = wait_output(run, Duration::from_secs(60), "the local run");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        seat.status.success(),
        "{}",
        String::from_utf8_lossy(&seat.stderr)
    );

    let remote = out_dir("remote_seat_py_zenoh");
    let (id, ep) = (run_id("pyzenoh"), endpoint(free_port()));
    let run = spawn_remote_run(
        &remote,
        &id,
        &ep,
        &[&scenario("hover-step.toml"), "--no-bridge"],
    );
    let seat = spawn_python("examples/python/hover_zenoh.py", &[&id, &ep]);
    let seat = wait_output(seat, Duration::from_secs(300), "the Python zenoh seat");
    let run = wait_output(run, Duration::from_secs(60), "the remote run");
    assert!(
        run.status.success(),
        "dfav run --remote failed: {}\nseat: {}",
        String::from_utf8_lossy(&run.stderr),
        String::from_utf8_lossy(&seat.stderr)
    );
    assert!(
        seat.status.success(),
        "{}",
        String::from_utf8_lossy(&seat.stderr)
    );
    let r = report(&remote);
    assert!(r.completed, "{}", r.reliability);
    assert_eq!(r.steps, 5001);
    assert!(spans(&r).is_empty(), "no failsafe: {}", r.reliability);
    let diff = largest_difference(&local, &remote);
    assert_eq!(
        diff, 0.0,
        "the zenoh seat's trace differs from the local seat's by {diff}"
    );
    let a = std::fs::read(local.join("trace.csv")).unwrap();
    let b = std::fs::read(remote.join("trace.csv")).unwrap();
    assert!(a.len() > 1000, "a real trace");
    assert!(
        a == b,
        "trace.csv differs between the local and the zenoh Python seat"
    );
    assert_no_processes_of(&id);
}
