//! `dfav bench` as a library: the transport floor, the full closed loop and lockstep throughput,
//! side by side, with cyclictest's OS wake-up jitter at the same rate, peak RSS per process and
//! whether each real-time option (pinning, SCHED_FIFO, mlockall) took effect.
//!
//! The floor is a chain with the same hops between the same number of processes as a run
//! (source -> relay -> relay -> source, i.e. plant -> supervisor -> controller -> plant), the same
//! services and subscribers (the Mode relay, like the controller, also reads State k), the same
//! payload types, wait strategy, placement and real-time options, paced at the same rate on
//! absolute deadlines, with no physics. Every figure is the median of `--repeat` runs; each floor
//! run is paired with a loop run, the two taking turns to go first.
//!
//! The library runs inside the `dfav` binary: it starts that binary again (its running
//! executable) for the raw chain's nodes (`dfav chain-node`, [`chain_node`]), the loop runs
//! (`dfav run`) and, with `--remote`, `dfav attach`. The binary parses the command line into
//! [`BenchOptions`] and [`ChainOptions`] (src/bench.rs); errors are [`BenchError`].
//!
//! Each submodule uses only those listed before it here: `error` ([`BenchError`]), `args` (the
//! options), `values` (JSON figures), `procfs` (the /proc sampler), `chain` (the raw chain's
//! processes), `setup` (a wait strategy's placement and real-time options), `cyclictest` (its
//! driver), `launch` (one raw chain or full loop run), `options` (which options took effect),
//! `measure` (a realtime comparison), `targets` (the judged targets), `auto` (`--wait auto`: its
//! resolution, measured crossover and the defaults' targets) and `table` (the printed table);
//! `exceedance` (latency distributions as exceedance curves) is used by `chain`, `cyclictest` and
//! `launch`, `progress` (a line per measurement with the time left) and `plot` (the PNGs drawn
//! from the table) only by this entry, which runs the sequence of measurements.

mod args;
mod auto;
mod chain;
mod cyclictest;
mod error;
mod exceedance;
mod launch;
mod measure;
mod options;
mod plot;
mod procfs;
mod progress;
mod python_seat;
mod remote;
mod setup;
mod table;
mod targets;
mod values;

pub use args::BenchOptions;
pub use chain::{chain_node, ChainOptions};
pub use error::BenchError;

use bus::process::TimingMode;
use cyclictest::cyclictest_for;
use launch::{full_loop, raw_chain};
use measure::measure_realtime;
use procfs::{Peaks, ProcSeen};
use progress::BenchProgress;
use serde_json::{json, Map, Value};
use setup::Setup;
use std::process::ExitCode;
use table::print_table;
use targets::evaluate_targets;
use values::{finite, med, num};

