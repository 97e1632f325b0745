//! `dfav run` and `dfav check`.

use crate::children::{self, Process};
use crate::inject::Fault;
use crate::record::{Progress, Recorder, Recording};
use crate::report::{self, Figures};
use crate::watch::{End, Watch};
use bus::process::TimingMode;
use bus::WaitStrategy;
use clap::Args;
use scenario::{Scenario, SettingError};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The built-in default scenario: the full mission.
const DEFAULT_SCENARIO: &str = include_str!("../scenarios/mission.toml");

#[derive(Args, Clone, Debug)]
pub struct ScenarioArgs {
    /// Scenario file (TOML). Default: the built-in mission (scenarios/mission.toml).
    pub scenario: Option<PathBuf>,
    /// Override a scenario field by its dotted path, e.g. --set vehicle.m=0.9 --set model.plant=P.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// Horizon in seconds (overrides the scenario's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Control rate in Hz (overrides sim.rate; default 1000).
    #[arg(long)]
    pub rate: Option<f64>,
}

#[derive(Args, Clone, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output folder (default: a new timestamped folder under ./runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Timing mode: lockstep (deterministic, as fast as the chain allows) or realtime.
    #[arg(long, value_enum, default_value_t = TimingMode::Lockstep)]
    pub mode: TimingMode,
    /// Wait strategy of every process: event, busy-poll, spin-then-wait[:MICROS].
    #[arg(long, default_value = "event", value_parser = WaitStrategy::parse)]
    pub wait: WaitStrategy,
    /// Run even if the wall reference violates F1^r < 0 or F2^r > 0.
    #[arg(long)]
    pub force: bool,
    /// Do not start the viewer-bridge (no recording.rrd).
    #[arg(long)]
    pub no_bridge: bool,
    /// Also stream live to a Rerun viewer (default address rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = "")]
    pub connect: Option<String>,
    /// Start a Rerun viewer (needs `rerun` on PATH) and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// Where the bridge saves the recording (default: recording.rrd in the run folder).
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Live stream decimation: send every N-th step (the file always gets every step).
    #[arg(long)]
    pub live_every: Option<u32>,
    /// Run id (default: derived from the scenario name, pid and time).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Pin processes to cores: "plant=0,supervisor=1,controller=1,viewer-bridge=1,launcher=1".
    #[arg(long)]
    pub pin: Option<String>,
    /// Realtime with the placement `dfav bench` measures (README "Performance"): implies
    /// `--mode realtime`; the plant, supervisor and controller on the last core with SCHED_FIFO
    /// 80 and mlockall, the launcher and the viewer-bridge on core 0, the loop's core kept out of
    /// halt (`--pm-qos auto`). An explicit `--pin` or `--process-arg` replaces that part; an
    /// option the system refuses is warned about and skipped.
    #[arg(long)]
    pub rt: bool,
    /// Realtime: keep cores out of halt during the run (CPU idle PM QoS), so a timer or an event
    /// wakes them without a trip through the hypervisor: `auto` = the cores the plant,
    /// supervisor and controller are pinned to (none if unpinned), `off`, `all` (every core,
    /// /dev/cpu_dma_latency 0, as cyclictest does), or cores such as `1` (README "Performance").
    #[arg(long, value_name = "auto|off|all|CORES", default_value = "auto", value_parser = crate::pmqos::parse_pm_qos)]
    pub pm_qos: crate::pmqos::PmQos,
    /// Extra arguments passed to every process (for example --fifo 80 or --mlock).
    #[arg(long = "process-arg", allow_hyphen_values = true)]
    pub process_args: Vec<String>,
    /// Print the report as JSON on stdout at the end instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Fault injection (repeatable): kill:PROCESS@T, stall:PROCESS@T:MS, corrupt-command@T,
    /// drop:SERVICE:N (see README, "Failures and failsafes").
    #[arg(long = "inject", value_name = "FAULT", value_parser = Fault::parse)]
    pub inject: Vec<Fault>,
    /// Restart this process if it dies (only `controller`); it rejoins at the current step.
    #[arg(long, value_name = "PROCESS", value_parser = parse_restartable)]
    pub restart_on_failure: Vec<String>,
}

fn parse_restartable(s: &str) -> Result<String, String> {
    match s {
        "controller" => Ok(s.to_string()),
        other => Err(format!(
            "`{other}` cannot be restarted (only the controller is stateless enough to rejoin mid-run)"
        )),
    }
}

