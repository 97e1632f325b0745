//! `--wait auto` (the default of `dfav run`): the wait strategy a run gets, chosen from its
//! timing mode, its rate, the machine's cores and the loop's placement by a rule from figures
//! measured with `dfav bench` (docs/performance.md, "Wait strategy by rate and mode"). Pure: the
//! caller passes the machine (cores, how busy the loop's core is) and the placement in;
//! [`sample_core_busy`] is the one function here that reads /proc.
//!
//! - **Realtime**: events while the period leaves [`EVENT_ROOM`] times the event chain's
//!   closed-loop p99 ([`EVENT_LOOP_P99_US`]); above that rate ([`event_crossover_hz`]), busy-poll
//!   with the plant, the supervisor and the controller on one core (the placement the bench
//!   measures it with), as long as there is a second core for the launcher and the loop's core
//!   is not busy with other work ([`BUSY_LIMIT`]): a busy-poller yields the core at every empty
//!   poll, and with other runnable work there a yield gives it away for a whole time slice.
//! - **Lockstep**: the fastest, busy-poll on one core beside the launcher's (bench, lockstep
//!   throughput: event 29 k, spin-then-wait 61 k, busy-poll 86 k steps/s), else events.

pub use crate::pin::LoopPlacement;
use crate::value::ValueError;
use bus::process::TimingMode;
use bus::WaitStrategy;

/// The event chain's closed-loop p99 (State k published → Command k received, µs) that the
/// realtime rule budgets for: the worst of the event loop's medians measured on the 2-core VM
/// (`dfav bench`: 57–77 µs at 1 and 10 kHz with `--rt`'s placement; three 10 s runs at 10 kHz
/// 82–101 µs).
pub const EVENT_LOOP_P99_US: f64 = 100.0;
/// How many times the event chain's p99 a period must hold for events to be chosen: the room
/// for the plant's wake-up jitter (cyclictest p99.9 51–248 µs here), a stall's catch-up steps
/// (about 60 µs each) and the loop's own work.
pub const EVENT_ROOM: f64 = 5.0;

/// Busy-poll only while other work used at most this share of the loop's core just before the
/// run (sampled over [`BUSY_SAMPLE`]). Measured with 5–6 compilers on the 2-core VM (load
/// average 30, both cores 100 % busy): hover-step lockstep, debug build, pinned to core 1,
/// event 204–220 steps/s, busy-poll 46–117.
pub const BUSY_LIMIT: f64 = 0.5;
/// How long [`sample_core_busy`] watches the core (10 ticks of a 250 Hz kernel).
pub const BUSY_SAMPLE: std::time::Duration = std::time::Duration::from_millis(40);

/// What the rule needs of the machine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Machine {
    /// How many CPUs the run may use (its affinity mask).
    pub cores: usize,
    /// The lowest and the highest of those CPUs: the launcher's and the loop's under
    /// busy-poll. In a cpuset such as {6, 7} (a Slurm task, a Kubernetes pod) they are 6 and 7,
    /// not 0 and 1.
    pub first_cpu: usize,
    pub last_cpu: usize,
    /// The share of the loop's core (the pinned one, else the last) that other work used just
    /// before the run, 0–1 (None: not known, taken as idle).
    pub loop_core_busy: Option<f64>,
}

impl Machine {
    /// The machine of `cpus` (lowest first, not empty: [`bus::process::allowed_cpus`]), its
    /// load not yet known.
    pub fn of(cpus: &[usize]) -> Machine {
        Machine {
            cores: cpus.len().max(1),
            first_cpu: cpus.first().copied().unwrap_or(0),
            last_cpu: cpus.last().copied().unwrap_or(0),
            loop_core_busy: None,
        }
    }

    /// The machine this process runs on ([`bus::process::allowed_cpus`]).
    pub fn this_process() -> Machine {
        Machine::of(&bus::process::allowed_cpus())
    }

