//! dfav viewer bridge: bus -> Rerun, never slowing the bus (docs/architecture.md section 5).
//!
//! The main thread reads the bus ([`reader::BusReader`]), pairs State/Mode/Command by step
//! ([`pairing`]) and offers each step record to one bounded channel per Rerun stream
//! ([`Fanout`], `try_send`, drops counted). One thread per stream ([`logger::Logger`]) batches the
//! records and logs them columnar ([`content`]): the `.rrd` file gets every step, the live stream
//! every N-th step plus every step where something discrete happened.

pub mod blueprint;
pub mod cli;
pub mod content;
pub mod geometry;
pub mod logger;
pub mod pairing;
pub mod reader;
pub mod sinks;

use crate::content::Context;
use crate::geometry::Vehicle;
use crate::logger::{Logger, LoggerCfg, LoggerStats};
use crate::pairing::StepRecord;
use crossbeam_channel::{Sender, TrySendError};
use scenario::Scenario;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// A failure to start: bad arguments, unreadable scenario, no viewer, no bus. Exit status 2.
/// Its [`std::error::Error::source`] chain is the rest of the message ([`chain`]).
#[derive(Debug)]
pub enum StartError {
    /// The scenario file cannot be read or is not valid.
    Scenario(scenario::ScenarioError),
    /// A Rerun stream cannot be opened.
    Sink(sinks::SinkError),
    /// The run's bus cannot be joined.
    Bus(bus::BusError),
    /// Neither `--save`, `--connect` nor `--spawn`.
    NothingToDo,
    /// SIGTERM / SIGINT cannot be caught.
    Signal(std::io::Error),
}

impl std::fmt::Display for StartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            // The scenario's and the bus's errors name what failed themselves.
            StartError::Scenario(e) => e.fmt(f),
            StartError::Bus(e) => e.fmt(f),
            StartError::Sink(e) => e.fmt(f),
            StartError::NothingToDo => {
                f.write_str("nothing to do: give --save FILE, --connect [URL] or --spawn")
            }
            StartError::Signal(_) => f.write_str("signal handler"),
        }
    }
}

impl std::error::Error for StartError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            // Transparent: their Display is this one's, so the chain goes on from theirs.
            StartError::Scenario(e) => e.source(),
            StartError::Bus(e) => e.source(),
            StartError::Sink(e) => e.source(),
            StartError::NothingToDo => None,
            StartError::Signal(e) => Some(e),
        }
    }
}

impl From<scenario::ScenarioError> for StartError {
    fn from(e: scenario::ScenarioError) -> StartError {
        StartError::Scenario(e)
    }
}

impl From<sinks::SinkError> for StartError {
    fn from(e: sinks::SinkError) -> StartError {
        StartError::Sink(e)
    }
}

impl From<bus::BusError> for StartError {
    fn from(e: bus::BusError) -> StartError {
        StartError::Bus(e)
    }
}

/// `e` and its sources, joined by ": " (the message the user sees): `bus::error::chain`.
pub use bus::error::chain;

/// Load the run constants from the scenario file.
pub fn context(run_id: &str, scenario: &Scenario) -> Context {
    Context {
        run_id: run_id.to_string(),
        scenario_name: scenario.name.clone(),
        vehicle: Vehicle::new(scenario.params()),
        lambda_v: scenario.vehicle.lambda_V,
        h: scenario.step(),
        wall_x: scenario.world.wall_x,
        initial_x: scenario.initial.x,
        phase_names: scenario.phases.iter().map(|p| p.name.clone()).collect(),
        sensors_on: scenario.sensors.is_on(),
    }
}

struct Outlet {
    tx: Sender<StepRecord>,
    logger: Logger,
    every: u64,
    dropped: u64,
    primary: bool,
}

/// The Rerun side: one bounded channel and one logger thread per stream.
pub struct Fanout {
    outlets: Vec<Outlet>,
}

/// Counters printed at exit (one JSON line on stdout).
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Steps dropped in the primary stream's channel (the file when saving, else the live stream).
    pub bridge_drops: u64,
    /// States missing from the State sequence (lost on the bus: the plant publishes every step).
    pub bus_gaps: u64,
    /// Steps missing from the Mode and Command sequences (lost on the bus, or never published:
    /// a realtime supervisor or controller that skips stale steps).
    pub mode_gaps: u64,
    pub command_gaps: u64,
    /// Steps logged to the primary stream.
    pub steps_logged: u64,
    /// Steps dropped for the live stream (when it is not the primary one).
    pub live_drops: u64,
    pub live_steps_logged: u64,
    /// .rrd files written for the recording (segments; 0 when not saving).
    pub file_segments: u32,
    pub end: String,
    pub cpu_s: f64,
    pub errors: Vec<String>,
}

impl Summary {
    pub fn json(&self) -> String {
        serde_json::json!({
            "bridge_drops": self.bridge_drops,
            "bus_gaps": self.bus_gaps,
            "steps_logged": self.steps_logged,
            "cpu_s": (self.cpu_s * 1e3).round() / 1e3,
            "mode_gaps": self.mode_gaps,
            "command_gaps": self.command_gaps,
            "live_drops": self.live_drops,
            "live_steps_logged": self.live_steps_logged,
            "file_segments": self.file_segments,
            "end": self.end,
            "errors": self.errors,
        })
        .to_string()
    }
}

