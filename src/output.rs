//! The edge of `dfav run`: the report written into the run folder and printed.

use crate::record::Recording;
use serde_json::Value;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why an output file could not be written.
#[derive(Debug)]
pub enum OutputError {
    Json(serde_json::Error),
    Write(PathBuf, std::io::Error),
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutputError::Json(e) => write!(f, "{e}"),
            OutputError::Write(path, e) => write!(f, "{}: {e}", path.display()),
        }
    }
}

impl std::error::Error for OutputError {}

/// Write report.json and latency_histogram.csv into the run folder.
pub fn write_outputs(out: &Path, report: &Value, rec: &Recording) -> Result<(), OutputError> {
    let path = out.join("report.json");
    let text = serde_json::to_string_pretty(report).map_err(OutputError::Json)?;
    std::fs::write(&path, text + "\n").map_err(|e| OutputError::Write(path, e))?;
    let hist = out.join("latency_histogram.csv");
    std::fs::write(&hist, rec.timing.histogram_csv()).map_err(|e| OutputError::Write(hist, e))?;
    Ok(())
}

/// The report on stdout: as JSON with `--json`, else the summary.
pub fn print_summary(json: bool, r: &Value, out: &Path) {
    if json {
        println!("{}", serde_json::to_string_pretty(r).unwrap_or_default());
        return;
    }
    let modes: Vec<String> = r["modes"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|m| {
                    format!(
                        "{}@{:.3}",
                        m["mode"].as_str().unwrap_or("?"),
                        m["t"].as_f64().unwrap_or(0.0)
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let lat = &r["timing"]["latency_us"]["closed_loop"];
    println!(
        "dfav: {} — {} ({} mode, {} Hz)",
        r["scenario"]["name"].as_str().unwrap_or(""),
        r["exit_reason"].as_str().unwrap_or(""),
        r["timing_mode"].as_str().unwrap_or(""),
        r["rate_hz"]
    );
    println!(
        "  steps {} in {:.2} s wall ({:.0} steps/s)",
        r["steps"],
        r["wall_time_s"].as_f64().unwrap_or(0.0),
        r["steps_per_second"].as_f64().unwrap_or(0.0)
    );
    println!("  modes: {}", modes.join(" -> "));
    if let Some(events) = r["events"].as_array() {
        let ev: Vec<String> = events
            .iter()
            .map(|e| {
                format!(
                    "{}@{:.4}",
                    e["kind"].as_str().unwrap_or("?"),
                    e["t"].as_f64().unwrap_or(0.0)
                )
            })
            .collect();
        if !ev.is_empty() {
            println!("  events: {}", ev.join(", "));
        }
    }
    println!(
        "  closed loop latency: p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; deadline misses {}{}",
        lat["p50_us"].as_f64().unwrap_or(0.0),
        lat["p99_us"].as_f64().unwrap_or(0.0),
        lat["p99_9_us"].as_f64().unwrap_or(0.0),
        lat["max_us"].as_f64().unwrap_or(0.0),
        r["timing"]["deadline_misses"],
        match r["timing"]["late_steps"].as_u64() {
            Some(n) if n > 0 => format!(
                "; {n} step(s) started over one period late, in {} stall(s) (caught up with real commands)",
                r["timing"]["stalls"]
            ),
            _ => String::new(),
        }
    );
    let spans = r["reliability"]["failsafe"]["spans"]
        .as_array()
        .map(Vec::len)
        .unwrap_or(0);
    if spans > 0 {
        let steps: u64 = r["reliability"]["failsafe"]["spans"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|s| {
                        s["to_step"].as_u64().unwrap_or(0) + 1
                            - s["from_step"].as_u64().unwrap_or(0)
                    })
                    .sum()
            })
            .unwrap_or(0);
        println!(
            "  failsafe: {spans} span(s), {steps} step(s) flown by the plant's failsafe (see report.json reliability)"
        );
    }
    // --no-bridge: no recording (the report's `bridge` is null).
    let recording = if r["bridge"].is_null() {
        ""
    } else {
        " recording.rrd,"
    };
    println!(
        "  outputs: {}/{{report.json, trace.csv, timing.csv,{recording} latency_histogram.csv}}",
        out.display()
    );
    let segments = r["bridge"]["file_segments"].as_u64().unwrap_or(0);
    if segments > 1 {
        println!(
            "  recording: {segments} segments (recording.rrd, recording-001.rrd, ...): open them together, \
             `rerun {}/recording*.rrd`",
            out.display()
        );
    }
    for q in r["flight_quality"].as_array().into_iter().flatten() {
        println!("  {}", crate::flight_quality::phase_line(q));
    }
}
