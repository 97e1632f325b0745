//! `dfav bench --python-seat`: the Python controller seat (examples/python/hover.py in the
//! `dfav` package's ControllerSeat, `dfav run --external controller`) against the built-in
//! controller, realtime 1 kHz, the first wait strategy's placement, in the same invocation: the
//! two take turns, `--repeat` times, and the row gives the medians of closed-loop p50/p99 and
//! deadline misses of each, and what the Python seat costs over the Rust controller.

use super::error::BenchError;
use super::launch::{full_loop, loop_with_external_seat};
use super::setup::Setup;
use super::values::{finite, med};
use bus::process::TimingMode;
use dfav_report::Report;
use serde_json::{json, Value};
use std::path::Path;

const RATE: f64 = 1000.0;

pub(super) fn python_seat_row(
    setup: &Setup,
    python: &Path,
    duration: f64,
    repeat: usize,
) -> Result<Value, BenchError> {
    let (mut builtin, mut seat) = (vec![], vec![]);
    for i in 0..repeat {
        let mut pair = [None, None];
        for side in if i % 2 == 0 { [0, 1] } else { [1, 0] } {
            pair[side] = Some(if side == 0 {
                full_loop(setup, TimingMode::Realtime, RATE, duration, false)?.report
            } else {
                loop_with_external_seat(setup, python, RATE, duration)?
            });
        }
        let [b, s] = pair;
        builtin.extend(b);
        seat.extend(s);
    }
    let figures = |runs: &[Report]| {
        let of = |f: fn(&Report) -> f64| runs.iter().map(f).collect::<Vec<_>>();
        let p50 = of(|r| r.latency("closed_loop", "p50_us"));
        let p99 = of(|r| r.latency("closed_loop", "p99_us"));
        let misses = of(|r| r.timing.deadline_misses as f64);
        let held = of(|r| r.timing.held_steps as f64);
        json!({
            "closed_p50_us": finite(med(&p50)), "closed_p99_us": finite(med(&p99)),
            "deadline_misses": finite(med(&misses)), "held_steps": finite(med(&held)),
            "runs": {"p50_us": p50, "p99_us": p99, "misses": misses},
        })
    };
    let (b, s) = (figures(&builtin), figures(&seat));
    let ratio = |k: &str| s[k].as_f64().unwrap_or(f64::NAN) / b[k].as_f64().unwrap_or(f64::NAN);
    Ok(json!({
        "rate_hz": RATE, "duration_s": duration, "wait": setup.wait, "setup": setup.describe(),
        "python": python.display().to_string(),
        "builtin_controller": b, "python_seat": s,
        "ratio_p50": finite(ratio("closed_p50_us")), "ratio_p99": finite(ratio("closed_p99_us")),
    }))
}

/// The row, under the table.
pub(super) fn print_python_seat(row: &Value) {
    let f = |side: &str, k: &str| row[side][k].as_f64().unwrap_or(f64::NAN);
    println!(
        "\nPython controller seat, realtime {} Hz, {} ({} s, median): closed loop p50/p99 (us), deadline misses",
        row["rate_hz"], row["wait"].as_str().unwrap_or(""), row["duration_s"]
    );
    for (name, side) in [
        ("built-in controller", "builtin_controller"),
        ("Python seat", "python_seat"),
    ] {
        println!(
            "  {name:20} {:8.1} {:8.1} {:6.0}",
            f(side, "closed_p50_us"),
            f(side, "closed_p99_us"),
            f(side, "deadline_misses")
        );
    }
    println!(
        "  Python / built-in: p50 x{:.2}, p99 x{:.2}",
        row["ratio_p50"].as_f64().unwrap_or(f64::NAN),
        row["ratio_p99"].as_f64().unwrap_or(f64::NAN)
    );
}
