//! `dfav`: run a scenario across the plant, supervisor, controller and viewer-bridge processes,
//! check a scenario's derived quantities, and benchmark the bus.

mod args;
mod attach;
mod bench;
mod check;
mod replay;
mod sweep;

use clap::{Parser, Subcommand};
use dfav_run::Session;
use std::process::ExitCode;

/// The exit codes of every `dfav` command, as `--help` lists them.
const EXIT_CODES: &str = "\
Exit codes:
  0  success: the run ended with every process healthy (or each failure recovered by
     --restart-on-failure); `check`: every condition holds; `bench`: the table was printed
  1  `run`: the run ended with a failure: a process could not start, died, stalled or was
     killed, or the launcher got SIGINT/SIGTERM (the report and outputs are written and
     say which); `check`: the scenario violates a condition (they are listed); `replay`:
     the replay differs from the run it replays (report.json `replay` says where), or its
     run failed
  2  refused or not carried through, with a message on stderr: a bad command line (unknown
     or contradictory flags, bad values, --pin roles or cores), an unreadable or invalid
     scenario, a wall reference refused without --force, a run folder or recorder that
     could not be set up, outputs that could not be written, a bench that could not measure,
     a run folder `replay` cannot fly exactly (another protocol or physics, a missing,
     edited or gapped trace, a --from outside the run)";

#[derive(Parser)]
#[command(
    name = "dfav",
    version,
    about = "zero-copy multi-process real-time simulation of a ducted-fan VTOL touching its environment",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario end to end (default: the built-in mission).
    #[command(after_help = EXIT_CODES)]
    Run(Box<args::RunArgs>),
    /// Print a scenario's derived quantities and Proposition 2's conditions.
    #[command(after_help = EXIT_CODES)]
    Check(args::CheckArgs),
    /// Run a scenario over a grid or random draws of its parameters (docs/sweeps.md).
    Sweep(sweep::SweepArgs),
    /// Fly a finished run again from its folder, bit for bit, or a what-if from a time T
    /// (docs/replay.md).
    #[command(after_help = EXIT_CODES)]
    Replay(replay::ReplayArgs),
    /// Take a run's controller seat over zenoh from this host (see `dfav run --remote`).
    Attach(attach::AttachArgs),
    /// Measure the transport floor, the closed loop and lockstep throughput side by side.
    #[command(after_help = EXIT_CODES)]
    Bench(bench::BenchArgs),
    /// (internal) One process of the benchmark's raw iceoryx2 chain.
    #[command(hide = true)]
    ChainNode(bench::ChainArgs),
    /// (internal) Keep cores out of halt until stdin closes, then restore them.
    #[command(hide = true)]
    PmQosGuard(args::GuardArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse_from(args::join_connect_url(std::env::args_os().collect()));
    let result = match cli.command {
        Command::Run(args) => Session::new(args.into_request())
            .run()
            .map_err(|e| e.to_string()),
        Command::Check(args) => check::check(args).map_err(|e| e.to_string()),
        Command::Sweep(args) => sweep::sweep(args).map_err(|e| e.to_string()),
        Command::Replay(args) => replay::replay(args).map_err(|e| e.to_string()),
        Command::Attach(args) => attach::attach(args).map_err(|e| e.to_string()),
        Command::Bench(args) => bench::bench(args).map_err(|e| e.to_string()),
        Command::ChainNode(args) => bench::chain_node(args).map_err(|e| e.to_string()),
        Command::PmQosGuard(args) => dfav_run::pmqos::guard(&args.cpus).map_err(|e| e.to_string()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("dfav: error: {e}");
            ExitCode::from(2)
        }
    }
}
