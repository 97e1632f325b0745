//! The plant's watchdog on its inputs: what a silence of the control chain (no valid Command for
//! some steps while the controller and the supervisor are alive) does to the inputs. Pure logic
//! over step counts, no clock: the plant feeds it one verdict per step, so the same silence gives
//! the same answers in lockstep and in realtime (where steps are paced at the rate, so a silence
//! of n steps is n periods of wall time).
//!
//! | silence s (consecutive steps without a valid Command, times h) | the step's inputs | verdict |
//! |-----------------------------------------------------------------|-------------------|---------|
//! | s ≤ hold                                                         | last command (zero-order hold) | `Hold` |
//! | hold < s < failsafe                                              | last command, the chain declared silent | `Silent` |
//! | s ≥ failsafe                                                     | the failsafe law | `Failsafe` |
//!
//! The first valid Command ends the silence (verdict `Fresh`): a stalled controller that resumes
//! takes the vehicle back at once. A dead peer does not go through the watchdog: the plant flies
//! the failsafe at once (see the plant process's `commands`).

/// The thresholds and their rule are the scenario's (`dfav run` validates them without a plant).
pub use scenario::{WatchdogError, WatchdogLimits};

/// What the watchdog makes of the step just classified.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// A valid Command: apply it.
    Fresh,
    /// Silent for no longer than the hold: apply the last command.
    Hold,
    /// Silent past the hold: still the last command, but the chain counts as silent.
    Silent,
    /// Silent for the failsafe threshold or longer: fly the failsafe.
    Failsafe,
}

/// The watchdog's state: the current silence in steps, and the thresholds in steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Watchdog {
    hold_steps: u64,
    failsafe_steps: u64,
    silent_steps: u64,
}

impl Watchdog {
    /// Thresholds converted to whole steps at `rate` Hz: the hold covers the steps whose
    /// silence (n h) is at most `hold_ms`; the failsafe starts at the first step whose silence
    /// reaches `failsafe_ms` (at least one step).
    pub fn new(limits: WatchdogLimits, rate: f64) -> Result<Watchdog, WatchdogError> {
        limits.validate()?;
        let steps = |ms: f64| ms * rate / 1000.0;
        // A tolerance of 1e-9 step keeps 20 ms at 1 kHz from becoming 19 or 21 by rounding.
        let hold_steps = (steps(limits.hold_ms) + 1e-9).floor() as u64;
        let failsafe_steps = ((steps(limits.failsafe_ms) - 1e-9).ceil() as u64).max(1);
        Ok(Watchdog {
            hold_steps,
            failsafe_steps: failsafe_steps.max(hold_steps + 1),
            silent_steps: 0,
        })
    }

    /// A valid Command arrived for this step.
    pub fn fresh(&mut self) -> Verdict {
        self.silent_steps = 0;
        Verdict::Fresh
    }

    /// No valid Command for this step (late, lost) while the peers are alive.
    pub fn missed(&mut self) -> Verdict {
        self.silent_steps += 1;
        if self.silent_steps >= self.failsafe_steps {
            Verdict::Failsafe
        } else if self.silent_steps > self.hold_steps {
            Verdict::Silent
        } else {
            Verdict::Hold
        }
    }

    /// Consecutive steps without a valid Command so far.
    pub fn silent_steps(&self) -> u64 {
        self.silent_steps
    }

    /// The thresholds in steps: (last step held without comment, first step of the failsafe).
    pub fn thresholds(&self) -> (u64, u64) {
        (self.hold_steps, self.failsafe_steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dog(hold_ms: f64, failsafe_ms: f64, rate: f64) -> Watchdog {
        Watchdog::new(
            WatchdogLimits {
                hold_ms,
                failsafe_ms,
            },
            rate,
        )
        .unwrap()
    }

    /// The verdicts of `n` missed steps in a row.
    fn silence(w: &mut Watchdog, n: u64) -> Vec<Verdict> {
        (0..n).map(|_| w.missed()).collect()
    }

    #[test]
    fn thresholds_in_steps() {
        assert_eq!(dog(20.0, 200.0, 1000.0).thresholds(), (20, 200));
        assert_eq!(dog(20.0, 200.0, 10_000.0).thresholds(), (200, 2000));
        assert_eq!(dog(25.0, 250.0, 100.0).thresholds(), (2, 25));
        // A failsafe shorter than one period still needs one missed step; never inside the hold.
        assert_eq!(dog(0.0, 0.1, 1000.0).thresholds(), (0, 1));
        assert_eq!(dog(5.0, 5.0, 1000.0).thresholds(), (5, 6));
    }

    #[test]
    fn a_short_silence_is_held() {
        let mut w = dog(20.0, 200.0, 1000.0);
        assert!(silence(&mut w, 20).iter().all(|v| *v == Verdict::Hold));
        assert_eq!(w.fresh(), Verdict::Fresh);
        assert_eq!(w.silent_steps(), 0);
    }

    #[test]
    fn past_the_hold_silent_then_failsafe() {
        let mut w = dog(20.0, 200.0, 1000.0);
        let v = silence(&mut w, 300);
        assert_eq!(v.iter().filter(|v| **v == Verdict::Hold).count(), 20);
        assert_eq!(v.iter().filter(|v| **v == Verdict::Silent).count(), 179);
        assert_eq!(v.iter().filter(|v| **v == Verdict::Failsafe).count(), 101);
        assert_eq!(v[199], Verdict::Failsafe);
        assert_eq!(v[198], Verdict::Silent);
        // Commands resume: fresh at once, and a new silence starts from zero.
        assert_eq!(w.fresh(), Verdict::Fresh);
        assert_eq!(w.missed(), Verdict::Hold);
    }

    #[test]
    fn rejects_impossible_limits() {
        let bad = |hold_ms, failsafe_ms| {
            Watchdog::new(
                WatchdogLimits {
                    hold_ms,
                    failsafe_ms,
                },
                1000.0,
            )
            .unwrap_err()
            .to_string()
        };
        assert!(bad(-1.0, 200.0).contains("watchdog.hold_ms"));
        assert!(bad(f64::NAN, 200.0).contains("watchdog.hold_ms"));
        assert!(bad(20.0, 0.0).contains("watchdog.failsafe_ms"));
        assert!(bad(300.0, 200.0).contains("shorter than watchdog.hold_ms"));
    }
}
