//! The launcher's watch over a running run: every 5 ms (every 0.2 ms once the recorder has the
//! terminal step, when the processes are about to end) it applies due fault injections, reaps
//! children, decides what each death means, restarts a controller when asked to, and says when
//! the run is over.
//!
//! | process that ends early | what the launcher does                                         |
//! |-------------------------|----------------------------------------------------------------|
//! | plant                   | the run ends: every other process is stopped, exit status 1    |
//! | controller              | the run goes on (the plant flies its failsafe); restarted with `--restart-on-failure controller` (at most 3 times); exit status 1 unless restarted |
//! | supervisor              | the run goes on (the plant flies its failsafe); exit status 1  |
//! | viewer-bridge           | the run goes on; the recording so far is kept; exit status 0, noted in the report |
//!
//! A process in an external seat (`--external`) is not a child: the launcher watches its pid,
//! and its end before the plant's is a failure like the built-in process's (never restarted).
//!
//! A process that exits with status 0 (it handled the terminal state) or ends after the plant
//! ended normally is the normal end of the run.

use crate::children::{self, Process};
use crate::inject::{Fault, Planned};
use crate::launch::LaunchError;
use crate::seat::{ExternalSeat, SeatLife};
use bus::process::process_alive;
use dfav_recorder::record::{FailsafeSpan, Progress};
use nix::sys::signal::Signal;
use serde_json::Value;
use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Restarts allowed per process.
const MAX_RESTARTS: u32 = 3;
/// Poll period of the watch loop (the recorder wakes it early when the terminal step is in).
const POLL: Duration = Duration::from_millis(5);
/// Poll period once the recorder has the terminal step: the processes end within a few
/// milliseconds, and each poll period the launcher sleeps past their end is start-up cost of the
/// next run of a sweep.
const END_POLL: Duration = Duration::from_micros(200);
/// How long after an external seat's process is gone the launcher waits for the run's end
/// before it counts that as a failure.
const EXTERNAL_END_GRACE: Duration = Duration::from_millis(300);
/// How long the others may take to end after the plant ended.
const END_GRACE: Duration = Duration::from_secs(3);
/// How long the processes other than the viewer-bridge get to end on their own after the plant
/// ended normally (a fatal end gives them none).
const STOP_GRACE: Duration = Duration::from_secs(10);
/// How long the viewer-bridge gets, at any end of the run, to log the steps it still holds (up to
/// one file batch, `--batch-secs`, plus its channel) and close the .rrd with its footer: its own
/// final flush waits at most 30 s, and SIGKILL would lose the last batch and the footer.
const BRIDGE_FLUSH_GRACE: Duration = Duration::from_secs(40);

/// A process that ended before the plant ended the run.
pub struct Failure {
    pub process: &'static str,
    pub pid: u32,
    pub status: String,
    pub last_error: Option<String>,
    /// Recorder step and sim time when the launcher noticed, and CLOCK_MONOTONIC ns.
    pub detected_step: u64,
    pub detected_t: f64,
    pub detected_ns: u64,
    /// The kill injected for it (CLOCK_MONOTONIC ns when sent), if any.
    pub injected_ns: Option<u64>,
    /// Pid of the restarted process.
    pub restarted_pid: Option<u32>,
    pub fatal: bool,
    /// The step and sim time from which the plant's failsafe flew for this death, from the
    /// plant's own record (filled in once the recording is in, [`WatchOutcome::locate_failsafe`]).
    pub failsafe_from: Option<(u64, f64)>,
}

impl Failure {
    /// The failure in one line. Once the recording is in, it names the step at which the
    /// plant's failsafe started for it; until then (the warning printed when the launcher finds
    /// the process gone) the step at which the launcher noticed, which in lockstep can be
    /// hundreds of steps later (the plant flies the failsafe without waiting).
    pub fn describe(&self) -> String {
        let why = self
            .last_error
            .as_ref()
            .map(|l| format!(": {l}"))
            .unwrap_or_default();
        match self.failsafe_from {
            Some((step, t)) => format!(
                "{} (pid {}) {}: the plant's failsafe flew from step {step} (t = {t:.3} s){why}",
                self.process, self.pid, self.status
            ),
            None => format!(
                "{} (pid {}) {}; noticed by the launcher at step {} (t = {:.3} s){why}",
                self.process, self.pid, self.status, self.detected_step, self.detected_t
            ),
        }
    }

