//! report.json, the report of one `dfav run`, as a type: [`Report`] is what the launcher
//! writes and what its readers (the summary it prints, `dfav replay`, `dfav sweep`) read back,
//! through serde, with every float exactly as written (serde_json's `float_roundtrip`).
//!
//! Non-finite numbers are written `null` (JSON has no NaN); the fields that can be NaN read
//! `null` back as NaN ([`nan`]). The parts of the report that other crates define and that no
//! reader looks into (the resolved scenario and its parameter tables, the viewer-bridge's own
//! summary, a remote seat's seat.json) stay JSON values.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// report.json.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Report {
    pub dfav_version: String,
    pub scenario: ScenarioInfo,
    /// The vehicle's parameters as the scenario resolved them (model::params::Params, `[vehicle]`).
    pub parameters: Value,
    /// The model's variants and options (scenario::Model).
    pub model: Value,
    /// `lockstep` or `realtime`.
    pub timing_mode: String,
    pub rate_hz: f64,
    pub wait_strategy: String,
    pub run_id: String,
    pub steps: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub steps_per_second: f64,
    pub exit_reason: String,
    pub completed: bool,
    pub failure: Option<String>,
    pub modes: Vec<ModeEntry>,
    pub estimated_modes: Vec<ModeEntry>,
    pub laws: Vec<ModeEntry>,
    pub phases: Vec<PhaseEntry>,
    pub events: Vec<EventEntry>,
    pub final_state: Option<FinalState>,
    /// The scenario's key figures by name (null: not finite).
    pub figures: BTreeMap<String, Option<f64>>,
    pub flight_quality: FlightQuality,
    pub timing: Timing,
    /// The viewer-bridge's own summary (or what became of it if it died); null without one.
    pub bridge: Value,
    pub reliability: Reliability,
    pub bridge_drops: Value,
    pub processes: Vec<ProcessEntry>,
    pub external_seats: Vec<ExternalSeat>,
    /// The seal a replay checks: protocol version, physics fingerprint, trace checksum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record: Option<Seal>,
    /// A replay's verdict (only in the report of `dfav replay`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<Value>,
    /// The command link as configured and as realised (only with `[link]` on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkReport>,
    /// The sensors as configured and as realised (only with `[sensors]` on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorsReport>,
}

/// `link`: the scenario's `[link]` and what the link did over the run. The realised delay is
/// that of the Commands that took effect (their arrival less their issue); the jitter is its
/// standard deviation; the loss is lost / sent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkReport {
    pub delay_s: f64,
    /// `link.jitter` as the scenario gives it (`dist` and its parameters).
    pub jitter: Value,
    pub loss: f64,
    pub seed: u64,
    pub sent: u64,
    pub lost: u64,
    pub overtaken: u64,
    pub applied: u64,
    #[serde(with = "nan")]
    pub realised_loss: f64,
    #[serde(with = "nan")]
    pub realised_delay_mean_s: f64,
    #[serde(with = "nan")]
    pub realised_jitter_std_s: f64,
    #[serde(with = "nan")]
    pub realised_delay_min_s: f64,
    #[serde(with = "nan")]
    pub realised_delay_max_s: f64,
}

/// `sensors`: the scenario's `[sensors]` and the realised error of each measured field
/// (measurement less the true value of the sample it was taken from).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorsReport {
    pub delay_s: f64,
    /// The delay as the plant applies it: whole steps, rounded up.
    pub delay_steps: u64,
    pub seed: u64,
    pub fields: BTreeMap<String, NoiseReport>,
}

/// One measured field: configured std, bias, quantum; realised std and bias over `samples`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseReport {
    pub std: f64,
    pub bias: f64,
    pub quantum: f64,
    pub samples: u64,
    #[serde(with = "nan")]
    pub realised_std: f64,
    #[serde(with = "nan")]
    pub realised_bias: f64,
}

impl Report {
    /// Read `path` (a run folder's report.json).
    pub fn read(path: &Path) -> Result<Report, ReadError> {
        let text = std::fs::read_to_string(path).map_err(|e| ReadError {
            path: path.display().to_string(),
            why: ReadFailure::Io(e.kind(), e.to_string()),
        })?;
        Report::parse(&text).map_err(|e| ReadError {
            path: path.display().to_string(),
            why: ReadFailure::NotAReport(e),
        })
    }

    /// Parse report.json text.
    pub fn parse(text: &str) -> Result<Report, ParseError> {
        serde_json::from_str(text).map_err(|e| ParseError(e.to_string()))
    }

