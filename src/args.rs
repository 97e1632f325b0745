//! Stage 1 of `dfav run`, parse: the command line as clap reads it, turned into the plain
//! [`RunRequest`] of the run library. Nothing here is decided yet; the plan stage
//! (`dfav_run::plan`) turns the request into a validated plan. Before clap reads the command
//! line, [`join_connect_url`] gives `--connect` its URL.

use bus::process::TimingMode;
use clap::Args;
use dfav_run::inject::Fault;
use dfav_run::pmqos::PmQos;
use dfav_run::wait_choice::WaitRequest;
use dfav_run::{RemoteRequest, RunRequest, ScenarioRequest};
use std::ffi::OsString;
use std::path::PathBuf;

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
    /// Timing mode: lockstep (deterministic, as fast as the chain allows; the default) or
    /// realtime.
    #[arg(long, value_enum)]
    pub mode: Option<TimingMode>,
    /// Wait strategy of every process: auto, event, busy-poll, spin-then-wait[:MICROS]. `auto`:
    /// realtime uses events up to 2 kHz (the period holds 5 x the event chain's closed-loop
    /// p99, 100 µs as measured by `dfav bench` on a 2-core VM) and busy-poll above, lockstep
    /// busy-poll (the fastest); busy-poll with the plant, supervisor and controller on the last
    /// CPU the run may use (the launcher on the first; an unpinned loop is pinned so) and
    /// without SCHED_FIFO,
    /// events on one core or a split `--pin`. The choice and its reason are printed and in
    /// report.json (timing.wait); docs/performance.md, "Wait strategy by rate and mode".
    #[arg(long, default_value = "auto", value_parser = WaitRequest::parse)]
    pub wait: WaitRequest,
    /// Run even if the wall reference violates F1^r < 0 or F2^r > 0.
    #[arg(long)]
    pub force: bool,
    /// Do not start the viewer-bridge (no recording.rrd).
    #[arg(long)]
    pub no_bridge: bool,
    /// Also stream live to a Rerun viewer (default address rerun+http://127.0.0.1:9876/proxy).
    /// The URL is taken as `--connect=URL`, or from the next word if it looks like one
    /// (rerun+http://, http://, host:port); a scenario file after `--connect` stays the scenario.
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "", value_name = "URL")]
    pub connect: Option<String>,
    /// Start a Rerun viewer (needs `rerun` on PATH) and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// IP address the --spawn viewer listens on (needs --spawn) (default 127.0.0.1, loopback only; 0.0.0.0 or ::
    /// opens it to other machines).
    #[arg(long, value_name = "ADDR")]
    pub viewer_bind: Option<std::net::IpAddr>,
    /// Where the bridge saves the recording (default: recording.rrd in the run folder).
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Live stream decimation: send every N-th step, N >= 1 (the file always gets every step);
    /// needs --connect or --spawn.
    #[arg(long, value_name = "N")]
    pub live_every: Option<u32>,
    /// Cut the recording into .rrd segments of this many simulated seconds (recording.rrd,
    /// recording-001.rrd, ...; default 600, 0 = one file however long the run): each segment
    /// closes with its footer, which bounds the bridge's memory (docs/performance.md).
    #[arg(long, value_name = "S", value_parser = parse_segment_secs)]
    pub segment_secs: Option<f64>,
    /// Run id (default: derived from the scenario name, pid and time).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Pin processes to cores: "plant=0,supervisor=1,controller=1,viewer-bridge=1,launcher=1"
    /// (each role at most once, each core one of the CPUs this run may use).
    #[arg(long)]
    pub pin: Option<String>,
    /// Realtime with the placement `dfav bench` measures (docs/performance.md): implies
    /// `--mode realtime` (refused with `--mode lockstep`); the plant, supervisor and controller
    /// on the last core with SCHED_FIFO 80 and mlockall, the launcher and the viewer-bridge on core 0, the loop's core kept out of
    /// halt (`--pm-qos auto`). An explicit `--pin` or `--process-arg` replaces that part; an
    /// option the system refuses is warned about and skipped.
    #[arg(long)]
    pub rt: bool,
    /// Realtime: keep cores out of halt during the run (CPU idle PM QoS), so a timer or an event
    /// wakes them without a trip through the hypervisor: `auto` = the cores the plant,
    /// supervisor and controller are pinned to (none if unpinned), `off`, `all` (every core,
    /// /dev/cpu_dma_latency 0, as cyclictest does), or cores such as `1` (docs/performance.md).
    #[arg(long, value_name = "auto|off|all|CORES", default_value = "auto", value_parser = dfav_run::pmqos::parse_pm_qos)]
    pub pm_qos: PmQos,
    /// Extra arguments passed to every process (for example --fifo 80 or --mlock).
    #[arg(long = "process-arg", allow_hyphen_values = true)]
    pub process_args: Vec<String>,
    /// Print the report as JSON on stdout at the end instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Fault injection (repeatable): kill:PROCESS@T, stall:PROCESS@T:MS, mute:controller@T:MS,
    /// corrupt-command@T, drop:SERVICE:N (SERVICE: state, mode or command), order-stuck (see
    /// README, "Failures and failsafes", and docs/faults.md).
    #[arg(long = "inject", value_name = "FAULT", value_parser = Fault::parse)]
    pub inject: Vec<Fault>,
    /// Leave this seat free for a process you start yourself (`controller`, `supervisor`;
    /// repeatable): see docs/protocol.md.
    #[arg(long, value_name = "ROLE", value_parser = dfav_run::seat::parse_external)]
    pub external: Vec<bus::Role>,
    /// How long `--external` waits for its seats to be taken, in seconds.
    #[arg(long, value_name = "S", default_value_t = dfav_run::seat::DEFAULT_TIMEOUT_S)]
    pub external_timeout: f64,
    /// Restart this process if it dies (only `controller`); it rejoins at the current step.
    #[arg(long, value_name = "PROCESS", value_parser = parse_restartable)]
    pub restart_on_failure: Vec<String>,
    #[command(flatten)]
    pub remote: RemoteArgs,
    /// (used by `dfav sweep`) Pre-start the run: start the recorder and the processes, held
    /// at their start gate, before the scenario's overrides are known; then read them from
    /// stdin, one `set PATH=VALUE` line each, and run at the line `go` (docs/sweeps.md,
    /// "Start-up cost"). stdin ending without `go` ends everything with nothing run.
    #[arg(long, hide = true)]
    pub prestart: bool,
    /// (used by `dfav sweep`) With --prestart: run point after point on the same processes,
    /// each point `out DIR`, its `set` lines and `go` on stdin, each answered by a line
    /// `done CODE more|last` on stdout (docs/sweeps.md, "Start-up cost").
    #[arg(long, hide = true, requires = "prestart")]
    pub resident: bool,
    /// (used by `dfav replay`) The controller's seat answers every step with the inputs this
    /// trace.csv records as applied (docs/replay.md).
    #[arg(long, hide = true, value_name = "TRACE_CSV")]
    pub replay_inputs: Option<PathBuf>,
    /// (used by `dfav replay --from T`) The plant integrates the recorded inputs in place of the
    /// Commands over the steps before T; the seats fly from T on.
    #[arg(long, hide = true, value_name = "T", requires = "replay_inputs")]
    pub replay_from: Option<f64>,
}

