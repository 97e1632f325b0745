//! `dfav sweep` as a library: many lockstep runs of one scenario over a grid or random draws of its
//! parameters, each point one `dfav run` of its own, the results gathered into results.csv,
//! summary.json and outcome.png (docs/sweeps.md). `--shard I/N` runs the points with
//! index mod N = I; `dfav sweep merge` puts the shards back together.
//!
//! The library runs inside the `dfav` binary: each point's run is that binary again (its
//! running executable, `dfav run`). The binary parses the command line into [`SweepOptions`]
//! and [`MergeOptions`] (src/sweep.rs); errors are [`SweepError`].
//!
//! The modules: `options` (what to run), `rng` (the draws), `spec` (the sweep file and its
//! points), `summary` (a run's report.json as a row's figures), `results` (a point's record,
//! results.csv and summary.json), `store` (the output folder), `runner` (one point's `dfav
//! run`, cold or resident), `plot` (outcome.png), `error` ([`SweepError`]) and `execute`
//! (the sweep carried out, and `merge`), each using only those before it.

mod error;
mod execute;
mod options;
mod plot;
mod results;
mod rng;
mod runner;
mod spec;
mod store;
mod summary;

pub use error::SweepError;
pub use options::{MergeOptions, SweepOptions};
pub use spec::SpecError;
pub use store::StoreError;

use std::process::ExitCode;

/// `dfav sweep FILE ...`: run the sweep's points and write its outputs.
pub fn sweep(options: &SweepOptions) -> Result<ExitCode, SweepError> {
    execute::run(options)
}

/// `dfav sweep merge OUT DIR...`: the shards' points gathered into OUT, every point once.
pub fn merge(options: &MergeOptions) -> Result<ExitCode, SweepError> {
    execute::merge(options)
}
