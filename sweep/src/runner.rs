//! One point, one lockstep `dfav run`: the launcher's own binary started with the point's
//! `--set`s, its own run id and run folder, in a process group of its own (so an interrupt is
//! passed on by the sweep, once). Its report.json becomes the point's [`PointRecord`].

use super::results::PointRecord;
use super::summary;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Why a point's run could not be started, or a resident run could not take its point. Its
/// message is the point's `exit` in the results.
#[derive(Debug)]
pub enum RunError {
    /// The run folder or a file in it could not be made.
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The dfav binary could not be started.
    Start {
        exe: PathBuf,
        source: std::io::Error,
    },
    /// Waiting for a point's `dfav run` failed.
    Wait(std::io::Error),
    /// The resident run was started without its stdin or stdout.
    NoPipes,
    /// The resident run's stdin is already closed.
    StdinClosed,
    /// A `--set` value with a line break (the resident run reads one per line).
    LineBreak(String),
    /// The resident run ended without answering: with this exit code (None: a signal).
    ResidentEnded(Option<i32>),
    /// Waiting for the resident run that did not answer failed.
    ResidentWait(std::io::Error),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Folder { path, source } => write!(f, "{}: {source}", path.display()),
            RunError::Start { exe, source } => {
                write!(f, "cannot start {}: {source}", exe.display())
            }
            RunError::Wait(e) => write!(f, "waiting for dfav run: {e}"),
            RunError::NoPipes => f.write_str("the resident run has no stdin or stdout"),
            RunError::StdinClosed => f.write_str("the resident run's stdin is closed"),
            RunError::LineBreak(set) => {
                write!(f, "error: --set {set:?}: a value with a line break")
            }
            RunError::ResidentEnded(Some(c)) => {
                write!(
                    f,
                    "error: dfav run (resident) exited with code {c} without a report"
                )
            }
            RunError::ResidentEnded(None) => {
                f.write_str("error: dfav run (resident) was killed by a signal")
            }
            RunError::ResidentWait(e) => write!(f, "error: waiting for dfav run (resident): {e}"),
        }
    }
}

impl std::error::Error for RunError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RunError::Folder { source, .. } | RunError::Start { source, .. } => Some(source),
            RunError::Wait(e) | RunError::ResidentWait(e) => Some(e),
            _ => None,
        }
    }
}

/// What every point's run shares.
#[derive(Debug, Clone)]
pub struct RunnerConfig {
    /// The dfav binary (the one running the sweep).
    pub exe: PathBuf,
    pub scenario: PathBuf,
    pub bridge: bool,
    /// Run ids are `<tag>-<index>`: the tag holds this process's pid, so two sweeps (two
    /// shards on one node) never share a run id.
    pub tag: String,
    /// Where the run folders go (DIR/runs).
    pub runs_dir: PathBuf,
    pub keep_runs: bool,
    /// The iceoryx2 configuration file the runs use (`DFAV_IOX2_CONFIG`), if the sweep chose one.
    pub iox2_config: Option<PathBuf>,
    pub host: String,
    /// `--wait` (and `--pin`) of every run, decided once for the sweep ([`RunWait::choose`]).
    pub wait: RunWait,
    /// Run the points of each worker on one resident run ([`start_resident`]); false: one cold
    /// `dfav run` per point (`--no-prestart`, or a sweep with the viewer-bridge).
    pub prestart: bool,
}

/// Fewer cores than this: one run at a time by default.
const CORES_FOR_SEVERAL_JOBS: usize = 8;

/// `--jobs` when it is not given. A lockstep run keeps its chain's core busy, and one run
/// alone busy-polls while several runs wait by events ([`RunWait::choose`]): the full loop
/// makes about 3 × the steps/s with busy-poll (86 k against 29 k, docs/performance.md), and on
/// the 2-core machine one resident run at a time made more TO1 runs/s than two (25.0 against
/// 16.9). Several event runs catch up with one busy-polling run at about three cores' worth of
/// runs, so below [`CORES_FOR_SEVERAL_JOBS`] cores the default is one run; from there on, one
/// run per two cores (each run's chain and its launcher).
pub fn default_jobs(cores: usize) -> usize {
    if cores < CORES_FOR_SEVERAL_JOBS {
        1
    } else {
        cores / 2
    }
}

/// The wait strategy of every run of a sweep, and the placement it holds with.
#[derive(Debug, Clone)]
pub struct RunWait {
    /// `--wait` of every run.
    pub wait: String,
    /// `--pin` of every run (busy-poll's placement), if any.
    pub pin: Option<String>,
    /// Why, for the sweep's first line.
    pub reason: String,
}

