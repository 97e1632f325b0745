//! The C seat library (libdfav_seat, include/dfav_seat.h) from C, compiled here with the system
//! compiler: examples/c/hover.c flies hover-step in the controller's seat, lockstep (the plant's
//! trace and the Commands byte for byte those of the built-in controller, and replayed exactly),
//! realtime, and over zenoh (`dfav run --remote controller`, dfav_seat_open_zenoh) in lockstep
//! with its local seat's trace byte for byte; tests/seats/c_seat_errors.c checks that every failing call says why,
//! local and over zenoh.

use crate::common::*;
use crate::gateway::remote_seat::{endpoint, spawn_remote_run, wait_output};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// Compile `source` against include/ and target/release/libdfav_seat.so into the e2e folder.
fn compile(source: &str, name: &str) -> PathBuf {
    let lib = repo().join("target/release");
    assert!(
        lib.join("libdfav_seat.so").exists(),
        "{}/libdfav_seat.so is missing: scripts/build.sh gateway builds it",
        lib.display()
    );
    let out = repo().join("target/e2e").join(name);
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let o = Command::new("cc")
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(repo().join("include"))
        .arg(repo().join(source))
        .arg("-L")
        .arg(&lib)
        .arg("-ldfav_seat")
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-lm", "-o"])
        .arg(&out)
        .output()
        .expect("cc runs (the system C compiler)");
    assert!(
        o.status.success(),
        "cc {source}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// hover-step with the C controller in the seat: the run's and the seat's output. `exe`: the
/// name of the compiled example (one per test: tests run at once).
fn fly(
    out: &Path,
    id: &str,
    args: &[&str],
    exe: &str,
) -> (std::process::Output, std::process::Output) {
    let hover = compile("examples/c/hover.c", exe);
    let run = dfav()
        .args([
            "run",
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--external",
            "controller",
        ])
        .args(["--run-id", id])
        .args(args)
        .arg("--out")
        .arg(out)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let seat = Command::new(hover).arg(id).output().unwrap();
    (run.wait_with_output().unwrap(), seat)
}

/// The columns the plant and the seat decide: the plant's, and the Commands as received.
fn flown(out: &Path) -> Vec<String> {
    let mut cols = protocol::applied::PLANT_COLUMNS.to_vec();
    cols.extend(["u_M_cmd", "u_F_cmd", "applied_seq", "flags"]);
    trace_columns(out, &cols)
}

#[test]
fn the_c_controller_flies_hover_step_as_the_built_in_one_does() {
    let builtin = out_dir("c_seat_builtin");
    run_ok(&builtin, &[&scenario("hover-step.toml"), "--no-bridge"]);
    let out = out_dir("c_seat_lockstep");
    let (run, seat) = fly(
        &out,
        &format!("c-seat-{}", std::process::id()),
        &[],
        "hover_c",
    );
    let said = format!(
        "{}\nseat: {}{}",
        String::from_utf8_lossy(&run.stderr),
        String::from_utf8_lossy(&seat.stdout),
        String::from_utf8_lossy(&seat.stderr)
    );
    assert!(run.status.success() && seat.status.success(), "{said}");
    assert_eq!(
        String::from_utf8_lossy(&seat.stdout).trim(),
        "hover: 5001 steps"
    );
    let r = report(&out);
    assert_eq!(r.external_seats[0].role, "controller");
    let (c, b) = (flown(&out), flown(&builtin));
    assert_eq!(c.len(), 5001);
    if let Some(i) = (0..c.len()).find(|&i| c[i] != b[i]) {
        panic!("row {i}:\nC        {}\nbuilt-in {}", c[i], b[i]);
    }
    // The C seat's run flies again from its folder, without the seat.
    crate::replay::assert_replays_exactly(&out);
}

/// Over zenoh the C seat flies the run its local seat flies: trace.csv byte for byte (and so the
/// plant's columns and the Commands those of the built-in controller; the law's own error
/// columns e_x, e_z are the built-in's only, the C law does not report them).
#[test]
fn the_c_controller_flies_hover_step_over_zenoh_as_its_local_seat_does() {
    let builtin = out_dir("c_seat_zenoh_builtin");
    run_ok(&builtin, &[&scenario("hover-step.toml"), "--no-bridge"]);
    let local = out_dir("c_seat_zenoh_local");
    let pid = std::process::id();
    let (run, seat) = fly(&local, &format!("c-seat-zl-{pid}"), &[], "hover_c_local");
    assert!(
        run.status.success() && seat.status.success(),
        "{}\nseat: {}",
        String::from_utf8_lossy(&run.stderr),
        String::from_utf8_lossy(&seat.stderr)
    );
    let hover = compile("examples/c/hover.c", "hover_c_zenoh");
    let out = out_dir("c_seat_zenoh");
    let (id, ep) = (format!("c-seat-z-{pid}"), endpoint(free_port()));
    let run = spawn_remote_run(
        &out,
        &id,
        &ep,
        &[&scenario("hover-step.toml"), "--no-bridge"],
    );
    let seat = Command::new(hover).args([&id, &ep]).output().unwrap();
    let run = wait_output(run, Duration::from_secs(300), "the remote run");
    let said = format!(
        "{}\nseat: {}{}",
        String::from_utf8_lossy(&run.stderr),
        String::from_utf8_lossy(&seat.stdout),
        String::from_utf8_lossy(&seat.stderr)
    );
    assert!(run.status.success() && seat.status.success(), "{said}");
    assert_eq!(
        String::from_utf8_lossy(&seat.stdout).trim(),
        "hover: 5001 steps",
        "{said}"
    );
    let (c, b) = (flown(&out), flown(&builtin));
    assert_eq!(c.len(), 5001);
    if let Some(i) = (0..c.len()).find(|&i| c[i] != b[i]) {
        panic!("row {i}:\nC over zenoh {}\nbuilt-in     {}", c[i], b[i]);
    }
    let a = std::fs::read(local.join("trace.csv")).unwrap();
    let z = std::fs::read(out.join("trace.csv")).unwrap();
    assert!(a.len() > 1000, "a real trace");
    assert!(
        a == z,
        "trace.csv differs between the C seat on iceoryx2 and over zenoh"
    );
    assert_no_processes_of(&id);
}

#[test]
fn the_c_controller_holds_a_realtime_run() {
    let _slot = realtime_slot();
    let out = out_dir("c_seat_realtime");
    let (run, seat) = fly(
        &out,
        &format!("c-seat-rt-{}", std::process::id()),
        &["--mode", "realtime", "--duration", "2"],
        "hover_c_rt",
    );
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
    let r = report(&out);
    assert_eq!((r.completed, r.steps), (true, 2001));
    assert_eq!(r.reliability.failsafe.steps, 0, "{}", r.reliability);
    let x = r.final_state.as_ref().unwrap().x;
    let z = r.final_state.as_ref().unwrap().z;
    assert!(
        x.is_finite() && (z - 1.0).abs() < 0.1,
        "hovering: x {x}, z {z}"
    );
}

#[test]
fn every_failing_call_of_the_c_library_says_why() {
    let errors = compile("tests/seats/c_seat_errors.c", "c_seat_errors");
    let absent = format!("c-absent-{}", std::process::id());
    let nowhere = endpoint(free_port());
    let o = Command::new(errors)
        .args([&absent, &nowhere])
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let line = |case: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("{case} ")))
            .unwrap_or_else(|| panic!("no line {case}: {text}"))
            .to_string()
    };
    assert!(
        line("absent").contains(&format!(
            "NULL no run {absent} answered a claim of its controller seat within 0.3 s"
        )),
        "{text}"
    );
    assert!(
        line("role").contains("NULL role `plant`: a seat is `controller` or `supervisor`"),
        "{text}"
    );
    assert!(line("null-id").contains("NULL run_id is NULL"), "{text}");
    assert!(
        line("timeout").contains("NULL timeout_s -1 is not a duration"),
        "{text}"
    );
    assert!(
        line("zenoh-absent").starts_with(&format!(
            "zenoh-absent NULL no answer after 0.3 s while waiting for {nowhere} to accept ("
        )),
        "{text}"
    );
    assert!(
        line("zenoh-endpoint")
            .starts_with("zenoh-endpoint NULL endpoint: `127.0.0.1:7447` is not a zenoh endpoint"),
        "{text}"
    );
    assert_eq!(line("zenoh-null-id"), "zenoh-null-id NULL run_id is NULL");
    assert_eq!(
        line("zenoh-null-endpoint"),
        "zenoh-null-endpoint NULL endpoint is NULL"
    );
    assert!(
        line("zenoh-bad-id").starts_with("zenoh-bad-id NULL run id `a/b`"),
        "{text}"
    );
    assert!(
        line("zenoh-timeout").contains("NULL timeout_s -1 is not a duration"),
        "{text}"
    );
    assert!(
        line("zenoh-config")
            .starts_with("zenoh-config NULL zenoh configuration /nonexistent/dfav.json5"),
        "{text}"
    );
    assert_eq!(line("next"), "next -1 seat is NULL");
    assert_eq!(line("reply"), "reply -1 seat is NULL");
    assert_eq!(line("realtime"), "realtime -1");
}
