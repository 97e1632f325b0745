//! The bench's progress: the measurements planned up front with an estimate of each one's wall
//! time, and a line on stderr as each ends, with the time left (the estimates of what remains,
//! scaled by how the finished ones compared with theirs).

use super::args::BenchOptions;
use std::time::Instant;

/// Seconds a `dfav run` or a raw chain takes besides its measured duration (processes, bus,
/// peers, outputs), for the estimates.
const STARTUP_S: f64 = 2.0;

/// One planned measurement: what it is and about how long it takes.
struct Planned {
    label: String,
    estimate_s: f64,
}

pub(super) struct BenchProgress {
    planned: Vec<Planned>,
    done: usize,
    started: Instant,
}

impl BenchProgress {
    /// Every measurement `bench` makes with these options, in its order.
    pub(super) fn plan(a: &BenchOptions, repeat: usize) -> BenchProgress {
        let r = repeat as f64;
        let mut planned = vec![];
        let mut add = |label: String, estimate_s: f64| planned.push(Planned { label, estimate_s });
        for rate in &a.rates {
            add(format!("cyclictest {rate} Hz"), a.duration + 0.5);
            for w in &a.waits {
                add(
                    format!("realtime {rate} Hz {w} ({repeat} x raw chain + loop)"),
                    r * 2.0 * (a.duration + STARTUP_S),
                );
            }
        }
        if a.long_duration > 0.0 {
            let w = a.waits.first().map_or("", String::as_str);
            add(
                format!(
                    "long realtime 1000 Hz {w}, {} s, with its cyclictest",
                    a.long_duration
                ),
                2.0 * a.long_duration + STARTUP_S,
            );
        }
        for w in &a.waits {
            add(
                format!("lockstep {w} ({repeat} x raw chain + 2 loops)"),
                r * (3.0 * STARTUP_S + a.lockstep_steps as f64 / 2000.0),
            );
        }
        if a.memory_duration > 0.0 {
            add(
                format!("memory run {} s", a.memory_duration),
                a.memory_duration + STARTUP_S,
            );
        }
        BenchProgress {
            planned,
            done: 0,
            started: Instant::now(),
        }
    }

    /// The plan's first line: how many measurements and about how long.
    pub(super) fn announce(&self) {
        let total: f64 = self.planned.iter().map(|p| p.estimate_s).sum();
        eprintln!(
            "dfav bench: {} measurements, about {} in all",
            self.planned.len(),
            minutes(total)
        );
    }

    /// The next planned measurement has ended: print it with the time spent and the time left.
    pub(super) fn finished(&mut self) {
        let Some(p) = self.planned.get(self.done) else {
            return;
        };
        self.done += 1;
        let elapsed = self.started.elapsed().as_secs_f64();
        let left = time_left(
            self.planned[..self.done].iter().map(|p| p.estimate_s).sum(),
            self.planned[self.done..].iter().map(|p| p.estimate_s).sum(),
            elapsed,
        );
        eprintln!(
            "dfav bench: [{}/{}] {} done; {} elapsed, about {} left",
            self.done,
            self.planned.len(),
            p.label,
            minutes(elapsed),
            minutes(left)
        );
    }
}

/// The time left: the remaining estimates scaled by elapsed / estimated of the finished part.
fn time_left(estimated_done: f64, estimated_left: f64, elapsed: f64) -> f64 {
    if estimated_done > 0.0 && elapsed > 0.0 {
        estimated_left * elapsed / estimated_done
    } else {
        estimated_left
    }
}

/// "1 h 02 min", "4 min 05 s", "12 s".
fn minutes(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, m, sec) => format!("{m} min {sec:02} s"),
        (h, m, _) => format!("{h} h {m:02} min"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_left_scales_by_how_the_done_part_went() {
        assert_eq!(time_left(0.0, 100.0, 0.0), 100.0);
        // Twice as slow as estimated so far: twice the estimate remains.
        assert_eq!(time_left(50.0, 100.0, 100.0), 200.0);
        assert_eq!(minutes(12.4), "12 s");
        assert_eq!(minutes(245.0), "4 min 05 s");
        assert_eq!(minutes(3720.0), "1 h 02 min");
    }

    #[test]
    fn the_plan_has_every_measurement_of_the_default_bench() {
        let a = BenchOptions::default();
        let p = BenchProgress::plan(&a, a.repeat);
        let (rates, waits) = (a.rates.len(), a.waits.len());
        // Per rate a cyclictest and a row per wait; the long run; lockstep per wait; memory.
        assert_eq!(p.planned.len(), rates * (1 + waits) + 1 + waits + 1);
    }
}
