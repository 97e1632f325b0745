//! What a run is asked to do, as plain data: the `dfav` binary parses its command line into a
//! [`RunRequest`] (each field is the flag of the same name, `dfav run --help` says what it
//! does), and the plan stage turns it into a checked [`crate::plan::Plan`]. Nothing here is
//! decided or checked yet.

use crate::inject::Fault;
use crate::pmqos::PmQos;
use crate::wait_choice::WaitRequest;
use bus::process::TimingMode;
use std::path::PathBuf;

/// The scenario of a run (or of `dfav check`) and the overrides given on the command line.
#[derive(Clone, Debug, Default)]
pub struct ScenarioRequest {
    /// The scenario file; None: the built-in mission (scenarios/mission.toml).
    pub scenario: Option<PathBuf>,
    /// `--set PATH=VALUE` overrides, in order.
    pub sets: Vec<String>,
    /// `--duration`: the horizon in seconds.
    pub duration: Option<f64>,
    /// `--rate`: the control rate in Hz.
    pub rate: Option<f64>,
}

/// `dfav run`: the scenario, the outputs, timing and placement, faults, seats, and the modes
/// that `dfav sweep` and `dfav replay` use.
#[derive(Clone, Debug)]
pub struct RunRequest {
    pub scenario: ScenarioRequest,
    /// The run folder; None: a new timestamped folder under ./runs/.
    pub out: Option<PathBuf>,
    /// None: lockstep (or realtime with `rt`).
    pub mode: Option<TimingMode>,
    pub wait: WaitRequest,
    /// Run even if the wall reference violates F1^r < 0 or F2^r > 0.
    pub force: bool,
    /// Start no viewer-bridge (no recording.rrd).
    pub no_bridge: bool,
    /// Stream live to a Rerun viewer at this URL ("": the default address).
    pub connect: Option<String>,
    /// Start a Rerun viewer and stream to it.
    pub spawn: bool,
    pub viewer_bind: Option<std::net::IpAddr>,
    /// Where the bridge saves the recording (None: recording.rrd in the run folder).
    pub save: Option<PathBuf>,
    pub live_every: Option<u32>,
    pub segment_secs: Option<f64>,
    pub run_id: Option<String>,
    /// `--pin ROLE=CORE,...`, as given.
    pub pin: Option<String>,
    /// Realtime with the measured placement.
    pub rt: bool,
    pub pm_qos: PmQos,
    /// Extra arguments passed to every process.
    pub process_args: Vec<String>,
    /// The report as JSON on stdout instead of the summary.
    pub json: bool,
    pub inject: Vec<Fault>,
    /// Seats left free for a foreign process.
    pub external: Vec<bus::Role>,
    pub external_timeout: f64,
    /// Processes restarted if they die (only "controller").
    pub restart_on_failure: Vec<String>,
    pub remote: RemoteRequest,
    /// Pre-start the run (docs/sweeps.md, "Start-up cost"): [`crate::prestart`].
    pub prestart: bool,
    /// With `prestart`: point after point on the same processes.
    pub resident: bool,
    /// `dfav replay`: the controller's seat answers with the inputs this trace.csv applied.
    pub replay_inputs: Option<PathBuf>,
    /// `dfav replay --from T`.
    pub replay_from: Option<f64>,
}

pub use crate::remote::RemoteRequest;
