//! Command line of `dfav-viewer-bridge`.

use clap::Parser;
use std::net::IpAddr;
use std::path::PathBuf;

/// Rerun's default gRPC proxy address (what `rerun` listens on by default).
pub const DEFAULT_CONNECT_URL: &str = rerun::DEFAULT_CONNECT_URL;

/// Address a viewer started with `--spawn` listens on unless told otherwise: loopback only.
pub const DEFAULT_VIEWER_BIND: &str = "127.0.0.1";

/// Longest wall time between two file batches unless told otherwise, seconds. Rerun's file
/// sink keeps a manifest row per chunk in memory until the file closes (the .rrd footer), and
/// each batch is one chunk per entity: ten-second batches make that growth ten times smaller
/// than one-second batches (docs/performance.md, "Long runs").
pub const DEFAULT_FILE_BATCH_SECS: f64 = 10.0;

/// Steps per file batch unless told otherwise: ten seconds at 1 kHz, so that a realtime run's
/// batches are cut by [`DEFAULT_FILE_BATCH_SECS`] and a lockstep run's by this count alike.
pub const DEFAULT_FILE_BATCH_STEPS: u64 = 10_000;

/// Simulated seconds per .rrd segment unless told otherwise: ten minutes. Each segment closes
/// with its footer, so the footer manifest Rerun's file sink holds in memory never covers more
/// than ten minutes (about 3 MiB at 1 kHz with the default batches), and a segment at 1 kHz is
/// a file of about 400 MB, which a viewer loads whole.
pub const DEFAULT_SEGMENT_SECS: f64 = 600.0;

/// Reads State / Mode / Command of one dfav run from the bus and logs them to Rerun: an `.rrd` file
/// (every step) and/or a live viewer (decimated). Never slows the bus: what it cannot keep up with
/// it drops and counts. Prints one JSON line with its counters on stdout at exit.
#[derive(Clone, Debug, Parser)]
#[command(name = "dfav-viewer-bridge", version)]
pub struct Args {
    /// Run id (the bus services are `dfav/<run-id>/...`).
    #[arg(long)]
    pub run_id: String,

    /// Scenario file of the run (geometry, wall position, true lambda_V, rate).
    #[arg(long)]
    pub scenario: PathBuf,

    /// Write every step to this .rrd file.
    #[arg(long, value_name = "FILE")]
    pub save: Option<PathBuf>,

    /// Stream live to a Rerun viewer or server (default: Rerun's default gRPC address).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_CONNECT_URL)]
    pub connect: Option<String>,

    /// Start a Rerun viewer (`rerun` must be on PATH) and stream live to it.
    #[arg(long)]
    pub spawn: bool,

    /// IP address the viewer started with --spawn listens on (its gRPC port). The default is
    /// loopback only; `0.0.0.0` or `::` opens it to other machines.
    #[arg(long, value_name = "ADDR", default_value = DEFAULT_VIEWER_BIND)]
    pub viewer_bind: IpAddr,

    /// Cut the --save file into segments of this many simulated seconds: FILE, then
    /// FILE-001.rrd, FILE-002.rrd, ... beside it, each a complete .rrd with its own footer, all
    /// of one recording (open them together: `rerun recording*.rrd`). Keeps the bridge's memory
    /// bounded over long runs. 0: one file, however long the run.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_SEGMENT_SECS, value_parser = non_negative)]
    pub segment_secs: f64,

    /// The live stream gets every N-th step (plus every step where something discrete happens).
    #[arg(long, value_name = "N", default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub live_every: u64,

    /// Memory limit of a spawned viewer (Rerun syntax: "25%", "2GB"); it drops the oldest data beyond.
    #[arg(long, value_name = "LIMIT", default_value = "25%")]
    pub memory_limit: String,

    /// Steps per columnar batch sent to the file, at most --batch-secs of wall time apart (live
    /// batches are flushed every 100 ms).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FILE_BATCH_STEPS, value_parser = clap::value_parser!(u64).range(1..))]
    pub batch: u64,

