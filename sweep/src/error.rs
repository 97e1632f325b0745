//! Why a sweep is refused or cannot go on (exit 2): [`SweepError`], each variant with its source.

use super::spec::SpecError;
use super::store::StoreError;
use std::fmt;

/// Why a sweep is refused or cannot go on (a point whose run fails is no error: it is a row).
/// Each Display is what `dfav` prints after `dfav: error:`; `source()` gives the chain.
#[derive(Debug)]
pub enum SweepError {
    /// The sweep file is unreadable or invalid, or one of its points is.
    Spec(SpecError),
    /// The output folder (or a shard's) could not be read or written, or holds another sweep.
    Store(StoreError),
    /// The running executable (`dfav`, which each point's run starts again) cannot be located.
    Executable(std::io::Error),
    /// Ctrl-C (SIGINT) or SIGTERM could not be caught, to stop the sweep cleanly.
    Signal { signal: i32, source: std::io::Error },
    /// outcome.png could not be drawn or written.
    Plot(dfav_plot::PlotError),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepError::Spec(e) => write!(f, "{e}"),
            SweepError::Store(e) => write!(f, "{e}"),
            SweepError::Executable(e) => write!(f, "cannot find the dfav binary: {e}"),
            SweepError::Signal { signal, source } => {
                write!(f, "cannot handle signal {signal}: {source}")
            }
            SweepError::Plot(e) => write!(f, "outcome.png: {e}"),
        }
    }
}

impl std::error::Error for SweepError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SweepError::Spec(e) => Some(e),
            SweepError::Store(e) => Some(e),
            SweepError::Executable(e) | SweepError::Signal { source: e, .. } => Some(e),
            SweepError::Plot(e) => Some(e),
        }
    }
}

impl From<SpecError> for SweepError {
    fn from(e: SpecError) -> SweepError {
        SweepError::Spec(e)
    }
}

impl From<StoreError> for SweepError {
    fn from(e: StoreError) -> SweepError {
        SweepError::Store(e)
    }
}
