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
//! The wrong order costs about half again the closed loop's p50 and a quarter of lockstep's
//! throughput, and which order a run gets is a coin toss of its start that holds for the whole
//! run (docs/performance.md, "The busy-poll order", has the measurements).
//!
//! Only a sleep changes the order. So the controller (and the bench chain's Mode relay alike)
//! watches the order, and draws it again when it is wrong:
//! - **The verdict is exact.** In the loop's order the controller never runs between State k
//!   going out and Mode k coming in: the supervisor runs right after the plant. So step k was out
//!   of order iff the controller's wait for Mode k had an empty poll later than State k's stamp
//!   ([`out_of_order`], from `Receiver::last_empty_poll_ns`).
//! - **The draw.** After [`WRONG_STEPS`] such steps in a row the controller, off the loop's path
//!   (Command k is out), yields once and then sleeps [`REDRAW_SLEEP`] plus a spread of up to
//!   [`REDRAW_SPREAD_NS`]; in realtime only with [`REDRAW_LEAD_NS`] to spare before the next step
//!   (State k's stamp plus one period).
//! - **Once right, the order holds**, because a busy-poller never sleeps: the plant paces by
//!   polling the clock ([`crate::clock::wait_until`]), and its lockstep flow control yields too.
//!
//! The draw yields first: the sleeping controller comes back right after whichever process is
//! running when its timer's wake-up is handled, the loop's order only after the supervisor, and
//! a sleep that ends while the plant is still at its step fails for sure. Draws fail in some
//! runs many times over, so failures space them out: [`FAST_REDRAWS`] of them every
//! [`WRONG_STEPS`] steps out of order, then each failure doubles the spacing, up to
//! [`MAX_SPACING`] steps. [`RIGHT_STEPS`] steps in order make the last draw a success and bring
//! the spacing back.
//! - **A fallback that holds.** After [`FALLBACK_AFTER`] failed draws in a row (a run whose
//!   draws all fail: [`FALLBACK_STEPS`] steps) the watch gives up and the controller waits for
//!   Mode by event from then on ([`YieldOrder::wait`]): the plant and the supervisor keep
//!   polling, and with two pollers there is only one round-robin order; the Mode hop becomes an
//!   event wake-up on the same core (a context switch and the supervisor's `notify` syscall).
//!   `CommandMsg::order_flags` carries it to the report (`timing.busy_poll_order.fallback_at_step`).
//!   Where draws cannot help (the processes do not share one core, or something else runs
//!   there) this ends the controller's sleeps too.
//!
//! Other ways to draw the order (the plant drawing, a sleep alone, an event wake-up, the
//! supervisor drawing) were measured and rejected: docs/performance.md, "The busy-poll order".
//!
//! The README's rule on busy-pollers has the numbers.

use crate::WaitStrategy;
use std::time::Duration;

/// Steps in a row out of order before the order is drawn again.
pub const WRONG_STEPS: u32 = 4;
/// The sleep that draws the order again (long enough that the kernel really blocks).
pub const REDRAW_SLEEP: Duration = Duration::from_micros(20);
/// The spread added to the sleep: about two turns of the rotation (2.5–3 µs each on the 2-core
/// VM of docs/performance.md).
pub const REDRAW_SPREAD_NS: u64 = 6_000;
/// Realtime: draw only with this much time left before the next step (the sleep, its spread and
/// a timer wake-up, 15–25 µs on the 2-core VM).
pub const REDRAW_LEAD_NS: u64 = 60_000;
/// Steps in a row in order that make a draw a success.
pub const RIGHT_STEPS: u32 = 64;
/// Draws in a row, each after [`WRONG_STEPS`] steps out of order, before failures space them out.
pub const FAST_REDRAWS: u32 = 16;
/// The widest spacing of draws that keep failing, in steps out of order.
pub const MAX_SPACING: u32 = 256;
/// Draws that fail in a row (no [`RIGHT_STEPS`] in order between them) before the watch gives
/// up and the controller waits for Mode by event instead ([`YieldOrder::wait`]): out of the
/// round-robin, it cannot be in the wrong place of it. With every step out of order that is
/// [`FALLBACK_STEPS`] steps; runs that got back in order took 0–20 draws in all but 4 of 40
/// (10 kHz, 2 s), and 2 of 60 runs of full benches never did.
pub const FALLBACK_AFTER: u32 = 20;
/// Steps out of order in a row after which a watch whose draws all fail falls back:
/// [`FAST_REDRAWS`] draws every [`WRONG_STEPS`], then the doubling spacings, then the spacing
/// of draw [`FALLBACK_AFTER`] + 1, which is not drawn but falls back.
pub const FALLBACK_STEPS: u64 = fallback_steps();

