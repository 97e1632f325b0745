//! One realtime comparison of a setup at a rate: repeated pairs of a raw chain run and a full
//! loop run, and the row of their medians.

use super::error::BenchError;
use super::launch::{full_loop, raw_chain};
use super::options::option_report;
use super::procfs::ProcSeen;
use super::setup::Setup;
use super::values::{finite, med, num};
use bus::process::TimingMode;
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// One realtime comparison: `repeat` pairs of a raw chain run and a full loop run, medians.
pub(super) struct Measured {
    pub(super) row: Value,
    pub(super) options: Vec<Value>,
    pub(super) last_procs: Vec<ProcSeen>,
}

pub(super) fn measure_realtime(
    setup: &Setup,
    rate: f64,
    duration: f64,
    repeat: usize,
    cyc: &Value,
) -> Result<Measured, BenchError> {
    let cyc_p99 = num(cyc, &["p99_us"]);
    let cyc_frac = num(cyc, &["fraction_over_one_period"]);
    let steps = ((duration * rate) as u64).max(100);
    // Every figure of every repeat, by its name in the row; the row has their medians.
    let mut runs: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut add = |key: String, v: f64| runs.entry(key).or_default().push(v);
    let mut last = None;
    for i in 0..repeat {
        // Floor and loop alternate which goes first (floor-loop, loop-floor, ...): a host whose
        // load drifts over the minutes of a measurement weighs on both alike.
        let (floor, run) = if i % 2 == 0 {
            let floor = raw_chain(setup, rate, steps, false)?;
            (
                floor,
                full_loop(setup, TimingMode::Realtime, rate, duration, false)?,
            )
        } else {
            let run = full_loop(setup, TimingMode::Realtime, rate, duration, false)?;
            (raw_chain(setup, rate, steps, false)?, run)
        };
        let r = &run.report;
        let lat = |q: &str, p: &str| r.latency(q, p);
        let floor_lat = |q: &str, p: &str| num(&floor, &["latency_us", q, p]);
        add(
            "floor_closed_p50_us".into(),
            floor_lat("closed_loop", "p50_us"),
        );
        add(
            "floor_closed_p99_us".into(),
            floor_lat("closed_loop", "p99_us"),
        );
        add(
            "floor_deadline_misses".into(),
            num(&floor, &["deadline_misses"]),
        );
        if setup.observer {
            add(
                "floor_observer_reads".into(),
                num(&floor, &["observer_reads"]),
            );
            add("floor_steps".into(), num(&floor, &["steps"]));
        }
        add("loop_closed_p50_us".into(), lat("closed_loop", "p50_us"));
        add("loop_closed_p99_us".into(), lat("closed_loop", "p99_us"));
        add(
            "loop_closed_p99_9_us".into(),
            lat("closed_loop", "p99_9_us"),
        );
        add(
            "period_jitter_p50_us".into(),
            lat("period_jitter", "p50_us"),
        );
        add(
            "period_jitter_p99_us".into(),
            lat("period_jitter", "p99_us"),
        );
        add(
            "period_jitter_p99_9_us".into(),
            lat("period_jitter", "p99_9_us"),
        );
        add("deadline_misses".into(), r.timing.deadline_misses as f64);
        add("late_steps".into(), r.timing.late_steps as f64);
        add("stalls".into(), r.timing.stalls as f64);
        add("steps".into(), r.steps as f64);
        // Busy-poll: how often the core's round-robin was out of the chain's order, and redrawn.
        let order = &r.timing.busy_poll_order;
        add(
            "loop_steps_out_of_order".into(),
            order.steps_out_of_order as f64,
        );
        add("loop_redraws".into(), order.redraws as f64);
        for q in ["steps_out_of_order", "redraws"] {
            add(format!("floor_{q}"), num(&floor, &["busy_poll_order", q]));
        }
        // Per hop and per compute, p50 and p99, of the loop and of its floor: where the gap is.
        for q in HOPS.iter().chain(&COMPUTES) {
            for p in ["p50", "p99"] {
                add(format!("loop_hop_{p}_us/{q}"), lat(q, &format!("{p}_us")));
                if HOPS.contains(q) {
                    add(
                        format!("floor_hop_{p}_us/{q}"),
                        floor_lat(q, &format!("{p}_us")),
                    );
                }
            }
        }
        last = Some((floor, run));
    }
    let (floor, run) = last.ok_or(BenchError::NoRepeat)?;
    let options = option_report(setup, &run, &floor);
    // The plots' distributions: the last repeat's loop and raw chain.
    let exceedance = json!({"loop": run.exceedance,
                            "floor": floor["exceedance"]["closed_loop"]});
    let m = |key: &str| runs.get(key).map_or(f64::NAN, |v| med(v));
    let (floor99, loop99, jit99) = (
        m("floor_closed_p99_us"),
        m("loop_closed_p99_us"),
        m("period_jitter_p99_us"),
    );
    let n = m("steps");
    let mut row = json!({
        "rate_hz": rate, "wait": setup.wait, "requested": setup.requested, "auto_reason": setup.auto_reason,
        "setup": setup.describe(), "repeats": repeat,
        "duration_s": duration,
        "cyclictest_p99_us": finite(cyc_p99),
        "cyclictest_expected_misses": finite(cyc_frac * n),
        "ratio_loop_over_floor_p99": finite(loop99 / floor99),
        "ratio_jitter_over_cyclictest_p99": finite(jit99 / cyc_p99),
        "runs": {"floor_p99_us": runs["floor_closed_p99_us"], "loop_p99_us": runs["loop_closed_p99_us"],
                 "jitter_p99_us": runs["period_jitter_p99_us"], "misses": runs["deadline_misses"],
                 "loop_steps_out_of_order": runs["loop_steps_out_of_order"], "loop_redraws": runs["loop_redraws"],
                 "floor_steps_out_of_order": runs["floor_steps_out_of_order"], "floor_redraws": runs["floor_redraws"]},
    });
    for (key, values) in &runs {
        let v = finite(med(values));
        match key.split_once('/') {
            Some((table, quantity)) => row[table][quantity] = v,
            None => row[key.as_str()] = v,
        }
    }
    row["exceedance"] = exceedance;
    Ok(Measured {
        row,
        options,
        last_procs: run.procs,
    })
}

/// The chain's hops (in the loop and in the floor) and the loop's computes, as report.json names
/// them.
const HOPS: [&str; 3] = [
    "hop_state_to_supervisor",
    "hop_mode_to_controller",
    "hop_command_to_plant",
];
const COMPUTES: [&str; 3] = ["plant_compute", "supervisor_compute", "controller_compute"];
