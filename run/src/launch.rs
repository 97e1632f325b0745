//! Stage 3 of `dfav run`, launch: the run folder is prepared, the recorder joins the bus, and
//! the processes of the [`Plan`] start (the plant last: it waits for the others). What this
//! stage starts, the watch looks after.

use crate::children::{self, Process, SpawnError};
use crate::plan::Plan;
use crate::pmqos::Guard;
use dfav_recorder::figures::Figures;
use dfav_recorder::flight_quality::FlightQualityFeed;
use dfav_recorder::record::{Progress, RecordError, Recorder, RecorderPorts, Recording};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;

/// Why a run could not be launched, or its recording not collected.
#[derive(Debug)]
pub enum LaunchError {
    /// The run folder cannot be made, or scenario.toml not written in it.
    Output(PathBuf, std::io::Error),
    /// The recorder could not join the bus or open its files.
    Recorder(RecordError),
    /// The recorder's thread ended before it reported back.
    RecorderDied,
    /// The recorder's thread panicked.
    RecorderPanicked,
    /// A process could not be started.
    Spawn(SpawnError),
    /// The external seats were not taken (`--external`).
    Seat(crate::seat::SeatError),
}

impl fmt::Display for LaunchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LaunchError::Output(path, e) => write!(f, "{}: {e}", path.display()),
            LaunchError::Recorder(why) => write!(f, "{why}"),
            LaunchError::RecorderDied => write!(f, "the recorder thread died"),
            LaunchError::RecorderPanicked => write!(f, "the recorder thread panicked"),
            LaunchError::Spawn(e) => write!(f, "{e}"),
            LaunchError::Seat(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LaunchError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LaunchError::Output(_, e) => Some(e),
            LaunchError::Recorder(e) => Some(e),
            LaunchError::Spawn(e) => Some(e),
            LaunchError::Seat(e) => Some(e),
            LaunchError::RecorderDied | LaunchError::RecorderPanicked => None,
        }
    }
}

impl From<SpawnError> for LaunchError {
    fn from(e: SpawnError) -> LaunchError {
        LaunchError::Spawn(e)
    }
}

/// Make the run folder and its logs/ (without the logs of an earlier run), and write the
/// resolved scenario the processes read.
pub fn prepare_outputs(plan: &Plan) -> Result<(), LaunchError> {
    prepare_run_folder(&plan.out)?;
    write_scenario(plan)
}

/// Make the run folder `out` and its logs/, without the logs of an earlier run.
pub fn prepare_run_folder(out: &Path) -> Result<(), LaunchError> {
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| LaunchError::Output(out.to_path_buf(), e))?;
    remove_old_logs(&logs);
    Ok(())
}

/// Write the resolved scenario the processes read (scenario.toml in the run folder).
pub fn write_scenario(plan: &Plan) -> Result<(), LaunchError> {
    let scenario_file = plan.scenario_file();
    std::fs::write(&scenario_file, plan.scenario.to_toml())
        .map_err(|e| LaunchError::Output(scenario_file, e))
}

/// Logs are appended to (a restarted process continues its log): start each run with none.
fn remove_old_logs(dir: &Path) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        if entry.path().extension().is_some_and(|e| e == "log") {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Pin the launcher (and so its recorder thread; children without their own --cpu inherit it).
pub fn pin_launcher(plan: &Plan) {
    pin_launcher_to(plan.launcher_cpu);
}

/// Pin the launcher to `cpu`, if one.
pub fn pin_launcher_to(cpu: Option<usize>) {
    if let Some(cpu) = cpu {
        if let Err(e) = bus::process::pin_to_cpu(cpu) {
            eprintln!("dfav: warning: --pin launcher={cpu} not applied: {e}");
        }
    }
}

/// Realtime: hold `--pm-qos` for the run (a guard process restores it however the run ends).
pub fn hold_pm_qos(plan: &Plan) -> Option<Guard> {
    let cpus = plan.pm_qos_cpus.as_deref()?;
    match Guard::start(cpus) {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("dfav: warning: --pm-qos {cpus} not applied: {e}");
            None
        }
    }
}

/// The recorder at work on a run; [`RecorderThread::finish`] hands over what it recorded.
pub struct RecorderThread {
    held: HeldRecorder,
}

impl RecorderThread {
    /// Wait for the recorder (it stops at the terminal row, or when `Progress::stop` is set).
    pub fn finish(self) -> Result<Recording, LaunchError> {
        self.finish_held().map(|(recording, _)| recording)
    }

