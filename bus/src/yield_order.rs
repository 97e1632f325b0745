//! Busy-poll with the plant, the supervisor and the controller on one core: keeping the kernel's
//! round-robin in the loop's order.
//!
//! Busy-polling processes that share a core wait by polling and `sched_yield`. The kernel then
//! runs them round-robin, in a fixed cyclic order: the order they happened to start in. (Linux
//! 6.18's EEVDF forfeits the rest of a yielder's slice, so the one that yielded longest ago runs
//! next.) With three processes there are two such orders:
//! - the loop's own, plant → supervisor → controller: each message is taken by the next process
//!   to run, and a step is three switches;
//! - the other, plant → controller → supervisor: the controller runs first and finds no Mode, the
//!   plant runs again before the controller has its Mode, the supervisor runs once more for
//!   nothing. A step is six switches.
//!
//! Measured on the 2-core VM (1 kHz busy-poll, 6 s runs, `perf record -e sched:sched_switch`):
//! closed-loop p50 14–15 µs in the wrong order against 9–10 µs in the right one, and lockstep
//! 52–57 k against 72–85 k steps/s. Which order a run got was a coin toss of its start, and it
//! held for the whole run. The raw chain of `dfav bench` has the same two orders, so its floor
//! was a coin toss too.
//!
//! Only a sleep changes the order: where a process that wakes lands in the rotation depends on
//! which process was running and on the kernel's accounting (its lag). So the plant (and the bench
//! chain's source alike) counts its yields while it waits for Command k. That is one in the loop's
//! order and two or more in the other. After [`WRONG_STEPS`] such steps in a row it sleeps once,
//! off the loop's path: after Command k, and in realtime only with [`REDRAW_LEAD_NS`] to spare
//! before the next deadline. That draws the order again. Once right, the order holds, because a
//! busy-poller never sleeps: the plant paces by polling the clock ([`crate::clock::wait_until`]),
//! and its lockstep flow control yields too.
//!
//! A draw is a chance, not a sure thing. After [`MAX_FAILED_REDRAWS`] draws in a row that did not
//! give [`RIGHT_STEPS`] steps in order, the watch stops trying. That is the case when the processes
//! do not share one core, or when something else runs there. But it also happened, measured, in
//! about a third of the realtime runs on one core (a full bench: 7 of its 20 busy-poll runs, loop
//! and raw chain alike; the others needed 0–10 draws), and in 2 of 6 lockstep runs of 200 k steps.
//! There the draws fail every time: how the kernel re-places a process that wakes from so short a
//! sleep is then no coin toss. A sleep with a random part did no better, nor (in lockstep) sleeps
//! doubling up to 1.3 ms. The README's rule on busy-pollers has the numbers.

use crate::WaitStrategy;
use std::time::Duration;

/// Steps in a row whose Command took more than one yield before the order is drawn again.
pub const WRONG_STEPS: u32 = 4;
/// The sleep that draws the order again (long enough that the kernel really blocks).
pub const REDRAW_SLEEP: Duration = Duration::from_micros(20);
/// Realtime: draw only with this much time left before the next deadline (the sleep plus this
/// VM's wake-up, 15–25 µs).
pub const REDRAW_LEAD_NS: u64 = 60_000;
/// Steps in a row in order that make a draw a success.
pub const RIGHT_STEPS: u32 = 64;
/// Draws in a row without success before giving up.
pub const MAX_FAILED_REDRAWS: u32 = 16;

/// The order's watch, for one busy-polling loop (a no-op with the other wait strategies).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct YieldOrder {
    enabled: bool,
    wrong_in_row: u32,
    right_in_row: u32,
    failed_redraws: u32,
    /// Steps whose Command took more than one yield (out of order, when the processes share a
    /// core).
    pub steps_out_of_order: u64,
    /// Sleeps that drew the order again.
    pub redraws: u64,
    /// Stopped trying after [`MAX_FAILED_REDRAWS`] draws without success.
    pub gave_up: bool,
}

impl YieldOrder {
    pub fn new(wait: WaitStrategy) -> YieldOrder {
        YieldOrder {
            enabled: wait == WaitStrategy::BusyPoll,
            ..Default::default()
        }
    }

    /// After step k: `command_yields`, the yields of the wait that brought Command k (None: it
    /// did not come); `next_deadline_ns`, the next step's deadline (None: lockstep). Sleeps to
    /// draw the order again when it has been wrong for [`WRONG_STEPS`] steps. Off busy-poll it
    /// does nothing, not even read the clock.
    pub fn after_step(&mut self, command_yields: Option<u64>, next_deadline_ns: Option<u64>) {
        if !self.enabled {
            return;
        }
        let time_left_ns = next_deadline_ns.map(|d| d.saturating_sub(crate::clock::now_ns()));
        if self.verdict(command_yields, time_left_ns) {
            std::thread::sleep(REDRAW_SLEEP);
        }
    }

