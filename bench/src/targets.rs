//! The judged targets: each one's value, limit and whether the bench's figures meet it.

use super::values::finite;
use serde_json::{json, Value};

pub(super) fn evaluate_targets(
    rows: &[Value],
    long: &Value,
    lockstep: &[Value],
    rss: &[Value],
    memory_duration: f64,
) -> Vec<Value> {
    let mut t = vec![];
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    for r in rows {
        let ratio = f(r, "ratio_loop_over_floor_p99");
        t.push(json!({
            "target": format!("closed-loop p99 <= 1.3 x raw chain p99 ({} Hz, {})", r["rate_hz"], r["wait"].as_str().unwrap_or("")),
            "value": finite(ratio), "limit": 1.3, "met": ratio <= 1.3,
        }));
    }
    let best = lockstep
        .iter()
        .max_by(|x, y| f(x, "loop_steps_per_second").total_cmp(&f(y, "loop_steps_per_second")))
        .cloned()
        .unwrap_or(Value::Null);
    let event = lockstep
        .iter()
        .find(|l| l["wait"] == "event")
        .map(|l| f(l, "loop_steps_per_second"))
        .unwrap_or(f64::NAN);
    let best_sps = f(&best, "loop_steps_per_second");
    t.push(json!({
        "target": format!("lockstep >= 20000 steps/s with the best strategy ({}; event: {:.0})", best["wait"].as_str().unwrap_or("?"), event),
        "value": finite(best_sps), "limit": 20000.0, "met": best_sps >= 20000.0,
    }));
    // Judged on the long run when there is one, else on the matrix's 1 kHz rows.
    let judged: Vec<&Value> = if long.is_null() {
        rows.iter().filter(|r| f(r, "rate_hz") == 1000.0).collect()
    } else {
        vec![&long["row"]]
    };
    for r in judged {
        let d = f(r, "duration_s");
        let short = if d < 60.0 {
            format!(" [measured over {d} s, the target is for 60 s]")
        } else {
            format!(" [{d} s]")
        };
        let ratio = f(r, "ratio_jitter_over_cyclictest_p99");
        t.push(json!({
            "target": format!("1 kHz period-jitter p99 <= 1.2 x cyclictest p99 ({}){short}", r["wait"].as_str().unwrap_or("")),
            "value": finite(ratio), "limit": 1.2, "met": ratio <= 1.2,
        }));
        let misses = f(r, "deadline_misses");
        let allowed = f(r, "cyclictest_expected_misses").ceil();
        t.push(json!({
            "target": format!("1 kHz deadline misses <= cyclictest's wake-ups over 1 ms, scaled to the steps ({}){short}", r["wait"].as_str().unwrap_or("")),
            "value": finite(misses), "limit": finite(allowed), "met": misses <= allowed,
        }));
    }
    // The 10 kHz rows are judged with the defaults' targets (bench::auto).
    for p in rss.iter().filter(|p| p["limit_mb"].is_number()) {
        let bridge_short = p["process"] == "viewer-bridge" && memory_duration < 60.0;
        t.push(json!({
            "target": format!("peak RSS of {} <= {} MB{}", p["process"].as_str().unwrap_or(""), p["limit_mb"],
                if bridge_short { format!(" [memory run {memory_duration} s, the target is for 60 s]") } else { String::new() }),
            "value": p["peak_rss_mb"], "limit": p["limit_mb"], "met": p["met"],
        }));
    }
    t
}
