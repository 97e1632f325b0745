//! The launcher's command-line conventions, on the real `dfav` binary: `--connect` takes a URL
//! only when it looks like one, contradictory flags and bad values are refused with exit 2 and a
//! message naming them before anything starts, `--help` lists the exit codes, and a run not on a
//! terminal prints progress lines.

use crate::common::{dfav, out_dir, scenario};
use std::process::Output;

/// `dfav run ARGS --out DIR` that must be refused: exit 2, nothing started (no run folder), and
/// every one of `needles` in the message on stderr.
fn assert_refused(test: &str, args: &[&str], needles: &[&str]) {
    let out = out_dir(test).join("run");
    let o: Output = dfav()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("dfav runs");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "dfav run {args:?}: {stderr}");
    for n in needles {
        assert!(
            stderr.contains(n),
            "dfav run {args:?}: `{n}` not in: {stderr}"
        );
    }
    assert!(
        !out.exists(),
        "dfav run {args:?} made its run folder before refusing"
    );
}

#[test]
fn a_scenario_after_connect_stays_the_scenario() {
    // The scenario does not exist: the error says so of the scenario file, so it was read as
    // one (taken as a URL, the built-in mission would have started).
    assert_refused(
        "cli_connect_scenario",
        &["--connect", "scenarios/no-such-scenario.toml"],
        &["no-such-scenario.toml"],
    );
}

#[test]
fn connect_takes_a_url_that_looks_like_one() {
    // Taken as the URL: the scenario is w3, and --no-bridge then refuses --connect by name.
    for url in [
        "localhost:9876",
        "rerun+http://127.0.0.1:9876/proxy",
        "http://127.0.0.1:9876",
    ] {
        assert_refused(
            "cli_connect_url",
            &["--connect", url, &scenario("w3.toml"), "--no-bridge"],
            &["--no-bridge", "--connect"],
        );
    }
    assert_refused(
        "cli_connect_equals",
        &[
            "--connect=scenarios-are-not-urls",
            &scenario("w3.toml"),
            "--no-bridge",
        ],
        &["--no-bridge", "--connect"],
    );
}

#[test]
fn no_bridge_refuses_every_bridge_option() {
    for (flag, value) in [
        ("--save", Some("x.rrd")),
        ("--connect", None),
        ("--spawn", None),
        ("--live-every", Some("5")),
        ("--viewer-bind", Some("0.0.0.0")),
    ] {
        let mut args = vec!["--no-bridge", flag];
        args.extend(value);
        assert_refused("cli_no_bridge", &args, &["--no-bridge", flag]);
    }
}

#[test]
fn rt_refuses_mode_lockstep() {
    assert_refused(
        "cli_rt_lockstep",
        &["--rt", "--mode", "lockstep"],
        &["--rt", "--mode lockstep"],
    );
}

#[test]
fn pin_is_validated() {
    assert_refused(
        "cli_pin_role",
        &["--pin", "plnt=1"],
        &["--pin", "`plnt` is not a role", "plant, supervisor"],
    );
    assert_refused(
        "cli_pin_core",
        &["--pin", "plant=x"],
        &["--pin", "`x` (for plant) is not a core number"],
    );
    assert_refused(
        "cli_pin_missing_core",
        &["--pin", "plant=4096"],
        &[
            "--pin",
            "core 4096 (for plant) is not a CPU this run may use (its CPUs: ",
        ],
    );
    assert_refused(
        "cli_pin_twice",
        &["--pin", "plant=0,plant=0"],
        &["--pin", "`plant` is pinned twice"],
    );
    assert_refused(
        "cli_pin_form",
        &["--pin", "plant"],
        &["--pin", "is not ROLE=CORE"],
    );
}

#[test]
fn invalid_values_are_refused_before_anything_starts() {
    assert_refused(
        "cli_live_every_0",
        &["--connect", "--live-every", "0"],
        &["--live-every 0", "at least 1"],
    );
    assert_refused(
        "cli_live_every_alone",
        &["--live-every", "5"],
        &["--live-every needs --connect or --spawn"],
    );
    assert_refused(
        "cli_viewer_bind_alone",
        &["--viewer-bind", "0.0.0.0"],
        &["--viewer-bind needs --spawn"],
    );
    assert_refused("cli_rate_0", &["--rate", "0"], &["sim.rate", "0 Hz"]);
    assert_refused(
        "cli_duration_nan",
        &["--duration", "nan"],
        &["duration", "NaN"],
    );
}

#[test]
fn help_lists_the_exit_codes() {
    for args in [&["--help"][..], &["run", "--help"], &["check", "--help"]] {
        let o = dfav().args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "dfav {args:?}");
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Exit codes:"), "dfav {args:?}: {text}");
        for code in [
            "  0  success",
            "  1  `run`: the run ended with a failure",
            "  2  refused",
        ] {
            assert!(text.contains(code), "dfav {args:?}: `{code}` not in {text}");
        }
    }
}

#[test]
fn a_run_not_on_a_terminal_prints_progress_lines() {
    // Realtime cannot run faster than the clock: 12 s of simulated time take at least 12 s of
    // wall time, over two 5 s progress periods.
    let out = out_dir("cli_progress");
    let o = dfav()
        .args(["run", &scenario("hover-step.toml"), "--no-bridge"])
        .args(["--mode", "realtime", "--duration", "12", "--out"])
        .arg(&out)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("dfav: progress: t = "))
        .collect();
    assert!(!lines.is_empty(), "no progress line in: {stderr}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains("/ 12.000 s simulated,") && l.ends_with(" s wall")),
        "{lines:?}"
    );
}

#[test]
fn bad_fall_back_values_are_refused_by_key() {
    let mission = scenario("mission.toml");
    for (set, needles) in [
        (
            "phase.0.law.fall_back.pivot=0.7",
            &["law.fall_back.pivot = 0.7", "]0, 0.5]"][..],
        ),
        (
            "phase.0.law.fall_back.pivot_thrust=1.5",
            &["law.fall_back.pivot_thrust = 1.5", "]0, 1["],
        ),
        (
            "phase.0.law.fall_back.rise_phid=0.3",
            &["law.fall_back.rise_phid = 0.3", "< 0"],
        ),
        ("phase.0.law.fall_back.rise=-1", &["unknown field `rise`"]),
    ] {
        assert_refused(
            "cli_fall_back",
            &[&mission, "--no-bridge", "--set", set],
            needles,
        );
    }
}
