//! `dfav bench` runs end to end (tiny durations, no timing thresholds): its JSON has every figure
//! the README's performance section names, and the ratios are finite numbers.

use crate::common::*;
use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
}

/// `dfav bench` with tiny durations at 1 kHz (one repeat unless `args` say, 300 lockstep steps)
/// and `args`, its JSON written to `OUT/bench.json` and its plots to `OUT/bench.plots/`: (stdout,
/// the JSON). Fails the test if the bench failed or drew no 1 kHz plot.
fn tiny_bench(out_name: &str, args: &[&str]) -> (String, Value) {
    let json = out_dir(out_name).join("bench.json");
    let repeat: &[&str] = if args.contains(&"--repeat") {
        &[]
    } else {
        &["--repeat", "1"]
    };
    let o = dfav()
        .args([
            "bench",
            "--duration",
            "0.3",
            "--rates",
            "1000",
            "--lockstep-steps",
            "300",
        ])
        .args(repeat)
        .args(args)
        .arg("--json")
        .arg(&json)
        .arg("--plot")
        .arg(json.with_extension("plots"))
        .output()
        .expect("dfav bench runs");
    assert!(
        o.status.success(),
        "dfav bench failed: {}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    // The latency plot of the one rate measured, a PNG.
    let png = json.with_extension("plots").join("latency-1000hz.png");
    let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    assert_eq!(&bytes[1..4], b"PNG", "{}", png.display());
    let t = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (String::from_utf8_lossy(&o.stdout).into_owned(), t)
}

#[test]
fn bench_writes_every_field_with_finite_ratios() {
    let (stdout, t) = tiny_bench(
        "bench",
        &[
            "--waits",
            "event,busy-poll",
            "--memory-duration",
            "0.3",
            "--long-duration",
            "0.5",
        ],
    );
    for heading in [
        "realtime closed loop",
        "lockstep throughput",
        "peak RSS",
        "targets:",
    ] {
        assert!(
            stdout.contains(heading),
            "table lacks `{heading}`:\n{stdout}"
        );
    }
    for key in [
        "config",
        "cyclictest",
        "realtime",
        "lockstep",
        "options",
        "peak_rss",
        "memory_run",
        "long_run",
        "targets",
    ] {
        assert!(!t[key].is_null(), "bench JSON lacks `{key}`");
    }
    let cyclictest_ran = t["cyclictest"]["1000"]["available"] == true;
    let rows = t["realtime"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "one row per wait strategy");
    for r in rows {
        for key in [
            "floor_closed_p50_us",
            "floor_closed_p99_us",
            "loop_closed_p50_us",
            "loop_closed_p99_us",
            "period_jitter_p99_us",
            "deadline_misses",
            "floor_deadline_misses",
            "steps",
        ] {
            assert!(num(r, key) >= 0.0, "{key} negative in {r}");
        }
        assert!(num(r, "ratio_loop_over_floor_p99").is_finite());
        // Per hop, loop beside floor (where a gap between them comes from).
        for side in ["loop", "floor"] {
            for p in ["p50", "p99"] {
                let hops = &r[format!("{side}_hop_{p}_us")];
                for hop in [
                    "hop_state_to_supervisor",
                    "hop_mode_to_controller",
                    "hop_command_to_plant",
                ] {
                    assert!(
                        hops[hop].as_f64().unwrap_or(0.0) > 0.0,
                        "{side} {hop} {p} in {r}"
                    );
                }
            }
        }
        assert!(
            r["loop_hop_p99_us"]["controller_compute"]
                .as_f64()
                .unwrap_or(0.0)
                > 0.0
        );
        if cyclictest_ran {
            assert!(num(r, "cyclictest_p99_us") > 0.0);
            assert!(num(r, "ratio_jitter_over_cyclictest_p99").is_finite());
        }
    }
    // The long run is the first strategy at 1 kHz, and the 1 kHz jitter target is judged on it.
    let long = &t["long_run"];
    assert_eq!(long["row"]["wait"], "event");
    assert_eq!(num(long, "duration_s"), 0.5);
    assert!(num(&long["row"], "steps") >= 500.0);
    assert!(num(&long["row"], "late_steps") >= 0.0);
    let jitter_targets: Vec<&Value> = t["targets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|g| g["target"].as_str().unwrap().contains("period-jitter"))
        .collect();
    assert_eq!(jitter_targets.len(), 1, "{jitter_targets:?}");
    assert!(jitter_targets[0]["target"]
        .as_str()
        .unwrap()
        .contains("measured over 0.5 s"));
    for l in t["lockstep"].as_array().unwrap() {
        assert!(num(l, "floor_steps_per_second") > 0.0, "{l}");
        assert!(num(l, "loop_steps_per_second_with_startup") > 0.0, "{l}");
    }
    let names: Vec<&str> = t["peak_rss"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["process"].as_str().unwrap())
        .collect();
    for p in ["plant", "supervisor", "controller", "viewer-bridge"] {
        assert!(names.contains(&p), "no peak RSS for {p}: {names:?}");
    }
    for p in t["peak_rss"].as_array().unwrap() {
        assert!(num(p, "peak_rss_mb") > 0.0, "{p}");
    }
    let options = t["options"].as_object().unwrap();
    assert!(
        options
            .values()
            .flat_map(|v| v.as_array().unwrap())
            .any(|o| o["option"].as_str().unwrap().starts_with("plant=")),
        "pinning reported: {options:?}"
    );
    for g in t["targets"].as_array().unwrap() {
        assert!(g["target"].is_string() && !g["met"].is_string(), "{g}");
    }
}

/// `--floor-observer` gives the raw chain the recorder's reads: an observer process polls every
/// State, Mode and Command of the chain (it reads all three per step), and the bench says so.
/// Two repeats: the floor goes first in one pair, the loop in the other; both pairs count.
#[test]
fn a_floor_observer_reads_every_message_of_the_chain() {
    let (stdout, t) = tiny_bench(
        "bench_observer",
        &[
            "--waits",
            "busy-poll",
            "--memory-duration",
            "0",
            "--long-duration",
            "0",
            "--floor-observer",
            "--repeat",
            "2",
        ],
    );
    assert_eq!(t["config"]["floor_observer"], true);
    assert_eq!(t["config"]["repeat"], 2);
    let row = &t["realtime"][0];
    for runs in [
        "floor_p99_us",
        "loop_p99_us",
        "jitter_p99_us",
        "misses",
        "loop_steps_out_of_order",
        "floor_redraws",
    ] {
        let n = row["runs"][runs].as_array().map_or(0, Vec::len);
        assert_eq!(n, 2, "{runs}: one figure per pair in {row}");
    }
    let steps = num(row, "floor_steps");
    assert!(steps >= 100.0, "{row}");
    // The source logs every State, and the Mode and Command of every step whose Command came.
    let answered = steps - num(row, "floor_deadline_misses");
    assert_eq!(
        num(row, "floor_observer_reads"),
        steps + 2.0 * answered,
        "State of every step, Mode and Command of every answered one"
    );
    assert!(stdout.contains("floor with observer"), "{stdout}");
    assert!(
        stdout.contains("busy-poll order (bus::yield_order)"),
        "{stdout}"
    );
}
