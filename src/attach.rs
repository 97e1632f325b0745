//! `dfav attach controller --zenoh-connect ENDPOINT ...`: take a run's controller seat from
//! another host (docs/remote.md). The remote side is the gateway's: this command runs
//! `dfav-gateway attach` from the folder of the dfav binaries, in this process's place.

use clap::Args;
use dfav_run::children::{self, SpawnError};
use std::os::unix::process::CommandExt;
use std::process::ExitCode;

#[derive(Args, Clone, Debug)]
pub struct AttachArgs {
    /// The seat and the options of `dfav-gateway attach`: controller --zenoh-connect ENDPOINT
    /// [--run-id ID] [--timeout S] [--zenoh-config FILE].
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, required = true)]
    pub args: Vec<String>,
}

/// Returns only if dfav-gateway is not built or does not start.
pub fn attach(a: AttachArgs) -> Result<ExitCode, SpawnError> {
    let gateway = children::built(children::GATEWAY)?;
    let e = std::process::Command::new(&gateway)
        .arg("attach")
        .args(&a.args)
        .exec();
    Err(SpawnError::Start(gateway, e))
}