    /// Does this failure make the run "not carried out" (exit status 1)?
    pub fn counts(&self) -> bool {
        self.fatal || (self.process != "viewer-bridge" && self.restarted_pid.is_none())
    }
}

impl Failure {
    /// What was done about it, in words.
    pub fn handling(&self) -> &'static str {
        handling(self.process, self.fatal, self.restarted_pid.is_some())
    }
}

fn handling(process: &str, fatal: bool, restarted: bool) -> &'static str {
    match process {
        _ if fatal => "the run ended (the plant is the truth: nothing to go on with)",
        "controller" if restarted => {
            "plant failsafe until the restarted controller's first valid command"
        }
        "controller" | "supervisor" => "plant failsafe (model::failsafe) to the end of the run",
        _ => "the run went on without it; the recording so far is kept",
    }
}

pub struct Watch {
    procs: Vec<Process>,
    planned: Vec<Planned>,
    failures: Vec<Failure>,
    progress: Arc<Progress>,
    restart: Vec<String>,
    restarts: std::collections::HashMap<&'static str, u32>,
    plant_ended: Option<Instant>,
    rate: f64,
    /// Processes in external seats (`--external`): not children, watched by their pid.
    external: Vec<ExternalSeat>,
    /// The external seats whose process was found gone, with when (the failure's detection:
    /// recorder step, sim time, CLOCK_MONOTONIC ns, and the instant), and whether it is judged.
    external_gone: Vec<(u32, u64, f64, u64, Instant, bool)>,
    /// Their heartbeats: a seat that said DONE before it left ended normally.
    lives: Vec<SeatLife>,
}

/// What ended a run before the plant ended it.
#[derive(Debug)]
pub enum Fatal {
    /// A process could not start.
    NotStarted(LaunchError),
    /// The plant ended with a failure (its [`Failure::describe`]).
    PlantDied(String),
    /// A process died before the plant took its first step (its [`Failure::describe`]): the
    /// plant would only wait for it to become ready.
    DiedBeforeStart(String),
    /// The launcher got SIGINT/SIGTERM.
    Interrupted,
}

impl fmt::Display for Fatal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fatal::NotStarted(e) => write!(f, "{e}"),
            Fatal::PlantDied(why) => write!(f, "{why}"),
            Fatal::DiedBeforeStart(why) => write!(f, "{why}, before the run started"),
            Fatal::Interrupted => write!(
                f,
                "interrupted by a signal: processes stopped, outputs written so far kept"
            ),
        }
    }
}

/// One process of the run as it ended.
pub struct ProcessRecord {
    pub name: &'static str,
    pub pid: u32,
    /// How it ended ("exited with code 0", "unknown" if it was never reaped).
    pub status: String,
    pub log: PathBuf,
    /// Its log's lines about the real-time options it was given.
    pub options: Vec<String>,
    /// It exited with status 0 (so its iceoryx2 node was removed by itself).
    pub exited_cleanly: bool,
}

/// What the watch saw of a run, for the report: how it ended, what failed, the faults it
/// applied, the processes as they ended and what they said last.
pub struct WatchOutcome {
    pub fatal: Option<Fatal>,
    pub failures: Vec<Failure>,
    /// The launcher-side faults (kill, stall) and what became of each.
    pub injections: Vec<Planned>,
    pub processes: Vec<ProcessRecord>,
    /// The last JSON line of the viewer-bridge's log (its own summary).
    pub bridge_summary: Option<Value>,
    /// What the plant's log says after "run ended: ".
    pub plant_end: Option<String>,
    /// What `--pm-qos` held during the run.
    pub pm_qos: Option<String>,
    /// Wall time from the launch to the end of the recording.
    pub wall: Duration,
    /// The seats taken by external processes (`--external`).
    pub external: Vec<ExternalSeat>,
}