impl Fanout {
    /// Open the streams asked for on the command line and start their logger threads.
    pub fn open(args: &cli::Args, ctx: Context) -> Result<Fanout, StartError> {
        let ctx = Arc::new(ctx);
        let capacity = args.channel_capacity as usize;
        let mut outlets = vec![];
        let name = ctx.scenario_name.clone();
        if let Some(path) = &args.save {
            let rec = sinks::open_file(path, &args.run_id, &name)?;
            let cfg = LoggerCfg {
                name: "file",
                batch: args.batch as usize,
                // Rerun's .rrd encoder keeps a footer manifest entry per chunk (one per entity
                // per batch, about 2 KB each) until the file closes: fewer, longer batches
                // (--batch-secs) grow it more slowly, segments bound it.
                max_latency: Duration::from_secs_f64(args.batch_secs),
                flush_timeout: Duration::from_secs(30),
                batch_flush: Some(Duration::from_secs(30)),
                segments: args.segment_steps(ctx.h).map(|steps| logger::Segments {
                    base: path.clone(),
                    steps,
                }),
                done_after_close: true,
            };
            let (tx, rx) = crossbeam_channel::bounded(capacity);
            outlets.push(Outlet {
                tx,
                logger: Logger::spawn(rec, rx, ctx.clone(), cfg),
                every: 1,
                dropped: 0,
                primary: true,
            });
        }
        if let Some(url) = args.live_url() {
            let rec = sinks::open_live(args, &url, &name)?;
            let cfg = LoggerCfg {
                name: "live",
                batch: 100,
                max_latency: Duration::from_millis(100),
                flush_timeout: Duration::from_secs(5),
                // Bounded by the live sink's own quota (LIVE_MAX_BYTES_IN_FLIGHT).
                batch_flush: None,
                segments: None,
                done_after_close: false,
            };
            let (tx, rx) = crossbeam_channel::bounded(capacity);
            let primary = outlets.is_empty();
            let logger = Logger::spawn(rec, rx, ctx.clone(), cfg);
            outlets.push(Outlet {
                tx,
                logger,
                every: args.live_every,
                dropped: 0,
                primary,
            });
        }
        if outlets.is_empty() {
            return Err(StartError::NothingToDo);
        }
        Ok(Fanout { outlets })
    }

    /// Progress of the file logger (the last step it took from its channel), when saving: the
    /// bridge's heartbeat reports it so that a lockstep plant never outruns the file (the plant's
    /// flow control; the bus side itself never waits). `Some(None)`: saving, nothing taken yet.
    pub fn file_progress(&self) -> Option<Option<u64>> {
        self.outlets
            .iter()
            .find(|o| o.every == 1 && o.logger.name() == "file")
            .map(|o| o.logger.consumed())
    }

    /// Hand records to the Rerun threads without ever waiting: a full channel drops (and counts).
    pub fn offer(&mut self, records: &[StepRecord]) {
        for o in &mut self.outlets {
            for r in records {
                if o.every > 1 && r.seq() % o.every != 0 && !r.notable {
                    continue;
                }
                match o.tx.try_send(*r) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                        o.dropped += 1
                    }
                }
            }
        }
    }

    /// Close the channels, let the threads log what is queued and flush; fill the counters.
    pub fn finish(self, summary: &mut Summary) {
        let mut waiting = vec![];
        for o in self.outlets {
            drop(o.tx);
            waiting.push((o.logger, o.dropped, o.primary));
        }
        for (logger, dropped, primary) in waiting {
            let name = logger.name();
            let stats = logger
                .finish(Duration::from_secs(40))
                .unwrap_or_else(|| LoggerStats {
                    last_error: Some(format!("{name}: the Rerun thread did not finish in time")),
                    ..LoggerStats::default()
                });
            if name == "file" {
                summary.file_segments = stats.segments;
            }
            if primary {
                summary.bridge_drops = dropped;
                summary.steps_logged = stats.steps_logged;
            } else {
                summary.live_drops = dropped;
                summary.live_steps_logged = stats.steps_logged;
            }
            summary
                .errors
                .extend(stats.last_error.map(|e| format!("{name}: {e}")));
            summary.errors.extend(
                stats
                    .flush_failed
                    .map(|e| format!("{name}: final flush: {e}")),
            );
        }
    }
}

/// User + system CPU time of this process, seconds.
pub fn cpu_seconds() -> f64 {
    use nix::sys::resource::{getrusage, UsageWho};
    match getrusage(UsageWho::RUSAGE_SELF) {
        Ok(u) => {
            let tv = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
            tv(u.user_time()) + tv(u.system_time())
        }
        Err(_) => 0.0,
    }
}

/// A flag raised by SIGTERM or SIGINT.
pub fn stop_flag() -> Result<Arc<AtomicBool>, StartError> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(StartError::Signal)?;
    }
    Ok(stop)
}
