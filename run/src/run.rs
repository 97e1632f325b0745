//! `dfav run`: the pipeline, one way. request ([`crate::RunRequest`]) → plan ([`crate::plan`]) →
//! launch ([`crate::launch`]) → watch ([`crate::watch`]) → record ([`dfav_recorder::record`], in a
//! thread beside the watch) → report ([`crate::report`], pure) → outputs ([`crate::output`]).

use crate::launch::{self, LaunchError, RecorderThread};
use crate::output::{self, OutputError};
use crate::plan::{Plan, PlanError};
use crate::report;
use crate::request::RunRequest;
use crate::watch::{Fatal, Watch, WatchOutcome};
use dfav_recorder::record::{Progress, Recording};
use std::fmt;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why `dfav run` could not carry a run through (a run whose process failed is no error: it
/// has a report and exit status 1).
#[derive(Debug)]
pub enum RunError {
    Plan(PlanError),
    Launch(LaunchError),
    Output(OutputError),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Plan(e) => write!(f, "{e}"),
            RunError::Launch(e) => write!(f, "{e}"),
            RunError::Output(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RunError::Plan(e) => Some(e),
            RunError::Launch(e) => Some(e),
            RunError::Output(e) => Some(e),
        }
    }
}

impl From<PlanError> for RunError {
    fn from(e: PlanError) -> RunError {
        RunError::Plan(e)
    }
}

impl From<LaunchError> for RunError {
    fn from(e: LaunchError) -> RunError {
        RunError::Launch(e)
    }
}

impl From<OutputError> for RunError {
    fn from(e: OutputError) -> RunError {
        RunError::Output(e)
    }
}

/// `dfav run` of a run that is not pre-started (`--prestart` is `prestart::run`), the exit code
/// as a number.
pub fn run_code(args: RunRequest) -> Result<u8, RunError> {
    let plan = Plan::new(args)?;
    let choice = &plan.wait_choice;
    if choice.requested == crate::wait_choice::WaitRequest::Auto {
        eprintln!(
            "dfav: --wait auto: {} ({})",
            choice.chosen.name(),
            choice.reason
        );
    }
    launch::pin_launcher(&plan);
    launch::prepare_outputs(&plan)?;
    let cleaned = bus::cleanup_all_dead_nodes();
    if cleaned > 0 {
        eprintln!("dfav: removed the leftovers of {cleaned} dead process(es) from an earlier run");
    }
    let pm_qos = launch::hold_pm_qos(&plan);
    let started = Instant::now();
    let ran = execute(&plan);
    let pm_qos_held = pm_qos.as_ref().map(|g| g.held.clone());
    drop(pm_qos);
    let (recording, mut outcome) = ran?;
    outcome.pm_qos = pm_qos_held;
    finish_code(&plan, recording, outcome, started)
}

/// The report and the outputs of a run that is over (started at `started`), and its exit code.
pub fn finish(
    plan: &Plan,
    recording: Recording,
    outcome: WatchOutcome,
    started: Instant,
) -> Result<ExitCode, RunError> {
    finish_code(plan, recording, outcome, started).map(ExitCode::from)
}

/// [`finish`], the exit code as a number: 0 the run was carried out, 1 it was not.
pub fn finish_code(
    plan: &Plan,
    recording: Recording,
    mut outcome: WatchOutcome,
    started: Instant,
) -> Result<u8, RunError> {
    outcome.wall = started.elapsed();
    outcome.locate_failsafe(&recording.hygiene.failsafe_spans);
    let mut report = report::report(plan, &recording, &outcome);
    report.record = Some(dfav_recorder::seal::seal(&plan.out));
    output::write_outputs(&plan.out, &report, &recording)?;
    output::print_summary(plan.json, &report, &plan.out);
    // The summary's first line gives the plant's own end (a failsafe landing, the horizon):
    // the failure, with the step at which the failsafe started for it, gets a line of its own.
    if let (Some(_), Some(failure)) = (&outcome.plant_end, outcome.failure()) {
        eprintln!("dfav: failure: {failure}");
    }
    // A process that did not exit cleanly (killed, crashed, restarted) left its node's files;
    // so may an external seat's, whose exit status the launcher cannot read.
    if !outcome.external.is_empty() || !outcome.processes.iter().all(|p| p.exited_cleanly) {
        bus::cleanup_all_dead_nodes();
    }
    Ok(outcome.exit_code())
}

