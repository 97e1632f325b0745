//! The options of `dfav bench`, plain data: the binary's command line (src/bench.rs, clap)
//! fills them field for field, with the same defaults as [`BenchOptions::default`].

use dfav_run::pmqos::PmQos;
use std::path::PathBuf;

/// What `dfav bench` measures and how (each field is the flag of the same name; the binary's
/// `--help` says what each does).
#[derive(Clone, Debug, PartialEq)]
pub struct BenchOptions {
    /// Seconds per realtime measurement of the matrix (rates x wait strategies).
    pub duration: f64,
    /// Seconds of the long realtime 1 kHz run of the first wait strategy (0 skips it).
    pub long_duration: f64,
    /// Rates of the realtime closed loop (Hz).
    pub rates: Vec<f64>,
    /// Wait strategies to compare (`auto` resolved as `dfav run` resolves it).
    pub waits: Vec<String>,
    /// Steps of each lockstep throughput run.
    pub lockstep_steps: u64,
    /// Each measurement this many times, the floor and the loop taking turns to go first.
    pub repeat: usize,
    /// CPU placement: `auto`, `none`, or a fixed `plant=0,supervisor=1,controller=1`.
    pub placement: String,
    /// SCHED_FIFO priority of the loop processes and of cyclictest (0: none).
    pub fifo: i32,
    /// Do not lock memory (mlockall) in the loop processes and cyclictest.
    pub no_mlock: bool,
    /// CPU idle PM QoS held during every realtime measurement.
    pub pm_qos: PmQos,
    /// Seconds of the memory run (0 skips it).
    pub memory_duration: f64,
    /// Give the raw chain the recorder's reads too (an observer process).
    pub floor_observer: bool,
    /// Also measure the Python controller seat, with this Python.
    pub python_seat: Option<PathBuf>,
    /// Only the controller's seat over zenoh on loopback.
    pub remote: bool,
    /// Write the whole table as JSON to this file.
    pub json: Option<PathBuf>,
    /// Folder for the latency plots (default: a new runs/bench-TIMESTAMP folder).
    pub plot: Option<PathBuf>,
}

impl Default for BenchOptions {
    /// The defaults of `dfav bench` (the binary's clap defaults are checked against these).
    fn default() -> BenchOptions {
        BenchOptions {
            duration: 10.0,
            long_duration: 60.0,
            rates: vec![1000.0, 10000.0],
            waits: ["event", "spin-then-wait:50", "busy-poll"]
                .map(String::from)
                .to_vec(),
            lockstep_steps: 20_000,
            repeat: 5,
            placement: "auto".into(),
            fifo: 80,
            no_mlock: false,
            pm_qos: PmQos::Auto,
            memory_duration: 60.0,
            floor_observer: false,
            python_seat: None,
            remote: false,
            json: None,
            plot: None,
        }
    }
}