impl WatchOutcome {
    /// Name in each failure of a controller or a supervisor the step from which the plant's
    /// failsafe flew for its death, from the recorded failsafe spans (`spans`, in step order):
    /// the span flown for that death nearest to the launcher's detection, as report.json's
    /// `failsafe_t`.
    pub fn locate_failsafe(&mut self, spans: &[FailsafeSpan]) {
        for f in &mut self.failures {
            let Some(cause) = dfav_recorder::failsafe::death_of(f.process) else {
                continue;
            };
            f.failsafe_from = spans
                .iter()
                .filter(|sp| sp.causes.contains(&cause))
                .min_by_key(|sp| sp.from_step.abs_diff(f.detected_step))
                .map(|sp| (sp.from_step, sp.t_from));
        }
    }

    /// The run's exit status: 1 when it was not carried out ([`WatchOutcome::failure`]), else 0.
    pub fn exit_code(&self) -> u8 {
        u8::from(self.failure().is_some())
    }

    /// Why the run was not carried out: the fatal end, else every failure that counts and was
    /// not recovered. None: the run completed.
    pub fn failure(&self) -> Option<String> {
        let unrecovered: Vec<String> = self
            .failures
            .iter()
            .filter(|f| f.counts() && !f.fatal)
            .map(|f| f.describe())
            .collect();
        self.fatal
            .as_ref()
            .map(|f| f.to_string())
            .or_else(|| (!unrecovered.is_empty()).then(|| unrecovered.join("; ")))
    }
}

impl Watch {
    pub fn new(
        procs: Vec<Process>,
        faults: &[Fault],
        restart: Vec<String>,
        progress: Arc<Progress>,
        rate: f64,
    ) -> Watch {
        let planned = faults
            .iter()
            .filter(|f| f.launcher_time().is_some())
            .cloned()
            .map(Planned::new)
            .collect();
        Watch {
            procs,
            planned,
            failures: vec![],
            progress,
            restart,
            restarts: Default::default(),
            plant_ended: None,
            rate,
            external: vec![],
            external_gone: vec![],
            lives: vec![],
        }
    }

    /// Watch the processes in external seats too (by pid: the launcher did not start them).
    pub fn with_external(mut self, external: Vec<ExternalSeat>, lives: Vec<SeatLife>) -> Watch {
        self.external = external;
        self.lives = lives;
        self
    }

    /// An external seat whose process is gone before the plant ended is a failure like a
    /// child's death (the plant flies its failsafe; its own watch found it by the same pid).
    /// A seat that leaves after the terminal step ends like a built-in process that exits 0: its
    /// heartbeat said DONE, or the plant ended before it was found gone (the launcher cannot
    /// read the exit status of a process it did not start). Judged [`EXTERNAL_END_GRACE`] after
    /// it is found gone, or at once when the plant has ended.
    fn reap_external(&mut self) {
        let (step, t, ns) = (self.step(), self.sim_time(), bus::clock::now_ns());
        // Read every seat's beats while it lives: a DONE sent just before the process exits must
        // not be missed because its pid was found gone first.
        for life in self.lives.iter_mut() {
            life.said_done();
        }
        for seat in &self.external {
            if !self.external_gone.iter().any(|g| g.0 == seat.pid) && !process_alive(seat.pid) {
                self.external_gone
                    .push((seat.pid, step, t, ns, Instant::now(), false));
            }
        }
        for i in 0..self.external_gone.len() {
            let (pid, step, t, ns, since, judged) = self.external_gone[i];
            let said_done = self
                .lives
                .iter_mut()
                .find(|l| l.pid == pid)
                .is_some_and(|l| l.said_done());
            // Gone after the plant ended, or after saying DONE: the run's normal end.
            let after_plant = self.plant_ended.is_some_and(|end| end <= since);
            let ended_normally = after_plant || said_done;
            if judged
                || (!ended_normally
                    && since.elapsed() < EXTERNAL_END_GRACE
                    && self.plant_ended.is_none())
            {
                continue;
            }
            self.external_gone[i].5 = true;
            if ended_normally {
                continue;
            }
            let Some(seat) = self.external.iter().find(|s| s.pid == pid) else {
                continue;
            };
            let injected_ns = self
                .planned
                .iter()
                .filter(|pl| matches!(pl.fault, Fault::Kill { .. }) && pl.pid == Some(seat.pid))
                .find_map(|pl| pl.applied.map(|a| a.2));
            let failure = Failure {
                process: seat.role.name(),
                pid: seat.pid,
                status: "ended (external process: its pid is gone)".into(),
                last_error: None,
                detected_step: step,
                detected_t: t,
                detected_ns: ns,
                injected_ns,
                restarted_pid: None,
                fatal: false,
                failsafe_from: None,
            };
            eprintln!("dfav: warning: {}", failure.describe());
            self.failures.push(failure);
        }
    }

