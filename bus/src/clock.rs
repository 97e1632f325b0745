//! CLOCK_MONOTONIC time and absolute-deadline sleeping (clock_nanosleep with TIMER_ABSTIME).

use nix::sys::time::TimeSpec;
use nix::time::{clock_getres, clock_gettime, clock_nanosleep, ClockId, ClockNanosleepFlags};

/// Ask for 1 ns timer slack for the calling thread (PR_SET_TIMERSLACK). A SCHED_OTHER thread's
/// default slack is 50 us: the kernel may fire its sleeps and timeouts that much late, on top of
/// the wake-up latency (SCHED_FIFO threads have none). `Bus::join` calls this, so every thread
/// that joins the bus paces and times out precisely. Returns whether the kernel accepted it.
pub fn precise_timers() -> bool {
    nix::sys::prctl::set_timerslack(1).is_ok()
}

/// CLOCK_MONOTONIC in nanoseconds.
pub fn now_ns() -> u64 {
    let ts = clock_gettime(ClockId::CLOCK_MONOTONIC).expect("CLOCK_MONOTONIC is always available");
    ts.tv_sec() as u64 * 1_000_000_000 + ts.tv_nsec() as u64
}

/// Sleep until the absolute CLOCK_MONOTONIC time `deadline_ns` (no drift: the deadline is absolute).
/// Interrupted sleeps resume.
pub fn sleep_until(deadline_ns: u64) {
    let ts = TimeSpec::new(
        (deadline_ns / 1_000_000_000) as i64,
        (deadline_ns % 1_000_000_000) as i64,
    );
    loop {
        match clock_nanosleep(
            ClockId::CLOCK_MONOTONIC,
            ClockNanosleepFlags::TIMER_ABSTIME,
            &ts,
        ) {
            Ok(_) => return,
            Err(nix::errno::Errno::EINTR) => continue,
            Err(_) => return,
        }
    }
}

/// Wait for a loop's deadline as its wait strategy waits for messages: busy-poll polls the clock
/// and yields the core between looks (no timer: a wake-up from one costs 15-25 µs on the 2-core
/// VM of docs/performance.md, and a poller that never sleeps keeps the core's round-robin in order, see
/// [`crate::yield_order`]); event and spin-then-wait sleep until it ([`sleep_until`]).
pub fn wait_until(deadline_ns: u64, wait: crate::WaitStrategy) {
    if wait == crate::WaitStrategy::BusyPoll {
        while now_ns() < deadline_ns {
            std::thread::yield_now();
        }
    } else {
        sleep_until(deadline_ns);
    }
}

/// Sleep until `deadline_ns - spin_ns`, then spin to the deadline (sharper wake-ups, costs CPU).
pub fn sleep_until_spin(deadline_ns: u64, spin_ns: u64) {
    if spin_ns > 0 && deadline_ns > spin_ns {
        sleep_until(deadline_ns - spin_ns);
        while now_ns() < deadline_ns {
            core::hint::spin_loop();
        }
    } else {
        sleep_until(deadline_ns);
    }
}

/// The kernel's scheduler tick: its period and the CLOCK_MONOTONIC time of one tick (ns). Found
/// by watching CLOCK_MONOTONIC_COARSE, which the kernel advances at each tick (its resolution is
/// the tick period); spins for up to two periods. None when the coarse clock's resolution is not
/// a tick (outside 1-10 ms) or it did not move.
pub fn kernel_tick() -> Option<(u64, u64)> {
    let to_ns = |ts: TimeSpec| ts.tv_sec() as u64 * 1_000_000_000 + ts.tv_nsec() as u64;
    let period = to_ns(clock_getres(ClockId::CLOCK_MONOTONIC_COARSE).ok()?);
    if !(1_000_000..=10_000_000).contains(&period) {
        return None;
    }
    let coarse = || {
        clock_gettime(ClockId::CLOCK_MONOTONIC_COARSE)
            .map(to_ns)
            .ok()
    };
    let first = coarse()?;
    let give_up = now_ns() + 2 * period;
    loop {
        let seen = coarse()?;
        let t = now_ns();
        if seen != first {
            return Some((period, t));
        }
        if t > give_up {
            return None;
        }
        core::hint::spin_loop();
    }
}