    /// The report as JSON (for writing, and for a reader that looks into a part kept as JSON).
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).unwrap_or(Value::Null)
    }

    /// Percentile `percentile` ("p50_us", "p99_us", ...) of latency `quantity` ("closed_loop",
    /// "period_jitter", a hop or a compute), µs; NaN when the run did not measure it.
    pub fn latency(&self, quantity: &str, percentile: &str) -> f64 {
        self.timing
            .latency_us
            .get(quantity)
            .and_then(|p| p.get(percentile))
            .unwrap_or(f64::NAN)
    }
}

/// Text that is not a dfav report.json: serde_json's reason (line, column, the field).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError(pub String);

impl std::fmt::Display for ParseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "not a dfav report: {}", self.0)
    }
}

impl std::error::Error for ParseError {}

/// Why a report.json could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReadFailure {
    /// The file could not be read (its kind, and the OS's words).
    Io(std::io::ErrorKind, String),
    NotAReport(ParseError),
}

impl std::fmt::Display for ReadFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadFailure::Io(_, why) => f.write_str(why),
            ReadFailure::NotAReport(e) => e.fmt(f),
        }
    }
}

/// A report.json that cannot be read: the file and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadError {
    pub path: String,
    pub why: ReadFailure,
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.why)
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.why {
            ReadFailure::NotAReport(e) => Some(e),
            ReadFailure::Io(..) => None,
        }
    }
}

/// `null` read as NaN (the writer writes a non-finite number as `null`).
pub mod nan {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ScenarioInfo {
    pub name: String,
    pub description: String,
    /// The file it came from, or "built-in mission".
    pub source: String,
    /// The scenario as run, overrides applied (scenario::Scenario).
    pub resolved: Value,
}

/// A plant mode, an estimated mode or a law, from the time it began.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModeEntry {
    pub mode: String,
    pub t: f64,
}

/// A mission phase, from the time it began.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseEntry {
    pub phase: u32,
    pub name: String,
    pub law: String,
    pub t: f64,
}

/// A discrete event (`source` "plant": impacts, contacts, lift-offs; "supervisor": an abort)
/// with the state at its instant.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EventEntry {
    pub kind: String,
    pub t: f64,
    pub source: String,
    pub x: f64,
    pub z: f64,
    pub phi: f64,
    pub xd: f64,
    pub zd: f64,
    pub phid: f64,
}

/// The last State of the run (non-finite values are null).
#[allow(non_snake_case)]
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FinalState {
    #[serde(with = "nan")]
    pub t: f64,
    pub seq: u64,
    pub mode: String,
    #[serde(with = "nan")]
    pub x: f64,
    #[serde(with = "nan")]
    pub z: f64,
    #[serde(with = "nan")]
    pub phi: f64,
    #[serde(with = "nan")]
    pub xd: f64,
    #[serde(with = "nan")]
    pub zd: f64,
    #[serde(with = "nan")]
    pub phid: f64,
    #[serde(with = "nan")]
    pub alpha: f64,
    #[serde(with = "nan")]
    pub beta: f64,
    #[serde(with = "nan")]
    pub theta: f64,
    #[serde(with = "nan")]
    pub alphad: f64,
    #[serde(with = "nan")]
    pub betad: f64,
    #[serde(with = "nan")]
    pub thetad: f64,
    #[serde(with = "nan")]
    pub u_M: f64,
    #[serde(with = "nan")]
    pub u_M_cmd: f64,
    #[serde(with = "nan")]
    pub u_F: f64,
    #[serde(with = "nan")]
    pub F_X: f64,
    #[serde(with = "nan")]
    pub F_Z: f64,
    #[serde(with = "nan")]
    pub N: f64,
    #[serde(with = "nan")]
    pub N_g: f64,
}

/// Flight quality: per phase flown, and for the whole run (docs/flight-quality.md).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FlightQuality {
    pub phases: Vec<PhaseQuality>,
    pub mission: MissionQuality,
}

/// One phase's figures; None where a figure does not apply (or is not finite); the name and
/// law None when the phase is not in `phases`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PhaseQuality {
    pub phase: u32,
    pub name: Option<String>,
    pub law: Option<String>,
    #[serde(with = "nan")]
    pub t_start: f64,
    #[serde(with = "nan")]
    pub t_end: f64,
    pub max_position_error_m: Option<f64>,
    pub max_abs_phi_rad: Option<f64>,
    pub max_abs_u_f_n: Option<f64>,
    pub saturation_s: Option<f64>,
    pub touchdown_speed_m_s: Option<f64>,
}

