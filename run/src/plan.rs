//! Stage 2 of `dfav run`, plan: the arguments turned into a [`Plan`] with everything decided and
//! validated before anything starts: the scenario (loaded, overridden, checked), the timing
//! mode, the run id, the output folder, every process with its arguments, the faults to inject
//! and what to print at the end. Reading the scenario file (and, for `--wait auto`, a 40 ms
//! sample of the loop core's load from /proc/stat) is the only I/O here.

// The request under the names the plan has always read it by (the flags of `dfav run`).
use crate::args_check::{check_run_args, usable_cores, ArgsError};
use crate::inject::Fault;
use crate::request::{RunRequest as RunArgs, ScenarioRequest as ScenarioArgs};
use crate::wait_choice::{
    busy_poll_core, choose_wait, fifo_unsuitable, sample_core_busy, LoopPlacement, Machine,
    WaitChoice, WaitRequest, BUSY_SAMPLE, EVENT_LOOP_P99_US,
};
use bus::process::TimingMode;
use bus::WaitStrategy;
use scenario::{Scenario, ScenarioError};
use std::fmt;
use std::path::{Path, PathBuf};

/// The built-in default scenario: the full mission.
const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/mission.toml");

/// Why a run cannot be planned.
#[derive(Debug)]
pub enum PlanError {
    /// The scenario could not be read, parsed or overridden.
    Scenario(ScenarioError),
    /// The scenario file holds nothing but blanks and comments.
    EmptyFile(PathBuf),
    /// The scenario's settings are out of range or cannot be set up (`origin: why`).
    Settings { origin: String, why: String },
    /// The scenario breaks a rule of a runnable scenario (`Scenario::validate`).
    Invalid {
        origin: String,
        error: scenario::SettingError,
    },
    /// The wall reference violates F1^r < 0 or F2^r > 0 and `--force` was not given.
    WallReference(String),
    /// `--run-id` is not a valid run id.
    RunId(protocol::RunIdError),
    /// The command line breaks one of the launcher's conventions (contradictory flags, a bad
    /// `--pin` or value).
    Args(ArgsError),
    /// `--remote`, `--zenoh-listen` or `--zenoh-config` cannot work as given.
    Remote(crate::remote::RemoteError),
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::Scenario(e) => write!(f, "{e}"),
            PlanError::EmptyFile(path) => write!(
                f,
                "{}: the scenario file is empty (set at least `name`; the defaults are in docs/model.md section 4)",
                path.display()
            ),
            PlanError::Settings { origin, why } => write!(f, "{origin}: {why}"),
            PlanError::Invalid { origin, error } => write!(f, "{origin}: {error}"),
            PlanError::WallReference(text) => write!(
                f,
                "wall reference refused: {text} (use --force to run anyway)"
            ),
            PlanError::RunId(e) => write!(f, "{e}"),
            PlanError::Args(e) => write!(f, "{e}"),
            PlanError::Remote(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlanError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlanError::Scenario(e) => Some(e),
            PlanError::Invalid { error, .. } => Some(error),
            PlanError::RunId(e) => Some(e),
            PlanError::Args(e) => Some(e),
            PlanError::Remote(e) => Some(e),
            PlanError::EmptyFile(_) | PlanError::Settings { .. } | PlanError::WallReference(_) => {
                None
            }
        }
    }
}

impl From<ScenarioError> for PlanError {
    fn from(e: ScenarioError) -> PlanError {
        PlanError::Scenario(e)
    }
}

use crate::children::ProcessPlan;

/// A run with everything decided.
#[derive(Debug)]
pub struct Plan {
    pub scenario: Scenario,
    /// Where the scenario came from (its file, or the built-in mission).
    pub origin: String,
    pub mode: TimingMode,
    pub wait: WaitStrategy,
    /// `--wait` as given, the strategy chosen and why (report.json `timing.wait`).
    pub wait_choice: WaitChoice,
    pub run_id: String,
    /// The run folder: scenario.toml, trace.csv, timing.csv, report.json, logs/.
    pub out: PathBuf,
    /// The processes in the order they start (the plant last: it waits for the others).
    pub processes: Vec<ProcessPlan>,
    /// Every `--inject` fault, as given.
    pub faults: Vec<Fault>,
    pub restart_on_failure: Vec<String>,
    /// The core the launcher (and its recorder thread) is pinned to.
    pub launcher_cpu: Option<usize>,
    /// Realtime: the cores `--pm-qos` keeps out of halt ("all" or "0,1").
    pub pm_qos_cpus: Option<String>,
    /// Print the report as JSON instead of the summary.
    pub json: bool,
    /// The seats left to external processes (`--external`), and how long to wait for them.
    pub external: Vec<bus::Role>,
    pub external_timeout: std::time::Duration,
}