    /// `--pin` of busy-poll's placement: the loop on the last CPU, the launcher and the bridge
    /// on the first.
    pub fn busy_poll_pin(&self) -> String {
        let (first, last) = (self.first_cpu, self.last_cpu);
        crate::pin::Pinning::of(&[
            ("plant", last),
            ("supervisor", last),
            ("controller", last),
            ("launcher", first),
            ("viewer-bridge", first),
        ])
        .to_string()
    }
}

/// The share of `cpu`'s time spent busy (not idle, not waiting for I/O) over `over`, from
/// /proc/stat (None if it cannot be read).
pub fn sample_core_busy(cpu: usize, over: std::time::Duration) -> Option<f64> {
    let read = || -> Option<(u64, u64)> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let name = format!("cpu{cpu}");
        let line = stat
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name.as_str()))?;
        let v: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .filter_map(|x| x.parse().ok())
            .collect();
        let total: u64 = v.iter().take(8).sum();
        let idle = v.get(3)? + v.get(4)?;
        Some((total, idle))
    };
    let (t0, i0) = read()?;
    std::thread::sleep(over);
    let (t1, i1) = read()?;
    let dt = t1.checked_sub(t0)?;
    (dt > 0).then(|| 1.0 - (i1.saturating_sub(i0)) as f64 / dt as f64)
}

/// The core the loop runs busy-poll on at `placement`: its pinned core, else the last.
pub fn busy_poll_core(placement: LoopPlacement, machine: &Machine) -> usize {
    match placement {
        LoopPlacement::OneCore(c) => c,
        _ => machine.last_cpu,
    }
}

/// The highest rate at which the rule chooses events for an event chain of p99 `loop_p99_us`.
pub fn event_crossover_hz(loop_p99_us: f64) -> f64 {
    1e6 / (EVENT_ROOM * loop_p99_us)
}

/// What `--wait` asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaitRequest {
    Auto,
    Fixed(WaitStrategy),
}

impl WaitRequest {
    /// `auto`, or a strategy as `WaitStrategy::parse` reads it.
    pub fn parse(s: &str) -> Result<WaitRequest, ValueError> {
        if s == "auto" {
            return Ok(WaitRequest::Auto);
        }
        WaitStrategy::parse(s)
            .map(WaitRequest::Fixed)
            .map_err(|e| ValueError(format!("{e} (or auto)")))
    }

    pub fn name(&self) -> String {
        match self {
            WaitRequest::Auto => "auto".into(),
            WaitRequest::Fixed(w) => w.name(),
        }
    }
}

/// The strategy a run gets, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct WaitChoice {
    pub requested: WaitRequest,
    pub chosen: WaitStrategy,
    pub reason: String,
    /// Busy-poll chosen for an unpinned loop: the placement it holds with
    /// (`plant=N,supervisor=N,controller=N,launcher=F,viewer-bridge=F`, N the last allowed CPU,
    /// F the first: [`Machine::busy_poll_pin`]).
    pub pin: Option<String>,
}

impl WaitChoice {
    /// `--wait` given: no choice to make.
    pub fn fixed(w: WaitStrategy) -> WaitChoice {
        WaitChoice {
            requested: WaitRequest::Fixed(w),
            chosen: w,
            reason: "given with --wait".into(),
            pin: None,
        }
    }

    /// report.json `timing.wait`.
    /// report.json `timing.wait`.
    pub fn report(&self) -> dfav_report::WaitChoice {
        dfav_report::WaitChoice {
            requested: self.requested.name(),
            chosen: self.chosen.name(),
            reason: self.reason.clone(),
            pin: self.pin.clone(),
        }
    }
}

