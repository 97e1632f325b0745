//! `dfav attach controller`: take a run's controller seat from another host. Waits for the sim
//! side to answer (up to `--timeout`), fetches the run's description (run id, timing mode,
//! resolved scenario), claims the seat (the steps of [`crate::join`]), and flies it with the stock control law answering in
//! the zenoh callbacks ([`crate::remote`]) until the run ends.

use crate::join::{self, Reach};
use crate::link::{self, Role as LinkRole};
use crate::{remote, GatewayError};
use bus::clock;
use bus::process::StopFlag;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Clone, Debug)]
pub struct AttachOptions {
    pub connect: Vec<String>,
    pub run_id: Option<String>,
    pub timeout: Duration,
    pub config_file: Option<PathBuf>,
}

/// Attach, run the remote seat, and return once the run is over.
pub fn attach(opts: &AttachOptions) -> Result<(), GatewayError> {
    // Checked before anything runs: a bad value is a usage error (exit 2).
    for ep in &opts.connect {
        link::check_endpoint(ep, "--zenoh-connect")?;
    }
    if opts.connect.is_empty() {
        return Err(GatewayError::Usage {
            flag: "--zenoh-connect",
            why: "give the sim side's endpoint, e.g. tcp/127.0.0.1:7447".into(),
        });
    }
    if let Some(id) = &opts.run_id {
        protocol::validate_run_id(id).map_err(GatewayError::RunId)?;
    }
    let config = link::config(
        &LinkRole::Connect(opts.connect.clone()),
        opts.config_file.as_deref(),
    )?;
    let stop = StopFlag::install();
    let stopped = || stop.stopped();
    let reach = Reach {
        endpoints: &opts.connect,
        timeout: opts.timeout,
        deadline_ns: clock::now_ns() + opts.timeout.as_nanos() as u64,
        stopped: &stopped,
    };
    let session = join::open_when_reachable(config, &reach)?;
    let info = join::fetch(&session, opts.run_id.as_deref(), &reach)?;
    let token = join::claim(&session, &info, &join::seat_name("dfav attach"))?;
    eprintln!(
        "dfav-gateway: attached to run {} ({})",
        info.run_id,
        info.mode.name()
    );
    let flown = remote::fly(&session, &info, &token, &stop);
    join::close_within(session, join::SESSION_CLOSE);
    flown
}