/// The first realtime deadline t0 >= `earliest_ns` of a loop with period `h_ns` that puts the
/// kernel's tick (`tick`: period, one tick time, from [`kernel_tick`]) three quarters into a
/// step, where the loop is idle, instead of wherever the start happened to fall. When the tick
/// period and h are multiples of one another every tick lands at the same point of a step, and a
/// tick (the timer interrupt, the scheduler tick, a VM's hypervisor exits) inside the loop's busy
/// part is most of a 10 kHz loop's p99, whether it falls there a coin toss of the start time
/// (docs/performance.md, "The kernel tick", has the measurements). Otherwise (or with no tick) t0 = `earliest_ns`.
pub fn tick_aligned_start(earliest_ns: u64, h_ns: u64, tick: Option<(u64, u64)>) -> u64 {
    let Some((tick_period, tick_at)) = tick else {
        return earliest_ns;
    };
    if h_ns == 0 || !(tick_period.is_multiple_of(h_ns) || h_ns.is_multiple_of(tick_period)) {
        return earliest_ns;
    }
    // Ticks fall every g into every step's grid; put one at 3/4 g after a deadline.
    let g = h_ns.min(tick_period);
    let want = (tick_at % g + g - (3 * g / 4) % g) % g;
    let have = earliest_ns % g;
    earliest_ns + (want + g - have) % g
}

/// The first deadline of a realtime loop with period `h_ns`: two periods from now, moved so that
/// the kernel's tick falls where the loop is idle ([`tick_aligned_start`]). The tick is found
/// first (that spins up to two tick periods), so "now" is after it.
pub fn first_realtime_deadline(h_ns: u64) -> u64 {
    let tick = kernel_tick();
    tick_aligned_start(now_ns() + 2 * h_ns, h_ns, tick)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_aligned_start_puts_every_tick_three_quarters_into_a_step() {
        let tick = Some((4_000_000, 1_000_123_456));
        for h in [100_000u64, 250_000, 1_000_000, 4_000_000, 8_000_000] {
            for earliest in [5_000_000_000u64, 5_000_012_345, 7_777_777_777] {
                let t0 = tick_aligned_start(earliest, h, tick);
                let g = h.min(4_000_000);
                assert!(t0 >= earliest && t0 < earliest + g, "h {h}: {t0}");
                // Some tick (1_000_123_456 + n * 4 ms) lands 3/4 g after a deadline t0 + k h.
                let phase = (1_000_123_456 + 1_000_000 * 4_000_000 - t0) % g;
                assert_eq!(phase, 3 * g / 4, "h {h}, earliest {earliest}");
            }
        }
        // Incommensurate periods, or no tick: start as asked.
        assert_eq!(
            tick_aligned_start(5_000_000_000, 300_000, tick),
            5_000_000_000
        );
        assert_eq!(
            tick_aligned_start(5_000_000_000, 100_000, None),
            5_000_000_000
        );
    }

    #[test]
    fn the_kernel_tick_is_found_where_there_is_one() {
        // Linux with a periodic or idle-nohz tick: the coarse clock moves within two periods.
        let Some((period, at)) = kernel_tick() else {
            panic!("no kernel tick found (CLOCK_MONOTONIC_COARSE did not move)");
        };
        assert!((1_000_000..=10_000_000).contains(&period), "{period}");
        assert!(at <= now_ns());
        // The first deadline is found after the tick is: never in the past.
        let before = now_ns();
        let t0 = first_realtime_deadline(100_000);
        assert!(t0 > before + 200_000 && t0 > now_ns(), "{t0}");
    }
}