/// The strategy for `request` in `mode` at `rate_hz` on `machine` with the loop at `placement`,
/// budgeting for an event chain of closed-loop p99 `event_loop_p99_us` ([`EVENT_LOOP_P99_US`]
/// unless measured).
pub fn choose_wait(
    request: WaitRequest,
    mode: TimingMode,
    rate_hz: f64,
    machine: Machine,
    placement: LoopPlacement,
    event_loop_p99_us: f64,
) -> WaitChoice {
    let cores = machine.cores;
    if let WaitRequest::Fixed(w) = request {
        return WaitChoice::fixed(w);
    }
    let choice = |chosen: WaitStrategy, reason: String, pin: Option<String>| WaitChoice {
        requested: request,
        chosen,
        reason,
        pin,
    };
    let period_us = 1e6 / rate_hz;
    let room_us = EVENT_ROOM * event_loop_p99_us;
    if mode == TimingMode::Realtime && period_us >= room_us {
        return choice(
            WaitStrategy::Event,
            format!(
                "realtime at {rate_hz} Hz: the period ({period_us:.0} µs) holds {EVENT_ROOM} x the event chain's closed-loop p99 ({event_loop_p99_us:.0} µs), events up to {:.0} Hz",
                event_crossover_hz(event_loop_p99_us)
            ),
            None,
        );
    }
    let why = match mode {
        TimingMode::Realtime => format!(
            "realtime at {rate_hz} Hz: the period ({period_us:.0} µs) is under {EVENT_ROOM} x the event chain's closed-loop p99 ({event_loop_p99_us:.0} µs; events up to {:.0} Hz)",
            event_crossover_hz(event_loop_p99_us)
        ),
        TimingMode::Lockstep => "lockstep: the fastest strategy".to_string(),
    };
    if cores < 2 {
        return choice(
            WaitStrategy::Event,
            format!("{why}, but busy-poll needs a second core for the launcher and this run may use {cores} CPU(s): events"),
            None,
        );
    }
    let (first, last) = (machine.first_cpu, machine.last_cpu);
    let core = busy_poll_core(placement, &machine);
    if let Some(busy) = machine.loop_core_busy.filter(|&b| b > BUSY_LIMIT) {
        if placement != LoopPlacement::Split {
            return choice(
                WaitStrategy::Event,
                format!("{why}, but core {core} was {:.0} % busy with other work (busy-poll's yields would hand it over; limit {:.0} %): events", 100.0 * busy, 100.0 * BUSY_LIMIT),
                None,
            );
        }
    }
    match placement {
        LoopPlacement::Unpinned => choice(
            WaitStrategy::BusyPoll,
            format!("{why}: busy-poll, with the plant, supervisor and controller on core {last} and the launcher on core {first}"),
            Some(machine.busy_poll_pin()),
        ),
        LoopPlacement::OneCore(c) => choice(
            WaitStrategy::BusyPoll,
            format!("{why}: busy-poll, the loop pinned to core {c}"),
            None,
        ),
        LoopPlacement::Split => choice(
            WaitStrategy::Event,
            format!("{why}, but --pin splits the plant, supervisor and controller (busy-poll holds only with the three on one core): events"),
            None,
        ),
    }
}