/// The run-wide figures; None where the run has no such event (no lift-off, no touchdown).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MissionQuality {
    pub liftoff_t_s: Option<f64>,
    pub liftoff_tilt_rad: Option<f64>,
    pub max_abs_phi_ff_rad: Option<f64>,
    pub max_abs_phi_ff_after_half_second_rad: Option<f64>,
    pub lateral_excursion_2s_m: Option<f64>,
    pub min_foot_clearance_m: Option<f64>,
    pub final_touchdown_t_s: Option<f64>,
    pub final_touchdown_speed_m_s: Option<f64>,
}

/// Latency percentiles of one quantity, µs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p99_9_us: f64,
    pub p99_99_us: f64,
    pub max_us: f64,
    pub mean_us: f64,
}

impl Percentiles {
    /// A percentile by its report.json name ("p50_us", "p90_us", "p99_us", "p99_9_us",
    /// "p99_99_us", "max_us", "mean_us").
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "p50_us" => self.p50_us,
            "p90_us" => self.p90_us,
            "p99_us" => self.p99_us,
            "p99_9_us" => self.p99_9_us,
            "p99_99_us" => self.p99_99_us,
            "max_us" => self.max_us,
            "mean_us" => self.mean_us,
            _ => return None,
        })
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timing {
    /// Per quantity (closed_loop, period_jitter, each hop and compute).
    pub latency_us: BTreeMap<String, Percentiles>,
    pub deadline_misses: u64,
    pub held_steps: u64,
    pub dead_peer_waits: u64,
    pub late_steps: u64,
    pub stalls: u64,
    pub late_commands: u64,
    pub rejected_commands: u64,
    pub busy_poll_order: BusyPollOrder,
    pub wait: WaitChoice,
    pub recorder_gaps: u64,
    pub pm_qos: Option<String>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BusyPollOrder {
    pub steps_out_of_order: u64,
    pub redraws: u64,
    pub fallbacks: u64,
    pub fallback_at_step: Option<u64>,
    pub out_of_order_at_end: bool,
}

/// The wait strategy asked for, the one chosen and why, and the placement it brought.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WaitChoice {
    pub requested: String,
    pub chosen: String,
    pub reason: String,
    pub pin: Option<String>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Reliability {
    pub failures: Vec<Failure>,
    /// Each `--inject` fault as applied (its shape depends on the fault).
    pub injections: Vec<Value>,
    pub restart_on_failure: Vec<String>,
    pub failsafe: FailsafeReport,
    pub input_hygiene: InputHygiene,
    pub watchdog: WatchdogReport,
    /// The seat served over zenoh (the gateway's seat.json), when one was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote_seat: Option<Value>,
}

/// A process that failed, how each side noticed, and what was done.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Failure {
    pub process: String,
    pub pid: u32,
    pub status: String,
    pub last_error: Option<String>,
    pub detected_by_launcher: LauncherDetection,
    pub handling: String,
    pub restarted_pid: Option<u32>,
    pub died_t: f64,
    pub failsafe_t: Option<f64>,
    pub landed_t: Option<f64>,
    pub detected_by_plant: Option<PlantDetection>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct LauncherDetection {
    pub recorder_step: u64,
    pub sim_time_s: f64,
    pub monotonic_ns: u64,
    pub ms_after_kill: Option<f64>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PlantDetection {
    pub failsafe_from_step: u64,
    pub last_command_before: Option<u64>,
    pub delay_steps: Option<u64>,
    pub ms_after_kill: Option<f64>,
    pub causes: Vec<FailsafeCause>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FailsafeReport {
    /// The law the plant flies, in words.
    pub law: String,
    pub steps: u64,
    pub spans: Vec<FailsafeSpan>,
}

/// One reason the plant applied its failsafe instead of the controller's Command (or, for
/// [`FailsafeCause::CommandRejected`], a Command it rejected while the failsafe flew), by the
/// name report.json gives it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FailsafeCause {
    /// The plant found the controller dead (`CONTROLLER_LOST`).
    #[serde(rename = "controller dead")]
    ControllerDead,
    /// The plant found the supervisor dead (`SUPERVISOR_LOST`).
    #[serde(rename = "supervisor dead")]
    SupervisorDead,
    /// No fresh Command for longer than watchdog.failsafe_ms (`PEER_SILENT`).
    #[serde(rename = "chain silent (watchdog.failsafe_ms)")]
    ChainSilent,
    /// A Command k came during the failsafe and was not applied (`INPUT_REJECTED`: it failed the
    /// plant's check, was flagged rejected, or its seq was ahead of the step). A rejected Command
    /// counts as lost and never engages the failsafe by itself (the silence it adds to does, past
    /// watchdog.failsafe_ms), so this cause only comes beside another one.
    #[serde(rename = "command rejected")]
    CommandRejected,
}

impl FailsafeCause {
    /// The name report.json gives the cause.
    pub fn name(self) -> &'static str {
        match self {
            FailsafeCause::ControllerDead => "controller dead",
            FailsafeCause::SupervisorDead => "supervisor dead",
            FailsafeCause::ChainSilent => "chain silent (watchdog.failsafe_ms)",
            FailsafeCause::CommandRejected => "command rejected",
        }
    }
}

impl std::fmt::Display for FailsafeCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One stretch of steps over which the plant applied its failsafe.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FailsafeSpan {
    /// First and last step k whose inputs were the failsafe's (State k+1 carries the flag).
    pub from_step: u64,
    pub to_step: u64,
    pub t_from: f64,
    pub causes: Vec<FailsafeCause>,
    /// Seq of the last Command the recorder saw before `from_step` (None: none).
    pub last_command_before: Option<u64>,
    /// Steps between the first step without a command and the failsafe.
    pub detection_delay_steps: Option<u64>,
    /// CLOCK_MONOTONIC stamp of the first State carrying the flag.
    pub flagged_stamp_ns: u64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct InputHygiene {
    pub plant_rejected_commands: u64,
    pub supervisor_rejected_states: u64,
    pub controller_rejected_inputs: u64,
    pub states_lost: u64,
    pub modes_lost: u64,
    pub commands_lost: u64,
    pub recorder_invalid: RecorderInvalid,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RecorderInvalid {
    pub state: u64,
    pub mode: u64,
    pub command: u64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WatchdogReport {
    pub hold_ms: f64,
    pub failsafe_ms: f64,
    pub silent_steps: u64,
    pub silences: u64,
    pub longest_silence_steps: u64,
    pub longest_silence_ms: f64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ProcessEntry {
    pub name: String,
    pub pid: u32,
    pub status: String,
    pub log: String,
    pub options: Vec<String>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ExternalSeat {
    pub role: String,
    pub pid: u32,
}

/// report.json `record`: what lets `dfav replay` trust a run folder.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Seal {
    pub protocol_version: u64,
    pub physics_fingerprint: String,
    /// trace.csv as the run left it (None: it could not be read).
    pub trace: Option<TraceChecksum>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceChecksum {
    pub file: String,
    pub bytes: u64,
    pub fnv1a64: String,
}

/// The parts of report.json that other programs write and the launcher copies in as JSON (the
/// viewer-bridge's summary, the gateway's seat.json, an `--inject` fault as applied, a replay's
/// verdict), as types for their readers: [`Report::bridge_summary`], [`Report::injections`],
/// [`Report::remote_seat`], [`Report::replay_verdict`]. The report keeps them as values so that
/// what the launcher writes stays what those programs wrote; these types name every key they
/// write today (python/dfav/report.py checks the same keys against a real run).
impl Report {
    /// report.json `bridge`: the viewer-bridge's summary, or what became of it (None without a
    /// bridge).
    pub fn bridge_summary(&self) -> Option<BridgeSummary> {
        typed(&self.bridge, "bridge")
    }

    /// report.json `reliability.injections`, each `--inject` fault as applied.
    pub fn injections(&self) -> Vec<Injection> {
        self.reliability
            .injections
            .iter()
            .map(|v| typed(v, "reliability.injections[]").expect("an injection is an object"))
            .collect()
    }

    /// report.json `reliability.remote_seat` (the gateway's seat.json), when a seat was served.
    pub fn remote_seat(&self) -> Option<RemoteSeat> {
        self.reliability
            .remote_seat
            .as_ref()
            .and_then(|v| typed(v, "reliability.remote_seat"))
    }

    /// report.json `replay`, in the report of `dfav replay`.
    pub fn replay_verdict(&self) -> Option<ReplayVerdict> {
        self.replay.as_ref().and_then(|v| typed(v, "replay"))
    }
}

/// `v` as a `T`; None when `v` is null. Panics naming `what` when `v` is not a `T`: these parts
/// are written by dfav's own programs, so a mismatch is a bug to fix here.
fn typed<T: serde::de::DeserializeOwned>(v: &Value, what: &str) -> Option<T> {
    if v.is_null() {
        return None;
    }
    Some(
        serde_json::from_value(v.clone())
            .unwrap_or_else(|e| panic!("report.json {what} is not what dfav writes: {e}: {v}")),
    )
}

/// report.json `bridge`: the viewer-bridge's summary line (viewer-bridge's `Summary`), or, when
/// the bridge died, `died`, `status`, `at_step` and `recording`. Every field is optional because
/// the two shapes share none.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeSummary {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bridge_drops: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bus_gaps: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_logged: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode_gaps: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_gaps: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub live_drops: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub live_steps_logged: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file_segments: Option<u32>,
    /// How the bridge's input ended ("terminal state", "plant gone", ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub errors: Option<Vec<String>>,
    /// The bridge died during the run (the launcher's note instead of a summary).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub died: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_step: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
}

/// One `--inject` fault as applied (report.json `reliability.injections[]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Injection {
    pub spec: String,
    /// `true`/`false` when the launcher applied it; "by the publishing process" for a fault the
    /// publishing process applies itself.
    pub applied: Applied,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recorder_step: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sim_time_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monotonic_ns: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pid: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// [`Injection::applied`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Applied {
    /// Whether the launcher applied it.
    Launcher(bool),
    /// Who applied it instead ("by the publishing process").
    By(String),
}

impl Default for Applied {
    fn default() -> Applied {
        Applied::Launcher(false)
    }
}

/// report.json `reliability.remote_seat`: the gateway's seat.json.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteSeat {
    /// The name of the claimant that held the seat (None: nobody did).
    pub holder: Option<String>,
    pub refused_claims: u64,
    pub ignored_foreign_commands: u64,
    pub ignored_foreign_seat_tokens: u64,
}

/// report.json `replay`: the verdict of `dfav replay`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayVerdict {
    /// The run folder replayed.
    pub of: String,
    pub run_id: String,
    pub timing_mode: String,
    /// `--from`, the time the replay takes over from (None: the whole run).
    pub from: Option<f64>,
    /// Who flew each seat before `from` (None without `--from`).
    pub controller: Option<String>,
    pub supervisor: Option<String>,
    pub exact: bool,
    pub compared: ReplayCompared,
    /// The first differing trace.csv cell or row count (None: none).
    pub first_difference: Option<Value>,
    /// The first differing plant event (None: none).
    pub event_difference: Option<Value>,
    pub summary: String,
}

/// [`ReplayVerdict::compared`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayCompared {
    pub rows: u64,
    pub rows_original: u64,
    pub rows_replay: u64,
    pub up_to_t: Option<f64>,
    pub columns: Vec<String>,
    pub events: bool,
}

/// Every part of the report shows as its JSON (compact), as report.json has it: what a
/// message about a run quotes.
macro_rules! display_as_json {
    ($($t:ty),* $(,)?) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                match serde_json::to_string(self) {
                    Ok(text) => f.write_str(&text),
                    Err(_) => write!(f, "{self:?}"),
                }
            }
        }
    )*};
}

