//! What can go wrong in either half of the gateway.

use std::fmt;
use std::path::PathBuf;

#[derive(Debug)]
pub enum GatewayError {
    /// A bad command-line value: the flag and why (exit status 2).
    Usage { flag: &'static str, why: String },
    /// `--zenoh-config FILE` cannot be read or is not a zenoh configuration.
    Config { file: PathBuf, why: String },
    /// zenoh refused an endpoint or a setting, or a session or declaration failed.
    Zenoh { what: String, why: String },
    /// The other side did not answer in time.
    Timeout { waiting: String, seconds: f64 },
    /// The run's iceoryx2 bus (join, ports, a peer).
    Bus(String),
    /// A file of the remote side (its domain, the fetched scenario).
    Io { path: PathBuf, why: String },
    /// The other half sent something this one cannot use.
    Protocol(String),
    /// SIGTERM / SIGINT.
    Stopped,
    /// The other half went away.
    Gone(String),
    /// The sim side refused the claim (another seat holds it; another protocol).
    Refused(String),
}

impl GatewayError {
    /// Exit status: 2 for a command line or configuration refused before anything ran, 1 else.
    pub fn exit_code(&self) -> u8 {
        match self {
            GatewayError::Usage { .. } | GatewayError::Config { .. } => 2,
            _ => 1,
        }
    }

    pub fn zenoh(what: impl Into<String>, why: impl fmt::Display) -> GatewayError {
        GatewayError::Zenoh {
            what: what.into(),
            why: why.to_string(),
        }
    }
}

impl fmt::Display for GatewayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GatewayError::Usage { flag, why } => write!(f, "{flag}: {why}"),
            GatewayError::Config { file, why } => {
                write!(f, "--zenoh-config {}: {why}", file.display())
            }
            GatewayError::Zenoh { what, why } => write!(f, "zenoh: {what}: {why}"),
            GatewayError::Timeout { waiting, seconds } => {
                write!(f, "no answer after {seconds} s while waiting {waiting}")
            }
            GatewayError::Bus(why) => write!(f, "{why}"),
            GatewayError::Io { path, why } => write!(f, "{}: {why}", path.display()),
            GatewayError::Protocol(why) => write!(f, "{why}"),
            GatewayError::Stopped => write!(f, "stopped by a signal"),
            GatewayError::Gone(why) => write!(f, "{why}"),
            GatewayError::Refused(why) => write!(f, "the seat was refused: {why}"),
        }
    }
}

impl std::error::Error for GatewayError {}

impl From<bus::BusError> for GatewayError {
    fn from(e: bus::BusError) -> GatewayError {
        GatewayError::Bus(e.to_string())
    }
}