const fn fallback_steps() -> u64 {
    let mut steps = 0u64;
    let mut draw = 0u32;
    while draw <= FALLBACK_AFTER {
        let doublings = draw.saturating_sub(FAST_REDRAWS - 1);
        let mut spacing = (WRONG_STEPS as u64) << doublings;
        if spacing > MAX_SPACING as u64 {
            spacing = MAX_SPACING as u64;
        }
        steps += spacing;
        draw += 1;
    }
    steps
}

/// What the watch did after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrderAction {
    /// Nothing (in order, not yet time to draw, or not watched).
    None,
    /// Slept to draw the order again.
    Redrew,
    /// Gave up drawing: from now on the controller waits for Mode by event.
    FellBack,
}

/// The order's watch, for one busy-polling loop (a no-op with the other wait strategies).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct YieldOrder {
    enabled: bool,
    wrong_in_row: u32,
    right_in_row: u32,
    failed_redraws: u32,
    /// Steps out of order: the controller polled for Mode k after State k went out.
    pub steps_out_of_order: u64,
    /// Sleeps that drew the order again.
    pub redraws: u64,
    /// The watch gave up after [`FALLBACK_AFTER`] failed draws (then it judges nothing more).
    pub fell_back: bool,
    /// The last step judged was out of order.
    pub out_of_order_now: bool,
    /// Test setting (`--inject order-stuck`): every step is judged out of order, as if no draw
    /// ever helped, so that the fallback is reached at a known step.
    stuck: bool,
}

impl YieldOrder {
    pub fn new(wait: WaitStrategy) -> YieldOrder {
        YieldOrder {
            enabled: wait == WaitStrategy::BusyPoll,
            ..Default::default()
        }
    }

    /// A watch that judges every step out of order (`--inject order-stuck`): its draws never
    /// help, so it falls back after [`FALLBACK_STEPS`] judged steps.
    pub fn stuck(mut self) -> YieldOrder {
        self.stuck = true;
        self
    }

    /// How the controller waits for its next Mode: `configured`, or `Event` once fallen back.
    pub fn wait(&self, configured: WaitStrategy) -> WaitStrategy {
        if self.fell_back {
            WaitStrategy::Event
        } else {
            configured
        }
    }

    /// The watch's state for `CommandMsg::order_flags`.
    pub fn flags(&self) -> u32 {
        use protocol::order_flags::{FELL_BACK, OUT_OF_ORDER};
        (if self.out_of_order_now {
            OUT_OF_ORDER
        } else {
            0
        }) | (if self.fell_back { FELL_BACK } else { 0 })
    }

    /// After sending Command k: `state_stamp_ns`, State k's stamp (carried in Mode k);
    /// `last_empty_poll_ns`, the last empty poll of the wait for Mode k
    /// (`Receiver::last_empty_poll_ns`); `period_ns`, the step's period in realtime (None:
    /// lockstep). Sleeps to draw the order again when it has been wrong for [`WRONG_STEPS`]
    /// steps, in realtime only with [`REDRAW_LEAD_NS`] left before the next step (State k's
    /// stamp plus one period). A step without a State (stamp 0: the supervisor's Mode for a
    /// lost State) is not judged. Off busy-poll it does nothing, not even read the clock.
    pub fn after_command(
        &mut self,
        state_stamp_ns: u64,
        last_empty_poll_ns: u64,
        period_ns: Option<u64>,
    ) -> OrderAction {
        if !self.enabled || state_stamp_ns == 0 {
            return OrderAction::None;
        }
        let time_left_ns = period_ns.map(|h| {
            state_stamp_ns
                .saturating_add(h)
                .saturating_sub(crate::clock::now_ns())
        });
        let wrong = self.stuck || out_of_order(state_stamp_ns, last_empty_poll_ns);
        let action = self.judge(wrong, time_left_ns);
        if action == OrderAction::Redrew {
            redraw();
        }
        action
    }

    /// Whether to draw the order again now (counts the step and the draw).
    pub fn verdict(&mut self, out_of_order: bool, time_left_ns: Option<u64>) -> bool {
        self.judge(out_of_order, time_left_ns) == OrderAction::Redrew
    }