display_as_json!(
    Report,
    ScenarioInfo,
    ModeEntry,
    PhaseEntry,
    EventEntry,
    FinalState,
    FlightQuality,
    PhaseQuality,
    MissionQuality,
    Percentiles,
    Timing,
    BusyPollOrder,
    WaitChoice,
    Reliability,
    Failure,
    LauncherDetection,
    PlantDetection,
    FailsafeReport,
    FailsafeSpan,
    InputHygiene,
    RecorderInvalid,
    WatchdogReport,
    ProcessEntry,
    ExternalSeat,
    Seal,
    TraceChecksum,
    BridgeSummary,
    Injection,
    RemoteSeat,
    ReplayVerdict,
    ReplayCompared,
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_float_reads_back_to_its_bits_and_nan_reads_back_as_nan() {
        let mut r = Report::default();
        let xs = [
            0.1,
            0.710_425_228_444_487_4,
            1e-300,
            -2.398_457_338_734_707,
            5e-324,
        ];
        for (i, x) in xs.iter().enumerate() {
            r.figures.insert(format!("f{i}"), Some(*x));
        }
        r.final_state = Some(FinalState {
            x: f64::NAN,
            t: 1.343,
            ..Default::default()
        });
        let text = serde_json::to_string_pretty(&r).unwrap();
        let back = Report::parse(&text).unwrap();
        for (i, x) in xs.iter().enumerate() {
            assert_eq!(
                back.figures[&format!("f{i}")].map(f64::to_bits),
                Some(x.to_bits())
            );
        }
        let f = back.final_state.unwrap();
        assert!(f.x.is_nan() && f.t == 1.343);
        assert!(text.contains("\"x\": null"), "NaN is written null");
    }

    #[test]
    fn a_file_that_is_not_a_report_is_named() {
        let e = Report::parse("{\"steps\": 3}").unwrap_err().to_string();
        assert!(e.starts_with("not a dfav report: missing field"), "{e}");
        let e = Report::read(Path::new("/nonexistent/report.json")).unwrap_err();
        assert_eq!(e.path, "/nonexistent/report.json");
    }
}
