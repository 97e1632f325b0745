//! `dfav replay RUN_DIR`: fly a finished run again, in lockstep, from its own folder: its
//! resolved scenario (scenario.toml) and the inputs its plant applied (trace.csv). The seat is
//! the stock controller process answering every step with the recorded inputs, so the plant,
//! the recorder, the bridge and the report work as in any run; the supervisor follows along.
//! Then the replay's trace is compared with the original's, plant column by plant column, and
//! the verdict goes into the replay's report.json (`replay`).
//!
//! What-if (`--from T` with `--controller stock` or `--external controller`): the seats fly
//! from step 0 as in any run, and the plant integrates the recorded inputs in place of their
//! Commands over every step before T, then theirs. The seats have computed on every State of
//! the replayed run, so their state (the wall law's λ̂, the supervisor's automaton) is up to
//! date when their Commands start to count.
//!
//! Before anything runs, a folder that cannot be replayed exactly is refused (exit 2): another
//! protocol version, another physics (report.json `record.physics_fingerprint`), a trace that
//! is missing, edited (`record.trace.fnv1a64`) or has gaps, a `--from` outside the run.

use crate::args::RunArgs;
use clap::{Args, Parser};
use dfav_recorder::seal::{checksum, hex};
use dfav_report::{ReplayCompared, ReplayVerdict, Report};
use dfav_run::run::RunError;
use plant::fingerprint::physics_fingerprint;
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Clone, Debug)]
pub struct ReplayArgs {
    /// The run folder to fly again (it holds scenario.toml, trace.csv and report.json).
    pub run: PathBuf,
    /// Output folder (default: a new timestamped folder under ./runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// What-if: the recorded inputs over every step before T (seconds of simulated time), then
    /// the controller's seat flies (`--controller stock` or `--external controller`), to the
    /// scenario's horizon.
    #[arg(long, value_name = "T")]
    pub from: Option<f64>,
    /// What-if: the built-in controller takes the seat at `--from`.
    #[arg(long, value_name = "stock", value_parser = ["stock"], requires = "from")]
    pub controller: Option<String>,
    /// What-if: the built-in supervisor (the default; with `--external supervisor` a process
    /// you start takes its seat).
    #[arg(long, value_name = "stock", value_parser = ["stock"], requires = "from")]
    pub supervisor: Option<String>,
    /// What-if: leave this seat (`controller`, `supervisor`; repeatable) for a process you start
    /// yourself, as with `dfav run --external`; it flies from step 0, and its Commands count
    /// from `--from` on.
    #[arg(long, value_name = "ROLE", value_parser = dfav_run::seat::parse_external, requires = "from")]
    pub external: Vec<bus::Role>,
    /// The replay's run id (default: derived from the scenario's name and the pid); the id an
    /// `--external` seat joins.
    #[arg(long)]
    pub run_id: Option<String>,
    /// How long `--external` waits for its seats to be taken, in seconds.
    #[arg(long, value_name = "S", default_value_t = dfav_run::seat::DEFAULT_TIMEOUT_S)]
    pub external_timeout: f64,
    /// Do not start the viewer-bridge (no recording.rrd).
    #[arg(long)]
    pub no_bridge: bool,
}