    /// Watch until the run is over: None when the plant ended it (and the others ended or were
    /// given their grace).
    pub fn run(
        &mut self,
        stop: &bus::process::StopFlag,
        mut tick: impl FnMut(f64),
    ) -> Option<Fatal> {
        self.progress.watch_from_here();
        loop {
            self.inject_due();
            if let Some(fatal) = self.reap() {
                return Some(fatal);
            }
            if self.over() {
                return None;
            }
            if stop.stopped() {
                return Some(Fatal::Interrupted);
            }
            tick(self.sim_time());
            let ending = self.progress.terminal.load(Ordering::Relaxed);
            self.progress.wait(if ending { END_POLL } else { POLL });
        }
    }

    fn sim_time(&self) -> f64 {
        self.progress.t_us.load(Ordering::Relaxed) as f64 / 1e6
    }

    fn step(&self) -> u64 {
        (self.sim_time() * self.rate).round() as u64
    }

    /// Kill or stall what is due at the recorder's progress; resume stalls whose time is up.
    fn inject_due(&mut self) {
        let (t, k, now) = (self.sim_time(), self.step(), bus::clock::now_ns());
        for plan in self.planned.iter_mut() {
            if let Some(resume) = plan.resume_at.filter(|r| now >= *r) {
                let _ = resume;
                signal_pid(plan.pid, Signal::SIGCONT);
                plan.resume_at = None;
            }
            let Some((at, name)) = plan.fault.launcher_time() else {
                continue;
            };
            if plan.applied.is_some() || t < at {
                continue;
            }
            let Some(p) = self.procs.iter_mut().find(|p| p.name == name) else {
                if let Some(seat) = self.external.iter().find(|s| s.role.name() == name) {
                    // An external seat: the same signal, by its pid.
                    let sig = match plan.fault {
                        Fault::Stall { ms, .. } => {
                            plan.resume_at = Some(now + ms * 1_000_000);
                            Signal::SIGSTOP
                        }
                        _ => Signal::SIGKILL,
                    };
                    signal_pid(Some(seat.pid), sig);
                    plan.pid = Some(seat.pid);
                    plan.applied = Some((k, t, bus::clock::now_ns()));
                    continue;
                }
                plan.note = Some(format!("{name} is not running in this run"));
                plan.applied = Some((k, t, now));
                continue;
            };
            if p.poll().is_some() {
                plan.note = Some(format!("{name} had already ended"));
            } else if let Fault::Stall { ms, .. } = plan.fault {
                p.signal(Signal::SIGSTOP);
                plan.resume_at = Some(now + ms * 1_000_000);
            } else {
                p.signal(Signal::SIGKILL);
            }
            plan.pid = Some(p.pid());
            plan.applied = Some((k, t, bus::clock::now_ns()));
        }
    }

