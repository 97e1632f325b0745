//! The bench and `--wait auto`: `--waits auto` resolved as `dfav run` resolves it, the crossover
//! of the auto rule measured (the event loop's closed-loop p99 here), and the judged targets of
//! the defaults (10 kHz realtime, the lockstep run).

use super::args::BenchOptions;
use super::error::BenchError;
use super::values::finite;
use bus::process::TimingMode;
use bus::WaitStrategy;
use dfav_run::wait_choice::{
    choose_wait, event_crossover_hz, LoopPlacement, Machine, WaitRequest, EVENT_LOOP_P99_US,
    EVENT_ROOM,
};
use serde_json::{json, Value};

/// The lockstep loop's steps/s that the default run must reach, as a share of the raw chain's
/// with the same strategy.
pub(super) const LOCKSTEP_SHARE: f64 = 0.8;
/// The 10 kHz jitter p99 limit, as a multiple of cyclictest's at the same rate and core.
pub(super) const JITTER_OVER_CYCLICTEST: f64 = 1.2;

/// The machine as the bench sees it: its cores, the loop's core taken as idle (the bench
/// measures each strategy on whatever load there is, and says so in its figures).
fn machine() -> Machine {
    Machine::this_process()
}

/// Where the bench's `--placement` puts the plant, the supervisor and the controller.
fn placement(a: &BenchOptions) -> LoopPlacement {
    match a.placement.as_str() {
        "auto" => LoopPlacement::OneCore(1),
        "none" => LoopPlacement::Unpinned,
        // Checked when the bench's setups are made (Setup::new refuses a text that does not
        // parse or leaves a loop process unplaced).
        fixed => {
            dfav_run::pin::Pinning::parse(fixed).map_or(LoopPlacement::Split, |p| p.placement())
        }
    }
}

/// The strategy `requested` (`auto` or a strategy) measures at `rate` in `mode`, and why `auto`
/// chose it (with the built-in figure, as `dfav run` chooses).
pub(super) fn resolve(
    a: &BenchOptions,
    requested: &str,
    rate: f64,
    mode: TimingMode,
) -> Result<(WaitStrategy, Option<String>), BenchError> {
    match WaitRequest::parse(requested).map_err(BenchError::Wait)? {
        WaitRequest::Fixed(w) => Ok((w, None)),
        WaitRequest::Auto => {
            let c = default_choice(a, rate, mode);
            Ok((c.0, Some(c.1)))
        }
    }
}

fn default_choice(a: &BenchOptions, rate: f64, mode: TimingMode) -> (WaitStrategy, String) {
    let c = choose_wait(
        WaitRequest::Auto,
        mode,
        rate,
        machine(),
        placement(a),
        EVENT_LOOP_P99_US,
    );
    (c.chosen, c.reason)
}

/// The auto rule against this machine: the event loop's closed-loop p99 measured (the worst of
/// the event rows' medians), the crossover it gives, and what `--wait auto` chooses per rate.
pub(super) fn crossover(a: &BenchOptions, rows: &[Value]) -> Value {
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let worst = rows
        .iter()
        .filter(|r| r["wait"] == "event")
        .max_by(|x, y| f(x, "loop_closed_p99_us").total_cmp(&f(y, "loop_closed_p99_us")));
    // A row without closed-loop samples (the loop fell behind entirely) measures nothing.
    let measured = worst
        .map(|r| f(r, "loop_closed_p99_us"))
        .filter(|p| *p > 0.0)
        .unwrap_or(f64::NAN);
    let mut choices: Vec<Value> = a
        .rates
        .iter()
        .map(|&rate| {
            let (w, why) = default_choice(a, rate, TimingMode::Realtime);
            let (m, mwhy) = measured_choice(a, rate, measured);
            json!({"mode": "realtime", "rate_hz": rate, "chosen": w.name(), "reason": why,
                   "with_measured_p99": m, "with_measured_p99_reason": mwhy})
        })
        .collect();
    let (w, why) = default_choice(a, 1000.0, TimingMode::Lockstep);
    choices.push(json!({"mode": "lockstep", "chosen": w.name(), "reason": why}));
    json!({
        "rule": format!("realtime: events while the period >= {EVENT_ROOM} x the event loop's closed-loop p99, busy-poll above; lockstep: busy-poll"),
        "built_in_event_loop_p99_us": EVENT_LOOP_P99_US,
        "built_in_crossover_hz": event_crossover_hz(EVENT_LOOP_P99_US),
        "measured_event_loop_p99_us": finite(measured),
        "measured_at_hz": worst.map_or(Value::Null, |r| r["rate_hz"].clone()),
        "measured_crossover_hz": finite(event_crossover_hz(measured)),
        "choices": choices,
    })
}