/// The watch of `plan`'s processes: its launcher-timed faults, its restarts, its rate.
pub(crate) fn watch_of(
    plan: &Plan,
    procs: Vec<crate::children::Process>,
    progress: &Arc<Progress>,
) -> Watch {
    Watch::new(
        procs,
        &plan.faults,
        plan.restart_on_failure.clone(),
        Arc::clone(progress),
        plan.scenario.sim.rate,
    )
}

/// Launch, watch until the run is over, end the processes and collect the recording.
fn execute(plan: &Plan) -> Result<(Recording, WatchOutcome), LaunchError> {
    let progress = Arc::new(Progress::default());
    let stop = bus::process::StopFlag::install();
    let mut seats = crate::launch::open_seats(plan)?;
    let recorder = launch::start_recorder(plan, &progress)?;
    let mut external = vec![];
    let (procs, started) = launch::start_processes(plan, |procs| {
        crate::launch::take_seats(plan, seats.as_mut(), &stop, procs).map(|taken| external = taken)
    });
    let watch = watch_of(plan, procs, &progress).with_external(
        external,
        seats.as_mut().map(|s| s.take_lives()).unwrap_or_default(),
    );
    let (recording, mut outcome) =
        watch_until_over(plan, watch, started, &progress, recorder, &stop);
    drop(seats);
    // Seats not taken: nothing ran. The processes started are ended; say why in one line.
    if matches!(outcome.fatal, Some(Fatal::NotStarted(LaunchError::Seat(_)))) {
        if let Some(Fatal::NotStarted(LaunchError::Seat(e))) = outcome.fatal.take() {
            bus::cleanup_all_dead_nodes();
            return Err(LaunchError::Seat(e));
        }
    }
    Ok((recording?, outcome))
}

/// Watch the started processes until the run is over, end them and collect the recording.
pub fn watch_until_over(
    plan: &Plan,
    watch: Watch,
    started: Result<(), LaunchError>,
    progress: &Arc<Progress>,
    recorder: RecorderThread,
    stop: &bus::process::StopFlag,
) -> (Result<Recording, LaunchError>, WatchOutcome) {
    let (outcome, _) = watch_to_end(plan, watch, started, progress, stop);
    (recorder.finish(), outcome)
}

/// Watch the started processes until the run is over and end their part in it (a resident
/// process is back at its gate, any other has exited); the recorder is told to stop. What the
/// watch saw, and the processes.
pub fn watch_to_end(
    plan: &Plan,
    mut watch: Watch,
    started: Result<(), LaunchError>,
    progress: &Arc<Progress>,
    stop: &bus::process::StopFlag,
) -> (WatchOutcome, Vec<crate::children::Process>) {
    let on_terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let progress_line = match (on_terminal, plan.json) {
        (true, false) => ProgressLine::Rewritten,
        (true, true) => ProgressLine::None,
        (false, _) => ProgressLine::Logged,
    };
    let fatal = match started {
        Err(e) => Some(Fatal::NotStarted(e)),
        Ok(()) => watch.run(
            stop,
            progress_printer(progress_line, plan.scenario.duration),
        ),
    };
    if progress_line == ProgressLine::Rewritten {
        eprint!("\r{:40}\r", "");
    }
    let ended = watch.end(fatal);
    progress.stop.store(true, Ordering::Relaxed);
    ended
}

/// How a run shows its progress on stderr.
#[derive(Clone, Copy, PartialEq)]
enum ProgressLine {
    /// On a terminal: one line rewritten every second.
    Rewritten,
    /// On a terminal with `--json`: nothing.
    None,
    /// Not on a terminal (a log file, a pipe, CI): a line every [`PROGRESS_EVERY`] of wall
    /// time, so a long run shows it is alive without flooding the log.
    Logged,
}

fn progress_printer(line: ProgressLine, t_end: f64) -> impl FnMut(f64) {
    let started = Instant::now();
    let mut last = Instant::now();
    move |t| {
        if line == ProgressLine::Rewritten && last.elapsed() > Duration::from_secs(1) {
            eprint!("\rdfav: t = {t:7.3} / {t_end:.3} s");
            last = Instant::now();
        } else if line == ProgressLine::Logged && last.elapsed() >= PROGRESS_EVERY {
            eprintln!(
                "dfav: progress: t = {t:.3} / {t_end:.3} s simulated, {:.1} s wall",
                started.elapsed().as_secs_f64()
            );
            last = Instant::now();
        }
    }
}

/// How often a run not on a terminal prints its progress line.
const PROGRESS_EVERY: Duration = Duration::from_secs(5);