    /// Reap children that ended; returns the fatal one.
    fn reap(&mut self) -> Option<Fatal> {
        // The plant first: when it ended, the others ending is a consequence, not a failure.
        if let Some(end) = self.reap_plant() {
            return Some(end);
        }
        self.reap_external();
        let mut restart = vec![];
        for i in 0..self.procs.len() {
            let p = &mut self.procs[i];
            if p.name == "plant" || p.status.is_some() || p.poll().is_none() {
                continue;
            }
            let started = self.progress.started.load(Ordering::Relaxed);
            let means = end_means(
                p.name,
                p.status.is_some_and(|s| s.success()),
                self.plant_ended.is_some(),
                started,
                self.restart.iter().any(|r| r == p.name),
            );
            let EndMeans::Failure { fatal } = means else {
                continue;
            };
            let failure = self.failure_of(i, fatal);
            if failure.fatal {
                let text = failure.describe();
                self.failures.push(failure);
                return Some(Fatal::DiedBeforeStart(text));
            }
            eprintln!("dfav: warning: {}", failure.describe());
            self.failures.push(failure);
            restart.push(i);
        }
        for i in restart {
            self.maybe_restart(i);
        }
        None
    }

    fn reap_plant(&mut self) -> Option<Fatal> {
        let i = self.procs.iter().position(|p| p.name == "plant")?;
        if self.plant_ended.is_some() || self.procs[i].status.is_some() {
            return None;
        }
        let status = self.procs[i].poll()?;
        let EndMeans::Failure { fatal } = end_means("plant", status.success(), false, true, false)
        else {
            self.plant_ended = Some(Instant::now());
            return None;
        };
        let failure = self.failure_of(i, fatal);
        let text = failure.describe();
        self.failures.push(failure);
        Some(Fatal::PlantDied(text))
    }

    fn failure_of(&self, i: usize, fatal: bool) -> Failure {
        let p = &self.procs[i];
        let injected_ns = self
            .planned
            .iter()
            .filter(|pl| matches!(pl.fault, Fault::Kill { .. }) && pl.pid == Some(p.pid()))
            .find_map(|pl| pl.applied.map(|a| a.2));
        Failure {
            process: p.name,
            pid: p.pid(),
            status: p
                .status
                .as_ref()
                .map(children::Ended::describe)
                .unwrap_or_default(),
            last_error: p.last_log_line("error"),
            detected_step: self.step(),
            detected_t: self.sim_time(),
            detected_ns: bus::clock::now_ns(),
            injected_ns,
            restarted_pid: None,
            fatal,
            failsafe_from: None,
        }
    }

    /// `--restart-on-failure NAME`: start it again (it rejoins at the current step).
    fn maybe_restart(&mut self, i: usize) {
        let name = self.procs[i].name;
        let n = self.restarts.entry(name).or_insert(0);
        if !self.restart.iter().any(|r| r == name) || *n >= MAX_RESTARTS {
            return;
        }
        *n += 1;
        bus::cleanup_all_dead_nodes();
        let args = restart_args(&self.procs[i].args);
        match self.procs[i].respawn(&args) {
            Ok(new) => {
                eprintln!("dfav: restarted {name} (pid {})", new.pid());
                if let Some(f) = self.failures.last_mut() {
                    f.restarted_pid = Some(new.pid());
                }
                let old = std::mem::replace(&mut self.procs[i], new);
                self.procs.push(old);
            }
            Err(e) => eprintln!("dfav: warning: could not restart {name}: {e}"),
        }
    }

    /// The plant ended and the others ended too, or had their grace.
    fn over(&mut self) -> bool {
        let Some(t) = self.plant_ended else {
            return false;
        };
        let others_done = self
            .procs
            .iter_mut()
            .filter(|p| p.name != "viewer-bridge")
            .all(|p| p.poll().is_some());
        others_done || t.elapsed() > END_GRACE
    }

    /// Processes that are still stopped by a stall are resumed (so that they can end).
    fn resume_stalled(&mut self) {
        for plan in self.planned.iter_mut().filter(|p| p.resume_at.is_some()) {
            signal_pid(plan.pid, Signal::SIGCONT);
            plan.resume_at = None;
        }
    }

