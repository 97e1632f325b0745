//! `dfav sweep` and `dfav sweep merge` as command lines (clap): each parsed into the options of
//! dfav-sweep, which runs the sweep.

use crate::args::BadValue;
use clap::{Args, Subcommand};
use dfav_sweep::{MergeOptions, SweepError, SweepOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Clone, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// The sweep file (TOML: scenario, set, [grid], [random]; see docs/sweeps.md).
    #[arg(required = true)]
    pub sweep: Option<PathBuf>,
    /// Output folder (default: sweeps-out/<sweep file name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs at once (default: 1 below 8 cores, where one busy-polling run beats several
    /// event-waiting ones; from 8 cores, one per two cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    pub jobs: Option<u32>,
    /// Run only the points with index mod N = I (0 <= I < N).
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Continue a sweep in --out: the points already finished there are not run again.
    #[arg(long)]
    pub resume: bool,
    /// Keep every run's folder (DIR/runs/NNNNNN: trace.csv, report.json, logs).
    #[arg(long)]
    pub keep_runs: bool,
    /// Start each point's run only when its turn comes (one cold `dfav run` per point), instead
    /// of pre-starting it while the point before runs (docs/sweeps.md, "Start-up cost").
    #[arg(long)]
    pub no_prestart: bool,
}

#[derive(Subcommand, Clone, Debug)]
pub enum SweepCommand {
    /// Merge the folders of a sweep's shards into OUT (results.csv, summary.json, outcome.png).
    Merge(MergeArgs),
}

#[derive(Args, Clone, Debug)]
pub struct MergeArgs {
    /// The merged sweep's folder.
    pub out: PathBuf,
    /// The shards' folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
}

/// `dfav sweep FILE ...` or `dfav sweep merge OUT DIR...`.
/// A missing sweep file is clap's usage error (clap requires it without a subcommand, so only
/// a change to the command line could get there).
pub fn sweep(args: SweepArgs) -> Result<ExitCode, SweepError> {
    match args.command {
        Some(SweepCommand::Merge(m)) => dfav_sweep::merge(&MergeOptions {
            out: m.out,
            dirs: m.dirs,
        }),
        None => dfav_sweep::sweep(&SweepOptions {
            sweep: args.sweep.unwrap_or_else(|| {
                clap::Error::raw(
                    clap::error::ErrorKind::MissingRequiredArgument,
                    "give a sweep file\n",
                )
                .exit()
            }),
            out: args.out,
            jobs: args.jobs,
            shard: args.shard,
            resume: args.resume,
            keep_runs: args.keep_runs,
            no_prestart: args.no_prestart,
        }),
    }
}

/// `I/N` with N >= 1 and I < N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), BadValue> {
    let bad = |why| BadValue::Shard {
        given: s.to_string(),
        why,
    };
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| bad("expected I/N, for example 0/4"))?;
    let i: usize = i.trim().parse().map_err(|_| bad("I is not a number"))?;
    let n: usize = n.trim().parse().map_err(|_| bad("N is not a number"))?;
    if n == 0 || i >= n {
        return Err(bad("need 0 <= I < N"));
    }
    Ok((i, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards() {
        assert_eq!(parse_shard("1/4"), Ok((1, 4)));
        assert!(parse_shard("4/4").is_err());
        assert!(parse_shard("0/0").is_err());
        assert!(parse_shard("x").is_err());
    }
}
