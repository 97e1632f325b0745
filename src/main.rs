//! `dfav`: run a scenario across the plant, supervisor, controller and viewer-bridge processes,
//! check a scenario's derived quantities, and benchmark the bus.

mod args;
mod attach;
mod bench;
mod check;
mod children;
mod failsafe;
mod figures;
mod inject;
mod launch;
mod output;
mod plan;
mod pmqos;
mod record;
mod remote;
mod report;
mod run;
mod stats;
mod watch;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dfav",
    version,
    about = "zero-copy multi-process real-time simulation of a ducted-fan VTOL touching its environment"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario end to end (default: the built-in mission).
    Run(Box<args::RunArgs>),
    /// Print a scenario's derived quantities and Proposition 2's conditions.
    Check(args::CheckArgs),
    /// Take a run's controller seat over zenoh from this host (see `dfav run --remote`).
    Attach(attach::AttachArgs),
    /// Measure the transport floor, the closed loop and lockstep throughput side by side.
    Bench(bench::BenchArgs),
    /// (internal) One process of the benchmark's raw iceoryx2 chain.
    #[command(hide = true)]
    ChainNode(bench::ChainArgs),
    /// (internal) Keep cores out of halt until stdin closes, then restore them.
    #[command(hide = true)]
    PmQosGuard(pmqos::GuardArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(*args).map_err(|e| e.to_string()),
        Command::Check(args) => check::check(args).map_err(|e| e.to_string()),
        Command::Attach(args) => attach::attach(args),
        Command::Bench(args) => bench::bench(args),
        Command::ChainNode(args) => bench::chain_node(args),
        Command::PmQosGuard(args) => pmqos::guard(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("dfav: error: {e}");
            ExitCode::from(2)
        }
    }
}