/// SCHED_FIFO does not suit `wait` at `rate_hz`: why (`dfav run --rt` and `dfav bench` leave it
/// out then). A FIFO busy-poller starves whatever shares its core (the launcher's recorder, its
/// peers beyond the round-robin); spinning over half a core under SCHED_FIFO runs into RT
/// throttling (`sched_rt_runtime_us`), which stalls the loop.
pub fn fifo_unsuitable(wait: WaitStrategy, rate_hz: f64) -> Option<String> {
    match wait {
        WaitStrategy::BusyPoll => {
            Some("busy-poll: SCHED_FIFO pollers would starve what shares their core".into())
        }
        WaitStrategy::SpinThenWait(d) if 3.0 * d.as_secs_f64() * rate_hz > 0.5 => Some(format!(
            "{} at {rate_hz} Hz: the spinning would keep the loop's core over {:.0} % busy under SCHED_FIFO (RT throttling would stall the loop)",
            wait.name(),
            (300.0 * d.as_secs_f64() * rate_hz).min(100.0)
        )),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    const RT: TimingMode = TimingMode::Realtime;
    const LS: TimingMode = TimingMode::Lockstep;

    fn idle(cores: usize) -> Machine {
        Machine {
            loop_core_busy: Some(0.05),
            ..Machine::of(&(0..cores).collect::<Vec<_>>())
        }
    }

    fn auto(mode: TimingMode, rate: f64, cores: usize, placement: LoopPlacement) -> WaitChoice {
        auto_on(mode, rate, idle(cores), placement)
    }

    /// `--wait auto` on `machine`.
    fn auto_on(
        mode: TimingMode,
        rate: f64,
        machine: Machine,
        placement: LoopPlacement,
    ) -> WaitChoice {
        choose_wait(
            WaitRequest::Auto,
            mode,
            rate,
            machine,
            placement,
            EVENT_LOOP_P99_US,
        )
    }

    #[test]
    fn realtime_uses_events_up_to_the_crossover_and_busy_poll_above() {
        assert_eq!(event_crossover_hz(EVENT_LOOP_P99_US), 2000.0);
        for rate in [100.0, 500.0, 1000.0, 2000.0] {
            let c = auto(RT, rate, 2, LoopPlacement::OneCore(1));
            assert_eq!(c.chosen, WaitStrategy::Event, "{rate} Hz: {}", c.reason);
            assert!(c.pin.is_none());
        }
        for rate in [2001.0, 5000.0, 10000.0, 20000.0] {
            let c = auto(RT, rate, 2, LoopPlacement::OneCore(1));
            assert_eq!(c.chosen, WaitStrategy::BusyPoll, "{rate} Hz: {}", c.reason);
            assert!(c.reason.contains("core 1"), "{}", c.reason);
        }
        // A slower measured event chain moves the crossover down.
        let c = choose_wait(
            WaitRequest::Auto,
            RT,
            1000.0,
            idle(2),
            LoopPlacement::OneCore(1),
            250.0,
        );
        assert_eq!(c.chosen, WaitStrategy::BusyPoll, "{}", c.reason);
        assert_eq!(event_crossover_hz(250.0), 800.0);
    }

    #[test]
    fn lockstep_uses_busy_poll_on_one_core() {
        for rate in [100.0, 1000.0, 10000.0] {
            let c = auto(LS, rate, 2, LoopPlacement::OneCore(1));
            assert_eq!(c.chosen, WaitStrategy::BusyPoll);
            assert!(c.reason.starts_with("lockstep"), "{}", c.reason);
        }
    }

    #[test]
    fn busy_poll_brings_its_placement_to_an_unpinned_loop() {
        for mode in [RT, LS] {
            let c = auto(mode, 10000.0, 4, LoopPlacement::Unpinned);
            assert_eq!(c.chosen, WaitStrategy::BusyPoll);
            assert_eq!(
                c.pin.as_deref(),
                Some("plant=3,supervisor=3,controller=3,launcher=0,viewer-bridge=0")
            );
        }
    }

    #[test]
    fn without_a_core_for_busy_poll_it_is_events() {
        for mode in [RT, LS] {
            let one = auto(mode, 10000.0, 1, LoopPlacement::Unpinned);
            assert_eq!(one.chosen, WaitStrategy::Event);
            assert!(one.reason.contains("may use 1 CPU(s)"), "{}", one.reason);
            let split = auto(mode, 10000.0, 2, LoopPlacement::Split);
            assert_eq!(split.chosen, WaitStrategy::Event);
            assert!(split.reason.contains("--pin"), "{}", split.reason);
            assert!(one.pin.is_none() && split.pin.is_none());
        }
    }

    #[test]
    fn a_given_strategy_is_kept() {
        let w = WaitStrategy::SpinThenWait(Duration::from_micros(20));
        let c = choose_wait(
            WaitRequest::Fixed(w),
            RT,
            10000.0,
            idle(1),
            LoopPlacement::Split,
            EVENT_LOOP_P99_US,
        );
        assert_eq!((c.chosen, &c.pin), (w, &None));
        assert_eq!(c.report().requested, "spin-then-wait:20");
        assert_eq!(WaitRequest::parse("auto"), Ok(WaitRequest::Auto));
        assert_eq!(
            WaitRequest::parse("busy-poll"),
            Ok(WaitRequest::Fixed(WaitStrategy::BusyPoll))
        );
        assert!(WaitRequest::parse("fast").unwrap_err().contains("or auto"));
    }

    #[test]
    fn a_core_busy_with_other_work_gets_events() {
        for mode in [RT, LS] {
            let busy = Machine {
                loop_core_busy: Some(BUSY_LIMIT + 0.01),
                ..Machine::of(&[0, 1])
            };
            let c = choose_wait(
                WaitRequest::Auto,
                mode,
                10000.0,
                busy,
                LoopPlacement::OneCore(1),
                EVENT_LOOP_P99_US,
            );
            assert_eq!(c.chosen, WaitStrategy::Event);
            assert!(c.reason.contains("core 1 was 51 % busy"), "{}", c.reason);
            let unknown = Machine::of(&[0, 1]);
            let c = choose_wait(
                WaitRequest::Auto,
                mode,
                10000.0,
                unknown,
                LoopPlacement::Unpinned,
                EVENT_LOOP_P99_US,
            );
            assert_eq!(c.chosen, WaitStrategy::BusyPoll, "unknown: taken as idle");
        }
        let four = Machine::of(&[0, 1, 2, 3]);
        assert_eq!(busy_poll_core(LoopPlacement::Unpinned, &four), 3);
        assert_eq!(busy_poll_core(LoopPlacement::OneCore(2), &four), 2);
    }

    #[test]
    fn busy_poll_is_placed_on_the_cpus_the_run_may_use() {
        // A cpuset of CPUs 6 and 7 (a Slurm task, a Kubernetes pod): the loop on 7, the
        // launcher on 6, never on CPUs outside the set.
        let task = Machine::of(&[6, 7]);
        assert_eq!((task.cores, task.first_cpu, task.last_cpu), (2, 6, 7));
        let c = auto_on(LS, 1000.0, task, LoopPlacement::Unpinned);
        assert_eq!(c.chosen, WaitStrategy::BusyPoll, "{}", c.reason);
        assert_eq!(
            c.pin.as_deref(),
            Some("plant=7,supervisor=7,controller=7,launcher=6,viewer-bridge=6")
        );
        assert!(
            c.reason.contains("on core 7 and the launcher on core 6"),
            "{}",
            c.reason
        );
        assert_eq!(busy_poll_core(LoopPlacement::Unpinned, &task), 7);
        // One allowed CPU, whatever its number: no second core for the launcher.
        let one = Machine::of(&[5]);
        assert_eq!((one.cores, one.first_cpu, one.last_cpu), (1, 5, 5));
        let c = auto_on(LS, 1000.0, one, LoopPlacement::Unpinned);
        assert_eq!(c.chosen, WaitStrategy::Event, "{}", c.reason);
    }

    #[test]
    fn placement_of_the_three_pins() {
        assert_eq!(LoopPlacement::of(None, None, None), LoopPlacement::Unpinned);
        assert_eq!(
            LoopPlacement::of(Some(1), Some(1), Some(1)),
            LoopPlacement::OneCore(1)
        );
        assert_eq!(
            LoopPlacement::of(Some(0), Some(1), Some(1)),
            LoopPlacement::Split
        );
        assert_eq!(LoopPlacement::of(Some(1), None, None), LoopPlacement::Split);
    }

    #[test]
    fn fifo_is_left_out_for_pollers_and_wide_spins() {
        assert!(fifo_unsuitable(WaitStrategy::BusyPoll, 1000.0).is_some());
        assert!(fifo_unsuitable(WaitStrategy::Event, 10000.0).is_none());
        let spin = WaitStrategy::SpinThenWait(Duration::from_micros(50));
        assert!(fifo_unsuitable(spin, 1000.0).is_none(), "15 % of a core");
        assert!(fifo_unsuitable(spin, 10000.0).is_some(), "150 % of a core");
    }
}
