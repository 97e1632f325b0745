//! The cyclictest driver: the OS wake-up jitter at the loop's rate, with the loop's policy,
//! memory lock, core and PM QoS, read from cyclictest's histogram.

use super::args::BenchOptions;
use super::exceedance::exceedance_curve;
use super::setup::Setup;
use serde_json::{json, Value};
use std::process::Command;

/// cyclictest at `interval_us` for `duration` s, with the loop's policy, memory lock and core.
fn cyclictest(
    interval_us: u64,
    duration: f64,
    fifo: i32,
    mlock: bool,
    pm_qos: Option<&str>,
    cpu: Option<usize>,
) -> Value {
    let loops = ((duration * 1e6 / interval_us as f64) as u64).max(100);
    let mut cmd = Command::new("cyclictest");
    cmd.args(["-q", "-h", "20000"])
        .arg(format!("-i{interval_us}"))
        .arg(format!("-l{loops}"))
        .arg(format!("-p{}", fifo.max(0)));
    if mlock {
        cmd.arg("-m");
    }
    // cyclictest holds /dev/cpu_dma_latency 0 unless told --laptop: give it the loop's PM QoS.
    let guard = match pm_qos {
        Some("all") => {
            cmd.arg("--latency=0");
            None
        }
        Some(cores) => {
            cmd.arg("--laptop");
            match dfav_run::pmqos::Guard::start(cores) {
                Ok(g) => Some(g),
                Err(e) => {
                    eprintln!(
                        "dfav bench: warning: --pm-qos {cores}: {e}; cyclictest runs without it"
                    );
                    None
                }
            }
        }
        None => {
            cmd.arg("--laptop");
            None
        }
    };
    if let Some(c) = cpu {
        cmd.arg(format!("-a{c}"));
    }
    let guard_held = guard.is_some() || pm_qos == Some("all");
    let output = cmd.output();
    drop(guard);
    let o = match output {
        Ok(o) => o,
        Err(e) => {
            return json!({"available": false, "error": format!("cyclictest: {e} (scripts/install-bench-tools.sh installs it)")})
        }
    };
    if !o.status.success() {
        return json!({"available": false, "error": String::from_utf8_lossy(&o.stderr).trim()});
    }
    // Histogram lines: "bucket_us count"; summary lines start with '#'.
    let text = String::from_utf8_lossy(&o.stdout);
    let Ok(mut hist) = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 100_000_000, 3) else {
        return json!({"available": false, "error": "histogram"});
    };
    let mut overflows = 0u64;
    let mut over_period = 0u64;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflows = rest
                .split_whitespace()
                .filter_map(|v| v.parse::<u64>().ok())
                .sum();
        }
        if line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        if let (Some(b), Some(c)) = (
            it.next().and_then(|v| v.parse::<u64>().ok()),
            it.next().and_then(|v| v.parse::<u64>().ok()),
        ) {
            if c > 0 {
                let _ = hist.record_n(b.max(1) * 1000, c);
                if b > interval_us {
                    over_period += c;
                }
            }
        }
    }
    let count = hist.len() + overflows;
    let q = |p: f64| hist.value_at_quantile(p) as f64 / 1000.0;
    json!({
        "available": true, "interval_us": interval_us, "count": count,
        "p50_us": q(0.5), "p99_us": q(0.99), "p99_9_us": q(0.999), "max_us": hist.max() as f64 / 1000.0,
        "overflows_over_20ms": overflows, "over_one_period": over_period + overflows,
        "fraction_over_one_period": if count > 0 { (over_period + overflows) as f64 / count as f64 } else { f64::NAN },
        "policy": if fifo > 0 { format!("SCHED_FIFO {fifo}") } else { "SCHED_OTHER".into() },
        "mlock": mlock, "cpu": cpu, "pm_qos": if guard_held { pm_qos } else { None },
        "exceedance": exceedance_curve(&hist),
    })
}

/// cyclictest at `rate` as a plain `dfav run` runs: SCHED_OTHER, no memory lock, on no core in
/// particular, without PM QoS (the comparison of `dfav bench --remote`).
pub(super) fn cyclictest_plain(rate: f64, duration: f64) -> Value {
    let interval_us = (1e6 / rate).round() as u64;
    cyclictest(interval_us, duration, 0, false, None, None)
}

/// cyclictest right before the loop, on the plant's core, with the loop's policy and PM QoS.
pub(super) fn cyclictest_for(
    a: &BenchOptions,
    setups: &[Setup],
    rate: f64,
    duration: f64,
) -> Value {
    let interval_us = (1e6 / rate).round() as u64;
    let cyc_cpu = setups.first().and_then(|s| s.cpus.map(|c| c[0]));
    cyclictest(
        interval_us,
        duration,
        a.fifo.max(0),
        !a.no_mlock,
        setups.first().and_then(|s| s.pm_qos.as_deref()),
        cyc_cpu,
    )
}
