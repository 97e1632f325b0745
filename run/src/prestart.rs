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
//!
//! `--resident` (a sweep's worker) runs point after point on the same launcher, recorder and
//! processes: each point is `out DIR` (its run folder, where its run.stdout and run.stderr go
//! too), its `set` lines and `go`; the processes are given the point's scenario and logs at
//! their gates, and come back to them after the run. Each point ends with the line
//! `done CODE more` on the launcher's stdout (CODE: what `dfav run` would exit with), or
//! `done CODE last` when the worker cannot take another point (a process of the run failed, or
//! a signal came): it then ends its processes and exits with CODE.

use crate::children::{self, Process};
use crate::launch::{self, HeldRecorder, LaunchError, RecorderSetup};
use crate::plan::{prestart_frame, Plan, PlanError, PrestartFrame};
use crate::request::RunRequest;
use crate::run::{self, RunError};
use bus::process::StopFlag;
use dfav_recorder::record::Progress;
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// How long the held processes get to end after their gate closed without `go`.
const END_GRACE: Duration = Duration::from_secs(2);
/// How long a resident plant may take to say that its gate opened.
const RELEASE_LIMIT: Duration = Duration::from_secs(2);

/// What came on stdin.
enum Point {
    /// `go` after `out DIR` (a resident run's) and these `--set`s.
    Sets(Option<PathBuf>, Vec<String>),
    /// stdin ended without `go`.
    Closed,
    /// A signal came first.
    Stopped,
    /// A line that is neither `set PATH=VALUE` nor `go`.
    Bad(String),
}

