//! `dfav run --external ROLE`: a seat taken by a process the launcher did not start (the Python
//! package `dfav` of python/, installed in .venv by scripts/setup-venv.sh), over real processes
//! and real iceoryx2 shared memory. The Python law flies as the built-in one, a NaN reply is
//! held over as a lost Command, a dead seat gets the failsafe, a seat never taken is an error, a taken seat or
//! another protocol version is refused, and the layouts of Rust, C and Python agree.

use crate::common::*;
use dfav_report::{FailsafeSpan, Report};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

const HOVER: &str = "hover-step.toml";

/// The venv's Python with the packages these tests need; fails loudly without them.
fn python() -> PathBuf {
    crate::common::venv_python("dfav")
}

fn run_id(test: &str) -> String {
    format!("hil-{test}-{}", std::process::id())
}

/// `dfav run HOVER ARGS --run-id ID --out DIR`, stderr piped.
fn start_run(out: &Path, id: &str, args: &[&str]) -> Child {
    dfav()
        .arg("run")
        .arg(scenario(HOVER))
        .args(args)
        .args(["--no-bridge", "--run-id", id, "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dfav starts")
}

/// A Python seat process: `script` (relative to the repository) with `args`.
fn start_seat(script: &str, args: &[&str]) -> Child {
    Command::new(python())
        .arg(repo().join(script))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python starts")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Run the launcher and one seat to their ends: (launcher, seat).
fn run_with_seat(
    test: &str,
    run_args: &[&str],
    script: &str,
    seat_args: &[&str],
) -> (Output, Output, PathBuf, String) {
    let out = out_dir(&format!("hil_{test}"));
    let id = run_id(test);
    let run = start_run(&out, &id, run_args);
    let mut args = vec![id.as_str()];
    args.extend_from_slice(seat_args);
    let seat = start_seat(script, &args);
    let seat = seat.wait_with_output().unwrap();
    let run = run.wait_with_output().unwrap();
    (run, seat, out, id)
}

fn failsafe_spans(r: &Report) -> Vec<FailsafeSpan> {
    r.reliability.failsafe.spans.clone()
}

fn pose_columns(out: &Path) -> Vec<Vec<f64>> {
    let (header, rows) = trace(out);
    ["x", "z", "phi", "xd", "zd", "phid"]
        .iter()
        .map(|c| column(&header, &rows, c))
        .collect()
}

fn max_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a[0].len(), b[0].len(), "as many rows (external, built-in)");
    a.iter()
        .zip(b)
        .flat_map(|(ca, cb)| ca.iter().zip(cb).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}

fn builtin_pose(test: &str, args: &[&str]) -> Vec<Vec<f64>> {
    let out = out_dir(&format!("hil_{test}_builtin"));
    let mut all = vec![scenario(HOVER)];
    all.extend(args.iter().map(|s| s.to_string()));
    all.push("--no-bridge".into());
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    run_ok(&out, &all);
    pose_columns(&out)
}

#[test]
fn python_hover_flies_hover_step_in_lockstep_as_the_built_in_controller() {
    let (run, seat, out, id) = run_with_seat(
        "hover",
        &["--external", "controller"],
        "examples/python/hover.py",
        &[],
    );
    assert!(run.status.success(), "{}", text(&run));
    assert!(seat.status.success(), "{}", text(&seat));
    let r = report(&out);
    assert!(r.completed);
    assert_eq!(r.external_seats[0].role, "controller");
    assert!(r.external_seats[0].pid > 0);
    assert_eq!(r.steps, 5001);
    let diff = max_difference(&pose_columns(&out), &builtin_pose("hover", &[]));
    assert!(diff <= 1e-6, "the Python law's trace differs by {diff} m");
    assert_left_nothing(&id);
}

#[test]
fn a_nan_reply_is_rejected_and_counted_as_lost() {
    let (run, seat, out, id) = run_with_seat(
        "nan",
        &["--external", "controller"],
        "tests/seats/controller_under_test.py",
        &["--nan-at", "1.5"],
    );
    assert!(run.status.success(), "{}", text(&run));
    assert!(seat.status.success(), "{}", text(&seat));
    let r = report(&out);
    assert_eq!(r.reliability.input_hygiene.plant_rejected_commands, 1);
    // Held over as a lost Command: one step is within the watchdog's hold, no failsafe.
    assert!(failsafe_spans(&r).is_empty(), "{}", r.reliability);
    assert_left_nothing(&id);
}

#[test]
fn a_seat_that_dies_gets_the_failsafe() {
    let (run, seat, out, id) = run_with_seat(
        "dies",
        &["--external", "controller"],
        "tests/seats/controller_under_test.py",
        &["--kill-at", "1.0"],
    );
    assert!(
        !run.status.success(),
        "a dead controller fails the run: {}",
        text(&run)
    );
    assert!(
        seat.status.code().is_none(),
        "the seat was killed: {:?}",
        seat.status
    );
    let r = report(&out);
    assert!(!r.completed);
    let f = &r.reliability.failures[0];
    assert_eq!(f.process, "controller", "{f}");
    assert!(f.status.contains("external"), "{f}");
    let s = failsafe_spans(&r);
    assert_eq!(s.len(), 1, "{s:?}");
    assert_eq!(s[0].causes[0], dfav_report::FailsafeCause::ControllerDead);
    let from = s[0].from_step;
    assert!((1000..=1010).contains(&from), "failsafe from step {from}");
    let (header, rows) = trace(&out);
    let phi = column(&header, &rows, "phi");
    assert!(
        phi.iter().skip(from as usize).all(|p| p.abs() < 0.05),
        "the failsafe levels the vehicle"
    );
    assert_left_nothing(&id);
}

#[test]
fn a_seat_never_taken_is_a_one_line_error_and_leaves_nothing() {
    let out = out_dir("hil_timeout");
    let id = run_id("timeout");
    let run = start_run(
        &out,
        &id,
        &["--external", "controller", "--external-timeout", "1"],
    )
    .wait_with_output()
    .unwrap();
    assert_eq!(run.status.code(), Some(2), "{}", text(&run));
    let stderr = String::from_utf8_lossy(&run.stderr);
    // Besides the `--wait auto` choice, which every run without `--wait` prints first.
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.starts_with("dfav: --wait auto:"))
        .collect();
    assert_eq!(lines.len(), 2, "the attach line and the error: {stderr}");
    assert!(
        lines[0].contains(&id) && lines[0].contains("ControllerSeat"),
        "{stderr}"
    );
    assert!(
        lines[1].contains("no external controller took its seat") && lines[1].contains("1 s"),
        "{stderr}"
    );
    assert_left_nothing(&id);
}