pub fn bench(a: BenchOptions) -> Result<ExitCode, BenchError> {
    if a.remote {
        return remote::bench_remote(&a);
    }
    let repeat = a.repeat.max(1);
    let setups_in = |rate: f64, mode: TimingMode| {
        a.waits
            .iter()
            .map(|w| Setup::new(&a, w, rate, mode))
            .collect::<Result<Vec<_>, _>>()
    };
    let setups_at = |rate: f64| setups_in(rate, TimingMode::Realtime);
    let lockstep_setups = setups_in(1000.0, TimingMode::Lockstep)?;
    println!(
        "dfav bench: {} s per realtime measurement, median of {repeat}; release build recommended",
        a.duration
    );
    let mut progress = BenchProgress::plan(&a, repeat);
    progress.announce();
    let mut peaks = Peaks::default();
    let mut rows = vec![];
    let mut cyclic = Map::new();
    let mut options = Map::new();
    for &rate in &a.rates {
        let setups = setups_at(rate)?;
        let cyc = cyclictest_for(&a, &setups, rate, a.duration);
        cyclic.insert(format!("{rate}"), cyc.clone());
        progress.finished();
        for setup in &setups {
            let m = measure_realtime(setup, rate, a.duration, repeat, &cyc)?;
            peaks.add(&m.last_procs, &format!("realtime {rate} Hz {}", setup.wait));
            options.insert(
                format!("{} at {rate} Hz", setup.wait),
                Value::Array(m.options),
            );
            rows.push(m.row);
            progress.finished();
        }
    }
    // The 60 s check: one long realtime 1 kHz run of the first strategy, with its own cyclictest.
    let mut long = Value::Null;
    if a.long_duration > 0.0 {
        let setups = setups_at(1000.0)?;
        let setup = &setups[0];
        let cyc = cyclictest_for(&a, &setups[..1], 1000.0, a.long_duration);
        let m = measure_realtime(setup, 1000.0, a.long_duration, 1, &cyc)?;
        peaks.add(
            &m.last_procs,
            &format!("realtime 1000 Hz {} for {} s", setup.wait, a.long_duration),
        );
        long = json!({"duration_s": a.long_duration, "cyclictest": cyc, "row": m.row});
        progress.finished();
    }
    // Lockstep: the raw chain unpaced, and the full loop as fast as the chain allows.
    let mut lockstep = vec![];
    for setup in &lockstep_setups {
        let mut floor_sps = vec![];
        let mut loop_sps = vec![];
        let mut loop_marginal = vec![];
        for _ in 0..repeat {
            let floor = raw_chain(setup, 1000.0, a.lockstep_steps, true)?;
            floor_sps.push(num(&floor, &["steps_per_second"]));
            // Startup (processes, bus, peers) is in the wall time: a short run measures it, and
            // the marginal rate (steps difference over wall-time difference) removes it.
            let small = full_loop(setup, TimingMode::Lockstep, 1000.0, 0.05, false)?;
            let duration = a.lockstep_steps as f64 / 1000.0;
            let big = full_loop(setup, TimingMode::Lockstep, 1000.0, duration, false)?;
            peaks.add(&big.procs, &format!("lockstep {}", setup.wait));
            let (b, s) = (&big.report, &small.report);
            loop_sps.push(b.steps_per_second);
            let ds = b.steps as f64 - s.steps as f64;
            let dt = b.wall_time_s - s.wall_time_s;
            loop_marginal.push(if dt > 0.0 { ds / dt } else { f64::NAN });
        }
        lockstep.push(json!({
            "wait": setup.wait, "requested": setup.requested, "setup": setup.describe(), "steps": a.lockstep_steps,
            "floor_steps_per_second": finite(med(&floor_sps)),
            "loop_steps_per_second": finite(med(&loop_marginal)),
            "ratio_loop_over_floor": finite(med(&loop_marginal) / med(&floor_sps)),
            "loop_steps_per_second_with_startup": finite(med(&loop_sps)),
            "runs": {"floor": floor_sps, "loop": loop_marginal},
        }));
        progress.finished();
    }
    // Memory: a realtime 1 kHz run with the viewer-bridge saving its recording.
    let memory_duration = a.memory_duration;
    let mut memory = Value::Null;
    if memory_duration > 0.0 {
        let setup = Setup::new(&a, "event", 1000.0, TimingMode::Realtime)?;
        let run = full_loop(&setup, TimingMode::Realtime, 1000.0, memory_duration, true)?;
        peaks.add(&run.procs, &format!("memory run {memory_duration} s"));
        memory = json!({
            "duration_s": memory_duration, "rate_hz": 1000.0, "wait": "event",
            "processes": run.procs.iter().map(ProcSeen::json).collect::<Vec<_>>(),
            "bridge_drops": run.report.bridge_drops,
        });
        progress.finished();
    }
    let rss: Vec<Value> = peaks
        .0
        .iter()
        .map(|(name, (mb, ctx))| {
            let limit = match name.as_str() {
                "viewer-bridge" => 300.0,
                "launcher" => f64::NAN,
                _ => 30.0,
            };
            json!({"process": name, "peak_rss_mb": mb, "during": ctx, "limit_mb": finite(limit),
                   "met": if limit.is_finite() { Value::Bool(*mb <= limit) } else { Value::Null }})
        })
        .collect();
    let python_seat = match &a.python_seat {
        Some(python) => {
            python_seat::python_seat_row(&lockstep_setups[0], python, a.duration, repeat)?
        }
        None => Value::Null,
    };
    let mut targets = evaluate_targets(&rows, &long, &lockstep, &rss, memory_duration);
    targets.extend(auto::default_targets(&a, &rows, &lockstep));
    let auto_wait = auto::crossover(&a, &rows);
    let table = json!({
        "config": {"duration_s": a.duration, "rates_hz": a.rates, "waits": a.waits, "repeat": repeat,
                   "lockstep_steps": a.lockstep_steps, "placement": a.placement, "fifo": a.fifo,
                   "mlock": !a.no_mlock, "pm_qos": format!("{:?}", a.pm_qos), "floor_observer": a.floor_observer, "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
                   "kernel": std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default().trim()},
        "cyclictest": cyclic,
        "realtime": rows,
        "long_run": long,
        "lockstep": lockstep,
        "options": options,
        "peak_rss": rss,
        "memory_run": memory,
        "targets": targets,
        "python_seat": python_seat,
        "auto_wait": auto_wait,
    });
    print_table(&table);
    auto::print_crossover(&table["auto_wait"]);
    if !table["python_seat"].is_null() {
        python_seat::print_python_seat(&table["python_seat"]);
    }
    if let Some(path) = &a.json {
        std::fs::write(
            path,
            serde_json::to_string_pretty(&table).unwrap_or_default() + "\n",
        )
        .map_err(|source| BenchError::Write {
            path: path.clone(),
            source,
        })?;
    }
    let plot_dir = a.plot.clone().unwrap_or_else(|| {
        std::path::PathBuf::from("runs").join(format!("bench-{}", dfav_run::plan::utc_stamp()))
    });
    for file in plot::write_plots(&table, &plot_dir)? {
        eprintln!("dfav bench: plot {}", file.display());
    }
    Ok(ExitCode::SUCCESS)
}
