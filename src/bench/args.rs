//! The command-line options of `dfav bench`.

use clap::Args;
use std::path::PathBuf;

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