/// The launcher's stderr, read until a line contains `needle`; the rest is drained in a thread.
fn read_until(run: &mut Child, needle: &str) -> (String, std::thread::JoinHandle<String>) {
    let mut reader = BufReader::new(run.stderr.take().unwrap());
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap() == 0 {
            panic!("the launcher ended before `{needle}`: {seen}");
        }
        seen.push_str(&line);
        if line.contains(needle) {
            break;
        }
    }
    let rest = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut reader, &mut s);
        s
    });
    (seen, rest)
}

#[test]
fn a_taken_seat_refuses_a_second_process() {
    let out = out_dir("hil_taken");
    let id = run_id("taken");
    let mut run = start_run(&out, &id, &["--external", "controller"]);
    // The first seat holds step 10 until the second claimant has been refused: the lockstep
    // run waits for it, so the run is surely alive and its seat surely taken meanwhile.
    let resume = out.with_file_name(format!("{id}.resume"));
    let _ = std::fs::remove_file(&resume);
    let first = start_seat(
        "tests/seats/controller_under_test.py",
        &[
            &id,
            "--pause-at-step",
            "10",
            "--resume-on",
            resume.to_str().unwrap(),
        ],
    );
    let (_, rest) = read_until(&mut run, "took its seat");
    let second = start_seat(
        "tests/seats/controller_under_test.py",
        &[&id, "--timeout", "5"],
    )
    .wait_with_output()
    .unwrap();
    let said = text(&second);
    assert_eq!(second.status.code(), Some(3), "{said}");
    assert!(said.starts_with("SeatTaken:"), "{said}");
    std::fs::write(&resume, b"").unwrap();
    let first = first.wait_with_output().unwrap();
    let _ = std::fs::remove_file(&resume);
    assert!(first.status.success(), "{}", text(&first));
    assert!(run.wait().unwrap().success(), "{}", rest.join().unwrap());
    assert!(report(&out).completed);
    assert_left_nothing(&id);
}

