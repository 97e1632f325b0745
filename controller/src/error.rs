//! Why a controller cannot be built for a scenario.

use model::params::ParamError;
use std::fmt;

/// A scenario the controller cannot run.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerError {
    /// The scenario's parameter set fails `Params::validate`.
    Params(ParamError),
}

impl fmt::Display for ControllerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControllerError::Params(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ControllerError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ControllerError::Params(e) => Some(e),
        }
    }
}

impl From<ParamError> for ControllerError {
    fn from(e: ParamError) -> Self {
        ControllerError::Params(e)
    }
}