    /// End every process (after the plant's normal end they get [`STOP_GRACE`] to finish on
    /// their own, after a fatal end none), then say what became of them. The viewer-bridge is
    /// told to stop (SIGTERM) after a fatal end and always gets [`BRIDGE_FLUSH_GRACE`], so the
    /// recording ends with the last step it received and its footer, however the run ended.
    /// The processes come back with it (a resident run's, back at their gates, go on to the
    /// next point).
    pub fn end(mut self, fatal: Option<Fatal>) -> (WatchOutcome, Vec<Process>) {
        self.resume_stalled();
        let grace = if fatal.is_some() {
            Duration::from_millis(0)
        } else {
            STOP_GRACE
        };
        let (mut bridge, mut others): (Vec<&mut Process>, Vec<&mut Process>) = self
            .procs
            .iter_mut()
            .partition(|p| p.name == "viewer-bridge");
        if fatal.is_some() {
            for p in &bridge {
                p.signal(Signal::SIGTERM);
            }
        }
        children::end_all(&mut others, grace);
        children::end_all(&mut bridge, BRIDGE_FLUSH_GRACE);
        let procs = &self.procs;
        let bridge_summary = procs
            .iter()
            .find(|p| p.name == "viewer-bridge")
            .and_then(|p| std::fs::read_to_string(&p.log).ok())
            .and_then(|t| {
                t.lines()
                    .rev()
                    .find_map(|l| serde_json::from_str::<Value>(l).ok())
            });
        let processes = procs
            .iter()
            .map(|p| ProcessRecord {
                name: p.name,
                pid: p.pid(),
                status: p
                    .status
                    .as_ref()
                    .map(children::Ended::describe)
                    .unwrap_or_else(|| "unknown".into()),
                log: p.log.clone(),
                options: p.log_lines(": option "),
                exited_cleanly: p.status.is_some_and(|s| s.success()),
            })
            .collect();
        let plant_end = procs
            .iter()
            .find(|p| p.name == "plant")
            .and_then(|p| p.last_log_line("run ended:"))
            .and_then(|l| l.split("run ended: ").nth(1).map(str::to_string));
        let outcome = WatchOutcome {
            fatal,
            failures: self.failures,
            injections: self.planned,
            processes,
            bridge_summary,
            plant_end,
            pm_qos: None,
            wall: Duration::ZERO,
            external: self.external,
        };
        (outcome, self.procs)
    }
}

/// What the end of a process means for the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EndMeans {
    /// The run's normal end (or a consequence of it).
    Normal,
    /// A failure; a fatal one ends the run.
    Failure { fatal: bool },
}

/// What it means that the process `name` ended (`success`: exit status 0 or back at its gate),
/// given whether the plant had ended normally before, the plant had taken its first step, and
/// the process is restarted on failure. The plant's end is the run's end: normal with status 0,
/// fatal otherwise. Another process that exits 0 handled the terminal state (or found the plant
/// gone), and any that ends after the plant ended normally ends with the run; else it failed,
/// fatally if the plant had not started (it would only wait for it) and it is not restarted.
fn end_means(
    name: &str,
    success: bool,
    plant_ended: bool,
    started: bool,
    restartable: bool,
) -> EndMeans {
    if name == "plant" {
        return if success {
            EndMeans::Normal
        } else {
            EndMeans::Failure { fatal: true }
        };
    }
    if plant_ended || success {
        return EndMeans::Normal;
    }
    EndMeans::Failure {
        fatal: !started && !restartable,
    }
}

/// A restarted process gets the same arguments, without the one-shot fault injection.
fn restart_args(args: &[String]) -> Vec<String> {
    let mut out = vec![];
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
            continue;
        }
        if a == "--corrupt-command-at" {
            skip = true;
            continue;
        }
        out.push(a.clone());
    }
    out
}

