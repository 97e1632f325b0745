//! `dfav run --prestart` (`dfav sweep` runs its points so): a run started before its point is
//! known. Everything that does not depend on the scenario happens first: the launcher's own
//! start, the run folder, the dead-node scan, the recorder's node and subscribers, and the
//! plant, supervisor and controller processes, each of which joins the bus, opens its ports
//! and holds at its start gate (`--gate`). Then the point comes on stdin (`set PATH=VALUE`
//! lines, then `go`): the plan is made and checked as `dfav run` makes it, scenario.toml is
//! written, the recorder opens its files, the gates open, and the run goes on as any other
//! (watch, report, outputs). A point refused by the plan ends the held processes and exits 2
//! with the error; stdin ending without `go`, or a signal before it, ends them with nothing
//! run.

use crate::args::RunArgs;
use crate::children::{self, Process};
use crate::launch::{self, HeldRecorder, LaunchError, RecorderSetup};
use crate::plan::{prestart_frame, Plan, PlanError, PrestartFrame};
use crate::record::Progress;
use crate::run::{self, RunError};
use bus::process::StopFlag;
use std::io::BufRead;
use std::process::ExitCode;
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// How long the held processes get to end after their gate closed without `go`.
const END_GRACE: Duration = Duration::from_secs(2);

/// What came on stdin.
enum Point {
    /// `go` after these `--set`s.
    Sets(Vec<String>),
    /// stdin ended without `go`.
    Closed,
    /// A signal came first.
    Stopped,
    /// A line that is neither `set PATH=VALUE` nor `go`.
    Bad(String),
}

pub fn run(mut args: RunArgs) -> Result<ExitCode, RunError> {
    // First: a signal from here on gives the run up cleanly.
    let stop = StopFlag::install();
    let frame = prestart_frame(&args)?;
    launch::pin_launcher_to(frame.launcher_cpu);
    launch::prepare_run_folder(&frame.out)?;
    bus::cleanup_all_dead_nodes();
    let progress = Arc::new(Progress::default());
    let recorder = launch::hold_recorder(&frame.run_id, &progress)?;
    let (mut procs, started) = start_held(&frame);
    if let Err(e) = started {
        give_up(&mut procs, recorder);
        return Err(e.into());
    }
    let sets = match read_point(&stop) {
        Point::Sets(sets) => sets,
        Point::Closed => {
            give_up(&mut procs, recorder);
            eprintln!(
                "dfav: pre-started run {}: no point came; nothing ran",
                frame.run_id
            );
            return Ok(ExitCode::SUCCESS);
        }
        Point::Stopped => {
            give_up(&mut procs, recorder);
            eprintln!(
                "dfav: pre-started run {}: stopped by a signal before its point; nothing ran",
                frame.run_id
            );
            return Ok(ExitCode::from(1));
        }
        Point::Bad(line) => {
            give_up(&mut procs, recorder);
            return Err(refused(format!(
                "stdin line `{line}`: expected `set PATH=VALUE` or `go`"
            )));
        }
    };
    args.scenario.sets.extend(sets);
    let plan = match plan_point(args, &frame) {
        Ok(plan) => plan,
        Err(e) => {
            give_up(&mut procs, recorder);
            return Err(e.into());
        }
    };
    if let Err(e) = launch::write_scenario(&plan) {
        give_up(&mut procs, recorder);
        return Err(e.into());
    }
    let recorder = recorder.release(RecorderSetup::of(&plan))?;
    let started_at = Instant::now();
    open_gates(&mut procs);
    let watch = run::watch_of(&plan, procs, &progress);
    let (recording, outcome) =
        run::watch_until_over(&plan, watch, Ok(()), &progress, recorder, &stop);
    run::finish(&plan, recording?, outcome, started_at)
}

/// The plan of the point, as `dfav run` makes it; its processes must be the ones started.
fn plan_point(args: RunArgs, frame: &PrestartFrame) -> Result<Plan, PlanError> {
    let plan = Plan::new(args)?;
    let started: Vec<_> = frame
        .processes
        .iter()
        .map(|p| (p.name, without_gate(&p.args)))
        .collect();
    let planned: Vec<_> = plan
        .processes
        .iter()
        .map(|p| (p.name, p.args.clone()))
        .collect();
    if started != planned {
        return Err(PlanError::Settings {
            origin: "--prestart".into(),
            why: format!("the processes started ({started:?}) are not the plan's ({planned:?})"),
        });
    }
    Ok(plan)
}

fn without_gate(args: &[String]) -> Vec<String> {
    args.iter()
        .filter(|a| *a != crate::plan::GATE_FLAG)
        .cloned()
        .collect()
}

fn refused(why: String) -> RunError {
    RunError::Plan(PlanError::Settings {
        origin: "--prestart".into(),
        why,
    })
}

/// Start the frame's processes, each held at its gate (the plant last, as in every run). The
/// ones that started are returned whatever happens; the error says which one could not start.
fn start_held(frame: &PrestartFrame) -> (Vec<Process>, Result<(), LaunchError>) {
    let logs = frame.out.join("logs");
    let mut procs = vec![];
    for p in &frame.processes {
        let log = logs.join(format!("{}.log", p.name));
        match children::spawn_held(p.name, p.binary, &p.args, &log) {
            Ok(process) => procs.push(process),
            Err(e) => return (procs, Err(e.into())),
        }
    }
    (procs, Ok(()))
}

/// Open every gate. A process that cannot be told (it died while held) is the watch's to see.
fn open_gates(procs: &mut [Process]) {
    for p in procs.iter_mut() {
        if let Err(e) = p.release() {
            eprintln!("dfav: warning: {}: cannot open its start gate: {e}", p.name);
        }
    }
}

/// No run: close the gates, let the processes end (ended for good after [`END_GRACE`]), and
/// let the recorder's thread leave the bus. Nothing of the run is left in iceoryx2's root.
fn give_up(procs: &mut [Process], recorder: HeldRecorder) {
    for p in procs.iter_mut() {
        p.close_gate();
    }
    let mut all: Vec<&mut Process> = procs.iter_mut().collect();
    children::end_all(&mut all, END_GRACE);
    recorder.abandon();
    if procs.iter().any(|p| p.status.is_none_or(|s| !s.success())) {
        bus::cleanup_all_dead_nodes();
    }
}

/// Read the point from stdin: `set PATH=VALUE` lines, then `go`.
fn read_point(stop: &StopFlag) -> Point {
    let (tx, rx) = mpsc::channel();
    // A blocking read in a thread of its own, so that a signal is seen at once.
    std::thread::spawn(move || {
        let mut sets = vec![];
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { break };
            if line == "go" {
                let _ = tx.send(Point::Sets(sets));
                return;
            }
            match line.strip_prefix("set ") {
                Some(set) => sets.push(set.to_string()),
                None => {
                    let _ = tx.send(Point::Bad(line));
                    return;
                }
            }
        }
        let _ = tx.send(Point::Closed);
    });
    loop {
        match rx.recv_timeout(Duration::from_millis(10)) {
            // A signal and the end of stdin together (a parent that ends): the signal says why.
            Ok(Point::Closed) | Err(mpsc::RecvTimeoutError::Disconnected) if stop.stopped() => {
                return Point::Stopped
            }
            Ok(point) => return point,
            Err(mpsc::RecvTimeoutError::Disconnected) => return Point::Closed,
            Err(mpsc::RecvTimeoutError::Timeout) if stop.stopped() => return Point::Stopped,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
    }
}