impl Plan {
    /// Decide and validate everything a run needs.
    pub fn new(mut args: RunArgs) -> Result<Plan, PlanError> {
        check_run_args(&args, &usable_cores()).map_err(PlanError::Args)?;
        if args.rt {
            apply_rt_placement(&mut args);
        }
        crate::remote::check(&args.remote, &args.inject, &args.external)
            .map_err(PlanError::Remote)?;
        let mode = args.mode.unwrap_or(TimingMode::Lockstep);
        let (scenario, origin) = resolve_scenario(&args.scenario)?;
        refuse_bad_wall_reference(&scenario, args.force)?;
        let placement = loop_placement(args.pin.as_deref());
        let machine = Machine::this_process();
        // Only auto looks at the load (the one read of /proc here, BUSY_SAMPLE long).
        let loop_core_busy = (args.wait == WaitRequest::Auto && machine.cores > 1)
            .then(|| sample_core_busy(busy_poll_core(placement, &machine), BUSY_SAMPLE))
            .flatten();
        let wait_choice = choose_wait(
            args.wait,
            mode,
            scenario.sim.rate,
            Machine {
                loop_core_busy,
                ..machine
            },
            placement,
            EVENT_LOOP_P99_US,
        );
        if args.pin.is_none() {
            args.pin.clone_from(&wait_choice.pin);
        }
        if args.rt {
            apply_rt_options(&mut args, wait_choice.chosen, scenario.sim.rate);
        }
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| default_out_dir(&scenario));
        let run_id = match &args.run_id {
            Some(id) => id.clone(),
            None => format!(
                "{}-{}-{}",
                sanitize(&scenario.name),
                std::process::id(),
                bus::clock::now_ns() % 1_000_000
            ),
        };
        bus::validate_run_id(&run_id).map_err(PlanError::RunId)?;
        let external_timeout = external_settings(&args)?;
        let pin = args.pin.as_deref();
        let pm_qos_cpus = if mode == TimingMode::Realtime {
            let loop_cores: Vec<usize> = ["plant", "supervisor", "controller"]
                .iter()
                .filter_map(|r| pinned_cpu(pin, r))
                .collect();
            args.pm_qos.guard_cpus(&loop_cores)
        } else {
            None
        };
        let mut plan = Plan {
            origin,
            mode,
            wait: wait_choice.chosen,
            wait_choice,
            run_id,
            out,
            processes: vec![],
            faults: args.inject.clone(),
            restart_on_failure: args.restart_on_failure.clone(),
            launcher_cpu: pinned_cpu(pin, "launcher"),
            pm_qos_cpus,
            json: args.json,
            external: args.external.iter().fold(vec![], |mut v, r| {
                if !v.contains(r) {
                    v.push(*r);
                }
                v
            }),
            external_timeout,
            scenario,
        };
        plan.processes = processes(
            &args,
            &ProcessContext {
                run_id: &plan.run_id,
                out: &plan.out,
                mode: plan.mode,
                wait: plan.wait,
                link_on: plan.scenario.link.is_on(),
            },
        );
        Ok(plan)
    }

    pub fn scenario_file(&self) -> PathBuf {
        self.out.join("scenario.toml")
    }

    pub fn logs(&self) -> PathBuf {
        self.out.join("logs")
    }

    pub fn trace_file(&self) -> PathBuf {
        self.out.join("trace.csv")
    }

    pub fn timing_file(&self) -> PathBuf {
        self.out.join("timing.csv")
    }
}

/// What the processes' arguments are made of: nothing of the scenario (the processes read it
/// from the run folder), so a pre-started run ([`prestart_frame`]) starts them before it.
struct ProcessContext<'a> {
    run_id: &'a str,
    out: &'a Path,
    mode: TimingMode,
    wait: WaitStrategy,
    /// The scenario's command link is on (a replay of its run is the plant's too).
    link_on: bool,
}

impl ProcessContext<'_> {
    fn scenario_file(&self) -> PathBuf {
        self.out.join("scenario.toml")
    }
}