fn signal_pid(pid: Option<u32>, sig: Signal) {
    if let Some(pid) = pid {
        let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid as i32), sig);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dfav_recorder::failsafe::FailsafeCause;

    fn span(from_step: u64, causes: Vec<FailsafeCause>) -> FailsafeSpan {
        FailsafeSpan {
            from_step,
            to_step: from_step + 10,
            t_from: from_step as f64 / 1000.0,
            causes,
            last_command_before: None,
            detection_delay_steps: None,
            flagged_stamp_ns: 0,
        }
    }

    fn outcome_with(process: &'static str, detected_step: u64) -> WatchOutcome {
        WatchOutcome {
            fatal: None,
            failures: vec![Failure {
                process,
                pid: 42,
                status: "ended (external process: its pid is gone)".into(),
                last_error: None,
                detected_step,
                detected_t: detected_step as f64 / 1000.0,
                detected_ns: 0,
                injected_ns: None,
                restarted_pid: None,
                fatal: false,
                failsafe_from: None,
            }],
            injections: vec![],
            processes: vec![],
            bridge_summary: None,
            plant_end: None,
            pm_qos: None,
            wall: Duration::ZERO,
            external: vec![],
        }
    }

    #[test]
    fn the_failure_line_names_the_step_the_failsafe_started_at_not_the_launchers() {
        // A seat gone at step 1000, noticed by the launcher at step 1494 (lockstep flew on).
        let mut o = outcome_with("controller", 1494);
        let live = o.failures[0].describe();
        assert!(
            live.contains("noticed by the launcher at step 1494"),
            "{live}"
        );
        o.locate_failsafe(&[
            span(300, vec![FailsafeCause::ChainSilent]),
            span(1000, vec![FailsafeCause::ControllerDead]),
        ]);
        let line = o.failure().unwrap();
        assert!(
            line.contains("failsafe flew from step 1000 (t = 1.000 s)"),
            "{line}"
        );
        assert!(!line.contains("1494"), "{line}");
    }

    #[test]
    fn a_death_without_a_failsafe_keeps_the_launchers_step() {
        let mut o = outcome_with("viewer-bridge", 700);
        o.locate_failsafe(&[span(650, vec![FailsafeCause::ControllerDead])]);
        assert_eq!(o.failures[0].failsafe_from, None);
        assert!(o.failures[0].describe().contains("at step 700"));
    }

    fn failure(process: &'static str, fatal: bool, restarted: Option<u32>) -> Failure {
        let mut f = outcome_with(process, 10).failures.remove(0);
        f.fatal = fatal;
        f.restarted_pid = restarted;
        f.status = "killed by signal 9 (SIGKILL)".into();
        f
    }

    #[test]
    fn the_plants_end_is_the_runs_end() {
        // Whatever else is known, the plant's status decides.
        for (plant_ended, started, restartable) in [(false, false, false), (true, true, true)] {
            assert_eq!(
                end_means("plant", true, plant_ended, started, restartable),
                EndMeans::Normal
            );
            assert_eq!(
                end_means("plant", false, plant_ended, started, restartable),
                EndMeans::Failure { fatal: true }
            );
        }
    }

    #[test]
    fn another_process_fails_unless_it_exits_0_or_ends_after_the_plant() {
        for name in ["controller", "supervisor", "viewer-bridge"] {
            assert_eq!(end_means(name, true, false, true, false), EndMeans::Normal);
            assert_eq!(end_means(name, false, true, true, false), EndMeans::Normal);
            assert_eq!(
                end_means(name, false, false, true, false),
                EndMeans::Failure { fatal: false },
                "{name} dying mid-run: the run goes on"
            );
            assert_eq!(
                end_means(name, false, false, false, false),
                EndMeans::Failure { fatal: true },
                "{name} dying before the first step: the plant would only wait"
            );
            assert_eq!(
                end_means(name, false, false, false, true),
                EndMeans::Failure { fatal: false },
                "{name} restarted on failure, even before the first step"
            );
        }
    }

    #[test]
    fn what_counts_against_the_run_and_what_was_done_about_it() {
        let f = failure("controller", false, None);
        assert!(f.counts());
        assert_eq!(
            f.handling(),
            "plant failsafe (model::failsafe) to the end of the run"
        );
        let f = failure("controller", false, Some(7));
        assert!(!f.counts());
        assert_eq!(
            f.handling(),
            "plant failsafe until the restarted controller's first valid command"
        );
        let f = failure("supervisor", false, None);
        assert!(f.counts());
        assert_eq!(
            f.handling(),
            "plant failsafe (model::failsafe) to the end of the run"
        );
        let f = failure("viewer-bridge", false, None);
        assert!(!f.counts(), "the bridge's death is noted, exit status 0");
        assert_eq!(
            f.handling(),
            "the run went on without it; the recording so far is kept"
        );
        for p in ["plant", "viewer-bridge", "controller"] {
            let f = failure(p, true, None);
            assert!(f.counts());
            assert_eq!(
                f.handling(),
                "the run ended (the plant is the truth: nothing to go on with)"
            );
        }
    }

    #[test]
    fn the_runs_failure_and_exit_code() {
        let mut o = outcome_with("viewer-bridge", 5);
        assert_eq!(o.failure(), None);
        assert_eq!(o.exit_code(), 0);

        // Every unrecovered failure that counts, joined; a restarted one is recovered.
        o.failures = vec![
            failure("controller", false, Some(9)),
            failure("supervisor", false, None),
            failure("viewer-bridge", false, None),
            failure("controller", false, None),
        ];
        let line = o.failure().unwrap();
        assert_eq!(
            line,
            "supervisor (pid 42) killed by signal 9 (SIGKILL); noticed by the launcher at step 10 (t = 0.010 s); \
             controller (pid 42) killed by signal 9 (SIGKILL); noticed by the launcher at step 10 (t = 0.010 s)"
        );
        assert_eq!(o.exit_code(), 1);

        // A fatal end is the reason, whatever else failed.
        o.fatal = Some(Fatal::Interrupted);
        assert_eq!(
            o.failure().unwrap(),
            "interrupted by a signal: processes stopped, outputs written so far kept"
        );
        o.fatal = Some(Fatal::DiedBeforeStart("controller (pid 3) exited".into()));
        assert_eq!(
            o.failure().unwrap(),
            "controller (pid 3) exited, before the run started"
        );
        o.fatal = Some(Fatal::PlantDied("plant (pid 4) exited with code 1".into()));
        assert_eq!(o.failure().unwrap(), "plant (pid 4) exited with code 1");
        assert_eq!(o.exit_code(), 1);
    }

    #[test]
    fn a_failure_line_carries_the_processes_last_error() {
        let mut f = failure("controller", false, None);
        f.last_error = Some("error: bus: peer gone".into());
        f.failsafe_from = Some((1000, 1.0));
        assert_eq!(
            f.describe(),
            "controller (pid 42) killed by signal 9 (SIGKILL): the plant's failsafe flew from step 1000 (t = 1.000 s): error: bus: peer gone"
        );
    }

    #[test]
    fn the_failsafe_nearest_the_launchers_detection_is_the_deaths() {
        let mut o = outcome_with("supervisor", 2000);
        o.locate_failsafe(&[
            span(100, vec![FailsafeCause::SupervisorDead]),
            span(1900, vec![FailsafeCause::SupervisorDead]),
            span(1990, vec![FailsafeCause::ControllerDead]),
            span(2300, vec![FailsafeCause::SupervisorDead]),
        ]);
        assert_eq!(o.failures[0].failsafe_from, Some((1900, 1.9)));
    }

    #[test]
    fn a_restart_drops_the_one_shot_corruption_and_keeps_the_rest() {
        let args: Vec<String> = [
            "--run-id",
            "r",
            "--corrupt-command-at",
            "1.5",
            "--mute",
            "2:10",
            "--drop-every",
            "4",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(
            restart_args(&args),
            ["--run-id", "r", "--mute", "2:10", "--drop-every", "4"]
        );
    }
}
