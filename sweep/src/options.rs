//! The options of `dfav sweep` and `dfav sweep merge`, plain data: the binary's command line
//! (src/sweep.rs, clap) fills them field for field.

use std::path::PathBuf;

/// What `dfav sweep FILE` runs and where (each field is the flag of the same name; the binary's
/// `--help` says what each does).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// The sweep file (TOML: scenario, set, [grid], [random]; see docs/sweeps.md).
    pub sweep: PathBuf,
    /// Output folder (default: sweeps-out/<sweep file name>).
    pub out: Option<PathBuf>,
    /// Runs at once (default: by the machine's cores, `runner::default_jobs`).
    pub jobs: Option<u32>,
    /// Run only the points with index mod N = I: `(I, N)`, 0 <= I < N.
    pub shard: Option<(usize, usize)>,
    /// Continue a sweep in `out`: the points already finished there are not run again.
    pub resume: bool,
    /// Keep every run's folder (DIR/runs/NNNNNN).
    pub keep_runs: bool,
    /// Start each point's run only when its turn comes, instead of pre-starting it.
    pub no_prestart: bool,
}

/// `dfav sweep merge OUT DIR...`: the shards' folders put back together.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeOptions {
    /// The merged sweep's folder.
    pub out: PathBuf,
    /// The shards' folders.
    pub dirs: Vec<PathBuf>,
}