    /// Longest wall time between two batches sent to the file, seconds (a SIGKILLed bridge loses
    /// at most this much of the recording; SIGTERM, SIGINT and the end of the run log what it
    /// holds and close the file). Each batch is one chunk per entity, and Rerun's file sink keeps
    /// about 1.5 KB per chunk in memory until the file closes (the footer's manifest).
    #[arg(long, value_name = "S", default_value_t = DEFAULT_FILE_BATCH_SECS, value_parser = positive)]
    pub batch_secs: f64,

    /// Capacity (in steps) of each channel between the bus reader and a Rerun thread.
    #[arg(long, value_name = "N", default_value_t = 8192, value_parser = clap::value_parser!(u64).range(1..))]
    pub channel_capacity: u64,

    /// Seconds without any State after which the bridge checks whether the plant is still alive.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub plant_timeout: f64,
}

/// A `--*-secs` / `--plant-timeout` value that is not a number of seconds in the flag's range.
#[derive(Clone, Debug, PartialEq)]
pub struct BadSeconds {
    pub given: String,
    /// The range, in words ("in (0, 3600]").
    pub range: &'static str,
}

impl std::fmt::Display for BadSeconds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:?} is not a number of seconds {}",
            self.given, self.range
        )
    }
}

impl std::error::Error for BadSeconds {}

fn positive(s: &str) -> Result<f64, BadSeconds> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 3600.0 => Ok(v),
        _ => Err(BadSeconds {
            given: s.into(),
            range: "in (0, 3600]",
        }),
    }
}

fn non_negative(s: &str) -> Result<f64, BadSeconds> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(BadSeconds {
            given: s.into(),
            range: ">= 0",
        }),
    }
}

impl Args {
    /// Steps per .rrd segment for a step of `h` seconds (None: one file).
    pub fn segment_steps(&self, h: f64) -> Option<u64> {
        let steps = (self.segment_secs / h).round();
        (self.segment_secs > 0.0 && h > 0.0 && steps.is_finite()).then(|| (steps as u64).max(1))
    }

    /// Does this invocation stream live?
    pub fn live_url(&self) -> Option<String> {
        match (&self.connect, self.spawn) {
            (Some(url), _) => Some(url.clone()),
            (None, true) => Some(DEFAULT_CONNECT_URL.to_string()),
            (None, false) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Args;
    use clap::Parser;

    fn parse(extra: &[&str]) -> Result<Args, clap::Error> {
        let base = [
            "dfav-viewer-bridge",
            "--run-id",
            "r",
            "--scenario",
            "s.toml",
        ];
        Args::try_parse_from(base.iter().chain(extra))
    }

    #[test]
    fn batch_secs_defaults_to_ten_seconds_and_rejects_non_positive_values() {
        assert_eq!(parse(&[]).map(|a| a.batch_secs).ok(), Some(10.0));
        assert_eq!(
            parse(&["--batch-secs", "1"]).map(|a| a.batch_secs).ok(),
            Some(1.0)
        );
        for bad in ["0", "-1", "nan", "inf", "3601", "x"] {
            assert!(parse(&["--batch-secs", bad]).is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn file_batches_default_to_ten_seconds_of_steps_at_1_khz_and_segments_to_ten_minutes() {
        let a = parse(&[]).unwrap();
        assert_eq!(a.batch, 10_000);
        assert_eq!(a.batch as f64 * 1e-3, a.batch_secs);
        assert_eq!(a.segment_secs, 600.0);
        assert_eq!(a.segment_steps(1e-3), Some(600_000));
        let one_file = parse(&["--segment-secs", "0"]).unwrap();
        assert_eq!(one_file.segment_steps(1e-3), None);
        assert_eq!(parse(&["--batch", "0"]).map(|a| a.batch).ok(), None);
    }
}
