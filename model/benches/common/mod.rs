//! A small benchmark harness: many timed samples of a batch of calls, percentiles of the
//! per-call time. Criterion's mean and confidence interval hide the tail; a control loop cares
//! about p99, so this reports p50/p90/p99/p99.9 over the samples, and the minimum.
//!
//! Environment: `DFAV_BENCH_SAMPLES` (default 20000) and `DFAV_BENCH_JSON` (append one JSON
//! line per benchmark to that file).

#![allow(dead_code)]

use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

pub struct Result {
    pub name: String,
    pub samples: usize,
    pub batch: usize,
    pub p50_ns: f64,
    pub p90_ns: f64,
    pub p99_ns: f64,
    pub p99_9_ns: f64,
    pub min_ns: f64,
    pub mean_ns: f64,
}

pub fn samples() -> usize {
    std::env::var("DFAV_BENCH_SAMPLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000)
}

/// Time `samples` batches of `batch` calls of `f` (after a warm-up); `reset` runs between
/// samples, untimed (to restart a simulation from the same state, say).
pub fn bench<S, F, R>(name: &str, batch: usize, state: &mut S, mut reset: R, mut f: F) -> Result
where
    F: FnMut(&mut S),
    R: FnMut(&mut S),
{
    let n = samples();
    for _ in 0..(n / 10).max(10) {
        reset(state);
        for _ in 0..batch {
            f(black_box(&mut *state));
        }
    }
    let mut per_call = Vec::with_capacity(n);
    for _ in 0..n {
        reset(state);
        let t0 = Instant::now();
        for _ in 0..batch {
            f(black_box(&mut *state));
        }
        per_call.push(t0.elapsed().as_nanos() as f64 / batch as f64);
    }
    per_call.sort_by(f64::total_cmp);
    let q = |p: f64| per_call[((p * n as f64) as usize).min(n - 1)];
    let r = Result {
        name: name.to_string(),
        samples: n,
        batch,
        p50_ns: q(0.5),
        p90_ns: q(0.9),
        p99_ns: q(0.99),
        p99_9_ns: q(0.999),
        min_ns: per_call[0],
        mean_ns: per_call.iter().sum::<f64>() / n as f64,
    };
    report(&r);
    r
}

pub fn header() {
    println!(
        "{:<52} {:>9} {:>9} {:>9} {:>9} {:>9}   (ns per call; samples x batch)",
        "benchmark", "min", "p50", "p90", "p99", "p99.9"
    );
}

fn report(r: &Result) {
    println!(
        "{:<52} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}   {} x {}",
        r.name, r.min_ns, r.p50_ns, r.p90_ns, r.p99_ns, r.p99_9_ns, r.samples, r.batch
    );
    if let Ok(path) = std::env::var("DFAV_BENCH_JSON") {
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
        {
            let _ = writeln!(
                f,
                "{{\"name\":\"{}\",\"samples\":{},\"batch\":{},\"min_ns\":{:.2},\"p50_ns\":{:.2},\"p90_ns\":{:.2},\"p99_ns\":{:.2},\"p99_9_ns\":{:.2},\"mean_ns\":{:.2}}}",
                r.name, r.samples, r.batch, r.min_ns, r.p50_ns, r.p90_ns, r.p99_ns, r.p99_9_ns, r.mean_ns
            );
        }
    }
}