/// What a pre-started run (`dfav run --prestart`) starts before its point is known.
#[derive(Debug)]
pub struct PrestartFrame {
    pub run_id: String,
    pub out: PathBuf,
    pub launcher_cpu: Option<usize>,
    /// The processes with their arguments and `--gate` (so [`Plan::new`]'s, plus the gate, and
    /// `--resident` for a resident run).
    pub processes: Vec<ProcessPlan>,
}

/// The flag a pre-started process gets (bus::process::ProcessArgs, `--gate`).
pub const GATE_FLAG: &str = "--gate";
/// The flag a resident run's processes get besides (`--resident`: back to the gate after each run).
pub const RESIDENT_FLAG: &str = "--resident";

/// The frame of `dfav run --prestart`. Its processes are started before the scenario is
/// known, so nothing they are started with may depend on it: the run id and the run folder
/// are given, the wait strategy is fixed, the mode is lockstep; the options a sweep does not
/// use (a viewer-bridge, external or remote seats, restarts, fault injection) are refused,
/// naming the flag.
pub fn prestart_frame(args: &RunArgs) -> Result<PrestartFrame, PlanError> {
    check_run_args(args, &usable_cores()).map_err(PlanError::Args)?;
    let refuse = |why: String| PlanError::Settings {
        origin: "--prestart".into(),
        why,
    };
    let WaitRequest::Fixed(wait) = args.wait else {
        return Err(refuse(
            "needs a fixed --wait (event, busy-poll, spin-then-wait): auto decides at the run's start"
                .into(),
        ));
    };
    let unsupported = [
        ("--mode realtime", args.mode == Some(TimingMode::Realtime)),
        ("--rt", args.rt),
        ("no --no-bridge", !args.no_bridge),
        ("--external", !args.external.is_empty()),
        ("--remote", args.remote.remote.is_some()),
        ("--restart-on-failure", !args.restart_on_failure.is_empty()),
        ("--inject", !args.inject.is_empty()),
        ("--json", args.json),
    ];
    if let Some((flag, _)) = unsupported.iter().find(|(_, given)| *given) {
        return Err(refuse(format!(
            "not with {flag} (a pre-started run is a lockstep run without a viewer-bridge, as a sweep's)"
        )));
    }
    let (Some(out), Some(run_id)) = (args.out.clone(), args.run_id.clone()) else {
        return Err(refuse("needs --out and --run-id".into()));
    };
    bus::validate_run_id(&run_id).map_err(PlanError::RunId)?;
    let mut processes = processes(
        args,
        &ProcessContext {
            run_id: &run_id,
            out: &out,
            mode: TimingMode::Lockstep,
            wait,
            link_on: false,
        },
    );
    for p in &mut processes {
        p.args.push(GATE_FLAG.into());
        if args.resident {
            p.args.push(RESIDENT_FLAG.into());
        }
    }
    Ok(PrestartFrame {
        launcher_cpu: pinned_cpu(args.pin.as_deref(), "launcher"),
        run_id,
        out,
        processes,
    })
}