    /// [`RecorderThread::finish`], and the recorder held again for another run (a resident
    /// run's next point): its node and subscribers stay on the bus.
    pub fn finish_held(self) -> Result<(Recording, HeldRecorder), LaunchError> {
        match self.held.recording.recv() {
            Ok(recording) => Ok((recording, self.held)),
            Err(_) => Err(self.held.died()),
        }
    }
}

/// What the recorder takes from the scenario (given once the point of a pre-started run is
/// known), and the progress it shows the watch.
pub struct RecorderSetup {
    trace: PathBuf,
    timing: PathBuf,
    period_ns: u64,
    phase_names: Vec<String>,
    figures: Figures,
    flight_quality: FlightQualityFeed,
    columns: dfav_recorder::imperfect_record::ImperfectColumns,
    progress: Arc<Progress>,
}

impl RecorderSetup {
    pub fn of(plan: &Plan, progress: &Arc<Progress>) -> RecorderSetup {
        let s = &plan.scenario;
        RecorderSetup {
            trace: plan.trace_file(),
            timing: plan.timing_file(),
            period_ns: (1e9 / s.sim.rate).round() as u64,
            phase_names: s.phases.iter().map(|p| p.name.clone()).collect(),
            figures: Figures::new(s),
            flight_quality: FlightQualityFeed::new(s),
            columns: dfav_recorder::imperfect_record::ImperfectColumns::of(s),
            progress: Arc::clone(progress),
        }
    }
}

/// The recorder's thread, joined to the bus and waiting for its [`RecorderSetup`]. Dropped, it
/// leaves the bus and its thread ends.
pub struct HeldRecorder {
    thread: Option<JoinHandle<()>>,
    setup: Option<mpsc::Sender<RecorderSetup>>,
    ready: mpsc::Receiver<Result<(), RecordError>>,
    recording: mpsc::Receiver<Recording>,
}

impl HeldRecorder {
    /// Hand over the setup; returns once trace.csv is open and the recorder announced READY.
    pub fn release(self, setup: RecorderSetup) -> Result<RecorderThread, LaunchError> {
        let sent = self.setup.as_ref().map(|tx| tx.send(setup).is_ok());
        if sent != Some(true) {
            return Err(self.died());
        }
        match self.ready.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(LaunchError::Recorder(e)),
            Err(_) => return Err(self.died()),
        }
        Ok(RecorderThread { held: self })
    }

    /// No run after all: the thread leaves the bus and ends.
    pub fn abandon(self) {
        drop(self);
    }

    /// Why the recorder's thread is gone: it panicked, or it ended.
    fn died(mut self) -> LaunchError {
        drop(self.setup.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Err(_)) => LaunchError::RecorderPanicked,
            _ => LaunchError::RecorderDied,
        }
    }
}