    /// What to do after a step judged `out_of_order`: draw, give up (after [`FALLBACK_AFTER`]
    /// failed draws in a row, where the next draw would be), or nothing. Counts the step and
    /// the draw.
    pub fn judge(&mut self, out_of_order: bool, time_left_ns: Option<u64>) -> OrderAction {
        if !self.enabled {
            return OrderAction::None;
        }
        self.out_of_order_now = out_of_order;
        if !out_of_order {
            self.wrong_in_row = 0;
            self.right_in_row = self.right_in_row.saturating_add(1);
            if self.right_in_row >= RIGHT_STEPS {
                self.failed_redraws = 0;
            }
            return OrderAction::None;
        }
        self.steps_out_of_order += 1;
        self.right_in_row = 0;
        self.wrong_in_row = self.wrong_in_row.saturating_add(1);
        if self.wrong_in_row < self.spacing() {
            return OrderAction::None;
        }
        if self.failed_redraws >= FALLBACK_AFTER {
            self.enabled = false;
            self.fell_back = true;
            self.out_of_order_now = false;
            return OrderAction::FellBack;
        }
        if time_left_ns.is_some_and(|t| t < REDRAW_LEAD_NS) {
            return OrderAction::None;
        }
        self.failed_redraws = self.failed_redraws.saturating_add(1);
        self.redraws += 1;
        self.wrong_in_row = 0;
        OrderAction::Redrew
    }

    /// Steps out of order in a row before the next draw: [`WRONG_STEPS`] for the first
    /// [`FAST_REDRAWS`] draws, then doubling with each failed one up to [`MAX_SPACING`].
    pub fn spacing(&self) -> u32 {
        let doublings = self.failed_redraws.saturating_sub(FAST_REDRAWS - 1).min(16);
        (u64::from(WRONG_STEPS) << doublings).min(u64::from(MAX_SPACING)) as u32
    }
}

/// Draw the order again: yield once, so that the plant finishes its step (a controller that
/// wakes while the plant is still at work lands right after it, in the wrong order again), then
/// sleep [`REDRAW_SLEEP`] plus up to [`REDRAW_SPREAD_NS`] (from the clock's low bits), so that
/// the wake-up does not fall at the same point of the rotation every time.
fn redraw() {
    std::thread::yield_now();
    let spread = crate::clock::now_ns() % REDRAW_SPREAD_NS;
    std::thread::sleep(REDRAW_SLEEP + Duration::from_nanos(spread));
}

/// Step k ran out of the loop's order: the wait for Mode k found nothing after State k had gone
/// out (the controller ran before the supervisor had passed the step on).
pub fn out_of_order(state_stamp_ns: u64, last_empty_poll_ns: u64) -> bool {
    last_empty_poll_ns > state_stamp_ns
}

#[cfg(test)]
mod tests {
    use super::*;

    fn busy() -> YieldOrder {
        YieldOrder::new(WaitStrategy::BusyPoll)
    }

    #[test]
    fn a_step_is_out_of_order_when_mode_k_was_polled_for_after_state_k() {
        assert!(!out_of_order(1_000, 0), "no empty poll yet");
        assert!(!out_of_order(1_000, 999), "polled before State k went out");
        assert!(!out_of_order(1_000, 1_000));
        assert!(out_of_order(1_000, 1_001));
        // Off busy-poll, and for a step without a State, nothing is judged or slept.
        let mut o = YieldOrder::new(WaitStrategy::Event);
        o.after_command(1_000, 2_000, None);
        let mut b = busy();
        b.after_command(0, 2_000, None);
        assert_eq!((o.steps_out_of_order, b.steps_out_of_order), (0, 0));
        b.after_command(1_000, 2_000, None);
        assert_eq!(b.steps_out_of_order, 1);
    }

    #[test]
    fn only_busy_poll_is_watched() {
        for wait in [
            WaitStrategy::Event,
            WaitStrategy::SpinThenWait(Duration::from_micros(50)),
        ] {
            let mut o = YieldOrder::new(wait);
            for _ in 0..100 {
                assert!(!o.verdict(true, None));
            }
            assert_eq!((o.steps_out_of_order, o.redraws), (0, 0));
        }
    }