/// Supervisor, controller, bridge (unless `--no-bridge`) and plant, with their arguments.
fn processes(args: &RunArgs, plan: &ProcessContext) -> Vec<ProcessPlan> {
    let one = |name: &'static str, binary: &'static str, extra: Vec<String>| {
        // The bridge takes only the run id and the scenario besides its own options.
        let mut a = if name == "viewer-bridge" {
            let common = process_args(args, plan, name);
            common[..4].to_vec()
        } else {
            process_args(args, plan, name)
        };
        a.extend(extra);
        a.extend(injection_args(&args.inject, name));
        ProcessPlan {
            name,
            binary,
            args: a,
        }
    };
    let mut v: Vec<ProcessPlan> = [
        (bus::Role::Supervisor, "dfav-supervisor"),
        (bus::Role::Controller, "dfav-controller"),
    ]
    .into_iter()
    .filter(|(role, _)| !args.external.contains(role))
    .map(|(role, binary)| one(role.name(), binary, replay_args(args, role, plan.link_on)))
    .map(|p| {
        if p.name == "controller" {
            crate::remote::controller_process(&args.remote, p)
        } else {
            p
        }
    })
    .collect();
    let mut expect = vec!["supervisor", "controller", "recorder"];
    let mut flow = vec!["recorder"];
    if !args.no_bridge {
        v.push(one(
            "viewer-bridge",
            "dfav-viewer-bridge",
            bridge_args(args, plan.out),
        ));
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
    plant.extend(replay_args(args, bus::Role::Plant, plan.link_on));
    v.push(one("plant", "dfav-plant", plant));
    v
}

/// `dfav replay`: the controller answers with the recorded inputs; a what-if (`--replay-from
/// T`) instead has the plant integrate them in place of the Commands before T, whoever holds
/// the seats.
///
/// A run recorded with the command link on is replayed by the plant too: it integrates each
/// step's recorded start inputs and arrivals (the link would otherwise delay them again).
fn replay_args(args: &RunArgs, role: bus::Role, link_on: bool) -> Vec<String> {
    let Some(trace) = &args.replay_inputs else {
        return vec![];
    };
    let trace = trace.display().to_string();
    match (role, args.replay_from) {
        (bus::Role::Controller, None) => vec!["--replay".into(), trace],
        (bus::Role::Plant, None) if link_on => vec![
            "--replay-inputs".into(),
            trace,
            "--replay-until".into(),
            "inf".into(),
        ],
        (bus::Role::Plant, Some(t)) => vec![
            "--replay-inputs".into(),
            trace,
            "--replay-until".into(),
            t.to_string(),
        ],
        _ => vec![],
    }
}

fn process_args(args: &RunArgs, plan: &ProcessContext, role: &str) -> Vec<String> {
    let mut v = vec![
        "--run-id".into(),
        plan.run_id.to_string(),
        "--scenario".into(),
        plan.scenario_file().display().to_string(),
        "--mode".into(),
        plan.mode.name().into(),
        "--wait".into(),
        plan.wait.name(),
        "--die-with-parent".into(),
    ];
    if let Some(cpu) = pinned_cpu(args.pin.as_deref(), role) {
        v.extend(["--cpu".into(), cpu.to_string()]);
    }
    v.extend(args.process_args.iter().cloned());
    v
}

/// The flags a process gets for the faults injected in it (drop at its publisher, corrupt).
fn injection_args(faults: &[Fault], name: &str) -> Vec<String> {
    let mut v = vec![];
    for fault in faults {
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
            (Fault::OrderStuck, "controller") => v.push("--order-stuck".into()),
            _ => {}
        }
    }
    v
}

fn bridge_args(args: &RunArgs, out: &Path) -> Vec<String> {
    let save = args
        .save
        .clone()
        .unwrap_or_else(|| out.join("recording.rrd"));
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
    if let Some(addr) = args.viewer_bind {
        v.extend(["--viewer-bind".into(), addr.to_string()]);
    }
    if let Some(n) = args.live_every {
        v.extend(["--live-every".into(), n.to_string()]);
    }
    if let Some(s) = args.segment_secs {
        v.extend(["--segment-secs".into(), s.to_string()]);
    }
    v
}

/// `--external` and `--external-timeout`: the timeout, once the combination is known to work.
/// The launcher cannot restart, corrupt, mute or drop at the publisher a process it did not
/// start: those options are refused for an external seat rather than silently ignored.
fn external_settings(args: &RunArgs) -> Result<std::time::Duration, PlanError> {
    let bad = |why: String| PlanError::Settings {
        origin: "--external".into(),
        why,
    };
    let t = args.external_timeout;
    if !(t.is_finite() && t > 0.0) {
        return Err(PlanError::Settings {
            origin: "--external-timeout".into(),
            why: format!("{t}: expected a positive number of seconds"),
        });
    }
    for role in &args.external {
        let name = role.name();
        if args.restart_on_failure.iter().any(|r| r == name) {
            return Err(bad(format!(
                "--restart-on-failure {name}: the launcher cannot restart an external {name}"
            )));
        }
        for fault in &args.inject {
            let in_seat = fault.drop_publisher().is_some_and(|(p, _)| p == name)
                || (name == "controller"
                    && matches!(fault, Fault::CorruptCommand { .. } | Fault::Mute { .. }));
            if in_seat {
                return Err(bad(format!(
                    "--inject {}: applied inside the {name} process, which is external here (kill and stall work)",
                    fault.spec()
                )));
            }
        }
    }
    Ok(std::time::Duration::from_secs_f64(t))
}