/// Why a run folder cannot be replayed (exit 2, before anything runs).
#[derive(Debug)]
pub enum ReplayError {
    /// A file of the run folder is missing, unreadable or not what a run writes.
    File { path: PathBuf, why: String },
    /// The run was recorded by a dfav that would not fly it the same way.
    Incompatible { path: PathBuf, why: String },
    /// `--from` is not a time of the run.
    From(String),
    /// The command line contradicts itself.
    Args(String),
    /// The replay itself could not be carried through.
    Run(RunError),
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReplayError::File { path, why } | ReplayError::Incompatible { path, why } => {
                write!(f, "{}: {why}", path.display())
            }
            ReplayError::From(why) => write!(f, "--from: {why}"),
            ReplayError::Args(why) => write!(f, "{why}"),
            ReplayError::Run(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ReplayError {}

use dfav_recorder::compare::{compare, first_event_difference, trace_steps};
use protocol::applied::PLANT_COLUMNS;

/// A run folder checked for replay.
struct Original {
    dir: PathBuf,
    report: Report,
    trace: String,
    rate: f64,
    last_seq: u64,
    t_last: f64,
}

impl Original {
    fn open(dir: &Path) -> Result<Original, ReplayError> {
        let file = |name: &str| dir.join(name);
        let read = |path: PathBuf| {
            std::fs::read(&path).map_err(|e| ReplayError::File {
                why: format!("{e} (a replay needs the run folder as `dfav run` wrote it)"),
                path,
            })
        };
        let report_path = file("report.json");
        let text = String::from_utf8(read(report_path.clone())?).unwrap_or_default();
        let report = Report::parse(&text).map_err(|e| ReplayError::File {
            path: report_path.clone(),
            why: e.to_string(),
        })?;
        let incompatible = |why: String| ReplayError::Incompatible {
            path: report_path.clone(),
            why,
        };
        let Some(record) = &report.record else {
            return Err(incompatible(
                "no `record` section: the run was written by a dfav without replay".into(),
            ));
        };
        if record.protocol_version != u64::from(protocol::PROTOCOL_VERSION) {
            return Err(incompatible(format!(
                "record.protocol_version is {}, this dfav speaks protocol {}",
                record.protocol_version,
                protocol::PROTOCOL_VERSION
            )));
        }
        let ours = hex(physics_fingerprint());
        if record.physics_fingerprint != ours {
            return Err(incompatible(format!(
                "record.physics_fingerprint is \"{}\", this dfav's physics is {ours}: it would not integrate the run the same way",
                record.physics_fingerprint
            )));
        }
        let trace_path = file("trace.csv");
        let bytes = read(trace_path.clone())?;
        let sum = checksum(&bytes);
        let recorded = record.trace.as_ref().map_or("none", |t| t.fnv1a64.as_str());
        if recorded != sum {
            return Err(ReplayError::Incompatible {
                path: trace_path,
                why: format!(
                    "its checksum is {sum} where report.json's record.trace.fnv1a64 says {recorded}: the trace was edited or cut"
                ),
            });
        }
        let trace = String::from_utf8(bytes).map_err(|_| ReplayError::File {
            path: trace_path.clone(),
            why: "not UTF-8 text".into(),
        })?;
        let steps = trace_steps(&trace).map_err(|e| ReplayError::File {
            path: trace_path.clone(),
            why: e.to_string(),
        })?;
        // Every applied input must read back (a step with more arrivals than a State lists
        // cannot be replayed): refused here rather than in the replay's plant.
        protocol::applied::AppliedInputs::from_trace(&trace, &trace_path.display().to_string())
            .map_err(|e| ReplayError::File {
                path: trace_path.clone(),
                why: e.to_string(),
            })?;
        let rate = Some(report.rate_hz)
            .filter(|r| *r > 0.0 && r.is_finite())
            .ok_or_else(|| incompatible(format!("rate_hz {} is not a rate", report.rate_hz)))?;
        let scenario = file("scenario.toml");
        read(scenario.clone())?;
        Ok(Original {
            dir: dir.to_path_buf(),
            report,
            trace,
            rate,
            last_seq: steps.0,
            t_last: steps.1,
        })
    }
}

/// Who flies a what-if's seats, checked: (controller, supervisor), each `stock` or `external`.
fn seats(args: &ReplayArgs) -> Result<(&'static str, &'static str), ReplayError> {
    let external = |r: bus::Role| args.external.contains(&r);
    let contradiction = |role: &str| {
        ReplayError::Args(format!(
            "--{role} stock and --external {role} name two different {role}s for the seat"
        ))
    };
    if args.controller.is_some() && external(bus::Role::Controller) {
        return Err(contradiction("controller"));
    }
    if args.supervisor.is_some() && external(bus::Role::Supervisor) {
        return Err(contradiction("supervisor"));
    }
    if args.from.is_some() && args.controller.is_none() && !external(bus::Role::Controller) {
        return Err(ReplayError::Args(
            "--from needs the controller that takes the seat: --controller stock or --external controller".into(),
        ));
    }
    let name = |r| if external(r) { "external" } else { "stock" };
    Ok((name(bus::Role::Controller), name(bus::Role::Supervisor)))
}

/// `dfav replay`.
pub fn replay(args: ReplayArgs) -> Result<ExitCode, ReplayError> {
    let seats = seats(&args)?;
    let original = Original::open(&args.run)?;
    let h = 1.0 / original.rate;
    if let Some(t) = args.from {
        if !(t.is_finite() && (0.0..=original.t_last).contains(&t)) {
            return Err(ReplayError::From(format!(
                "{t} s is outside the run ({} ran from 0 to {} s)",
                original.dir.display(),
                original.t_last
            )));
        }
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!(
            "{}-replay-{}-{}",
            dfav_run::plan::utc_stamp(),
            original
                .dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            std::process::id()
        ))
    });
    let request = run_args(&args, &original, &out)?.into_request();
    let code = dfav_run::Session::new(request)
        .run_code()
        .map_err(ReplayError::Run)?;
    let verdict = verdict(&args, seats, &original, &out, h)?;
    let exact = verdict.exact;
    let report_path = out.join("report.json");
    let mut report = Report::read(&report_path).map_err(|e| ReplayError::File {
        path: report_path.clone(),
        why: format!("the replay's report: {}", e.why),
    })?;
    eprintln!("dfav: {}", verdict.summary);
    report.replay = Some(
        serde_json::to_value(&verdict).map_err(|e| ReplayError::File {
            path: report_path.clone(),
            why: format!("the replay's verdict: {e}"),
        })?,
    );
    dfav_run::output::write_report(&out, &report).map_err(|e| ReplayError::File {
        path: report_path,
        why: e.to_string(),
    })?;
    Ok(ExitCode::from(u8::from(code != 0 || !exact)))
}

