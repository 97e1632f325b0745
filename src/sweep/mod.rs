//! `dfav sweep`: many lockstep runs of one scenario over a grid or random draws of its
//! parameters, each point one `dfav run` of its own, the results gathered into results.csv,
//! summary.json and outcome.png (docs/sweeps.md). `--shard I/N` runs the points with
//! index mod N = I; `dfav sweep merge` puts the shards back together.

mod args;
mod execute;
mod plot;
mod results;
mod rng;
mod runner;
mod spec;
mod store;
mod summary;

pub use args::SweepArgs;

use std::fmt;
use std::process::ExitCode;

/// Why a sweep is refused or cannot go on (a point whose run fails is no error: it is a row).
#[derive(Debug)]
pub enum SweepError {
    Spec(spec::SpecError),
    Store(store::StoreError),
    /// A command-line value is wrong (flag: why).
    Arg(String),
    Plot(String),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepError::Spec(e) => write!(f, "{e}"),
            SweepError::Store(e) => write!(f, "{e}"),
            SweepError::Arg(why) => write!(f, "{why}"),
            SweepError::Plot(why) => write!(f, "outcome.png: {why}"),
        }
    }
}

impl std::error::Error for SweepError {}

impl From<spec::SpecError> for SweepError {
    fn from(e: spec::SpecError) -> SweepError {
        SweepError::Spec(e)
    }
}

impl From<store::StoreError> for SweepError {
    fn from(e: store::StoreError) -> SweepError {
        SweepError::Store(e)
    }
}

/// `dfav sweep ...` and `dfav sweep merge ...`.
pub fn sweep(args: SweepArgs) -> Result<ExitCode, SweepError> {
    match args.command {
        Some(args::SweepCommand::Merge(m)) => execute::merge(&m),
        None => execute::run(&args),
    }
}