impl Drop for HeldRecorder {
    fn drop(&mut self) {
        drop(self.setup.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The recorder runs in a thread of the launcher. iceoryx2 ports are not Send: they are built
/// inside the thread, which reports back once it has joined the bus (so the plant finds it),
/// then records one run for each setup it is given, on the same ports, until it is dropped.
pub fn hold_recorder(run_id: &str) -> Result<HeldRecorder, LaunchError> {
    let (ready_tx, ready_rx) = mpsc::channel();
    let (setup_tx, setup_rx) = mpsc::channel::<RecorderSetup>();
    let (recording_tx, recording_rx) = mpsc::channel();
    let run_id = run_id.to_string();
    let thread = std::thread::spawn(move || {
        let mut ports = match RecorderPorts::join(&run_id) {
            Ok(ports) => ports,
            Err(e) => {
                let _ = ready_tx.send(Err(e));
                return;
            }
        };
        let _ = ready_tx.send(Ok(()));
        while let Ok(setup) = setup_rx.recv() {
            let recorder = Recorder::new(
                ports,
                &setup.trace,
                &setup.timing,
                setup.period_ns,
                setup.phase_names,
                dfav_recorder::record::Feeds {
                    figures: setup.figures,
                    flight_quality: setup.flight_quality,
                    columns: setup.columns,
                },
            );
            match recorder {
                Ok(recorder) => {
                    let _ = ready_tx.send(Ok(()));
                    let (recording, back) = recorder.run(setup.progress);
                    ports = back;
                    if recording_tx.send(recording).is_err() {
                        return;
                    }
                }
                Err((e, back)) => {
                    let _ = ready_tx.send(Err(e));
                    ports = *back;
                }
            }
        }
    });
    ready_rx
        .recv()
        .map_err(|_| LaunchError::RecorderDied)?
        .map_err(LaunchError::Recorder)?;
    Ok(HeldRecorder {
        thread: Some(thread),
        setup: Some(setup_tx),
        ready: ready_rx,
        recording: recording_rx,
    })
}

/// The recorder of `plan`, joined and set up.
pub fn start_recorder(
    plan: &Plan,
    progress: &Arc<Progress>,
) -> Result<RecorderThread, LaunchError> {
    hold_recorder(&plan.run_id)?.release(RecorderSetup::of(plan, progress))
}

/// Start the plan's processes in order; `before_plant` runs just before the plant starts (the
/// external seats are taken there). The ones that started are returned whatever happens (the
/// watch ends them); the error says which one could not start.
pub fn start_processes(
    plan: &Plan,
    mut before_plant: impl FnMut(&mut [Process]) -> Result<(), LaunchError>,
) -> (Vec<Process>, Result<(), LaunchError>) {
    let logs = plan.logs();
    let mut procs = vec![];
    for p in &plan.processes {
        if p.name == "plant" {
            if let Err(e) = before_plant(&mut procs) {
                return (procs, Err(e));
            }
        }
        let log = logs.join(format!("{}.log", p.name));
        match children::spawn(p.name, p.binary, &p.args, &log) {
            Ok(process) => procs.push(process),
            Err(e) => return (procs, Err(e.into())),
        }
    }
    (procs, Ok(()))
}

/// `--remote controller`: the one line that says where the seat is served over zenoh, and how
/// to take it (None: no seat is served over zenoh). The endpoints are the gateway's
/// `--zenoh-listen` arguments, as the plan passes them.
pub fn remote_line(plan: &Plan) -> Option<String> {
    let p = plan
        .processes
        .iter()
        .find(|p| p.binary == crate::children::GATEWAY)?;
    let listen: Vec<&str> = p
        .args
        .windows(2)
        .filter(|w| w[0] == "--zenoh-listen")
        .map(|w| w[1].as_str())
        .collect();
    let run_id = &plan.run_id;
    let first = listen.first().copied().unwrap_or("ENDPOINT");
    // A configured link (TLS, credentials) needs the other side's configuration too.
    let config = if p.args.iter().any(|a| a == "--zenoh-config") {
        " --zenoh-config FILE"
    } else {
        ""
    };
    Some(format!(
        "dfav: run {run_id}: waiting for the {role}'s remote seat over zenoh, listening on {listen} (keys \"{prefix}...\"): take it with `dfav attach {role} --zenoh-connect {first}{config} --run-id {run_id}` or dfav.ZenohControllerSeat(\"{run_id}\", connect=\"{first}\") (docs/remote.md)",
        role = p.name,
        listen = listen.join(", "),
        prefix = protocol::services::run_prefix(run_id),
    ))
}

/// The run's free seats, opened and announced (None: every seat is dfav's own), and the seat
/// served over zenoh announced.
pub fn open_seats(plan: &Plan) -> Result<Option<crate::seat::SeatHost>, LaunchError> {
    if let Some(line) = remote_line(plan) {
        eprintln!("{line}");
    }
    if plan.external.is_empty() {
        return Ok(None);
    }
    let host = crate::seat::SeatHost::open(
        &plan.run_id,
        &plan.external,
        plan.mode == bus::process::TimingMode::Realtime,
    )
    .map_err(LaunchError::Seat)?;
    eprintln!("{}", host.attach_line(&plan.run_id, plan.external_timeout));
    Ok(Some(host))
}

/// Just before the plant starts: wait for the free seats (none: nothing to wait for), while the
/// processes started so far keep running.
pub fn take_seats(
    plan: &Plan,
    host: Option<&mut crate::seat::SeatHost>,
    stop: &bus::process::StopFlag,
    procs: &mut [crate::children::Process],
) -> Result<Vec<crate::seat::ExternalSeat>, LaunchError> {
    let Some(host) = host else {
        return Ok(vec![]);
    };
    host.wait_taken(&plan.run_id, plan.external_timeout, stop, || {
        procs.iter_mut().find_map(|p| {
            p.poll()
                .map(|status| format!("{} (pid {}) {}", p.name, p.pid(), status.describe()))
        })
    })
    .map_err(LaunchError::Seat)
}