#[test]
fn another_protocol_version_is_refused_on_both_sides() {
    let (run, seat, _, id) = run_with_seat(
        "protocol",
        &["--external", "controller", "--external-timeout", "6"],
        "tests/seats/controller_under_test.py",
        &["--protocol", "99"],
    );
    let v = protocol::PROTOCOL_VERSION;
    let said = text(&seat);
    assert_eq!(seat.status.code(), Some(3), "{said}");
    assert!(
        said.starts_with("ProtocolMismatch:")
            && said.contains("v99")
            && said.contains(&format!("v{v}")),
        "{said}"
    );
    let launcher = String::from_utf8_lossy(&run.stderr);
    assert!(
        launcher.contains("refused the external controller")
            && launcher.contains("v99")
            && launcher.contains(&format!("v{v}")),
        "{launcher}"
    );
    assert_eq!(run.status.code(), Some(2), "nobody else came: {launcher}");
    assert_left_nothing(&id);
}

#[test]
fn python_hover_holds_realtime() {
    let (run, seat, out, id) = run_with_seat(
        "realtime",
        &[
            "--external",
            "controller",
            "--mode",
            "realtime",
            "--duration",
            "2",
        ],
        "examples/python/hover.py",
        &[],
    );
    assert!(run.status.success(), "{}", text(&run));
    assert!(seat.status.success(), "{}", text(&seat));
    let r = report(&out);
    assert!(r.completed);
    assert_eq!(r.timing_mode, "realtime");
    let (header, rows) = trace(&out);
    let z = column(&header, &rows, "z");
    assert!(z.iter().all(|z| (z - 1.0).abs() < 0.05), "hovering at 1 m");
    assert_left_nothing(&id);
}

#[test]
fn a_python_supervisor_seat_decides_for_the_built_in_controller() {
    let (run, seat, out, id) = run_with_seat(
        "supervisor",
        &["--external", "supervisor", "--duration", "0.9"],
        "tests/seats/supervisor_hold.py",
        &[],
    );
    assert!(run.status.success(), "{}", text(&run));
    assert!(seat.status.success(), "{}", text(&seat));
    assert_eq!(report(&out).external_seats[0].role, "supervisor");
    // Before hover-step's x step (t < 1 s) the built-in supervisor decides exactly this.
    let diff = max_difference(
        &pose_columns(&out),
        &builtin_pose("supervisor", &["--duration", "0.9"]),
    );
    assert!(diff <= 1e-9, "differs by {diff}");
    assert_left_nothing(&id);
}

#[test]
fn rust_c_and_python_agree_on_every_size_and_offset() {
    let py = Command::new(python())
        .args(["-m", "dfav.layout"])
        .output()
        .unwrap();
    assert!(py.status.success(), "{}", text(&py));
    assert_eq!(
        String::from_utf8_lossy(&py.stdout),
        protocol::layout::layout_lines()
    );
    // C against Rust: protocol/tests/messages/generated_files.rs compiles include/dfav.h and compares.
}

#[test]
fn external_seat_options_that_cannot_apply_are_refused() {
    let out = out_dir("hil_refused_options");
    for (args, needle) in [
        (vec!["--external", "plant"], "no seat"),
        (
            vec![
                "--external",
                "controller",
                "--restart-on-failure",
                "controller",
            ],
            "cannot restart",
        ),
        (
            vec!["--external", "controller", "--inject", "corrupt-command@1"],
            "external here",
        ),
        (
            vec!["--external", "controller", "--external-timeout", "0"],
            "--external-timeout",
        ),
    ] {
        let mut all = vec![scenario(HOVER)];
        all.extend(args.iter().map(|s| s.to_string()));
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        let o = run(&out, &all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
    }
}
