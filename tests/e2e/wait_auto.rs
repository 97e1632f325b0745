//! `--wait auto` (the default) and busy-poll's fallback, through the real processes: the choice
//! and its reason in report.json, and a busy-poll order watch that cannot restore the order
//! (forced with `--inject order-stuck`) falling back at a known step, the lockstep trace unchanged
//! whatever the wait strategy.

use crate::common::*;
use bus::yield_order::{FALLBACK_AFTER, FALLBACK_STEPS};

const HOVER: &str = "hover-step.toml";

/// The CPUs this test (and the dfav it starts, which inherits its mask) may run on.
fn cores() -> usize {
    bus::process::allowed_cpus().len()
}

/// Busy-poll's placement: the loop on the last allowed CPU, the launcher on the first.
fn first_and_last() -> (usize, usize) {
    let cpus = bus::process::allowed_cpus();
    (cpus[0], cpus[cpus.len() - 1])
}

/// What auto chose where busy-poll is the answer, checked against its reason: busy-poll with two
/// cores or more, events with one core or with the loop's core busy with other work (a loaded
/// machine: then the reason gives the share).
fn assert_busy_poll_where_it_holds(w: &dfav_report::WaitChoice) {
    let reason = w.reason.as_str();
    let loaded = reason.contains("% busy with other work");
    if cores() >= 2 && !loaded {
        assert_eq!(w.chosen, "busy-poll", "{w}");
        let (first, last) = first_and_last();
        assert!(reason.contains(&format!("core {last}")), "{w}");
        if reason.contains("the launcher on core") {
            assert!(
                reason.ends_with(&format!("launcher on core {first}")),
                "{w}"
            );
        }
    } else {
        assert_eq!(w.chosen, "event", "{w}");
        assert!(w.pin.is_none(), "{w}");
    }
}

fn stderr_of(out: &std::path::Path, args: &[&str]) -> (dfav_report::Report, String) {
    let o = run(out, args);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "dfav run {args:?} failed: {stderr}");
    (report(out), stderr)
}

#[test]
fn the_default_wait_is_chosen_by_mode_and_rate_and_reported() {
    let hover = scenario(HOVER);
    // Lockstep: the fastest, busy-poll on the last core (the unpinned loop gets that placement).
    let out = out_dir("wait_auto_lockstep");
    let (r, err) = stderr_of(&out, &[&hover, "--duration", "0.3", "--no-bridge"]);
    let w = &r.timing.wait;
    assert_eq!(w.requested, "auto", "{w}");
    assert_busy_poll_where_it_holds(w);
    assert_eq!(r.wait_strategy, w.chosen);
    assert!(w.reason.as_str().starts_with("lockstep"), "{w}");
    if w.chosen == "busy-poll" {
        let (first, last) = first_and_last();
        assert_eq!(
            w.pin,
            Some(format!("plant={last},supervisor={last},controller={last},launcher={first},viewer-bridge={first}"))
        );
    }
    assert!(
        err.contains(&format!("dfav: --wait auto: {}", w.chosen.as_str())),
        "the choice is printed: {err}"
    );

    // Realtime 1 kHz: events (the period holds 5 x the event chain's p99); 10 kHz: busy-poll.
    for (rate, why) in [("1000", "holds"), ("10000", "is under")] {
        let out = out_dir(&format!("wait_auto_realtime_{rate}"));
        let (r, _) = stderr_of(
            &out,
            &[
                &hover,
                "--mode",
                "realtime",
                "--rate",
                rate,
                "--duration",
                "0.2",
                "--no-bridge",
            ],
        );
        let w = &r.timing.wait;
        if rate == "1000" {
            assert_eq!(w.chosen, "event", "{rate} Hz: {w}");
        } else {
            assert_busy_poll_where_it_holds(w);
        }
        assert!(w.reason.as_str().contains(why), "{w}");
    }

    // Given: kept, and nothing printed about a choice.
    let out = out_dir("wait_auto_given");
    let (r, err) = stderr_of(
        &out,
        &[
            &hover,
            "--duration",
            "0.2",
            "--no-bridge",
            "--wait",
            "event",
        ],
    );
    let w = &r.timing.wait;
    assert_eq!(
        (w.requested.as_str(), w.chosen.as_str()),
        ("event", "event")
    );
    assert!(w.pin.is_none());
    assert!(!err.contains("--wait auto"), "{err}");
}