#[derive(Args, Clone, Debug)]
pub struct CheckArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// Load, override and validate a scenario.
pub fn resolve_scenario(args: &ScenarioArgs) -> Result<(Scenario, String), String> {
    let (base, origin) = match &args.scenario {
        Some(path) => {
            refuse_empty_file(path)?;
            (
                Scenario::load(path).map_err(|e| e.to_string())?,
                path.display().to_string(),
            )
        }
        None => (
            Scenario::from_toml(DEFAULT_SCENARIO, "built-in mission").map_err(|e| e.to_string())?,
            "built-in mission".to_string(),
        ),
    };
    let mut s = base.with_overrides(&args.sets).map_err(|e| e.to_string())?;
    if let Some(d) = args.duration {
        s.duration = d;
    }
    if let Some(r) = args.rate {
        s.sim.rate = r;
    }
    validate_run_settings(&s).map_err(|e| format!("{origin}: {e}"))?;
    Ok((s, origin))
}

/// An empty scenario file (nothing but blanks and comments) is a mistake, most likely a file cut
/// short: refuse it rather than run every default silently.
fn refuse_empty_file(path: &Path) -> Result<(), String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(()); // Scenario::load says why.
    };
    let empty = text
        .lines()
        .all(|l| l.trim().is_empty() || l.trim_start().starts_with('#'));
    if empty {
        return Err(format!(
            "{}: the scenario file is empty (set at least `name`; the defaults are in MODEL.md section 4)",
            path.display()
        ));
    }
    Ok(())
}

/// The scenario's own rules (`Scenario::validate`): no process is built to check them.
fn validate_run_settings(s: &Scenario) -> Result<(), SettingError> {
    for w in s.validate()? {
        eprintln!("dfav: warning: {w}");
    }
    Ok(())
}

