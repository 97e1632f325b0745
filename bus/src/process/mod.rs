//! Process life: what every dfav process shares besides the transport. One job per module:
//!
//! - this module: the command line of a loop process ([`ProcessArgs`]), its timing mode, the
//!   fault-injection dropper and the one-line failure exit;
//! - [`life`]: signals, heartbeats, the watch of a peer, waiting for peers to be ready;
//! - [`rt`]: real-time options (core pinning, SCHED_FIFO, mlockall, PM QoS);
//! - [`gate`]: the start gate of a pre-started process (`--gate`);
//! - [`crate::yield_order`]: busy-poll on one shared core, kept in the loop's round-robin order.
//!
//! It uses the transport (`Bus`, `Sender`, `Receiver`) and never the other way round.

pub mod gate;
pub mod life;
pub mod rt;
pub mod yield_order;

pub use gate::*;
pub use life::*;
pub use rt::*;

use crate::WaitStrategy;
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

/// Timing mode (docs/architecture.md section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum TimingMode {
    /// The plant waits for Command k before integrating step k: deterministic.
    #[default]
    Lockstep,
    /// The plant steps on absolute deadlines t0 + k h; a late command is replaced by the last one.
    Realtime,
}

impl TimingMode {
    pub fn name(self) -> &'static str {
        match self {
            TimingMode::Lockstep => "lockstep",
            TimingMode::Realtime => "realtime",
        }
    }
}

/// Options common to the plant, supervisor, controller and viewer-bridge processes.
#[derive(Args, Clone, Debug)]
pub struct ProcessArgs {
    /// Run id: services are named dfav/<run-id>/...
    #[arg(long)]
    pub run_id: String,
    /// Scenario file (TOML; `dfav run` writes the resolved one into the run folder).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Timing mode.
    #[arg(long, value_enum, default_value_t = TimingMode::Lockstep)]
    pub mode: TimingMode,
    /// Control rate in Hz (default: the scenario's sim.rate).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Wait strategy: event, busy-poll, spin-then-wait[:MICROS].
    #[arg(long, default_value = "event", value_parser = WaitStrategy::parse)]
    pub wait: WaitStrategy,
    #[command(flatten)]
    pub rt: RtOptions,
    /// Exit when the launching process dies (set by `dfav run`).
    #[arg(long)]
    pub die_with_parent: bool,
    /// A wait for a peer longer than this (ms) checks the peer's liveness (iceoryx2 node state)
    /// and its heartbeat: a dead peer is detected within one such slice.
    #[arg(long, default_value_t = DEFAULT_LOCKSTEP_TIMEOUT_MS)]
    pub lockstep_timeout_ms: u64,
    /// Fault injection: drop every N-th message this process publishes on its main service
    /// (plant: state, supervisor: mode, controller: command). 0: never.
    #[arg(long, default_value_t = 0)]
    pub drop_every: u64,
    /// Pre-started (set by `dfav run --prestart`): join the bus and open the ports, then hold
    /// until the line `go` on stdin before reading the scenario and applying the real-time
    /// options; stdin ending without `go` ends the process with nothing run.
    #[arg(long)]
    pub gate: bool,
    /// With `--gate`: come back to the gate after each run that ended normally and hold for the
    /// next one, ports open (`dfav sweep`'s workers keep their processes so from point to
    /// point); each hold writes `held` on stdout.
    #[arg(long, requires = "gate")]
    pub resident: bool,
}

/// Realtime: how long the supervisor and the controller wait for their next message before they
/// check that the plant is still alive (in lockstep: `--lockstep-timeout-ms`, which also tells a
/// lost message from a slow one). Long on purpose, so that in a steady run the wait's timer is
/// never the core's next timer event: waking a receiver cancels its timer, and cancelling the
/// next event reprograms the core's timer device, a trip through the hypervisor on a VM. With the
/// controller's 2 ms and the supervisor's 3 periods, that cost 6-7 µs on the hop whose receiver
/// held the next timer (1 kHz spin-then-wait: Mode k stamp to the controller's return from
/// `select`, p50 15.9 against the raw chain relay's 8.2 µs; the relays waited 5 s). A dead peer is
/// still detected at once by the plant (its deadline) and the launcher; this only bounds how
/// long a supervisor or controller outlives a plant that died.
pub const REALTIME_LIVENESS_SLICE: Duration = Duration::from_millis(100);

/// `--lockstep-timeout-ms` unless given.
pub const DEFAULT_LOCKSTEP_TIMEOUT_MS: u64 = 2;

/// How long a wait for the upstream peer lasts before the peer's liveness is checked, in `mode`
/// with `--lockstep-timeout-ms` = `lockstep_timeout_ms` (the bench's chain relays use it too).
pub fn peer_wait_slice(mode: TimingMode, lockstep_timeout_ms: u64) -> Duration {
    match mode {
        TimingMode::Lockstep => Duration::from_millis(lockstep_timeout_ms.max(1)),
        TimingMode::Realtime => REALTIME_LIVENESS_SLICE,
    }
}

impl ProcessArgs {
    /// [`peer_wait_slice`] for this process.
    pub fn peer_wait_slice(&self) -> Duration {
        peer_wait_slice(self.mode, self.lockstep_timeout_ms)
    }
}

/// Fault injection at the publisher: drops every N-th message (counted from 1).
#[derive(Clone, Copy, Debug, Default)]
pub struct Dropper {
    every: u64,
    count: u64,
    pub dropped: u64,
}

impl Dropper {
    pub fn new(every: u64) -> Dropper {
        Dropper {
            every,
            ..Dropper::default()
        }
    }

    /// Call once per message: true if this one is to be dropped.
    pub fn drop_this(&mut self) -> bool {
        self.count += 1;
        let drop = self.every > 0 && self.count.is_multiple_of(self.every);
        self.dropped += u64::from(drop);
        drop
    }
}

/// Print a one-line error for `process` and return the exit code 1.
pub fn fail(process: &str, msg: impl std::fmt::Display) -> std::process::ExitCode {
    eprintln!("{process}: error: {msg}");
    std::process::ExitCode::from(1)
}

#[cfg(test)]
mod peer_wait_tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        common: ProcessArgs,
    }

    fn args(extra: &[&str]) -> ProcessArgs {
        let base = ["p", "--run-id", "r", "--scenario", "s.toml"];
        Cli::parse_from(base.iter().chain(extra)).common
    }

    #[test]
    fn realtime_waits_in_long_slices_lockstep_in_the_configured_ones() {
        let realtime = args(&["--mode", "realtime", "--lockstep-timeout-ms", "7"]);
        assert_eq!(realtime.peer_wait_slice(), REALTIME_LIVENESS_SLICE);
        // Longer than the slowest kernel tick (HZ = 100): with the tick running, the wait's timer
        // is never the core's next one.
        assert!(REALTIME_LIVENESS_SLICE >= Duration::from_millis(20));
        let lockstep = args(&["--mode", "lockstep", "--lockstep-timeout-ms", "7"]);
        assert_eq!(lockstep.peer_wait_slice(), Duration::from_millis(7));
        let zero = args(&["--lockstep-timeout-ms", "0"]);
        assert_eq!(zero.peer_wait_slice(), Duration::from_millis(1));
    }
}