fn measured_choice(a: &BenchOptions, rate: f64, p99: f64) -> (Value, Value) {
    if !p99.is_finite() {
        return (Value::Null, Value::Null);
    }
    let c = choose_wait(
        WaitRequest::Auto,
        TimingMode::Realtime,
        rate,
        machine(),
        placement(a),
        p99,
    );
    (json!(c.chosen.name()), json!(c.reason))
}

/// Print the crossover (after the table).
pub(super) fn print_crossover(c: &Value) {
    println!();
    println!(
        "--wait auto (the default of dfav run): {}",
        c["rule"].as_str().unwrap_or("")
    );
    let built = format!(
        "built in: event loop p99 {} us -> events up to {} Hz",
        c["built_in_event_loop_p99_us"], c["built_in_crossover_hz"]
    );
    match c["measured_event_loop_p99_us"].as_f64() {
        Some(p) => println!(
            "  {built}; measured here: event loop p99 {p:.1} us (at {} Hz) -> events up to {:.0} Hz",
            c["measured_at_hz"],
            c["measured_crossover_hz"].as_f64().unwrap_or(f64::NAN)
        ),
        None => println!("  {built}; not measured here (no event row: add event to --waits)"),
    }
    for ch in c["choices"].as_array().into_iter().flatten() {
        let at = match ch["rate_hz"].as_f64() {
            Some(r) => format!("realtime {r:>6} Hz"),
            None => format!("{:<17}", "lockstep"),
        };
        let measured = match ch["with_measured_p99"].as_str() {
            Some(m) if ch["chosen"].as_str() != Some(m) => {
                format!("  [with the measured p99: {m}]")
            }
            _ => String::new(),
        };
        println!("  {at}: {}{measured}", ch["chosen"].as_str().unwrap_or(""));
    }
}

/// The judged targets of the defaults: at 10 kHz every strategy's jitter p99 against 1.2 x
/// cyclictest's and its deadline misses against cyclictest's late wake-ups (the strategy `--rt`
/// chooses there named as the default); the default lockstep run at 0.8 x the raw chain's
/// steps/s with the same strategy.
pub(super) fn default_targets(a: &BenchOptions, rows: &[Value], lockstep: &[Value]) -> Vec<Value> {
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let mut t = vec![];
    let (rt10k, _) = default_choice(a, 10000.0, TimingMode::Realtime);
    for r in rows.iter().filter(|r| f(r, "rate_hz") == 10000.0) {
        let wait = r["wait"].as_str().unwrap_or("");
        let label = if wait == rt10k.name() {
            format!("{wait}, the default of --rt at 10 kHz")
        } else {
            wait.to_string()
        };
        let ratio = f(r, "ratio_jitter_over_cyclictest_p99");
        t.push(json!({
            "target": format!("10 kHz jitter p99 <= {JITTER_OVER_CYCLICTEST} x cyclictest p99 ({label})"),
            "value": finite(ratio), "limit": JITTER_OVER_CYCLICTEST, "met": ratio <= JITTER_OVER_CYCLICTEST,
        }));
        let misses = f(r, "deadline_misses");
        let allowed = f(r, "cyclictest_expected_misses").ceil();
        t.push(json!({
            "target": format!("10 kHz deadline misses <= cyclictest's late wake-ups, scaled to the steps ({label})"),
            "value": finite(misses), "limit": finite(allowed), "met": misses <= allowed,
        }));
    }
    let (ls, _) = default_choice(a, 1000.0, TimingMode::Lockstep);
    if let Some(l) = lockstep.iter().find(|l| l["wait"] == ls.name().as_str()) {
        let ratio = f(l, "loop_steps_per_second") / f(l, "floor_steps_per_second");
        t.push(json!({
            "target": format!("default lockstep run ({}) >= {LOCKSTEP_SHARE} x the raw chain's steps/s with the same strategy", ls.name()),
            "value": finite(ratio), "limit": LOCKSTEP_SHARE, "met": ratio >= LOCKSTEP_SHARE,
        }));
    }
    t
}
