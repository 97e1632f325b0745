//! The graduated watchdog and a dead peer, through the real processes.
//!
//! Lockstep carries the exact assertions: `--inject mute:controller@T:MS` makes a live controller
//! publish nothing for MS ms of sim time while it keeps reporting its steps, so the plant sees
//! exactly MS steps (at 1 kHz) without a Command, below, between and above the scenario's
//! `watchdog.hold_ms` and `watchdog.failsafe_ms`. Realtime checks what only realtime has (a
//! SIGSTOP, a SIGKILL and the plant's deadlines) by counts and flags, never by wall-clock time.

use crate::common::*;
use dfav_report::Report;
use std::process::Output;

const HOVER: &str = "hover-step.toml";

fn run_id(test: &str) -> String {
    format!("wd-{test}-{}", std::process::id())
}

fn run_hover(test: &str, args: &[&str]) -> (Output, Report) {
    let out = out_dir(&format!("watchdog_{test}"));
    let id = run_id(test);
    let mut all = vec![scenario(HOVER), "--no-bridge".into()];
    all.extend(args.iter().map(|s| s.to_string()));
    all.extend(["--run-id".into(), id.clone()]);
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    let o = run(&out, &all);
    assert!(
        out.join("report.json").exists(),
        "no report: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = report(&out);
    assert_left_nothing(&id);
    (o, r)
}

fn spans(r: &Report) -> Vec<(u64, u64, Vec<String>)> {
    r.reliability
        .failsafe
        .spans
        .iter()
        .map(|s| {
            (
                s.from_step,
                s.to_step,
                s.causes.iter().map(|c| c.name().to_string()).collect(),
            )
        })
        .collect()
}

fn lost(r: &Report) -> u64 {
    r.reliability.input_hygiene.commands_lost
}

/// Mute the controller at t = 0.5 s for `ms` (lockstep, 1 kHz: `ms` steps without a Command).
fn mute_lockstep(test: &str, ms: u64, extra: &[&str]) -> Report {
    let spec = format!("mute:controller@0.5:{ms}");
    let mut args = vec!["--duration", "1.5", "--inject", &spec];
    args.extend_from_slice(extra);
    let (o, r) = run_hover(test, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(lost(&r), ms, "every muted step is a lost Command");
    assert_eq!(r.reliability.watchdog.longest_silence_steps, ms);
    r
}

#[test]
fn a_silence_within_the_hold_flies_the_last_command_without_comment() {
    // Defaults: hold 50 ms, failsafe 200 ms.
    let r = mute_lockstep("below_hold", 40, &[]);
    assert_eq!(r.reliability.watchdog.silences, 0);
    assert_eq!(r.reliability.watchdog.silent_steps, 0);
    assert_eq!(r.reliability.failsafe.steps, 0);
    assert_eq!(r.exit_reason, "horizon reached");
}

#[test]
fn a_silence_past_the_hold_is_declared_but_still_flies_the_last_command() {
    let r = mute_lockstep("between", 150, &[]);
    assert_eq!(r.reliability.watchdog.silences, 1);
    // Steps 51..=150 of the silence.
    assert_eq!(r.reliability.watchdog.silent_steps, 100);
    assert_eq!(r.reliability.failsafe.steps, 0);
}

#[test]
fn a_silence_reaching_the_failsafe_threshold_flies_the_failsafe_until_commands_resume() {
    let r = mute_lockstep("above", 300, &[]);
    // Muted steps 500..=799: the 200th missed (step 699) engages the failsafe, the first
    // Command after the silence (step 800) releases it.
    assert_eq!(
        spans(&r),
        [(699, 799, vec!["chain silent (watchdog.failsafe_ms)".into()])]
    );
    assert_eq!(r.reliability.failsafe.steps, 101);
    assert_eq!(r.reliability.watchdog.silent_steps, 149);
    assert_eq!(r.exit_reason, "horizon reached");
    assert!(r.completed);
}

#[test]
fn the_thresholds_are_scenario_settings() {
    let r = mute_lockstep(
        "settings",
        30,
        &[
            "--set",
            "watchdog.hold_ms=5",
            "--set",
            "watchdog.failsafe_ms=20",
        ],
    );
    assert_eq!(r.reliability.watchdog.hold_ms, 5.0);
    // Missed steps 6..=19 silent, 20..=30 failsafe (steps 519..=529).
    assert_eq!(r.reliability.watchdog.silent_steps, 14);
    assert_eq!(
        spans(&r),
        [(519, 529, vec!["chain silent (watchdog.failsafe_ms)".into()])]
    );
}

#[test]
fn impossible_thresholds_are_refused_before_anything_starts() {
    for (set, needle) in [
        (
            "watchdog.failsafe_ms=10",
            "watchdog.failsafe_ms (10) is shorter than watchdog.hold_ms (50)",
        ),
        (
            "watchdog.hold_ms=-1",
            "watchdog.hold_ms: -1 is not a duration >= 0",
        ),
        (
            "watchdog.failsafe_ms=0",
            "watchdog.failsafe_ms: 0 is not a duration > 0",
        ),
        ("watchdog.periods=3", "unknown field `watchdog.periods`"),
    ] {
        let o = dfav()
            .args(["run", &scenario(HOVER), "--no-bridge", "--set", set])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(needle), "{set}: {err}");
    }
}

#[test]
fn a_stall_shorter_than_the_failsafe_threshold_flies_no_failsafe_step_in_realtime() {
    let _slot = realtime_slot();
    // 20 ms of SIGSTOP against a 200 ms threshold: only a scheduling gap of 180 ms on top of
    // it could trip the failsafe.
    let (o, r) = run_hover(
        "rt_short_stall",
        &[
            "--mode",
            "realtime",
            "--duration",
            "2",
            "--inject",
            "stall:controller@0.5:20",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(r.reliability.failsafe.steps, 0, "{}", r.reliability);
    assert!(r.reliability.watchdog.longest_silence_steps >= 1);
}

#[test]
fn a_long_stall_in_realtime_flies_the_failsafe_and_recovers_when_the_controller_resumes() {
    let _slot = realtime_slot();
    let (o, r) = run_hover(
        "rt_long_stall",
        &[
            "--mode",
            "realtime",
            "--duration",
            "4",
            "--inject",
            "stall:controller@1:1500",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = spans(&r);
    let (from, to, causes) = s
        .iter()
        .max_by_key(|(a, b, _)| b - a)
        .expect("a failsafe span")
        .clone();
    // 1.5 s of SIGSTOP: far more than the 200 ms threshold even when a loaded machine slows
    // the plant's own steps (the silence is counted in steps: the sim time the vehicle flew).
    // Flagged silent (never dead: it was only stopped), after the failsafe threshold (200
    // steps without a Command), and released: commands resumed before the horizon.
    assert_eq!(causes, ["chain silent (watchdog.failsafe_ms)"]);
    let span = r
        .reliability
        .failsafe
        .spans
        .iter()
        .find(|sp| sp.from_step == from)
        .unwrap();
    assert!(span.detection_delay_steps.unwrap() >= 199, "{span}");
    assert!(to < r.steps - 2, "failsafe left on");
    assert!(r.reliability.watchdog.silences >= 1);
}

#[test]
fn a_dead_controller_in_realtime_costs_the_clock_nothing_and_the_failsafe_lands() {
    let _slot = realtime_slot();
    let (o, r) = run_hover(
        "rt_kill",
        &[
            "--mode",
            "realtime",
            "--duration",
            "10",
            "--inject",
            "kill:controller@1",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "a lost controller fails the run");
    assert_eq!(r.timing.dead_peer_waits, 0, "{}", r.timing);
    let f = r
        .reliability
        .failures
        .iter()
        .find(|f| f.process == "controller")
        .expect("the controller's failure")
        .clone();
    let died = f.died_t;
    let failsafe = f.failsafe_t.expect("failsafe_t");
    let landed = f.landed_t.expect("the failsafe landed");
    assert!((0.99..1.5).contains(&died), "{f}");
    assert!(failsafe >= died && failsafe <= died + 0.05, "{f}");
    assert!(landed > failsafe, "{f}");
    let end = r.sim_time_s;
    assert!(
        end - landed < 1.0,
        "the run ended {end} s, landed {landed} s"
    );
    assert!(
        r.exit_reason.starts_with("failsafe landing"),
        "{}",
        r.exit_reason
    );
    // Every step from the death to the end was the failsafe's.
    let flown = r.reliability.failsafe.steps;
    let after = r.steps - (failsafe * 1000.0).round() as u64;
    assert!(
        flown + 2 >= after,
        "failsafe steps {flown}, steps after the death {after}"
    );
    // The landing is the failsafe's: a level touchdown into L, the vehicle upright.
    assert_eq!(mode_sequence(&r).last().map(String::as_str), Some("L"));
    let phi = r.final_state.as_ref().unwrap().phi;
    assert!(phi.abs() < 0.05, "final phi {phi}");
}