/// `--rt`, its placement: realtime, the loop on the last CPU the run may use, the launcher and
/// the bridge on the first (with one CPU, everything on it).
fn apply_rt_placement(args: &mut RunArgs) {
    args.mode = Some(TimingMode::Realtime);
    if args.pin.is_none() {
        args.pin = Some(Machine::this_process().busy_poll_pin());
    }
}

/// `--rt`, its options for the strategy `wait` at `rate_hz`: mlockall, and SCHED_FIFO 80 where
/// it suits the strategy ([`fifo_unsuitable`]; the bench measures busy-poll without it).
fn apply_rt_options(args: &mut RunArgs, wait: WaitStrategy, rate_hz: f64) {
    if !args.process_args.iter().any(|a| a == "--fifo") {
        match fifo_unsuitable(wait, rate_hz) {
            None => args.process_args.extend(["--fifo".into(), "80".into()]),
            Some(why) => eprintln!("dfav: --rt: no SCHED_FIFO ({why})"),
        }
    }
    if !args.process_args.iter().any(|a| a == "--mlock") {
        args.process_args.push("--mlock".into());
    }
}

/// Where `--pin` puts the plant, the supervisor and the controller.
fn loop_placement(pin: Option<&str>) -> LoopPlacement {
    pinning(pin).map_or(LoopPlacement::Unpinned, |p| p.placement())
}

fn pinned_cpu(pin: Option<&str>, role: &str) -> Option<usize> {
    pinning(pin)?.core_of(role)
}

/// `--pin` as checked by `args_check` (a text that does not parse pins nothing).
fn pinning(pin: Option<&str>) -> Option<crate::pin::Pinning> {
    crate::pin::Pinning::parse(pin?).ok()
}

/// Load, override and validate a scenario.
pub fn resolve_scenario(args: &ScenarioArgs) -> Result<(Scenario, String), PlanError> {
    let (base, origin) = match &args.scenario {
        Some(path) => {
            refuse_empty_file(path)?;
            (Scenario::load(path)?, path.display().to_string())
        }
        None => (
            Scenario::from_toml(DEFAULT_SCENARIO, "built-in mission")?,
            "built-in mission".to_string(),
        ),
    };
    let mut s = base.with_overrides(&args.sets)?;
    if let Some(d) = args.duration {
        s.duration = d;
    }
    if let Some(r) = args.rate {
        s.sim.rate = r;
    }
    // A measured jitter's run folder is relative to where dfav was started; the processes read
    // the scenario from the run folder, so it is written absolute.
    if let scenario::Jitter::Measured { run } = &mut s.link.jitter {
        if run.is_relative() {
            if let Ok(cwd) = std::env::current_dir() {
                *run = cwd.join(&*run);
            }
        }
    }
    validate_run_settings(&s).map_err(|error| PlanError::Invalid {
        origin: origin.clone(),
        error,
    })?;
    Ok((s, origin))
}

/// An empty scenario file (nothing but blanks and comments) is a mistake, most likely a file cut
/// short: refuse it rather than run every default silently.
fn refuse_empty_file(path: &Path) -> Result<(), PlanError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(()); // Scenario::load says why.
    };
    let empty = text
        .lines()
        .all(|l| l.trim().is_empty() || l.trim_start().starts_with('#'));
    if empty {
        return Err(PlanError::EmptyFile(path.to_path_buf()));
    }
    Ok(())
}

/// Every rule of a runnable scenario (`Scenario::validate`: pure functions of the scenario,
/// no process instantiated); its warnings are printed.
fn validate_run_settings(s: &Scenario) -> Result<(), scenario::SettingError> {
    for w in s.validate()? {
        eprintln!("dfav: warning: {w}");
    }
    Ok(())
}

fn refuse_bad_wall_reference(s: &Scenario, force: bool) -> Result<(), PlanError> {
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
        Err(PlanError::WallReference(text))
    }
}

fn default_out_dir(s: &Scenario) -> PathBuf {
    PathBuf::from("runs").join(format!(
        "{}-{}-{}",
        utc_stamp(),
        sanitize(&s.name),
        std::process::id()
    ))
}

/// The current UTC time as YYYYMMDD-HHMMSS, for folder names.
pub fn utc_stamp() -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = now.as_secs();
    let (d, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, day) = civil_from_days(d as i64);
    format!(
        "{y:04}{m:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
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

#[cfg(test)]
mod tests;
