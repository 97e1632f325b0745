//! `dfav bench` and its hidden `dfav chain-node` as command lines (clap): each parsed into the
//! options of dfav-bench, which measures.

use bus::process::RtOptions;
use bus::WaitStrategy;
use clap::Args;
use dfav_bench::{BenchError, BenchOptions, ChainOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Clone, Debug)]
pub struct BenchArgs {
    /// Seconds per realtime measurement of the matrix (rates x wait strategies).
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Seconds of the long realtime 1 kHz run of the first wait strategy, with a cyclictest of
    /// the same length right before it: the 1 kHz jitter and miss targets are judged on it
    /// (0 skips it, and they are judged on the matrix's shorter runs).
    #[arg(long, default_value_t = 60.0)]
    pub long_duration: f64,
    /// Rates of the realtime closed loop (Hz).
    #[arg(long, value_delimiter = ',', default_value = "1000,10000")]
    pub rates: Vec<f64>,
    /// Wait strategies to compare.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "event,spin-then-wait:50,busy-poll"
    )]
    pub waits: Vec<String>,
    /// Steps of each lockstep throughput run.
    #[arg(long, default_value_t = 20_000)]
    pub lockstep_steps: u64,
    /// Repeat each measurement this many times, the floor and the loop taking turns to go
    /// first; the table shows medians.
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// CPU placement: `auto` (per wait strategy, see docs/performance.md), `none`, or a fixed
    /// `plant=0,supervisor=1,controller=1` for every strategy.
    #[arg(long, default_value = "auto")]
    pub placement: String,
    /// SCHED_FIFO priority of the loop processes and of cyclictest (0: none). Not applied to
    /// busy-poll, whose pollers would starve the launcher's recorder.
    #[arg(long, default_value_t = 80)]
    pub fifo: i32,
    /// Do not lock memory (mlockall) in the loop processes and cyclictest.
    #[arg(long)]
    pub no_mlock: bool,
    /// CPU idle PM QoS held during every realtime measurement (loop, raw chain and cyclictest
    /// alike): `auto` = keep the cores the loop is pinned to out of halt, `off`, `all` (every
    /// core, /dev/cpu_dma_latency 0: cyclictest's own default), or cores such as `1`.
    #[arg(long, value_name = "auto|off|all|CORES", default_value = "auto", value_parser = dfav_run::pmqos::parse_pm_qos)]
    pub pm_qos: dfav_run::pmqos::PmQos,
    /// Seconds of the memory run (realtime 1 kHz, event, with the viewer-bridge saving a
    /// recording); 0 skips it.
    #[arg(long, default_value_t = 60.0)]
    pub memory_duration: f64,
    /// Give the raw chain the recorder's reads too: the source republishes each step on the log
    /// services once it has Command k, as the plant does, and an observer process on the
    /// launcher's core polls them as `dfav run`'s recorder does (every 1 ms, never listening).
    /// The floor is then the chain with a run's fan-out, and loop/floor what the three processes'
    /// own work adds; without it (the default) the floor is the bare three-process chain.
    #[arg(long)]
    pub floor_observer: bool,
    /// Also measure the Python controller seat (examples/python/hover.py, `dfav run --external
    /// controller`) against the built-in controller at 1 kHz realtime, with this Python (the
    /// venv's of scripts/setup-venv.sh when no path is given).
    #[arg(long, value_name = "PYTHON", num_args = 0..=1, default_missing_value = ".venv/bin/python")]
    pub python_seat: Option<PathBuf>,
    /// Only the controller's seat over zenoh on loopback (realtime 1 kHz): the loop beside the
    /// local one and beside a raw zenoh round trip of the same payloads (docs/remote.md).
    #[arg(long)]
    pub remote: bool,
    /// Write the whole table as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Folder for the latency plots (PNG exceedance curves per rate and wait strategy; default:
    /// a new runs/bench-TIMESTAMP folder).
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

impl From<BenchArgs> for BenchOptions {
    fn from(a: BenchArgs) -> BenchOptions {
        BenchOptions {
            duration: a.duration,
            long_duration: a.long_duration,
            rates: a.rates,
            waits: a.waits,
            lockstep_steps: a.lockstep_steps,
            repeat: a.repeat,
            placement: a.placement,
            fifo: a.fifo,
            no_mlock: a.no_mlock,
            pm_qos: a.pm_qos,
            memory_duration: a.memory_duration,
            floor_observer: a.floor_observer,
            python_seat: a.python_seat,
            remote: a.remote,
            json: a.json,
            plot: a.plot,
        }
    }
}

/// Hidden helper: one process of the raw floor chain.
#[derive(Args, Clone, Debug)]
pub struct ChainArgs {
    #[arg(long)]
    pub run_id: String,
    /// source | relay-state | relay-mode
    #[arg(long)]
    pub role: String,
    #[arg(long, value_parser = WaitStrategy::parse, default_value = "event")]
    pub wait: WaitStrategy,
    /// Pacing rate (Hz) of the source; ignored with --lockstep.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    #[arg(long, default_value_t = 10000)]
    pub steps: u64,
    /// Unpaced: the source sends State k+1 as soon as Command k arrives.
    #[arg(long)]
    pub lockstep: bool,
    /// Source: republish each step on the log services once Command k is in (as the plant).
    #[arg(long)]
    pub log: bool,
    #[command(flatten)]
    pub rt: RtOptions,
}

impl From<ChainArgs> for ChainOptions {
    fn from(a: ChainArgs) -> ChainOptions {
        ChainOptions {
            run_id: a.run_id,
            role: a.role,
            wait: a.wait,
            rate: a.rate,
            steps: a.steps,
            lockstep: a.lockstep,
            log: a.log,
            rt: a.rt,
        }
    }
}

/// `dfav bench ...`.
pub fn bench(a: BenchArgs) -> Result<ExitCode, BenchError> {
    dfav_bench::bench(a.into())
}

/// `dfav chain-node ...` (started by the bench).
pub fn chain_node(a: ChainArgs) -> Result<ExitCode, BenchError> {
    dfav_bench::chain_node(a.into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        a: BenchArgs,
    }

    #[test]
    fn the_command_lines_defaults_are_the_librarys() {
        let a: BenchOptions = Cli::parse_from(["bench"]).a.into();
        assert_eq!(a, BenchOptions::default());
    }
}