    #[test]
    fn the_order_is_drawn_again_after_wrong_steps_in_a_row() {
        let mut o = busy();
        for _ in 0..WRONG_STEPS - 1 {
            assert!(!o.verdict(true, None));
        }
        // A step in order breaks the row.
        assert!(!o.verdict(false, None));
        for _ in 0..WRONG_STEPS - 1 {
            assert!(!o.verdict(true, None));
        }
        assert!(o.verdict(true, None));
        assert_eq!(o.steps_out_of_order, 2 * u64::from(WRONG_STEPS) - 1);
        assert_eq!(o.redraws, 1);
        // The row starts again after a draw.
        for _ in 0..WRONG_STEPS - 1 {
            assert!(!o.verdict(true, None));
        }
        assert!(o.verdict(true, None));
    }

    #[test]
    fn a_realtime_draw_waits_for_time_to_spare() {
        let mut o = busy();
        for _ in 0..WRONG_STEPS - 1 {
            o.verdict(true, Some(1_000_000));
        }
        assert!(!o.verdict(true, Some(REDRAW_LEAD_NS - 1)));
        assert!(!o.verdict(true, Some(0)));
        assert!(o.verdict(true, Some(REDRAW_LEAD_NS)));
        // Failed draws do not raise the lead: at 10 kHz every draw fits.
        for _ in 0..FAST_REDRAWS - 2 {
            for _ in 0..WRONG_STEPS - 1 {
                assert!(!o.verdict(true, Some(REDRAW_LEAD_NS)));
            }
            assert!(o.verdict(true, Some(REDRAW_LEAD_NS)));
        }
    }

    #[test]
    fn draws_that_never_help_space_out_then_fall_back_and_a_success_brings_them_back() {
        let mut o = busy();
        let mut gaps = vec![];
        let mut since = 0;
        let mut fell_back_at = None;
        for step in 1..=20_000u64 {
            since += 1;
            match o.judge(true, None) {
                OrderAction::Redrew => {
                    gaps.push(since);
                    since = 0;
                }
                OrderAction::FellBack => fell_back_at = Some(step),
                OrderAction::None => {}
            }
        }
        let fast = FAST_REDRAWS as usize;
        assert_eq!(gaps.len(), FALLBACK_AFTER as usize);
        assert!(gaps[..fast].iter().all(|&g| g == WRONG_STEPS));
        assert_eq!(gaps[fast..], [8, 16, 32, 64]);
        // The fallback comes where draw FALLBACK_AFTER + 1 would have been (spacing 128).
        assert_eq!(FALLBACK_STEPS, 4 * 16 + 8 + 16 + 32 + 64 + 128);
        assert_eq!(fell_back_at, Some(FALLBACK_STEPS));
        assert!(o.fell_back && !o.out_of_order_now);
        assert_eq!(o.steps_out_of_order, FALLBACK_STEPS, "nothing judged after");
        assert_eq!(o.redraws, u64::from(FALLBACK_AFTER));
        assert_eq!(o.wait(WaitStrategy::BusyPoll), WaitStrategy::Event);
        assert_eq!(o.flags(), protocol::order_flags::FELL_BACK);

        // The stuck setting reaches the same step whatever the polls say.
        let mut s = busy().stuck();
        let mut steps = 0;
        while !s.fell_back {
            steps += 1;
            s.after_command(1_000, 0, None);
        }
        assert_eq!(steps, FALLBACK_STEPS);

        // Before the fallback, RIGHT_STEPS steps in order make the last draw a success and bring
        // the spacing back to the start.
        let mut o = busy();
        for _ in 0..4 * 16 + 8 + 16 + 32 {
            o.verdict(true, None);
        }
        assert_eq!(o.spacing(), 64);
        assert_eq!(o.flags(), protocol::order_flags::OUT_OF_ORDER);
        for _ in 0..RIGHT_STEPS - 1 {
            assert!(!o.verdict(false, None));
        }
        assert_eq!(o.spacing(), 64, "not yet a success");
        assert!(!o.verdict(false, None));
        assert_eq!(o.spacing(), WRONG_STEPS);
        assert_eq!(o.flags(), 0);
        assert!(!o.fell_back);

        // Failed draws interrupted by RIGHT_STEPS steps in order never space out.
        let mut o = busy();
        let mut draws = 0;
        for _ in 0..(3 * FAST_REDRAWS) {
            for _ in 0..WRONG_STEPS {
                draws += u32::from(o.verdict(true, None));
            }
            for _ in 0..RIGHT_STEPS {
                assert!(!o.verdict(false, None));
            }
        }
        assert_eq!(draws, 3 * FAST_REDRAWS);
        assert!(!o.fell_back);
    }
}
