//! Why the plant process stops with an error. Each variant keeps the typed error of the step
//! that failed as its source; the message is that error's own (the text a user sees).

use bus::applied::ReplayError;
use bus::BusError;
use plant::watchdog::WatchdogError;
use plant::InitError;
use scenario::{ScenarioError, SettingError};
use std::fmt;
use std::path::PathBuf;

/// A failure of the plant process (its ports, its scenario or its loop).
#[derive(Debug)]
pub enum PlantError {
    /// A port, a wait or a send on the bus.
    Bus(BusError),
    /// The scenario file cannot be read.
    Scenario(ScenarioError),
    /// A scenario setting the plant cannot use.
    Setting(SettingError),
    /// The scenario's `[watchdog]` at the run's rate.
    Watchdog(WatchdogError),
    /// The initial state of the hybrid plant.
    Init(InitError),
    /// `--replay-inputs`: the trace cannot be read.
    ReplayRead {
        /// The trace.csv given.
        path: PathBuf,
        /// Why it cannot be read.
        source: std::io::Error,
    },
    /// `--replay-inputs`: the trace has no usable applied inputs.
    Replay(ReplayError),
    /// `--expect` or `--flow-control` names no role.
    UnknownRole(String),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Bus(e) => e.fmt(f),
            PlantError::Scenario(e) => e.fmt(f),
            PlantError::Setting(e) => e.fmt(f),
            PlantError::Watchdog(e) => e.fmt(f),
            PlantError::Init(e) => e.fmt(f),
            PlantError::ReplayRead { path, source } => {
                write!(f, "--replay-inputs {}: {source}", path.display())
            }
            PlantError::Replay(e) => e.fmt(f),
            PlantError::UnknownRole(name) => write!(f, "unknown role `{name}`"),
        }
    }
}

impl std::error::Error for PlantError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlantError::Bus(e) => Some(e),
            PlantError::Scenario(e) => Some(e),
            PlantError::Setting(e) => Some(e),
            PlantError::Watchdog(e) => Some(e),
            PlantError::Init(e) => Some(e),
            PlantError::ReplayRead { source, .. } => Some(source),
            PlantError::Replay(e) => Some(e),
            PlantError::UnknownRole(_) => None,
        }
    }
}

impl From<BusError> for PlantError {
    fn from(e: BusError) -> Self {
        PlantError::Bus(e)
    }
}

impl From<ScenarioError> for PlantError {
    fn from(e: ScenarioError) -> Self {
        PlantError::Scenario(e)
    }
}

impl From<SettingError> for PlantError {
    fn from(e: SettingError) -> Self {
        PlantError::Setting(e)
    }
}

impl From<WatchdogError> for PlantError {
    fn from(e: WatchdogError) -> Self {
        PlantError::Watchdog(e)
    }
}

impl From<InitError> for PlantError {
    fn from(e: InitError) -> Self {
        PlantError::Init(e)
    }
}

impl From<ReplayError> for PlantError {
    fn from(e: ReplayError) -> Self {
        PlantError::Replay(e)
    }
}
