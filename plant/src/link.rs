//! The command path's model (`[link]`, docs/imperfect-loop.md): every Command the plant accepts
//! is delayed by `delay` plus a jitter draw, or lost, and takes effect at its arrival instant.
//! Pure: the caller says when a Command was issued and asks what is in force when.
//!
//! - Instants are integer nanoseconds of simulation time, so that a delay of a whole number of
//!   steps lands exactly on a step boundary: a Command arriving at t_k is in force over the
//!   whole of step k; one arriving inside (t_k, t_k+1) splits the step there.
//! - A lost Command never arrives: the Command in force stays (held).
//! - A Command arriving after a newer one took effect is dropped (overtaken).
//! - The draws of Command k (loss, jitter) depend only on the seed and k ([`crate::draws`]).

use crate::draws::Draws;
use crate::step_protocol::Inputs;
use std::collections::VecDeque;

/// The random part of the delay, in the plant's units (ns).
#[derive(Clone, Debug, PartialEq)]
pub enum JitterModel {
    None,
    Uniform {
        low_ns: u64,
        high_ns: u64,
    },
    /// Truncated at 0 (negative draws are drawn again).
    Normal {
        std_s: f64,
    },
    /// Equal-weight draws among recorded latencies.
    Measured(Vec<u64>),
}

/// `[link]` resolved: fixed delay, jitter, loss probability and seed.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkModel {
    pub delay_ns: u64,
    pub jitter: JitterModel,
    pub loss: f64,
    pub seed: u64,
}

/// Draw streams of the link (fixed: changing them changes every seeded run).
const LOSS_STREAM: u64 = 0x4c4f_5353; // "LOSS"
const JITTER_STREAM: u64 = 0x4a49_5454; // "JITT"

impl LinkModel {
    /// The delay (ns) of the Command (seq, sub), or None if it is lost.
    pub fn draw(&self, seq: u64, sub: u64) -> Option<u64> {
        if self.loss > 0.0 && Draws::new(self.seed, LOSS_STREAM).uniform(seq, sub) < self.loss {
            return None;
        }
        let d = Draws::new(self.seed, JITTER_STREAM);
        let jitter = match &self.jitter {
            JitterModel::None => 0,
            JitterModel::Uniform { low_ns, high_ns } => {
                let span = (high_ns - low_ns) as f64;
                low_ns + (d.uniform(seq, sub) * span).round() as u64
            }
            JitterModel::Normal { std_s } => {
                // Rejection of the negative half: at most 64 tries (probability 2^-64 of none).
                let z = (0..64)
                    .map(|i| d.normal(seq, sub * 64 + i))
                    .find(|z| *z >= 0.0)
                    .unwrap_or(0.0);
                (z * std_s * 1e9).round() as u64
            }
            JitterModel::Measured(samples) => {
                let i = (d.uniform(seq, sub) * samples.len() as f64) as usize;
                samples[i.min(samples.len() - 1)]
            }
        };
        Some(self.delay_ns + jitter)
    }
}

/// The Command in force: where its inputs came from and when it took effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Applied {
    /// Its sequence number (u64::MAX: none, the initial hold or the failsafe's inputs).
    pub seq: u64,
    pub inputs: Inputs,
    /// When it took effect (ns of simulation time; i64::MIN: before the run).
    pub arrival_ns: i64,
}

/// What the link did so far (cumulative), for the report: the wire's counters
/// (`protocol::LinkCounters`: sent, lost, overtaken, applied, the applied Commands' delays),
/// which each State carries.
pub use bus::LinkCounters as LinkStats;

#[derive(Clone, Copy, Debug)]
struct InFlight {
    /// Issue order: (step, resample index), increasing.
    order: (u64, u64),
    seq: u64,
    delay_ns: u64,
    arrival_ns: i64,
    inputs: Inputs,
}

/// The Commands on their way and the one in force.
#[derive(Clone, Debug)]
pub struct CommandLink {
    model: LinkModel,
    in_flight: VecDeque<InFlight>,
    in_force: Applied,
    /// Issue order of the Command in force (None: none took effect yet).
    in_force_order: Option<(u64, u64)>,
    stats: LinkStats,
}

impl CommandLink {
    /// A link with `initial` in force (the hold before the first Command).
    pub fn new(model: LinkModel, initial: Inputs) -> CommandLink {
        CommandLink {
            model,
            in_flight: VecDeque::with_capacity(256),
            in_force: Applied {
                seq: u64::MAX,
                inputs: initial,
                arrival_ns: i64::MIN,
            },
            in_force_order: None,
            stats: LinkStats::default(),
        }
    }

    /// Command `seq` (its `sub`-th answer within the step: 0 at t_k, 1, 2, ... at contacts)
    /// was issued at `issue_ns` with `inputs`: it arrives later, or never.
    pub fn send(&mut self, seq: u64, sub: u64, issue_ns: i64, inputs: Inputs) {
        self.stats.sent += 1;
        let Some(delay_ns) = self.model.draw(seq, sub) else {
            self.stats.lost += 1;
            return;
        };
        let flight = InFlight {
            order: (seq, sub),
            seq,
            delay_ns,
            arrival_ns: issue_ns.saturating_add(delay_ns as i64),
            inputs,
        };
        // Kept sorted by (arrival, issue order); ties arrive oldest first (and the newest wins).
        let at = self
            .in_flight
            .iter()
            .rposition(|f| (f.arrival_ns, f.order) <= (flight.arrival_ns, flight.order))
            .map_or(0, |i| i + 1);
        self.in_flight.insert(at, flight);
    }