impl RunWait {
    /// With several runs at once, events (`--wait auto` would put every run's busy-polling loop
    /// on the same last core). With one, what `--wait auto` chooses for a lockstep run, decided
    /// here once: `--wait auto` samples the load of the loop's core for
    /// [`BUSY_SAMPLE`](dfav_run::wait_choice::BUSY_SAMPLE) (40 ms) before every run, which a sweep
    /// of short runs would pay at every point (docs/sweeps.md, "Start-up cost").
    pub fn choose(jobs: usize) -> RunWait {
        use dfav_run::wait_choice::{
            busy_poll_core, choose_wait, sample_core_busy, LoopPlacement, Machine, WaitRequest,
            BUSY_SAMPLE, EVENT_LOOP_P99_US,
        };
        if jobs > 1 {
            return RunWait {
                wait: "event".into(),
                pin: None,
                reason: format!("{jobs} runs at once share the cores"),
            };
        }
        let machine = Machine::this_process();
        let placement = LoopPlacement::Unpinned;
        let loop_core_busy = (machine.cores > 1)
            .then(|| sample_core_busy(busy_poll_core(placement, &machine), BUSY_SAMPLE))
            .flatten();
        // Lockstep: the rate does not enter the rule (it is the realtime budget's).
        let choice = choose_wait(
            WaitRequest::Auto,
            bus::process::TimingMode::Lockstep,
            1000.0,
            Machine {
                loop_core_busy,
                ..machine
            },
            placement,
            EVENT_LOOP_P99_US,
        );
        RunWait {
            wait: choice.chosen.name(),
            pin: choice.pin,
            reason: choice.reason,
        }
    }
}

/// The pids of the runs in flight, so an interrupt reaches each of them.
#[derive(Default, Clone)]
pub struct Running(Arc<Mutex<Vec<u32>>>);

impl Running {
    /// Send `signal` to every run in flight (each is the leader of its process group).
    pub fn signal_all(&self, signal: nix::sys::signal::Signal) {
        let pids = self.0.lock().unwrap_or_else(|e| e.into_inner());
        for pid in pids.iter() {
            let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(*pid as i32), signal);
        }
    }
    fn add(&self, pid: u32) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(pid);
    }
    fn remove(&self, pid: u32) {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|p| *p != pid);
    }
}

/// The run folder of point `index`.
pub fn run_dir(runs_dir: &Path, index: usize) -> PathBuf {
    runs_dir.join(format!("{index:06}"))
}

/// Run point `index` with `sets` and read what it gave. A run that cannot start or fails is a
/// record with its error in `exit`.
pub fn run_point(
    cfg: &RunnerConfig,
    index: usize,
    sets: &[String],
    values: Vec<String>,
    running: &Running,
) -> PointRecord {
    let dir = run_dir(&cfg.runs_dir, index);
    let started = Instant::now();
    let mut record = empty_record(cfg, index, values);
    match launch(cfg, index, sets, &dir, running) {
        Ok((pid, code)) => {
            record.wall_pid = pid;
            read_outcome(&mut record, &dir, code);
        }
        Err(why) => record.exit = why.to_string(),
    }
    record.wall_time_s = started.elapsed().as_secs_f64();
    if !cfg.keep_runs {
        let _ = std::fs::remove_dir_all(&dir);
    }
    record
}

/// The record of point `index` whose run could not start: `why` in `exit`.
pub fn failed_record(
    cfg: &RunnerConfig,
    index: usize,
    values: Vec<String>,
    why: String,
) -> PointRecord {
    PointRecord {
        exit: why,
        ..empty_record(cfg, index, values)
    }
}

fn empty_record(cfg: &RunnerConfig, index: usize, values: Vec<String>) -> PointRecord {
    PointRecord {
        run: index,
        values,
        final_mode: String::new(),
        exit: String::new(),
        end: String::new(),
        t_end: None,
        steps: None,
        events: BTreeMap::new(),
        figures: BTreeMap::new(),
        wall_time_s: 0.0,
        wall_host: cfg.host.clone(),
        wall_pid: 0,
    }
}

/// Start `dfav run` for the point and wait for it: its pid and exit code.
fn launch(
    cfg: &RunnerConfig,
    index: usize,
    sets: &[String],
    dir: &Path,
    running: &Running,
) -> Result<(u32, Option<i32>), RunError> {
    let mut cmd = run_command(cfg, &index.to_string(), dir)?;
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    cmd.stdin(Stdio::null());
    let mut child = cmd.spawn().map_err(|source| RunError::Start {
        exe: cfg.exe.clone(),
        source,
    })?;
    let pid = child.id();
    running.add(pid);
    let status = child.wait();
    running.remove(pid);
    let status = status.map_err(RunError::Wait)?;
    Ok((pid, status.code()))
}

