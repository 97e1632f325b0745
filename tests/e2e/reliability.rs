//! Reliability through the real processes: each failure injected (`dfav run --inject`, or from
//! outside: SIGKILL of the launcher, a foreign iceoryx2 publisher, a second run beside), with the
//! detection delay in steps (lockstep: exact), the failsafe chosen, the report's contents, the
//! recording checked by the real Rerun CLI, no orphan process and no stale node left, and a
//! rerun right after. No wall-clock thresholds: lockstep carries the exact assertions.

use crate::common::*;
use dfav_report::{Applied, FailsafeCause, FailsafeSpan, Failure, InputHygiene, Report};
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

const HOVER: &str = "hover-step.toml";

fn run_id(test: &str) -> String {
    format!("rel-{test}-{}", std::process::id())
}

/// `dfav run HOVER ARGS --run-id ID --out DIR`, report.json parsed.
fn run_with(test: &str, args: &[&str]) -> (Output, Report, std::path::PathBuf) {
    let out = out_dir(&format!("reliability_{test}"));
    let id = run_id(test);
    let mut all = vec![scenario(HOVER)];
    all.extend(args.iter().map(|s| s.to_string()));
    all.extend(["--run-id".into(), id.clone()]);
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    let o = run(&out, &all);
    let r = report(&out);
    assert_left_nothing(&id);
    (o, r, out)
}

fn spans(r: &Report) -> Vec<FailsafeSpan> {
    r.reliability.failsafe.spans.clone()
}

fn failure<'a>(r: &'a Report, process: &str) -> &'a Failure {
    r.reliability
        .failures
        .iter()
        .find(|f| f.process == process)
        .unwrap_or_else(|| panic!("no failure of {process}: {:?}", r.reliability))
}