    /// Everything that arrived by `t_ns` (inclusive) takes effect, in arrival order; a Command
    /// older than the one in force is dropped. Returns what is in force at `t_ns`.
    pub fn take_effect_through(&mut self, t_ns: i64) -> Applied {
        while let Some(f) = self.in_flight.front().copied() {
            if f.arrival_ns > t_ns {
                break;
            }
            self.in_flight.pop_front();
            if self.in_force_order.is_some_and(|o| f.order <= o) {
                self.stats.overtaken += 1;
                continue;
            }
            self.in_force_order = Some(f.order);
            self.in_force = Applied {
                seq: f.seq,
                inputs: f.inputs,
                arrival_ns: f.arrival_ns,
            };
            let s = &mut self.stats;
            s.delay_min_ns = if s.applied == 0 {
                f.delay_ns
            } else {
                s.delay_min_ns.min(f.delay_ns)
            };
            s.applied += 1;
            s.delay_sum_ns += f.delay_ns;
            s.delay_max_ns = s.delay_max_ns.max(f.delay_ns);
            s.jitter_sq_sum_ns2 += (f.delay_ns.saturating_sub(self.model.delay_ns) as f64).powi(2);
        }
        self.in_force
    }

    /// The first instant in (after_ns, before_ns) at which a Command takes effect (one that
    /// will be overtaken does not count), if any.
    pub fn next_arrival(&self, after_ns: i64, before_ns: i64) -> Option<i64> {
        let mut newest = self.in_force_order;
        for f in &self.in_flight {
            if f.arrival_ns >= before_ns {
                break;
            }
            if newest.is_some_and(|o| f.order <= o) {
                continue;
            }
            if f.arrival_ns > after_ns {
                return Some(f.arrival_ns);
            }
            newest = Some(f.order);
        }
        None
    }

    /// The plant's failsafe took the actuators: its `inputs` are in force, and what is on the
    /// way is discarded (the failsafe holds until a Command sent after it arrives).
    pub fn override_with(&mut self, inputs: Inputs) {
        self.in_flight.clear();
        self.in_force = Applied {
            seq: u64::MAX,
            inputs,
            arrival_ns: i64::MIN,
        };
    }

    pub fn in_force(&self) -> Applied {
        self.in_force
    }

    pub fn stats(&self) -> LinkStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn link(delay_ns: u64, jitter: JitterModel, loss: f64) -> CommandLink {
        CommandLink::new(
            LinkModel {
                delay_ns,
                jitter,
                loss,
                seed: 3,
            },
            Inputs::new(0.0, 0.0),
        )
    }

    fn u(v: f64) -> Inputs {
        Inputs::new(v, 0.0)
    }

    #[test]
    fn a_whole_step_delay_lands_on_the_boundary() {
        let mut l = link(3 * MS, JitterModel::None, 0.0);
        for k in 0..10u64 {
            let t = (k * MS) as i64;
            l.send(k, 0, t, u(k as f64));
            let applied = l.take_effect_through(t);
            assert_eq!(
                l.next_arrival(t, t + MS as i64),
                None,
                "no arrival inside a step"
            );
            if k >= 3 {
                assert_eq!(applied.seq, k - 3);
                assert_eq!(applied.arrival_ns, t);
            } else {
                assert_eq!(applied.seq, u64::MAX);
            }
        }
    }

    #[test]
    fn a_fractional_delay_splits_the_step_and_overtaken_commands_are_dropped() {
        let mut l = link(MS / 2, JitterModel::None, 0.0);
        l.send(0, 0, 0, u(1.0));
        assert_eq!(l.take_effect_through(0).seq, u64::MAX);
        assert_eq!(l.next_arrival(0, MS as i64), Some((MS / 2) as i64));
        assert_eq!(l.take_effect_through((MS / 2) as i64).seq, 0);
        // Two Commands arriving out of order: the older one is dropped.
        l.send(2, 0, 5 * MS as i64, u(2.0)); // arrives 5.5 ms
        l.send(1, 0, 6 * MS as i64, u(1.5)); // older seq, arrives 6.5 ms
        assert_eq!(l.take_effect_through(7 * MS as i64).seq, 2);
        assert_eq!(l.stats().overtaken, 1);
        assert_eq!(l.stats().applied, 2);
    }

    #[test]
    fn losses_follow_the_probability_and_the_seed() {
        let mut l = link(0, JitterModel::None, 0.1);
        for k in 0..20_000u64 {
            l.send(k, 0, (k * MS) as i64, u(1.0));
        }
        let lost = l.stats().lost as f64;
        // Binomial(20000, 0.1): mean 2000, sd 42.4; 5 sd.
        assert!((lost - 2000.0).abs() < 5.0 * 42.43, "lost {lost}");
        let again = link(0, JitterModel::None, 0.1).model;
        assert_eq!(
            (0..100).map(|k| again.draw(k, 0)).collect::<Vec<_>>(),
            (0..100).map(|k| l.model.draw(k, 0)).collect::<Vec<_>>()
        );
    }

    #[test]
    fn jitter_draws_lie_in_their_distribution() {
        let m = link(
            MS,
            JitterModel::Uniform {
                low_ns: 0,
                high_ns: MS,
            },
            0.0,
        )
        .model;
        assert!((0..1000).all(|k| (MS..=2 * MS).contains(&m.draw(k, 0).unwrap())));
        let n = link(0, JitterModel::Normal { std_s: 1e-3 }, 0.0).model;
        let draws: Vec<f64> = (0..20_000).map(|k| n.draw(k, 0).unwrap() as f64).collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        // Half-normal mean: std * sqrt(2/pi).
        assert!((mean / 1e6 - (2.0 / std::f64::consts::PI).sqrt()).abs() < 0.02);
        let m = link(0, JitterModel::Measured(vec![10, 20, 30]), 0.0).model;
        assert!((0..100).all(|k| [10, 20, 30].contains(&m.draw(k, 0).unwrap())));
    }
}