/// A flag's value that the command line refuses (clap prints it after the flag).
#[derive(Debug, PartialEq)]
pub enum BadValue {
    /// `--segment-secs`: not a number of seconds >= 0.
    SegmentSecs(String),
    /// `--restart-on-failure`: a process that cannot rejoin a run.
    NotRestartable(String),
    /// `dfav sweep --shard`: not I/N with 0 <= I < N.
    Shard { given: String, why: &'static str },
}

impl std::fmt::Display for BadValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BadValue::SegmentSecs(s) => write!(
                f,
                "`{s}` is not a number of simulated seconds >= 0 (0: one file)"
            ),
            BadValue::NotRestartable(s) => write!(
                f,
                "`{s}` cannot be restarted (only the controller is stateless enough to rejoin mid-run)"
            ),
            BadValue::Shard { given, why } => write!(f, "`{given}`: {why}"),
        }
    }
}

impl std::error::Error for BadValue {}

fn parse_segment_secs(s: &str) -> Result<f64, BadValue> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(BadValue::SegmentSecs(s.to_string())),
    }
}

fn parse_restartable(s: &str) -> Result<String, BadValue> {
    match s {
        "controller" => Ok(s.to_string()),
        other => Err(BadValue::NotRestartable(other.to_string())),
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

#[derive(Args, Clone, Debug, Default)]
pub struct RemoteArgs {
    /// Serve this seat over zenoh instead of running its process here (only `controller`);
    /// take it from the other host with `dfav attach controller` (docs/remote.md).
    #[arg(long, value_name = "SEAT", value_parser = ["controller"])]
    pub remote: Option<String>,
    /// zenoh endpoint the seat is served on, e.g. tcp/127.0.0.1:7447 (repeatable; required with
    /// --remote; nothing else listens).
    #[arg(long = "zenoh-listen", value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
    /// zenoh configuration file (JSON5) for the seat: authentication (user/password, mutual
    /// TLS), access control, timeouts (docs/remote.md).
    #[arg(long = "zenoh-config", value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Serve a non-loopback --zenoh-listen endpoint without authentication: anyone who
    /// reaches the port can claim the seat (refused without this flag).
    #[arg(long = "zenoh-insecure")]
    pub zenoh_insecure: bool,
}

/// Hidden `dfav pm-qos-guard`: hold the cores awake until stdin closes.
#[derive(Args, Clone, Debug)]
pub struct GuardArgs {
    /// Cores to keep out of halt (comma separated); `all` holds /dev/cpu_dma_latency at 0.
    #[arg(long)]
    pub cpus: String,
}

impl ScenarioArgs {
    /// The scenario part of the run library's request.
    pub fn into_request(self) -> ScenarioRequest {
        ScenarioRequest {
            scenario: self.scenario,
            sets: self.sets,
            duration: self.duration,
            rate: self.rate,
        }
    }
}

impl RunArgs {
    /// The run library's request: the same values, without clap.
    pub fn into_request(self) -> RunRequest {
        let RemoteArgs {
            remote,
            zenoh_listen,
            zenoh_config,
            zenoh_insecure,
        } = self.remote;
        RunRequest {
            scenario: self.scenario.into_request(),
            out: self.out,
            mode: self.mode,
            wait: self.wait,
            force: self.force,
            no_bridge: self.no_bridge,
            connect: self.connect,
            spawn: self.spawn,
            viewer_bind: self.viewer_bind,
            save: self.save,
            live_every: self.live_every,
            segment_secs: self.segment_secs,
            run_id: self.run_id,
            pin: self.pin,
            rt: self.rt,
            pm_qos: self.pm_qos,
            process_args: self.process_args,
            json: self.json,
            inject: self.inject,
            external: self.external,
            external_timeout: self.external_timeout,
            restart_on_failure: self.restart_on_failure,
            remote: RemoteRequest {
                remote,
                zenoh_listen,
                zenoh_config,
                zenoh_insecure,
            },
            prestart: self.prestart,
            resident: self.resident,
            replay_inputs: self.replay_inputs,
            replay_from: self.replay_from,
        }
    }
}

/// Does `s` look like a viewer address (so that `--connect s` takes it as the URL)?
/// `rerun+http://…`, `rerun+https://…`, `http://…`, `https://…`, or `host:port`.
pub fn looks_like_url(s: &str) -> bool {
    const SCHEMES: [&str; 4] = ["rerun+http://", "rerun+https://", "http://", "https://"];
    if SCHEMES.iter().any(|p| s.starts_with(p)) {
        return true;
    }
    match s.rsplit_once(':') {
        Some((host, port)) => {
            !host.is_empty()
                && !host.contains('/')
                && !port.is_empty()
                && port.chars().all(|c| c.is_ascii_digit())
        }
        None => false,
    }
}

/// `--connect URL` becomes `--connect=URL` when the next token looks like a URL; any other
/// token after a bare `--connect` (a scenario file, another flag) is left where it is, so
/// `dfav run --connect scenarios/w3.toml` runs w3 and streams to the default address. Tokens
/// after `--` are left alone.
pub fn join_connect_url(argv: Vec<OsString>) -> Vec<OsString> {
    let mut out = Vec::with_capacity(argv.len());
    let mut it = argv.into_iter().peekable();
    while let Some(a) = it.next() {
        if a == "--" {
            out.push(a);
            out.extend(it);
            break;
        }
        if a == "--connect" {
            if let Some(url) = it
                .peek()
                .and_then(|n| n.to_str())
                .filter(|n| looks_like_url(n))
            {
                let joined = format!("--connect={url}");
                it.next();
                out.push(joined.into());
                continue;
            }
        }
        out.push(a);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joined(args: &[&str]) -> Vec<String> {
        join_connect_url(args.iter().map(OsString::from).collect())
            .into_iter()
            .map(|s| s.into_string().unwrap())
            .collect()
    }

    #[test]
    fn urls_are_told_from_paths() {
        for url in [
            "rerun+http://127.0.0.1:9876/proxy",
            "http://host/x",
            "https://h",
            "localhost:9876",
            "10.0.0.2:9876",
        ] {
            assert!(looks_like_url(url), "{url}");
        }
        for path in [
            "scenarios/w3.toml",
            "w3.toml",
            "./a:1",
            "--spawn",
            ":9876",
            "host:",
        ] {
            assert!(!looks_like_url(path), "{path}");
        }
    }

    #[test]
    fn connect_takes_only_a_url() {
        assert_eq!(
            joined(&["run", "--connect", "scenarios/w3.toml"]),
            ["run", "--connect", "scenarios/w3.toml"]
        );
        assert_eq!(
            joined(&["run", "--connect", "localhost:9876", "w3.toml"]),
            ["run", "--connect=localhost:9876", "w3.toml"]
        );
        assert_eq!(
            joined(&["run", "--", "--connect", "localhost:1"]),
            ["run", "--", "--connect", "localhost:1"]
        );
    }
}