/// The `dfav run` of the replay.
fn run_args(args: &ReplayArgs, o: &Original, out: &Path) -> Result<RunArgs, ReplayError> {
    #[derive(Parser)]
    struct Run {
        #[command(flatten)]
        run: RunArgs,
    }
    let mut v: Vec<String> = vec![
        "dfav replay".into(),
        o.dir.join("scenario.toml").display().to_string(),
        "--mode".into(),
        "lockstep".into(),
        "--out".into(),
        out.display().to_string(),
        "--replay-inputs".into(),
        o.dir.join("trace.csv").display().to_string(),
    ];
    match args.from {
        // A what-if flies to the scenario's horizon; a replay stops where the run stopped.
        Some(t) => v.extend(["--replay-from".into(), t.to_string()]),
        None => v.extend([
            "--duration".into(),
            (o.last_seq as f64 / o.rate).to_string(),
        ]),
    }
    if args.no_bridge {
        v.push("--no-bridge".into());
    }
    if let Some(id) = &args.run_id {
        v.extend(["--run-id".into(), id.clone()]);
    }
    for role in &args.external {
        v.extend(["--external".into(), role.name().into()]);
    }
    if !args.external.is_empty() {
        v.extend([
            "--external-timeout".into(),
            args.external_timeout.to_string(),
        ]);
    }
    Run::try_parse_from(&v)
        .map(|r| r.run)
        .map_err(|e| ReplayError::From(format!("internal: {e}")))
}

/// The replay's verdict: the plant columns and the events, compared with the original's (up
/// to the last step before `--from` for a what-if).
fn verdict(
    args: &ReplayArgs,
    (controller, supervisor): (&str, &str),
    o: &Original,
    out: &Path,
    h: f64,
) -> Result<ReplayVerdict, ReplayError> {
    let path = out.join("trace.csv");
    let replayed = std::fs::read_to_string(&path).map_err(|e| ReplayError::File {
        path: path.clone(),
        why: format!("the replay's trace: {e}"),
    })?;
    let before = args.from.map(|t| t - 0.5 * h);
    let c = compare(&o.trace, &replayed, before);
    let replayed_events = Report::read(&out.join("report.json"))
        .map(|r| r.events)
        .unwrap_or_default();
    let events_differ = first_event_difference(&o.report.events, &replayed_events, before);
    let exact = c.difference.is_none() && events_differ.is_none();
    let of = std::fs::canonicalize(&o.dir).unwrap_or_else(|_| o.dir.clone());
    let what = match args.from {
        Some(t) => format!(
            "what-if of {} from t = {t} s ({controller} controller, {supervisor} supervisor)",
            of.display()
        ),
        None => format!("replay of {}", of.display()),
    };
    let summary = match (&c.difference, &events_differ) {
        (None, None) => format!(
            "{what}: exact: {} rows x {} plant columns and {} plant events byte for byte",
            c.rows,
            PLANT_COLUMNS.len(),
            o.report
                .events
                .iter()
                .filter(|e| e.source == "plant")
                .count()
        ),
        (Some(d), _) => format!("{what}: NOT exact: {}", d.says),
        (None, Some(e)) => format!("{what}: NOT exact: {e}"),
    };
    let first_difference = c
        .difference
        .as_ref()
        .map(serde_json::to_value)
        .transpose()
        .map_err(|e| ReplayError::File {
            path: path.clone(),
            why: format!("the trace's difference: {e}"),
        })?;
    Ok(ReplayVerdict {
        of: of.display().to_string(),
        run_id: o.report.run_id.clone(),
        timing_mode: o.report.timing_mode.clone(),
        from: args.from,
        controller: args.from.map(|_| controller.to_string()),
        supervisor: args.from.map(|_| supervisor.to_string()),
        exact,
        compared: ReplayCompared {
            rows: c.rows as u64,
            rows_original: c.rows_original as u64,
            rows_replay: c.rows_replay as u64,
            up_to_t: before,
            columns: PLANT_COLUMNS.iter().map(|c| c.to_string()).collect(),
            events: true,
        },
        first_difference,
        event_difference: events_differ.map(serde_json::Value::String),
        summary,
    })
}