pub fn run(mut args: RunRequest) -> Result<ExitCode, RunError> {
    // First: a signal from here on gives the run up cleanly.
    let stop = StopFlag::install();
    let frame = prestart_frame(&args)?;
    launch::pin_launcher_to(frame.launcher_cpu);
    launch::prepare_run_folder(&frame.out)?;
    bus::cleanup_all_dead_nodes();
    let recorder = launch::hold_recorder(&frame.run_id)?;
    let (mut procs, started) = start_held(&frame, args.resident);
    if let Err(e) = started {
        give_up(&mut procs, recorder);
        return Err(e.into());
    }
    let mut points = PointLines::new(args.resident);
    if args.resident {
        return serve(args, &frame, procs, recorder, &mut points, &stop);
    }
    let sets = match points.next(&stop) {
        Point::Sets(_, sets) => sets,
        other => return no_point(other, &frame, &mut procs, recorder),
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
    let progress = Arc::new(Progress::default());
    let recorder = recorder.release(RecorderSetup::of(&plan, &progress))?;
    let started_at = Instant::now();
    open_gates(&mut procs);
    let watch = run::watch_of(&plan, procs, &progress);
    let (recording, outcome) =
        run::watch_until_over(&plan, watch, Ok(()), &progress, recorder, &stop);
    run::finish(&plan, recording?, outcome, started_at)
}

/// What came instead of a point: the held processes are ended, and what is said of it.
fn no_point(
    point: Point,
    frame: &PrestartFrame,
    procs: &mut [Process],
    recorder: HeldRecorder,
) -> Result<ExitCode, RunError> {
    give_up(procs, recorder);
    match point {
        Point::Sets(..) | Point::Closed => {
            eprintln!(
                "dfav: pre-started run {}: no point came; nothing ran",
                frame.run_id
            );
            Ok(ExitCode::SUCCESS)
        }
        Point::Stopped => {
            eprintln!(
                "dfav: pre-started run {}: stopped by a signal before its point; nothing ran",
                frame.run_id
            );
            Ok(ExitCode::from(1))
        }
        Point::Bad(why) => Err(refused(why)),
    }
}

/// `--resident`: run point after point until stdin ends, on the same recorder and processes.
fn serve(
    args: RunRequest,
    frame: &PrestartFrame,
    mut procs: Vec<Process>,
    recorder: HeldRecorder,
    points: &mut PointLines,
    stop: &StopFlag,
) -> Result<ExitCode, RunError> {
    // Replies go to the stdout the worker was started with; each point's own output goes to
    // its run folder.
    let mut replies = match std::io::stdout().as_fd().try_clone_to_owned() {
        Ok(fd) => std::fs::File::from(fd),
        Err(e) => {
            give_up(&mut procs, recorder);
            return Err(refused(format!("cannot keep stdout for the replies: {e}")));
        }
    };
    let mut recorder = recorder;
    loop {
        let (out, sets) = match points.next(stop) {
            Point::Sets(Some(out), sets) => (out, sets),
            Point::Sets(None, _) => {
                let why = "a point without its `out DIR` line".to_string();
                return no_point(Point::Bad(why), frame, &mut procs, recorder);
            }
            other => return no_point(other, frame, &mut procs, recorder),
        };
        let (code, back) = match redirect_output(&out) {
            Ok(()) => run_point(&args, frame, &mut procs, recorder, out, sets, stop),
            Err(e) => {
                eprintln!("dfav: error: {e}");
                (2, Some(recorder))
            }
        };
        let _ = std::io::Write::flush(&mut std::io::stdout());
        let goes_on = back.is_some() && !stop.stopped() && !procs.iter_mut().any(Process::exited);
        let reply = format!("done {code} {}\n", if goes_on { "more" } else { "last" });
        let answered = std::io::Write::write_all(&mut replies, reply.as_bytes()).is_ok();
        match back {
            Some(held) if goes_on && answered => recorder = held,
            Some(held) => {
                give_up(&mut procs, held);
                return Ok(ExitCode::from(code));
            }
            None => {
                end_processes(&mut procs);
                return Ok(ExitCode::from(code));
            }
        }
    }
}

/// From now on the launcher's stdout and stderr go to run.stdout and run.stderr in `out`.
fn redirect_output(out: &Path) -> Result<(), LaunchError> {
    std::fs::create_dir_all(out).map_err(|e| LaunchError::Output(out.to_path_buf(), e))?;
    let file = |name: &str| {
        let path = out.join(name);
        std::fs::File::create(&path).map_err(|e| LaunchError::Output(path, e))
    };
    let (stdout, stderr) = (file("run.stdout")?, file("run.stderr")?);
    let redirect = |name: &str, e: nix::Error| LaunchError::Output(out.join(name), e.into());
    nix::unistd::dup2_stdout(&stdout).map_err(|e| redirect("run.stdout", e))?;
    nix::unistd::dup2_stderr(&stderr).map_err(|e| redirect("run.stderr", e))
}

/// One point of a resident run, in `out`: its exit code (errors are written to run.stderr, as
/// `dfav run` writes them) and the recorder, held again, unless it was lost.
fn run_point(
    args: &RunRequest,
    frame: &PrestartFrame,
    procs: &mut Vec<Process>,
    recorder: HeldRecorder,
    out: PathBuf,
    sets: Vec<String>,
    stop: &StopFlag,
) -> (u8, Option<HeldRecorder>) {
    let error = |e: RunError| {
        eprintln!("dfav: error: {e}");
        2
    };
    let mut point = args.clone();
    point.out = Some(out);
    point.scenario.sets.extend(sets);
    let plan = match plan_point(point, frame) {
        Ok(plan) => plan,
        Err(e) => return (error(e.into()), Some(recorder)),
    };
    let prepared =
        launch::prepare_run_folder(&plan.out).and_then(|()| launch::write_scenario(&plan));
    if let Err(e) = prepared {
        return (error(e.into()), Some(recorder));
    }
    // The plant first: every READY beat of the run (the recorder's, the supervisor's, the
    // controller's) must come after it forgot the run before.
    let started_at = Instant::now();
    let logs = plan.logs();
    let (plant, others): (Vec<&mut Process>, Vec<&mut Process>) =
        procs.iter_mut().partition(|p| p.name == "plant");
    let release = |p: &mut Process| {
        let log = logs.join(format!("{}.log", p.name));
        let opened = p.release_to(&plan.scenario_file(), &log);
        if let Err(e) = &opened {
            eprintln!("dfav: warning: {}: cannot open its start gate: {e}", p.name);
        }
        opened.is_ok()
    };
    for p in plant {
        if release(p) && !p.await_release(RELEASE_LIMIT) {
            eprintln!("dfav: warning: the plant did not say it opened its start gate");
        }
    }
    let progress = Arc::new(Progress::default());
    let thread = match recorder.release(RecorderSetup::of(&plan, &progress)) {
        Ok(thread) => thread,
        Err(e) => {
            // The plant waits for a recorder that will not come: end the run's processes.
            let mut all: Vec<&mut Process> = procs.iter_mut().collect();
            children::end_all(&mut all, Duration::ZERO);
            return (error(e.into()), None);
        }
    };
    for p in others {
        release(p);
    }
    let watch = run::watch_of(&plan, std::mem::take(procs), &progress);
    let (outcome, back) = run::watch_to_end(&plan, watch, Ok(()), &progress, stop);
    *procs = back;
    let (recording, recorder) = match thread.finish_held() {
        Ok((recording, held)) => (recording, Some(held)),
        Err(e) => return (error(e.into()), None),
    };
    match run::finish_code(&plan, recording, outcome, started_at) {
        Ok(code) => (code, recorder),
        Err(e) => (error(e), recorder),
    }
}

/// The plan of the point, as `dfav run` makes it; its processes must be the ones started.
fn plan_point(args: RunRequest, frame: &PrestartFrame) -> Result<Plan, PlanError> {
    let plan = Plan::new(args)?;
    let started: Vec<_> = frame
        .processes
        .iter()
        .map(|p| (p.name, without_gate(&p.args)))
        .collect();
    let planned: Vec<_> = plan
        .processes
        .iter()
        .map(|p| (p.name, without_gate(&p.args)))
        .collect();
    if started != planned {
        return Err(PlanError::Settings {
            origin: "--prestart".into(),
            why: format!("the processes started ({started:?}) are not the plan's ({planned:?})"),
        });
    }
    Ok(plan)
}

/// A process's arguments without what only a pre-started one has (`--gate`, `--resident`)
/// and without its scenario file (a resident process is given each point's at its gate).
fn without_gate(args: &[String]) -> Vec<String> {
    let mut kept = vec![];
    let mut skip = false;
    for a in args {
        if std::mem::take(&mut skip) {
            continue;
        }
        match a.as_str() {
            crate::plan::GATE_FLAG | crate::plan::RESIDENT_FLAG => {}
            "--scenario" => skip = true,
            _ => kept.push(a.clone()),
        }
    }
    kept
}

fn refused(why: String) -> RunError {
    RunError::Plan(PlanError::Settings {
        origin: "--prestart".into(),
        why,
    })
}

/// Start the frame's processes, each held at its gate (the plant last, as in every run). The
/// ones that started are returned whatever happens; the error says which one could not start.
fn start_held(frame: &PrestartFrame, resident: bool) -> (Vec<Process>, Result<(), LaunchError>) {
    let logs = frame.out.join("logs");
    let mut procs = vec![];
    let spawn = if resident {
        children::spawn_resident
    } else {
        children::spawn_held
    };
    for p in &frame.processes {
        let log = logs.join(format!("{}.log", p.name));
        match spawn(p.name, p.binary, &p.args, &log) {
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
    end_processes(procs);
    recorder.abandon();
}

/// Close the gates and let the processes end (ended for good after [`END_GRACE`]).
fn end_processes(procs: &mut [Process]) {
    for p in procs.iter_mut() {
        p.close_gate();
    }
    let mut all: Vec<&mut Process> = procs.iter_mut().collect();
    children::end_all(&mut all, END_GRACE);
    if procs.iter().any(|p| p.status.is_none_or(|s| !s.success())) {
        bus::cleanup_all_dead_nodes();
    }
}

/// stdin, a line at a time ([`bus::process::stdin_lines`]).
struct PointLines {
    lines: mpsc::Receiver<String>,
    resident: bool,
}

impl PointLines {
    fn new(resident: bool) -> PointLines {
        PointLines {
            lines: bus::process::stdin_lines(),
            resident,
        }
    }

    /// The next point: (`out DIR`, a resident run's,) `set PATH=VALUE` lines, then `go`.
    fn next(&mut self, stop: &StopFlag) -> Point {
        let (mut out, mut sets) = (None, vec![]);
        loop {
            let line = match self.lines.recv_timeout(Duration::from_millis(10)) {
                Ok(line) => line,
                // A signal and the end of stdin together (a parent that ends): the signal says why.
                Err(_) if stop.stopped() => return Point::Stopped,
                Err(mpsc::RecvTimeoutError::Disconnected) => return Point::Closed,
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
            };
            if line == "go" {
                return Point::Sets(out, sets);
            }
            match (line.split_once(' '), self.resident) {
                (Some(("set", set)), _) => sets.push(set.to_string()),
                (Some(("out", dir)), true) if !dir.is_empty() => out = Some(PathBuf::from(dir)),
                _ => {
                    return Point::Bad(format!(
                        "stdin line `{line}`: expected {}`set PATH=VALUE` or `go`",
                        if self.resident { "`out DIR`, " } else { "" }
                    ))
                }
            }
        }
    }
}
