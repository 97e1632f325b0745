//! CLOCK_MONOTONIC time and absolute-deadline sleeping (clock_nanosleep with TIMER_ABSTIME).

use nix::sys::time::TimeSpec;
use nix::time::{clock_gettime, clock_nanosleep, ClockId, ClockNanosleepFlags};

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
