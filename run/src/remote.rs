//! `dfav run --remote controller --zenoh-listen ENDPOINT`: the controller's seat served over
//! zenoh. The launcher starts `dfav-gateway seat` in place of dfav-controller, under the name
//! `controller`, so that the watch, the report, `--restart-on-failure` and the plant's failsafe
//! treat it as the controller (docs/remote.md). This module checks the flags and makes that
//! process's plan; the gateway crate does the rest.

use crate::children::{ProcessPlan, SpawnError};
use crate::inject::Fault;
use std::fmt;
use std::path::PathBuf;

/// Why the flags of a remote seat cannot work.
#[derive(Debug)]
pub enum RemoteError {
    /// A flag that makes no sense as given; the message names it and says why.
    Flags(String),
    /// `--zenoh-config FILE` cannot be read.
    Config(PathBuf, std::io::Error),
    /// dfav-gateway is not built or cannot be located.
    Gateway(SpawnError),
    /// `dfav-gateway check-listen` could not be run.
    CheckListen(std::io::Error),
    /// The gateway refused the endpoints or the configuration: its own words.
    Refused(String),
}

impl fmt::Display for RemoteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RemoteError::Flags(why) | RemoteError::Refused(why) => write!(f, "{why}"),
            RemoteError::Config(path, e) => write!(f, "--zenoh-config {}: {e}", path.display()),
            RemoteError::Gateway(e) => write!(f, "--remote controller: {e}"),
            RemoteError::CheckListen(e) => write!(
                f,
                "--remote controller: cannot run dfav-gateway check-listen: {e}"
            ),
        }
    }
}

impl std::error::Error for RemoteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RemoteError::Config(_, e) | RemoteError::CheckListen(e) => Some(e),
            RemoteError::Gateway(e) => Some(e),
            RemoteError::Flags(_) | RemoteError::Refused(_) => None,
        }
    }
}

/// `--remote controller` and its zenoh settings, as asked (`dfav run --help`).
#[derive(Clone, Debug, Default)]
pub struct RemoteRequest {
    /// The seat served over zenoh instead of running its process here (only "controller").
    pub remote: Option<String>,
    /// `--zenoh-listen`: the endpoints the seat is served on.
    pub zenoh_listen: Vec<String>,
    /// `--zenoh-config`: the seat's zenoh configuration file (JSON5).
    pub zenoh_config: Option<PathBuf>,
    /// `--zenoh-insecure`: serve a non-loopback endpoint without authentication.
    pub zenoh_insecure: bool,
}

/// The flags of a remote seat that cannot work, and why.
pub fn check(
    remote: &RemoteRequest,
    faults: &[Fault],
    external: &[bus::Role],
) -> Result<(), RemoteError> {
    let flags = |why: &str| RemoteError::Flags(why.to_string());
    if remote.remote.is_none() {
        if !remote.zenoh_listen.is_empty() || remote.zenoh_config.is_some() || remote.zenoh_insecure
        {
            return Err(flags(
                "--zenoh-listen / --zenoh-config / --zenoh-insecure: only with --remote controller (nothing is served over zenoh otherwise)",
            ));
        }
        return Ok(());
    }
    if external.contains(&bus::Role::Controller) {
        return Err(flags(
            "--remote controller cannot be used with --external controller: the seat is either served over zenoh or left free for a local process",
        ));
    }
    if remote.zenoh_listen.is_empty() {
        return Err(flags(
            "--remote controller needs --zenoh-listen ENDPOINT (where the seat is served, e.g. tcp/127.0.0.1:7447; nothing listens unless told)",
        ));
    }
    for ep in &remote.zenoh_listen {
        let ok = ep
            .split_once('/')
            .is_some_and(|(proto, addr)| !proto.is_empty() && !addr.is_empty());
        if !ok {
            return Err(flags(&format!(
                "--zenoh-listen {ep}: not a zenoh endpoint such as tcp/127.0.0.1:7447"
            )));
        }
    }
    if let Some(f) = &remote.zenoh_config {
        std::fs::metadata(f).map_err(|e| RemoteError::Config(f.clone(), e))?;
    }
    let gateway = crate::children::built(crate::children::GATEWAY).map_err(RemoteError::Gateway)?;
    check_listen(&gateway, remote)?;
    for fault in faults {
        if matches!(fault, Fault::CorruptCommand { .. } | Fault::Mute { .. }) {
            return Err(flags(&format!(
                "--inject {fault:?}: with --remote controller the controller runs on the other host"
            )));
        }
    }
    Ok(())
}

/// The gateway's own verdict on the endpoints and the configuration (`dfav-gateway
/// check-listen`): a non-loopback endpoint without authentication is refused here, before
/// anything starts, with the gateway's words.
fn check_listen(gateway: &std::path::Path, remote: &RemoteRequest) -> Result<(), RemoteError> {
    let mut cmd = std::process::Command::new(gateway);
    cmd.arg("check-listen");
    for ep in &remote.zenoh_listen {
        cmd.args(["--zenoh-listen", ep]);
    }
    if let Some(f) = &remote.zenoh_config {
        cmd.arg("--zenoh-config").arg(f);
    }
    if remote.zenoh_insecure {
        cmd.arg("--zenoh-insecure");
    }
    let out = cmd.output().map_err(RemoteError::CheckListen)?;
    if out.status.success() {
        return Ok(());
    }
    let said = String::from_utf8_lossy(&out.stderr);
    let line = said
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("dfav-gateway check-listen failed");
    Err(RemoteError::Refused(
        line.trim_start_matches("dfav-gateway: error: ").to_string(),
    ))
}

/// The controller's process of the plan, served by the gateway when the seat is remote.
pub fn controller_process(remote: &RemoteRequest, local: ProcessPlan) -> ProcessPlan {
    if remote.remote.is_none() {
        return local;
    }
    let mut args = vec!["seat".to_string()];
    args.extend(local.args);
    for ep in &remote.zenoh_listen {
        args.extend(["--zenoh-listen".into(), ep.clone()]);
    }
    if let Some(f) = &remote.zenoh_config {
        args.extend(["--zenoh-config".into(), f.display().to_string()]);
    }
    if remote.zenoh_insecure {
        args.push("--zenoh-insecure".into());
    }
    ProcessPlan {
        name: local.name,
        binary: crate::children::GATEWAY,
        args,
    }
}
