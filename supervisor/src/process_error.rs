//! Why the supervisor process stops with an error. Each variant keeps the typed error of the
//! step that failed as its source; the message is that error's own (the text a user sees).

use bus::BusError;
use scenario::ScenarioError;
use std::fmt;
use supervisor::SupervisorError;

/// A failure of the supervisor process (its ports, its scenario or its loop).
#[derive(Debug)]
pub enum ProcessError {
    /// A port, a wait or a send on the bus.
    Bus(BusError),
    /// The scenario file cannot be read.
    Scenario(ScenarioError),
    /// The scenario's phases or parameters the automaton cannot use.
    Supervisor(SupervisorError),
    /// SIGINT or SIGTERM while waiting for a State.
    Stopped,
    /// No State, and the plant's node is not alive.
    PlantGone,
}

impl fmt::Display for ProcessError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProcessError::Bus(e) => e.fmt(f),
            ProcessError::Scenario(e) => e.fmt(f),
            ProcessError::Supervisor(e) => e.fmt(f),
            ProcessError::Stopped => f.write_str("stopped by a signal"),
            ProcessError::PlantGone => {
                f.write_str("the plant is gone (no State and its node is not alive)")
            }
        }
    }
}

impl std::error::Error for ProcessError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ProcessError::Bus(e) => Some(e),
            ProcessError::Scenario(e) => Some(e),
            ProcessError::Supervisor(e) => Some(e),
            ProcessError::Stopped | ProcessError::PlantGone => None,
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

impl From<SupervisorError> for ProcessError {
    fn from(e: SupervisorError) -> Self {
        ProcessError::Supervisor(e)
    }
}