/// A worker's resident run (`dfav run --prestart --resident`): a launcher with its recorder and
/// processes, started once and kept from one point to the next: each point is handed over on
/// its stdin and answered on its stdout (docs/sweeps.md, "Start-up cost"). Dropped, its stdin
/// closes: it ends its processes and exits, and its folder is removed.
pub struct ResidentRun {
    child: Child,
    /// None once closed.
    stdin: Option<std::process::ChildStdin>,
    replies: std::io::BufReader<std::process::ChildStdout>,
    /// The worker's own folder (the logs of its processes until their first point).
    dir: PathBuf,
    running: Running,
}

/// Start the resident run of worker `worker` (its `generation`-th: a worker whose run could not
/// go on starts another). Its run id is its own, as every run's.
pub fn start_resident(
    cfg: &RunnerConfig,
    worker: usize,
    generation: usize,
    running: &Running,
) -> Result<ResidentRun, RunError> {
    let name = format!("w{worker}-{generation}");
    let dir = cfg.runs_dir.join(&name);
    let mut cmd = run_command(cfg, &name, &dir)?;
    cmd.arg("--prestart")
        .arg("--resident")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped());
    let mut child = cmd.spawn().map_err(|source| RunError::Start {
        exe: cfg.exe.clone(),
        source,
    })?;
    running.add(child.id());
    let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
        let _ = child.kill();
        let _ = child.wait();
        running.remove(child.id());
        return Err(RunError::NoPipes);
    };
    Ok(ResidentRun {
        child,
        stdin: Some(stdin),
        replies: std::io::BufReader::new(stdout),
        dir,
        running: running.clone(),
    })
}

impl ResidentRun {
    /// Run point `index` with `sets` (as [`run_point`] does with a run of its own): its record,
    /// and whether this resident run can take another point. The run folder is left for the
    /// caller to remove (off the sweep's critical path).
    pub fn run_point(
        &mut self,
        cfg: &RunnerConfig,
        index: usize,
        sets: &[String],
        values: Vec<String>,
    ) -> (PointRecord, bool) {
        let dir = run_dir(&cfg.runs_dir, index);
        let started = Instant::now();
        let mut record = empty_record(cfg, index, values);
        record.wall_pid = self.child.id();
        let goes_on = match self.hand_over(&dir, sets) {
            Ok((code, goes_on)) => {
                read_outcome(&mut record, &dir, Some(code));
                goes_on
            }
            Err(why) => {
                record.exit = why.to_string();
                false
            }
        };
        record.wall_time_s = started.elapsed().as_secs_f64();
        (record, goes_on)
    }

    /// Write the point (`out DIR`, `set PATH=VALUE` lines, `go`) and read the reply
    /// (`done CODE more|last`): the run's exit code and whether another point may follow.
    fn hand_over(&mut self, dir: &Path, sets: &[String]) -> Result<(i32, bool), RunError> {
        use std::io::{BufRead, Write};
        if let Some(bad) = sets.iter().find(|s| s.contains('\n')) {
            return Err(RunError::LineBreak(bad.clone()));
        }
        let _ = std::fs::remove_dir_all(dir);
        let mut text = format!("out {}\n", dir.display());
        text.extend(sets.iter().map(|s| format!("set {s}\n")));
        text.push_str("go\n");
        let mut reply = String::new();
        let stdin = self.stdin.as_mut().ok_or(RunError::StdinClosed)?;
        let read = stdin
            .write_all(text.as_bytes())
            .and_then(|()| stdin.flush())
            .and_then(|()| self.replies.read_line(&mut reply));
        let parsed = reply
            .trim_end()
            .strip_prefix("done ")
            .and_then(|r| r.split_once(' '))
            .and_then(|(code, more)| Some((code.parse().ok()?, more == "more")));
        match (read, parsed) {
            (Ok(_), Some(answer)) => Ok(answer),
            _ => Err(self.why_gone()),
        }
    }

    /// The resident launcher did not answer: it ended (how, from its exit status).
    fn why_gone(&mut self) -> RunError {
        match self.child.wait() {
            Ok(status) => RunError::ResidentEnded(status.code()),
            Err(e) => RunError::ResidentWait(e),
        }
    }
}