fn rerun_verify(file: &Path, footers: bool) {
    let Some(rerun) = rerun_cli() else { return };
    let o = std::process::Command::new(rerun)
        .args(["rrd", "verify", &format!("--check-footers={footers}")])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rerun rrd verify {}: {}{}",
        file.display(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A short clean lockstep run with the same run id works right after (no manual cleanup).
fn rerun_works(id: &str) {
    let again = out_dir(&format!("reliability_rerun_{id}"));
    run_ok(
        &again,
        &[
            &scenario(HOVER),
            "--duration",
            "0.3",
            "--no-bridge",
            "--run-id",
            id,
        ],
    );
}

fn trace_bytes(out: &Path) -> Vec<u8> {
    std::fs::read(out.join("trace.csv")).unwrap()
}

fn baseline(test: &str) -> Vec<u8> {
    baseline_with(test, &[])
}

/// [`baseline`] with `extra` arguments after the scenario.
fn baseline_with(test: &str, extra: &[&str]) -> Vec<u8> {
    let out = out_dir(&format!("reliability_baseline_{test}"));
    let hover = scenario(HOVER);
    let mut args = vec![hover.as_str(), "--no-bridge"];
    args.extend_from_slice(extra);
    run_ok(&out, &args);
    trace_bytes(&out)
}

#[test]
fn killed_controller_lockstep_plant_flies_failsafe_from_the_next_step() {
    let (o, r, _) = run_with(
        "kill_controller",
        &["--no-bridge", "--inject", "kill:controller@1"],
    );
    assert!(
        !o.status.success(),
        "an unrecovered controller death exits non-zero"
    );
    assert!(!r.completed);
    let f = failure(&r, "controller");
    assert!(f.status.contains("SIGKILL"), "{f:?}");
    assert!(f.detected_by_launcher.ms_after_kill.is_some(), "{f:?}");
    let plant = f.detected_by_plant.as_ref().expect("detected by the plant");
    assert_eq!(
        plant.delay_steps,
        Some(0),
        "lockstep: detected at the step it missed: {f:?}"
    );
    assert_eq!(plant.causes[0], FailsafeCause::ControllerDead);
    let from = plant.failsafe_from_step;
    assert_eq!(plant.last_command_before.unwrap() + 1, from);
    // One span, from the first step without a command to the end of the run.
    let s = spans(&r);
    assert_eq!(s.len(), 1, "{s:?}");
    let steps = r.steps;
    assert_eq!(s[0].to_step, steps - 2);
    // The failsafe levels the vehicle: the trace after the kill has |phi| small and u_M near
    // hover (1 s hold) or below (descent).
    let (header, rows) = trace(&r_out("kill_controller"));
    let phi = column(&header, &rows, "phi");
    // The kill lands at a step that varies (lockstep runs ahead of the launcher's clock), at
    // whatever attitude the hover step had then: the failsafe never tilts the vehicle further,
    // and has it level within 0.3 s.
    let from = from as usize;
    let at_kill = phi[from].abs().max(0.05);
    assert!(
        phi[from..].iter().all(|p| p.abs() <= at_kill + 0.01),
        "the failsafe tilted the vehicle beyond {at_kill} rad"
    );
    let level_from = (from + 300).min(phi.len());
    assert!(
        phi[level_from..].iter().all(|p| p.abs() < 0.05),
        "not level 0.3 s after step {from}"
    );
    rerun_works(&run_id("kill_controller"));
}

fn r_out(test: &str) -> std::path::PathBuf {
    repo()
        .join("target")
        .join("e2e")
        .join(format!("reliability_{test}"))
}

#[test]
fn restarted_controller_rejoins_and_the_plant_leaves_failsafe() {
    let (o, r, _) = run_with(
        "restart_controller",
        &[
            "--no-bridge",
            "--inject",
            "kill:controller@1",
            "--restart-on-failure",
            "controller",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(r.completed);
    assert_eq!(r.exit_reason, "horizon reached");
    let f = failure(&r, "controller");
    assert!(f.restarted_pid.is_some(), "{f:?}");
    assert_eq!(f.detected_by_plant.as_ref().unwrap().delay_steps, Some(0));
    // Failsafe over the step the dead controller missed and the step it restarted during;
    // the restarted controller's first command is applied at the next one.
    let s = spans(&r);
    assert_eq!(s.len(), 1, "{s:?}");
    let (from, to) = (s[0].from_step, s[0].to_step);
    assert!(to - from <= 1, "{s:?}");
    let (header, rows) = trace(&r_out("restart_controller"));
    let law = header.iter().position(|h| h == "law").unwrap();
    let cmd = header.iter().position(|h| h == "u_M_cmd").unwrap();
    assert!(
        !rows[to as usize + 1][cmd].is_empty(),
        "command at {}",
        to + 1
    );
    assert_eq!(rows[to as usize + 1][law], "free_flight");
    // And it still does its job: the final position is the step's target.
    let x = r.final_state.as_ref().unwrap().x;
    assert!((x - 0.5).abs() < 1e-2, "final x {x}");
    let names: Vec<&str> = r.processes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names.iter().filter(|n| **n == "controller").count(), 2);
}

#[test]
fn killed_supervisor_plant_falls_back_to_failsafe() {
    let (o, r, _) = run_with(
        "kill_supervisor",
        &["--no-bridge", "--inject", "kill:supervisor@1"],
    );
    assert!(!o.status.success());
    let f = failure(&r, "supervisor");
    let plant = f.detected_by_plant.as_ref().expect("detected by the plant");
    assert_eq!(plant.delay_steps, Some(0), "{f:?}");
    assert_eq!(plant.causes[0], FailsafeCause::SupervisorDead);
    assert!(r.failure.as_ref().unwrap().contains("supervisor"));
    rerun_works(&run_id("kill_supervisor"));
}

#[test]
fn killed_plant_ends_the_run() {
    let (o, r, _) = run_with("kill_plant", &["--no-bridge", "--inject", "kill:plant@1"]);
    assert!(!o.status.success());
    assert!(!r.completed);
    let failure = r.failure.as_deref().unwrap();
    assert!(
        failure.contains("plant") && failure.contains("SIGKILL"),
        "{failure}"
    );
    assert!(r.exit_reason.starts_with("failed"));
    assert!(r.steps < 5001);
    rerun_works(&run_id("kill_plant"));
}

#[test]
fn killed_bridge_run_goes_on_and_the_recording_so_far_is_readable() {
    let (o, r, out) = run_with("kill_bridge", &["--inject", "kill:viewer-bridge@1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(r.steps, 5001, "the run went on to the horizon");
    let b = r.bridge_summary().expect("the bridge's part of the report");
    assert_eq!(b.died, Some(true), "{b:?}");
    assert!(b.status.as_deref().unwrap().contains("SIGKILL"));
    assert!(spans(&r).is_empty(), "no failsafe for a dead bridge");
    // A SIGKILLed bridge cannot write the RRD footer; everything before it must still load.
    rerun_verify(&out.join("recording.rrd"), false);
}

#[test]
fn killed_launcher_leaves_no_orphan_and_a_verified_recording() {
    let out = out_dir("reliability_kill_launcher");
    let id = run_id("kill_launcher");
    let mut child = dfav()
        .args([
            "run",
            &scenario(HOVER),
            "--mode",
            "realtime",
            "--duration",
            "30",
        ])
        .args(["--run-id", &id, "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while trace_bytes_len(&out) < 50_000 {
        assert!(t0.elapsed() < Duration::from_secs(60), "run did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_left_nothing_but_the_recorder(&id);
    // The children got SIGTERM (parent death): the bridge closed the file properly.
    rerun_verify(&out.join("recording.rrd"), true);
    let trace = trace_bytes(&out);
    assert_eq!(trace.last(), Some(&b'\n'), "trace.csv ends on a whole row");
    rerun_works(&id);
    assert_eq!(bus::nodes_of_run(&id), (0, 0));
}

fn trace_bytes_len(out: &Path) -> u64 {
    std::fs::metadata(out.join("trace.csv"))
        .map(|m| m.len())
        .unwrap_or(0)
}

/// The launcher's own node (the recorder) dies with it: the next run cleans it.
fn assert_left_nothing_but_the_recorder(id: &str) {
    assert_no_processes_of(id);
    assert_eq!(bus::nodes_of_run(id).0, 0, "alive nodes left");
}

#[test]
fn corrupt_command_is_rejected_counted_and_held_over_as_a_lost_one() {
    let (o, r, out) = run_with(
        "corrupt",
        &["--no-bridge", "--inject", "corrupt-command@1.5"],
    );
    assert!(o.status.success());
    let h = &r.reliability.input_hygiene;
    assert_eq!(h.plant_rejected_commands, 1);
    assert_eq!(h.recorder_invalid.command, 1);
    // Not applied, counted as lost: the last Command is held, one step is far below the
    // watchdog's failsafe_ms, so no failsafe flies.
    let s = spans(&r);
    assert!(s.is_empty(), "{s:?}");
    let log = std::fs::read_to_string(out.join("logs/plant.log")).unwrap();
    let said: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("Command rejected"))
        .collect();
    assert_eq!(said.len(), 1, "{log}");
    assert!(
        said[0].contains("step 1500") && said[0].contains("counted as lost"),
        "{}",
        said[0]
    );
    // Nothing propagated: every state the recorder saw is finite, and up to step 1500 the
    // trace is the clean run's, bit for bit.
    assert_eq!(h.recorder_invalid.state, 0);
    let clean = baseline("corrupt");
    let ours = trace_bytes(&out);
    let prefix = |t: &[u8]| {
        t.split(|b| *b == b'\n')
            .take(1501)
            .map(<[u8]>::len)
            .sum::<usize>()
    };
    assert_eq!(ours[..prefix(&ours)], clean[..prefix(&clean)]);
}

#[test]
fn dropped_messages_are_detected_counted_and_the_last_one_held() {
    type Counter = fn(&InputHygiene) -> u64;
    let lost: [(&str, Counter); 3] = [
        ("command", |h| h.commands_lost),
        ("mode", |h| h.modes_lost),
        ("state", |h| h.states_lost),
    ];
    for (service, counter) in lost {
        let spec = format!("drop:{service}:100");
        let (o, r, _) = run_with(
            &format!("drop_{service}"),
            &["--no-bridge", "--inject", &spec],
        );
        assert!(o.status.success(), "{spec}");
        assert_eq!(
            counter(&r.reliability.input_hygiene),
            50,
            "{spec}: every 100th of 5000"
        );
        assert!(
            spans(&r).is_empty(),
            "{spec}: one lost message holds, no failsafe"
        );
        // The record is the plant's: a State the loop lost still has its row (and carries what
        // the plant applied over the step before it).
        let gaps = r.timing.recorder_gaps;
        assert_eq!(gaps, 0, "{spec}");
        assert_eq!(r.steps, 5001, "{spec}");
        assert_eq!(r.injections()[0].spec, spec);
    }
}

#[test]
fn stalled_controller_in_lockstep_is_waited_for() {
    let (o, r, out) = run_with(
        "stall_lockstep",
        &["--no-bridge", "--inject", "stall:controller@1:300"],
    );
    assert!(o.status.success());
    assert_eq!(r.injections()[0].applied, Applied::Launcher(true));
    assert!(
        spans(&r).is_empty(),
        "an alive peer is waited for in lockstep"
    );
    assert!(
        trace_bytes(&out) == baseline("stall"),
        "a stall changes nothing in lockstep"
    );
}

#[test]
fn killed_controller_in_realtime_is_detected_within_three_periods() {
    let (o, r, _) = run_with(
        "kill_realtime",
        &[
            "--no-bridge",
            "--mode",
            "realtime",
            "--duration",
            "3",
            "--inject",
            "kill:controller@1",
        ],
    );
    assert!(!o.status.success());
    let f = failure(&r, "controller");
    let plant = f.detected_by_plant.as_ref().expect("detected by the plant");
    let delay = plant.delay_steps.unwrap();
    assert!(delay <= 3, "{f:?}");
    assert!(plant.ms_after_kill.is_some());
}

#[test]
fn a_foreign_publisher_is_refused_and_the_run_is_unaffected() {
    let out = out_dir("reliability_foreign");
    let id = run_id("foreign");
    // Long enough that the intruder joins while the run is live: the 5 s hover takes about
    // 0.2 s in lockstep with the release build, 60 s about 2 s.
    const LONGER: [&str; 2] = ["--duration", "60"];
    let child = dfav()
        .args([
            "run",
            &scenario(HOVER),
            "--no-bridge",
            LONGER[0],
            LONGER[1],
            "--run-id",
            &id,
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while trace_bytes_len(&out) == 0 {
        assert!(t0.elapsed() < Duration::from_secs(60), "run did not start");
        std::thread::sleep(Duration::from_millis(2));
    }
    // A foreign process joins the run's services and tries to publish on each.
    let intruder = bus::Bus::join(&id, bus::Role::Bridge).unwrap();
    let refused = [
        intruder.state().unwrap().sender().err(),
        intruder.mode().unwrap().sender().err(),
        intruder.command().unwrap().sender().err(),
    ];
    for e in &refused {
        let e = e
            .as_ref()
            .expect("a second publisher must be refused")
            .to_string();
        assert!(e.contains("refused a second publisher"), "{e}");
    }
    let o = child.wait_with_output().unwrap();
    drop(intruder);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        trace_bytes(&out) == baseline_with("foreign", &LONGER),
        "the intruder changed the run"
    );
}

#[test]
fn two_runs_at_once_never_interfere() {
    let outs: Vec<_> = ["a", "b"]
        .iter()
        .map(|n| out_dir(&format!("reliability_two_{n}")))
        .collect();
    let children: Vec<_> = outs
        .iter()
        .enumerate()
        .map(|(i, out)| {
            dfav()
                .args(["run", &scenario(HOVER), "--no-bridge", "--run-id"])
                .arg(run_id(&format!("two{i}")))
                .arg("--out")
                .arg(out)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let clean = baseline("two");
    for out in &outs {
        assert!(
            trace_bytes(out) == clean,
            "{} differs from a run alone",
            out.display()
        );
    }
}
