//! The edge of `dfav run`: the report written into the run folder and printed.

use dfav_recorder::record::Recording;
use dfav_report::Report;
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

impl std::error::Error for OutputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            OutputError::Json(e) => Some(e),
            OutputError::Write(_, e) => Some(e),
        }
    }
}

/// Write report.json and latency_histogram.csv into the run folder.
pub fn write_outputs(out: &Path, report: &Report, rec: &Recording) -> Result<(), OutputError> {
    write_report(out, report)?;
    let hist = out.join("latency_histogram.csv");
    std::fs::write(&hist, rec.timing.histogram_csv()).map_err(|e| OutputError::Write(hist, e))?;
    Ok(())
}

/// Write `report` as `out`/report.json.
pub fn write_report(out: &Path, report: &Report) -> Result<(), OutputError> {
    let path = out.join("report.json");
    let text = serde_json::to_string_pretty(report).map_err(OutputError::Json)?;
    std::fs::write(&path, text + "\n").map_err(|e| OutputError::Write(path, e))
}

/// The report on stdout: as JSON with `--json`, else the summary.
pub fn print_summary(json: bool, r: &Report, out: &Path) {
    if json {
        println!("{}", serde_json::to_string_pretty(r).unwrap_or_default());
        return;
    }
    let modes: Vec<String> = r
        .modes
        .iter()
        .map(|m| format!("{}@{:.3}", m.mode, m.t))
        .collect();
    let lat = r.timing.latency_us.get("closed_loop");
    let at = |f: fn(&dfav_report::Percentiles) -> f64| lat.map_or(0.0, f);
    println!(
        "dfav: {} — {} ({} mode, {:?} Hz)",
        r.scenario.name, r.exit_reason, r.timing_mode, r.rate_hz
    );
    println!(
        "  steps {} in {:.2} s wall ({:.0} steps/s)",
        r.steps, r.wall_time_s, r.steps_per_second
    );
    println!("  modes: {}", modes.join(" -> "));
    let ev: Vec<String> = r
        .events
        .iter()
        .map(|e| format!("{}@{:.4}", e.kind, e.t))
        .collect();
    if !ev.is_empty() {
        println!("  events: {}", ev.join(", "));
    }
    println!(
        "  closed loop latency: p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us; deadline misses {}{}",
        at(|p| p.p50_us),
        at(|p| p.p99_us),
        at(|p| p.p99_9_us),
        at(|p| p.max_us),
        r.timing.deadline_misses,
        match r.timing.late_steps {
            n if n > 0 => format!(
                "; {n} step(s) started over one period late, in {} stall(s) (caught up with real commands)",
                r.timing.stalls
            ),
            _ => String::new(),
        }
    );
    let spans = &r.reliability.failsafe.spans;
    if !spans.is_empty() {
        let steps: u64 = spans.iter().map(|s| s.to_step + 1 - s.from_step).sum();
        println!(
            "  failsafe: {} span(s), {steps} step(s) flown by the plant's failsafe (see report.json reliability)",
            spans.len()
        );
    }
    // --no-bridge: no recording (the report's `bridge` is null).
    let recording = if r.bridge.is_null() {
        ""
    } else {
        " recording.rrd,"
    };
    println!(
        "  outputs: {}/{{report.json, trace.csv, timing.csv,{recording} latency_histogram.csv}}",
        out.display()
    );
    let segments = r
        .bridge_summary()
        .and_then(|b| b.file_segments)
        .map_or(0, u64::from);
    if segments > 1 {
        println!(
            "  recording: {segments} segments (recording.rrd, recording-001.rrd, ...): open them together, \
             `rerun {}/recording*.rrd`",
            out.display()
        );
    }
    for q in &r.flight_quality.phases {
        println!("  {}", dfav_recorder::flight_quality::phase_line(q));
    }
    if let Some(line) = dfav_recorder::flight_quality::mission_line(&r.flight_quality.mission) {
        println!("  {line}");
    }
}