#[test]
fn a_bad_wait_is_refused_with_exit_2() {
    let out = out_dir("wait_auto_bad");
    let o = run(&out, &[&scenario(HOVER), "--wait", "fastest"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--wait") && err.contains("or auto"), "{err}");
}

/// The order watch judges every step out of order: after FALLBACK_AFTER failed draws it gives up
/// and the controller waits for Mode by event; the report says when, and the lockstep trace is
/// that of an event run and of the default run.
#[test]
fn a_stuck_busy_poll_order_falls_back_at_a_known_step_and_the_trace_holds() {
    let hover = scenario(HOVER);
    let base = [hover.as_str(), "--duration", "1", "--no-bridge"];
    let stuck = out_dir("wait_auto_stuck");
    let mut args = base.to_vec();
    args.extend([
        "--wait",
        "busy-poll",
        "--pin",
        "plant=1,supervisor=1,controller=1,launcher=0",
        "--inject",
        "order-stuck",
    ]);
    let r = run_ok(&stuck, &args);
    let order = &r.timing.busy_poll_order;
    // Steps 0 .. FALLBACK_STEPS - 1 judged out of order; the Command of step FALLBACK_STEPS is
    // the first sent after the fallback.
    assert_eq!(order.fallbacks, 1, "{order}");
    assert_eq!(order.fallback_at_step, Some(FALLBACK_STEPS), "{order}");
    assert_eq!(order.steps_out_of_order, FALLBACK_STEPS, "{order}");
    assert_eq!(order.redraws, u64::from(FALLBACK_AFTER), "{order}");
    assert!(!order.out_of_order_at_end, "{order}");
    assert!(r.steps > FALLBACK_STEPS + 100);
    let log = std::fs::read_to_string(stuck.join("logs").join("controller.log")).unwrap();
    assert!(
        log.contains(&format!("step {}", FALLBACK_STEPS - 1))
            && log.contains("waiting for Mode by event"),
        "the controller says so: {log}"
    );

    let event = out_dir("wait_auto_stuck_event");
    let e = run_ok(&event, &[&base[..], &["--wait", "event"]].concat());
    assert_eq!(e.timing.busy_poll_order.fallbacks, 0);
    assert!(e.timing.busy_poll_order.fallback_at_step.is_none());
    let default = out_dir("wait_auto_stuck_default");
    run_ok(&default, &base);
    let trace = |d: &std::path::Path| std::fs::read(d.join("trace.csv")).unwrap();
    assert!(
        trace(&stuck) == trace(&event),
        "busy-poll with a fallback and event give different lockstep traces"
    );
    assert!(
        trace(&default) == trace(&event),
        "the default (auto) and event give different lockstep traces"
    );
}

/// `--rt` at 10 kHz: auto chooses busy-poll on the last core, and the preset leaves SCHED_FIFO out
/// for it (mlockall stays); at 1 kHz it is events with SCHED_FIFO 80.
#[test]
fn rt_at_10_khz_busy_polls_without_sched_fifo() {
    for rate in ["10000", "1000"] {
        let out = out_dir(&format!("wait_auto_rt_{rate}"));
        let (r, err) = stderr_of(
            &out,
            &[
                &scenario(HOVER),
                "--rt",
                "--rate",
                rate,
                "--duration",
                "0.2",
                "--no-bridge",
            ],
        );
        let w = &r.timing.wait;
        let plant = r.processes.iter().find(|p| p.name == "plant").unwrap();
        let options = plant.options.join(" ");
        assert!(options.contains("mlockall"), "{options}");
        if w.chosen == "busy-poll" {
            assert_eq!(rate, "10000", "{w}");
            assert!(
                !options.contains("fifo="),
                "no SCHED_FIFO for busy-poll: {options}"
            );
            assert!(err.contains("--rt: no SCHED_FIFO (busy-poll"), "{err}");
        } else {
            assert!(options.contains("fifo=80"), "{options}");
        }
        if rate == "10000" {
            assert_busy_poll_where_it_holds(w);
        }
    }
}