    /// Whether to draw the order again now (counts the step and the draw).
    pub fn verdict(&mut self, command_yields: Option<u64>, time_left_ns: Option<u64>) -> bool {
        let Some(yields) = command_yields.filter(|_| self.enabled) else {
            return false;
        };
        if yields <= 1 {
            self.wrong_in_row = 0;
            self.right_in_row = self.right_in_row.saturating_add(1);
            if self.right_in_row >= RIGHT_STEPS {
                self.failed_redraws = 0;
            }
            return false;
        }
        self.steps_out_of_order += 1;
        self.right_in_row = 0;
        self.wrong_in_row = self.wrong_in_row.saturating_add(1);
        if self.gave_up
            || self.wrong_in_row < WRONG_STEPS
            || time_left_ns.is_some_and(|t| t < REDRAW_LEAD_NS)
        {
            return false;
        }
        if self.failed_redraws >= MAX_FAILED_REDRAWS {
            self.gave_up = true;
            return false;
        }
        self.failed_redraws += 1;
        self.redraws += 1;
        self.wrong_in_row = 0;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn busy() -> YieldOrder {
        YieldOrder::new(WaitStrategy::BusyPoll)
    }

    #[test]
    fn only_busy_poll_is_watched() {
        for wait in [
            WaitStrategy::Event,
            WaitStrategy::SpinThenWait(Duration::from_micros(50)),
        ] {
            let mut o = YieldOrder::new(wait);
            for _ in 0..100 {
                assert!(!o.verdict(Some(5), None));
            }
            assert_eq!((o.steps_out_of_order, o.redraws), (0, 0));
        }
    }

    #[test]
    fn the_order_is_drawn_again_after_wrong_steps_in_a_row() {
        let mut o = busy();
        for _ in 0..WRONG_STEPS - 1 {
            assert!(!o.verdict(Some(2), None));
        }
        // A step in order (or without a Command) breaks the row.
        assert!(!o.verdict(Some(1), None));
        assert!(!o.verdict(None, None));
        for _ in 0..WRONG_STEPS - 1 {
            assert!(!o.verdict(Some(2), None));
        }
        assert!(o.verdict(Some(3), None));
        assert_eq!(o.steps_out_of_order, 2 * u64::from(WRONG_STEPS) - 1);
        assert_eq!(o.redraws, 1);
        // The row starts again after a draw.
        for _ in 0..WRONG_STEPS - 1 {
            assert!(!o.verdict(Some(2), None));
        }
        assert!(o.verdict(Some(2), None));
    }

    #[test]
    fn a_realtime_draw_waits_for_time_to_spare() {
        let mut o = busy();
        for _ in 0..WRONG_STEPS - 1 {
            o.verdict(Some(2), Some(1_000_000));
        }
        assert!(!o.verdict(Some(2), Some(REDRAW_LEAD_NS - 1)));
        assert!(!o.verdict(Some(2), Some(0)));
        assert!(o.verdict(Some(2), Some(REDRAW_LEAD_NS)));
        // Failed draws do not raise the lead: at 10 kHz every draw fits.
        for _ in 0..MAX_FAILED_REDRAWS - 2 {
            for _ in 0..WRONG_STEPS - 1 {
                assert!(!o.verdict(Some(2), Some(REDRAW_LEAD_NS)));
            }
            assert!(o.verdict(Some(2), Some(REDRAW_LEAD_NS)));
        }
    }

    #[test]
    fn draws_that_never_help_end_in_giving_up_and_a_success_resets_the_count() {
        let mut o = busy();
        let mut draws = 0;
        for _ in 0..10_000 {
            draws += u32::from(o.verdict(Some(2), None));
        }
        assert_eq!(draws, MAX_FAILED_REDRAWS);
        assert!(o.gave_up);
        assert_eq!(o.steps_out_of_order, 10_000);

        // Failed draws interrupted by RIGHT_STEPS steps in order never add up.
        let mut o = busy();
        let mut draws = 0;
        for _ in 0..(3 * MAX_FAILED_REDRAWS) {
            for _ in 0..WRONG_STEPS {
                draws += u32::from(o.verdict(Some(2), None));
            }
            for _ in 0..RIGHT_STEPS {
                assert!(!o.verdict(Some(1), None));
            }
        }
        assert_eq!(draws, 3 * MAX_FAILED_REDRAWS);
        assert!(!o.gave_up);
    }
}
