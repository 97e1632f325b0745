//! Why the controller process stops with an error. Each variant keeps the typed error of the
//! step that failed as its source; the message is that error's own (the text a user sees).

use bus::applied::ReplayError;
use bus::BusError;
use controller::error::ControllerError;
use scenario::ScenarioError;
use std::fmt;
use std::path::PathBuf;

/// A failure of the controller process (its ports, its scenario or its loop).
#[derive(Debug)]
pub enum ProcessError {
    /// A port, a wait or a send on the bus.
    Bus(BusError),
    /// The scenario file cannot be read.
    Scenario(ScenarioError),
    /// The scenario's laws or gains the controller cannot use.
    Controller(ControllerError),
    /// `--replay`: the trace cannot be read.
    ReplayRead {
        /// The trace.csv given.
        path: PathBuf,
        /// Why it cannot be read.
        source: std::io::Error,
    },
    /// `--replay`: the trace has no usable applied inputs.
    Replay(ReplayError),
    /// SIGINT or SIGTERM while waiting for a Mode.
    Stopped,
}

impl fmt::Display for ProcessError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProcessError::Bus(e) => e.fmt(f),
            ProcessError::Scenario(e) => e.fmt(f),
            ProcessError::Controller(e) => e.fmt(f),
            ProcessError::ReplayRead { path, source } => {
                write!(f, "--replay {}: {source}", path.display())
            }
            ProcessError::Replay(e) => e.fmt(f),
            ProcessError::Stopped => f.write_str("stopped by a signal"),
        }
    }
}

impl std::error::Error for ProcessError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ProcessError::Bus(e) => Some(e),
            ProcessError::Scenario(e) => Some(e),
            ProcessError::Controller(e) => Some(e),
            ProcessError::ReplayRead { source, .. } => Some(source),
            ProcessError::Replay(e) => Some(e),
            ProcessError::Stopped => None,
        }
    }
}

impl From<BusError> for ProcessError {
    fn from(e: BusError) -> Self {
        ProcessError::Bus(e)
    }
}

impl From<ScenarioError> for ProcessError {
    fn from(e: ScenarioError) -> Self {
        ProcessError::Scenario(e)
    }
}

impl From<ControllerError> for ProcessError {
    fn from(e: ControllerError) -> Self {
        ProcessError::Controller(e)
    }
}

impl From<ReplayError> for ProcessError {
    fn from(e: ReplayError) -> Self {
        ProcessError::Replay(e)
    }
}
