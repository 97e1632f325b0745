//! Why a supervisor cannot be built for a scenario.

use model::params::ParamError;
use std::fmt;

/// A scenario the supervisor cannot run.
#[derive(Clone, Debug, PartialEq)]
pub enum SupervisorError {
    /// The scenario's parameter set fails `Params::validate`.
    Params(ParamError),
    /// A phase's `until.mode` names no plant mode.
    UnknownMode {
        /// The phase's name.
        phase: String,
        /// The mode as the scenario spells it.
        mode: String,
    },
}

impl fmt::Display for SupervisorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SupervisorError::Params(e) => write!(f, "{e}"),
            SupervisorError::UnknownMode { phase, mode } => write!(
                f,
                "phase `{phase}`: until.mode `{mode}` is not a mode (L, ToL, FF, SS)"
            ),
        }
    }
}

impl std::error::Error for SupervisorError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SupervisorError::Params(e) => Some(e),
            SupervisorError::UnknownMode { .. } => None,
        }
    }
}

impl From<ParamError> for SupervisorError {
    fn from(e: ParamError) -> Self {
        SupervisorError::Params(e)
    }
}