pub fn check(args: CheckArgs) -> Result<ExitCode, String> {
    let (s, origin) = resolve_scenario(&args.scenario)?;
    let report = supervisor::check(&s);
    let value = serde_json::to_value(&report).map_err(|e| e.to_string())?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?
        );
    } else {
        println!("{origin}: {}", s.name);
        print_tree(&value, 1);
        let verdict = if report.ok() {
            "all conditions hold".to_string()
        } else {
            format!("{} violation(s)", report.violations.len())
        };
        println!("  => {verdict}");
    }
    Ok(if report.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn print_tree(v: &Value, depth: usize) {
    let pad = "  ".repeat(depth);
    if let Value::Object(map) = v {
        for (k, v) in map {
            match v {
                Value::Object(_) => {
                    println!("{pad}{k}:");
                    print_tree(v, depth + 1);
                }
                Value::Array(items) if items.iter().any(Value::is_object) => {
                    println!("{pad}{k}:");
                    for item in items {
                        println!("{pad}  - {}", compact(item));
                    }
                }
                _ => println!("{pad}{k}: {}", compact(v)),
            }
        }
    }
}

fn compact(v: &Value) -> String {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() => format!("{f:.6}"),
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn default_out_dir(s: &Scenario) -> PathBuf {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = now.as_secs();
    let (d, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, day) = civil_from_days(d as i64);
    let stamp = format!(
        "{y:04}{m:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    );
    PathBuf::from("runs").join(format!(
        "{stamp}-{}-{}",
        sanitize(&s.name),
        std::process::id()
    ))
}

/// Days since 1970-01-01 -> (year, month, day) (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    s.chars().take(24).collect()
}

struct Launch {
    run_id: String,
    out: PathBuf,
    scenario_file: PathBuf,
    bridge: bool,
}

pub fn run(mut args: RunArgs) -> Result<ExitCode, String> {
    if args.rt {
        apply_rt_preset(&mut args);
    }
    if let Some(cpu) = pinned_cpu(args.pin.as_deref(), "launcher") {
        // The launcher and its recorder thread; children without their own --cpu inherit it.
        if let Err(e) = bus::process::pin_to_cpu(cpu) {
            eprintln!("dfav: warning: --pin launcher={cpu} not applied: {e}");
        }
    }
    let (s, origin) = resolve_scenario(&args.scenario)?;
    refuse_bad_wall_reference(&s, args.force)?;
    let out = args.out.clone().unwrap_or_else(|| default_out_dir(&s));
    std::fs::create_dir_all(out.join("logs")).map_err(|e| format!("{}: {e}", out.display()))?;
    remove_old_logs(&out.join("logs"));
    let scenario_file = out.join("scenario.toml");
    std::fs::write(&scenario_file, s.to_toml())
        .map_err(|e| format!("{}: {e}", scenario_file.display()))?;
    let run_id = match &args.run_id {
        Some(id) => id.clone(),
        None => format!(
            "{}-{}-{}",
            sanitize(&s.name),
            std::process::id(),
            bus::clock::now_ns() % 1_000_000
        ),
    };
    bus::validate_run_id(&run_id).map_err(|e| e.to_string())?;
    let cleaned = bus::cleanup_all_dead_nodes();
    if cleaned > 0 {
        eprintln!("dfav: removed the leftovers of {cleaned} dead process(es) from an earlier run");
    }
    let launch = Launch {
        run_id,
        out: out.clone(),
        scenario_file,
        bridge: !args.no_bridge,
    };
    let pm_qos = hold_pm_qos(&args);
    let started = Instant::now();
    let outcome = execute(&args, &s, &launch);
    let pm_qos_held = pm_qos.as_ref().map(|g| g.held.clone());
    drop(pm_qos);
    let mut outcome = outcome?;
    outcome.pm_qos = pm_qos_held;
    let report = build_report(&args, &s, &origin, &launch, &outcome, started.elapsed());
    write_outputs(&out, &report, &outcome.recording)?;
    print_summary(&args, &report, &out);
    bus::cleanup_all_dead_nodes();
    Ok(if outcome.failure.is_none() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Logs are appended to (a restarted process continues its log): start each run with none.
fn remove_old_logs(dir: &Path) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        if entry.path().extension().is_some_and(|e| e == "log") {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

fn refuse_bad_wall_reference(s: &Scenario, force: bool) -> Result<(), String> {
    let report = supervisor::check(s);
    let (refused, other): (Vec<_>, Vec<_>) = report
        .violations
        .iter()
        .partition(|v| v.check.starts_with("F₁^r") || v.check.starts_with("F₂^r"));
    for v in other {
        eprintln!("dfav: warning: {v}");
    }
    if refused.is_empty() {
        return Ok(());
    }
    let text = refused
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join("; ");
    if force {
        eprintln!("dfav: warning (--force): {text}");
        Ok(())
    } else {
        Err(format!(
            "wall reference refused: {text} (use --force to run anyway)"
        ))
    }
}

struct Outcome {
    recording: Recording,
    processes: Vec<Value>,
    failure: Option<String>,
    bridge_summary: Option<Value>,
    exit_reason: String,
    /// Failures, injections and the plant's failsafe (report.json "reliability").
    reliability: Value,
    /// What `--pm-qos` held during the run.
    pm_qos: Option<String>,
}

fn process_args(args: &RunArgs, launch: &Launch, role: &str) -> Vec<String> {
    let mut v = vec![
        "--run-id".into(),
        launch.run_id.clone(),
        "--scenario".into(),
        launch.scenario_file.display().to_string(),
        "--mode".into(),
        args.mode.name().into(),
        "--wait".into(),
        args.wait.name(),
        "--die-with-parent".into(),
    ];
    if let Some(cpu) = pinned_cpu(args.pin.as_deref(), role) {
        v.extend(["--cpu".into(), cpu.to_string()]);
    }
    v.extend(args.process_args.iter().cloned());
    v
}

/// `--rt`: realtime, the loop on the last core with SCHED_FIFO 80 and mlockall, the launcher
/// and the bridge on core 0 (with one core, everything on it).
fn apply_rt_preset(args: &mut RunArgs) {
    args.mode = TimingMode::Realtime;
    if args.pin.is_none() {
        let last = std::thread::available_parallelism().map_or(1, |n| n.get()) - 1;
        args.pin = Some(format!(
            "plant={last},supervisor={last},controller={last},launcher=0,viewer-bridge=0"
        ));
    }
    if !args.process_args.iter().any(|a| a == "--fifo") {
        args.process_args.extend(["--fifo".into(), "80".into()]);
    }
    if !args.process_args.iter().any(|a| a == "--mlock") {
        args.process_args.push("--mlock".into());
    }
}

/// Realtime: hold `--pm-qos` for the run (a guard process restores it however the run ends).
fn hold_pm_qos(args: &RunArgs) -> Option<crate::pmqos::Guard> {
    if args.mode != TimingMode::Realtime {
        return None;
    }
    let loop_cores: Vec<usize> = ["plant", "supervisor", "controller"]
        .iter()
        .filter_map(|r| pinned_cpu(args.pin.as_deref(), r))
        .collect();
    let cpus = args.pm_qos.guard_cpus(&loop_cores)?;
    match crate::pmqos::Guard::start(&cpus) {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("dfav: warning: --pm-qos {cpus} not applied: {e}");
            None
        }
    }
}

fn pinned_cpu(pin: Option<&str>, role: &str) -> Option<usize> {
    pin?.split(',')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == role)
        .and_then(|(_, v)| v.parse().ok())
}

fn execute(args: &RunArgs, s: &Scenario, launch: &Launch) -> Result<Outcome, String> {
    let progress = Arc::new(Progress::default());
    let recorder_thread = start_recorder(s, launch, &progress)?;
    let (procs, started) = start_processes(args, launch);
    let stop = bus::process::StopFlag::install();
    let mut watch = Watch::new(
        procs,
        &args.inject,
        args.restart_on_failure.clone(),
        Arc::clone(&progress),
        s.sim.rate,
    );
    let tty = !args.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut fatal = started.err();
    if fatal.is_none() {
        fatal = match watch.run(&stop, progress_printer(tty, s.duration)) {
            End::Plant => None,
            End::Fatal(why) => Some(why),
            End::Interrupted => Some(
                "interrupted by a signal: processes stopped, outputs written so far kept".into(),
            ),
        };
    }
    if tty {
        eprint!("\r{:40}\r", "");
    }
    watch.resume_stalled();
    let grace = if fatal.is_some() {
        Duration::from_millis(0)
    } else {
        Duration::from_secs(10)
    };
    if fatal.is_some() {
        // Give the bridge a chance to flush what it has before it is stopped.
        signal_bridge(&watch.procs);
    }
    children::end_all(&mut watch.procs, grace);
    progress.stop.store(true, Ordering::Relaxed);
    let recording = recorder_thread
        .join()
        .map_err(|_| "the recorder thread panicked".to_string())?
        .ok_or("the recorder could not start")?;
    Ok(outcome(args, &watch, fatal, recording))
}

/// The recorder runs in a thread of the launcher. iceoryx2 ports are not Send: it is built
/// inside its thread, which reports back once it has joined the bus (so the plant finds it).
fn start_recorder(
    s: &Scenario,
    launch: &Launch,
    progress: &Arc<Progress>,
) -> Result<std::thread::JoinHandle<Option<Recording>>, String> {
    let phase_names = s.phases.iter().map(|p| p.name.clone()).collect();
    let figures = Figures::new(s);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let p = Arc::clone(progress);
    let (run_id, trace) = (launch.run_id.clone(), launch.out.join("trace.csv"));
    let timing = launch.out.join("timing.csv");
    let period_ns = (1e9 / s.sim.rate).round() as u64;
    let thread = std::thread::spawn(move || {
        match Recorder::new(&run_id, &trace, &timing, period_ns, phase_names, figures) {
            Ok(recorder) => {
                let _ = ready_tx.send(Ok(()));
                Some(recorder.run(p))
            }
            Err(e) => {
                let _ = ready_tx.send(Err(e));
                None
            }
        }
    });
    ready_rx
        .recv()
        .map_err(|_| "the recorder thread died".to_string())??;
    Ok(thread)
}

/// Start supervisor, controller, bridge and plant (the plant last: it waits for the others).
fn start_processes(args: &RunArgs, launch: &Launch) -> (Vec<Process>, Result<(), String>) {
    let logs = launch.out.join("logs");
    let mut procs: Vec<Process> = vec![];
    let mut start = |name: &'static str, bin: &str, extra: Vec<String>| -> Result<(), String> {
        // The bridge takes only the run id and the scenario besides its own options.
        let mut a = if name == "viewer-bridge" {
            let common = process_args(args, launch, name);
            common[..4].to_vec()
        } else {
            process_args(args, launch, name)
        };
        a.extend(extra);
        a.extend(injection_args(args, name));
        procs.push(children::spawn(
            name,
            bin,
            &a,
            &logs.join(format!("{name}.log")),
        )?);
        Ok(())
    };
    let mut expect = vec!["supervisor", "controller", "recorder"];
    let mut flow = vec!["recorder"];
    let started = (|| -> Result<(), String> {
        start("supervisor", "dfav-supervisor", vec![])?;
        start("controller", "dfav-controller", vec![])?;
        if launch.bridge {
            start(
                "viewer-bridge",
                "dfav-viewer-bridge",
                bridge_args(args, launch),
            )?;
            expect.push("viewer-bridge");
            flow.push("viewer-bridge");
        }
        let mut plant = vec![
            "--expect".into(),
            expect.join(","),
            "--flow-control".into(),
            flow.join(","),
        ];
        if args.restart_on_failure.iter().any(|r| r == "controller") {
            plant.push("--await-restart".into());
        }
        start("plant", "dfav-plant", plant)
    })();
    (procs, started)
}

/// The flags a process gets for the faults injected in it (drop at its publisher, corrupt).
fn injection_args(args: &RunArgs, name: &str) -> Vec<String> {
    let mut v = vec![];
    for fault in &args.inject {
        if let Some((publisher, every)) = fault.drop_publisher() {
            if publisher == name {
                v.extend(["--drop-every".into(), every.to_string()]);
            }
        }
        match (fault, name) {
            (Fault::CorruptCommand { at }, "controller") => {
                v.extend(["--corrupt-command-at".into(), at.to_string()]);
            }
            (Fault::Mute { at, ms }, "controller") => {
                v.extend(["--mute".into(), format!("{at}:{ms}")]);
            }
            _ => {}
        }
    }
    v
}

fn progress_printer(tty: bool, t_end: f64) -> impl FnMut(f64) {
    let mut last = Instant::now();
    move |t| {
        if tty && last.elapsed() > Duration::from_secs(1) {
            eprint!("\rdfav: t = {t:7.3} / {t_end:.3} s");
            last = Instant::now();
        }
    }
}

/// What the report needs from the processes, the failures and the recorder.
fn outcome(args: &RunArgs, watch: &Watch, fatal: Option<String>, recording: Recording) -> Outcome {
    let procs = &watch.procs;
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
        .map(|p| {
            json!({
                "name": p.name, "pid": p.pid(),
                "status": p.status.as_ref().map(children::describe).unwrap_or_else(|| "unknown".into()),
                "log": p.log.display().to_string(),
                "options": p.log_lines(": option "),
            })
        })
        .collect();
    let unrecovered: Vec<String> = watch
        .failures
        .iter()
        .filter(|f| f.counts() && !f.fatal)
        .map(|f| f.describe())
        .collect();
    let failure = fatal.or_else(|| (!unrecovered.is_empty()).then(|| unrecovered.join("; ")));
    let plant_end = procs
        .iter()
        .find(|p| p.name == "plant")
        .and_then(|p| p.last_log_line("run ended:"))
        .and_then(|l| l.split("run ended: ").nth(1).map(str::to_string));
    let exit_reason = match (&plant_end, &failure) {
        (Some(end), _) => end.clone(),
        (None, Some(f)) => format!("failed: {f}"),
        (None, None) => "completed".into(),
    };
    let reliability = crate::report::reliability_json(args, watch, &recording);
    Outcome {
        recording,
        processes,
        failure,
        bridge_summary,
        exit_reason,
        reliability,
        pm_qos: None,
    }
}

fn signal_bridge(procs: &[Process]) {
    for p in procs.iter().filter(|p| p.name == "viewer-bridge") {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(p.pid() as i32),
            nix::sys::signal::Signal::SIGTERM,
        );
    }
}

fn bridge_args(args: &RunArgs, launch: &Launch) -> Vec<String> {
    let save = args
        .save
        .clone()
        .unwrap_or_else(|| launch.out.join("recording.rrd"));
    let mut v = vec!["--save".into(), save.display().to_string()];
    if let Some(url) = &args.connect {
        v.push("--connect".into());
        if !url.is_empty() {
            v.push(url.clone());
        }
    }
    if args.spawn {
        v.push("--spawn".into());
    }
    if let Some(n) = args.live_every {
        v.extend(["--live-every".into(), n.to_string()]);
    }
    v
}

fn build_report(
    args: &RunArgs,
    s: &Scenario,
    origin: &str,
    launch: &Launch,
    o: &Outcome,
    wall: Duration,
) -> Value {
    let rec = &o.recording;
    let scenario_value = serde_json::to_value(s).unwrap_or(Value::Null);
    let h = &rec.hygiene;
    let mut reliability = o.reliability.clone();
    reliability["watchdog"] = json!({
        "hold_ms": s.watchdog.hold_ms,
        "failsafe_ms": s.watchdog.failsafe_ms,
        "silent_steps": h.silent_steps,
        "silences": h.silences,
        "longest_silence_steps": h.longest_silence_steps,
        "longest_silence_ms": h.longest_silence_steps as f64 * 1000.0 / s.sim.rate,
    });
    json!({
        "dfav_version": env!("CARGO_PKG_VERSION"),
        "scenario": { "name": s.name, "description": s.description, "source": origin, "resolved": scenario_value },
        "parameters": serde_json::to_value(&s.vehicle).unwrap_or(Value::Null),
        "model": serde_json::to_value(&s.model).unwrap_or(Value::Null),
        "timing_mode": args.mode.name(),
        "rate_hz": s.sim.rate,
        "wait_strategy": args.wait.name(),
        "run_id": launch.run_id,
        "steps": rec.steps,
        "sim_time_s": rec.final_state.map(|f| f.t).unwrap_or(0.0),
        "wall_time_s": wall.as_secs_f64(),
        "steps_per_second": if wall.as_secs_f64() > 0.0 { rec.steps as f64 / wall.as_secs_f64() } else { 0.0 },
        "exit_reason": o.exit_reason,
        "completed": o.failure.is_none(),
        "failure": o.failure,
        "modes": rec.modes,
        "estimated_modes": rec.estimated_modes,
        "laws": rec.laws,
        "phases": rec.phases,
        "events": rec.events,
        "final_state": rec.final_state.as_ref().map(report::state_json),
        "figures": rec.figures.to_json(rec.final_state.as_ref()),
        "timing": {
            "latency_us": report::timing_json(rec),
            "deadline_misses": rec.deadline_misses,
            "held_steps": rec.held_steps,
            "dead_peer_waits": rec.dead_peer_waits,
            "late_steps": rec.late_steps,
            "stalls": rec.stalls,
            "late_commands": rec.late_commands,
            "rejected_commands": rec.rejected_commands,
            "busy_poll_order": {
                "steps_out_of_order": rec.steps_out_of_order,
                "redraws": rec.order_redraws,
            },
            "recorder_gaps": rec.gaps,
            "pm_qos": o.pm_qos,
        },
        "bridge": bridge_json(o),
        "reliability": reliability,
        "bridge_drops": o.bridge_summary.as_ref().and_then(|b| b.get("bridge_drops")).cloned().unwrap_or(Value::Null),
        "processes": o.processes,
    })
}

/// The bridge's own summary, or what became of it if it died.
fn bridge_json(o: &Outcome) -> Value {
    let died = o.reliability["failures"]
        .as_array()
        .and_then(|fs| fs.iter().find(|f| f["process"] == "viewer-bridge"));
    match (died, &o.bridge_summary) {
        (Some(f), _) => json!({
            "died": true,
            "status": f["status"],
            "at_step": f["detected_by_launcher"]["recorder_step"],
            "recording": "kept as written up to the bridge's death (the run went on without it)",
        }),
        (None, Some(summary)) => summary.clone(),
        (None, None) => Value::Null,
    }
}

fn write_outputs(out: &Path, report: &Value, rec: &Recording) -> Result<(), String> {
    let path = out.join("report.json");
    let text = serde_json::to_string_pretty(report).map_err(|e| e.to_string())?;
    std::fs::write(&path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))?;
    let hist = out.join("latency_histogram.csv");
    std::fs::write(&hist, rec.timing.histogram_csv())
        .map_err(|e| format!("{}: {e}", hist.display()))?;
    Ok(())
}

fn print_summary(args: &RunArgs, r: &Value, out: &Path) {
    if args.json {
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
    println!(
        "  outputs: {}/{{report.json, trace.csv, timing.csv, recording.rrd, latency_histogram.csv}}",
        out.display()
    );
}