impl Drop for ResidentRun {
    /// No more points: close its stdin, wait for it to end, remove its folder.
    fn drop(&mut self) {
        drop(self.stdin.take());
        let _ = self.child.wait();
        self.running.remove(self.child.id());
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// `dfav run` with run id `<tag>-<name>` in `dir` (made afresh, with run.stdout and
/// run.stderr), the sweep's options, without a point's `--set`s.
fn run_command(cfg: &RunnerConfig, name: &str, dir: &Path) -> Result<Command, RunError> {
    let _ = std::fs::remove_dir_all(dir);
    let folder = |path: PathBuf| move |source| RunError::Folder { path, source };
    std::fs::create_dir_all(dir).map_err(folder(dir.to_path_buf()))?;
    let file = |name: &str| std::fs::File::create(dir.join(name)).map_err(folder(dir.join(name)));
    let mut cmd = Command::new(&cfg.exe);
    cmd.arg("run").arg(&cfg.scenario);
    if !cfg.bridge {
        cmd.arg("--no-bridge");
    }
    cmd.arg("--wait").arg(&cfg.wait.wait);
    if let Some(pin) = &cfg.wait.pin {
        cmd.arg("--pin").arg(pin);
    }
    cmd.arg("--out")
        .arg(dir)
        .arg("--run-id")
        .arg(format!("{}-{name}", cfg.tag))
        .stdout(file("run.stdout")?)
        .stderr(file("run.stderr")?);
    if let Some(c) = &cfg.iox2_config {
        cmd.env(bus::location::CONFIG_ENV, c);
    }
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    Ok(cmd)
}

/// Fill the record from the run folder: report.json if there is one, else the run's error.
fn read_outcome(record: &mut PointRecord, dir: &Path, code: Option<i32>) {
    let report = std::fs::read_to_string(dir.join("report.json"));
    let stderr = std::fs::read_to_string(dir.join("run.stderr")).unwrap_or_default();
    let error_line = stderr
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("dfav: error: "))
        .map(str::to_string);
    let summary = match (code, report) {
        (Some(0 | 1), Ok(text)) => summary::summarize(&text).map_err(|e| e.to_string()),
        (Some(2), _) => Err(error_line.unwrap_or_else(|| "dfav run exited with code 2".into())),
        (code, _) => Err(match code {
            Some(c) => format!("dfav run exited with code {c} without a report"),
            None => "dfav run was killed by a signal".into(),
        }),
    };
    match summary {
        Ok(s) => {
            record.exit = if s.completed {
                "ok".into()
            } else {
                format!("failed: {}", s.failure.as_deref().unwrap_or("?"))
            };
            record.final_mode = s.final_mode;
            record.end = s.exit_reason;
            record.t_end = s.t_end;
            record.steps = s.steps;
            record.events = s.events;
            record.figures = s.figures;
        }
        Err(why) => record.exit = format!("error: {why}"),
    }
}

#[cfg(test)]
mod tests {
    use super::{default_jobs, RunError, RunWait};
    use bus::WaitStrategy;

    /// A point's `exit` in the results is the error's message: these are what the results hold.
    #[test]
    fn a_run_error_reads_as_the_results_record_it() {
        let io = || std::io::Error::from(std::io::ErrorKind::NotFound);
        let cases = [
            (
                RunError::Start {
                    exe: "/x/dfav".into(),
                    source: io(),
                },
                "cannot start /x/dfav: entity not found",
            ),
            (
                RunError::LineBreak("a=1\nb".into()),
                "error: --set \"a=1\\nb\": a value with a line break",
            ),
            (
                RunError::ResidentEnded(Some(3)),
                "error: dfav run (resident) exited with code 3 without a report",
            ),
            (
                RunError::ResidentEnded(None),
                "error: dfav run (resident) was killed by a signal",
            ),
            (RunError::StdinClosed, "the resident run's stdin is closed"),
        ];
        for (e, text) in cases {
            assert_eq!(e.to_string(), text);
        }
    }

    #[test]
    fn one_run_at_a_time_below_eight_cores_then_one_per_two_cores() {
        let jobs: Vec<usize> = [1, 2, 4, 7, 8, 16, 64].map(default_jobs).to_vec();
        assert_eq!(jobs, [1, 1, 1, 1, 4, 8, 32]);
    }

    #[test]
    fn several_runs_at_once_wait_by_events_unpinned() {
        let w = RunWait::choose(2);
        assert_eq!(w.wait, "event");
        assert_eq!(w.pin, None);
    }

    #[test]
    fn one_run_at_a_time_gets_a_strategy_dfav_run_accepts_with_its_placement() {
        let w = RunWait::choose(1);
        let parsed = WaitStrategy::parse(&w.wait).expect("a --wait value");
        match parsed {
            // Busy-poll holds only with the loop on one core and the launcher on another: the
            // last and the first CPU this process may use.
            WaitStrategy::BusyPoll => {
                let cpus = bus::process::allowed_cpus();
                let (first, last) = (cpus[0], cpus[cpus.len() - 1]);
                assert_eq!(
                    w.pin.as_deref(),
                    Some(
                        format!("plant={last},supervisor={last},controller={last},launcher={first},viewer-bridge={first}")
                            .as_str()
                    ),
                    "{}",
                    w.reason
                );
            }
            WaitStrategy::Event => assert_eq!(w.pin, None, "{}", w.reason),
            other => panic!("unexpected strategy {other:?} ({})", w.reason),
        }
        assert!(w.reason.starts_with("lockstep"), "{}", w.reason);
    }
}
