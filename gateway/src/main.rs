//! dfav-gateway: the controller's seat of a run over zenoh (docs/remote.md).
//!
//! - `seat`: the sim side, started by `dfav run --remote controller` in place of dfav-controller;
//! - `attach`: the remote side, what `dfav attach controller` runs;
//! - `floor-ping` / `floor-echo`: the raw zenoh round trip of the loop's payloads (the bench's
//!   floor for the remote seat).

use bus::process::ProcessArgs;
use clap::{Parser, Subcommand};
use gateway::attach::AttachOptions;
use gateway::seat::SeatOptions;
use gateway::GatewayError;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "dfav-gateway",
    about = "dfav gateway: the controller's seat of a run over zenoh"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The sim side: take the run's controller seat and serve it over zenoh.
    Seat {
        #[command(flatten)]
        common: ProcessArgs,
        /// zenoh endpoint(s) to listen on, e.g. tcp/127.0.0.1:7447 (repeatable; nothing else listens).
        #[arg(long = "zenoh-listen", value_name = "ENDPOINT", required = true)]
        listen: Vec<String>,
        /// zenoh configuration file (JSON5): TLS, access control, timeouts.
        #[arg(long = "zenoh-config", value_name = "FILE")]
        config: Option<PathBuf>,
        /// Lockstep: how long Command k may take over the link before the step is reported
        /// handled without it (the plant holds, then fails safe); 0: as long as the remote seat
        /// is present (its zenoh liveliness token).
        #[arg(long, default_value_t = 0, value_name = "MS")]
        link_timeout_ms: u64,
        /// How long to wait for a remote seat before the run can start.
        #[arg(long, default_value_t = 60.0, value_name = "S")]
        startup_timeout: f64,
        /// Serve a non-loopback endpoint without authentication (anyone who reaches it can
        /// claim the seat).
        #[arg(long = "zenoh-insecure")]
        insecure: bool,
    },
    /// Check that the sim side could listen as given (endpoints, configuration, authentication
    /// of non-loopback endpoints), without listening: what `dfav run --remote` asks first.
    CheckListen {
        #[arg(long = "zenoh-listen", value_name = "ENDPOINT", required = true)]
        listen: Vec<String>,
        #[arg(long = "zenoh-config", value_name = "FILE")]
        config: Option<PathBuf>,
        #[arg(long = "zenoh-insecure")]
        insecure: bool,
    },
    /// The remote side: fetch a run over zenoh and fly its controller seat with the stock law.
    Attach(AttachCli),
    /// (bench) The floor's ping: paced State+Mode puts, Command round trips, JSON on stdout.
    FloorPing {
        #[arg(long = "zenoh-listen", value_name = "ENDPOINT", required = true)]
        listen: Vec<String>,
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        #[arg(long, default_value_t = 5000)]
        steps: u64,
        #[arg(long, default_value_t = 30.0)]
        timeout: f64,
    },
    /// (bench) The floor's echo: answer each Mode with a Command.
    FloorEcho {
        #[arg(long = "zenoh-connect", value_name = "ENDPOINT", required = true)]
        connect: Vec<String>,
        /// How long to answer.
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
    },
}

#[derive(clap::Args)]
struct AttachCli {
    /// The seat to take (only `controller`).
    #[arg(value_parser = ["controller"])]
    seat: String,
    /// The sim side's zenoh endpoint(s), e.g. tcp/127.0.0.1:7447.
    #[arg(long = "zenoh-connect", value_name = "ENDPOINT", required = true)]
    connect: Vec<String>,
    /// The run to attach to (default: the one run that answers).
    #[arg(long)]
    run_id: Option<String>,
    /// How long to wait for the sim side to answer, in seconds.
    #[arg(long, default_value_t = 60.0, value_name = "S")]
    timeout: f64,
    /// zenoh configuration file (JSON5): TLS, access control, timeouts.
    #[arg(long = "zenoh-config", value_name = "FILE")]
    config: Option<PathBuf>,
}

fn seconds(flag: &'static str, s: f64) -> Result<Duration, GatewayError> {
    Duration::try_from_secs_f64(s)
        .ok()
        .filter(|d| !d.is_zero())
        .ok_or_else(|| GatewayError::Usage {
            flag,
            why: format!("{s}: a positive number of seconds"),
        })
}

fn check_listen(
    listen: &[String],
    config: Option<&std::path::Path>,
    insecure: bool,
) -> Result<(), GatewayError> {
    use gateway::link;
    let c = link::config(&link::Role::Listen(listen.to_vec()), config)?;
    link::check_listen_security(listen, &c, insecure)
}

fn run(cli: Cli) -> Result<(), GatewayError> {
    match cli.command {
        Cmd::Seat {
            common,
            listen,
            config,
            link_timeout_ms,
            startup_timeout,
            insecure,
        } => {
            check_listen(&listen, config.as_deref(), insecure)?;
            if common.gate {
                return Err(GatewayError::Usage {
                    flag: "--gate",
                    why: "a seat gateway is not pre-started (only the plant, supervisor and controller of `dfav run --prestart` are)".into(),
                });
            }
            bus::process::report_options("dfav-gateway", &common.apply_process_options());
            let opts = SeatOptions {
                args: common,
                listen,
                config_file: config,
                link_timeout: (link_timeout_ms > 0).then(|| Duration::from_millis(link_timeout_ms)),
                startup: seconds("--startup-timeout", startup_timeout)?,
            };
            gateway::seat::serve(&opts)
        }
        Cmd::CheckListen {
            listen,
            config,
            insecure,
        } => check_listen(&listen, config.as_deref(), insecure),
        Cmd::Attach(a) => gateway::attach::attach(&AttachOptions {
            connect: a.connect,
            run_id: a.run_id,
            timeout: seconds("--timeout", a.timeout)?,
            config_file: a.config,
        }),
        Cmd::FloorPing {
            listen,
            rate,
            steps,
            timeout,
        } => {
            if !(rate.is_finite() && rate > 0.0) {
                return Err(GatewayError::Usage {
                    flag: "--rate",
                    why: format!("{rate}: a positive rate in Hz"),
                });
            }
            let f =
                gateway::floor::ping(&listen, None, rate, steps, seconds("--timeout", timeout)?)?;
            println!("{}", f.to_json());
            Ok(())
        }
        Cmd::FloorEcho {
            connect,
            seconds: s,
        } => gateway::floor::echo(&connect, None, seconds("--seconds", s)?.as_secs_f64()),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dfav-gateway: error: {}", e.message());
            ExitCode::from(e.exit_code())
        }
    }
}
