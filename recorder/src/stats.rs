//! Latency and jitter statistics: HdrHistogram (3 significant digits) per measured quantity.

use hdrhistogram::Histogram;

/// Quantities measured each step, in the order of `bus::StepTiming`.
pub const QUANTITIES: [&str; 8] = [
    "hop_state_to_supervisor",
    "supervisor_compute",
    "hop_mode_to_controller",
    "controller_compute",
    "hop_command_to_plant",
    "closed_loop",
    "period_jitter",
    "plant_compute",
];

pub struct TimingStats {
    histograms: Vec<Histogram<u64>>,
}

/// Percentiles of one quantity, in microseconds (report.json's type).
pub use dfav_report::Percentiles;

impl Default for TimingStats {
    fn default() -> TimingStats {
        TimingStats::new()
    }
}

impl TimingStats {
    pub fn new() -> TimingStats {
        let histograms = QUANTITIES
            .iter()
            .map(|_| {
                let mut h = Histogram::new_with_bounds(1, 120_000_000_000, 3)
                    .expect("valid histogram bounds");
                // The counts (about 220 KiB per quantity) come zeroed but not yet resident; writing
                // them once makes them resident now, so the recorder's RSS does not creep up over
                // a long run as new latency buckets are hit for the first time.
                h.reset();
                h
            })
            .collect();
        TimingStats { histograms }
    }

    /// Record one step's timing (negative values: not measured).
    pub fn record(&mut self, t: &bus::StepTiming) {
        let values = [
            t.hop_state_ns,
            t.supervisor_compute_ns,
            t.hop_mode_ns,
            t.controller_compute_ns,
            t.hop_command_ns,
            t.loop_ns,
            t.wake_jitter_ns,
            t.plant_compute_ns,
        ];
        for (h, v) in self.histograms.iter_mut().zip(values) {
            if v >= 0 {
                h.saturating_record((v as u64).max(1));
            }
        }
    }

    pub fn percentiles(&self) -> Vec<(&'static str, Percentiles)> {
        QUANTITIES
            .iter()
            .zip(&self.histograms)
            .map(|(name, h)| {
                let q = |p: f64| {
                    if h.is_empty() {
                        0.0
                    } else {
                        h.value_at_quantile(p) as f64 / 1000.0
                    }
                };
                (
                    *name,
                    Percentiles {
                        count: h.len(),
                        p50_us: q(0.5),
                        p90_us: q(0.9),
                        p99_us: q(0.99),
                        p99_9_us: q(0.999),
                        p99_99_us: q(0.9999),
                        max_us: if h.is_empty() {
                            0.0
                        } else {
                            h.max() as f64 / 1000.0
                        },
                        mean_us: if h.is_empty() { 0.0 } else { h.mean() / 1000.0 },
                    },
                )
            })
            .collect()
    }

    /// The histogram of one of [`QUANTITIES`] (nanoseconds).
    pub fn histogram(&self, quantity: &str) -> Option<&Histogram<u64>> {
        let i = QUANTITIES.iter().position(|q| *q == quantity)?;
        self.histograms.get(i)
    }

    /// cyclictest-style histogram: one row per microsecond bucket, one count column per quantity.
    pub fn histogram_csv(&self) -> String {
        let max_us = self
            .histograms
            .iter()
            .filter(|h| !h.is_empty())
            .map(|h| h.max() / 1000)
            .max()
            .unwrap_or(0);
        let max_us = max_us.min(100_000);
        let mut out = String::from("bucket_us");
        for q in QUANTITIES {
            out.push(',');
            out.push_str(q);
        }
        out.push('\n');
        for bucket in 0..=max_us {
            let lo = bucket * 1000;
            let hi = lo + 999;
            let counts: Vec<u64> = self
                .histograms
                .iter()
                .map(|h| h.count_between(lo.max(1), hi))
                .collect();
            if counts.iter().all(|c| *c == 0) {
                continue;
            }
            out.push_str(&bucket.to_string());
            for c in counts {
                out.push(',');
                out.push_str(&c.to_string());
            }
            out.push('\n');
        }
        out
    }
}

/// Median of the finite values (the mean of the middle two for an even count); None if none.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_non_finite() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[f64::NAN, 5.0]), Some(5.0));
        assert_eq!(median(&[f64::NAN]), None);
    }

    #[test]
    fn percentiles_skip_unmeasured_values() {
        let mut s = TimingStats::new();
        for i in 1..=100 {
            s.record(&bus::StepTiming {
                loop_ns: i * 1000,
                ..Default::default()
            });
        }
        let p = s.percentiles();
        let closed = &p.iter().find(|(n, _)| *n == "closed_loop").unwrap().1;
        assert_eq!(closed.count, 100);
        assert!((closed.p50_us - 50.0).abs() < 0.1);
        let jitter = &p.iter().find(|(n, _)| *n == "period_jitter").unwrap().1;
        assert_eq!(jitter.count, 0);
    }
}
