//! What can go wrong in either half of the gateway: [`GatewayError`], whose
//! [`std::error::Error::source`] chain ends at the error that caused it (zenoh's, the bus's, the
//! file system's). [`GatewayError::message`] is what the user sees: the error and its sources,
//! joined by ": ".

use std::error::Error;
use std::fmt;
use std::path::PathBuf;

#[derive(Debug)]
pub enum GatewayError {
    /// A bad command-line value: the flag and why (exit status 2).
    Usage { flag: &'static str, why: String },
    /// `--run-id` is not a run id (exit status 2).
    RunId(protocol::RunIdError),
    /// `--zenoh-config FILE` cannot be read or is not a zenoh configuration.
    Config { file: PathBuf, source: zenoh::Error },
    /// zenoh refused an endpoint or a setting, or a session or declaration failed.
    Zenoh { what: String, source: zenoh::Error },
    /// The other side did not answer in time.
    Timeout { waiting: String, seconds: f64 },
    /// The run's iceoryx2 bus (join, ports, a peer).
    Bus(bus::BusError),
    /// The run's scenario cannot be read.
    Scenario(scenario::ScenarioError),
    /// The control law cannot be built for the run's scenario (the remote side).
    Law(controller::ControllerError),
    /// A thread of the gateway could not start, or ended before its time.
    Thread {
        what: &'static str,
        source: Option<std::io::Error>,
    },
    /// A file of the remote side (its domain, the fetched scenario), or a program it starts:
    /// the path, what was being done (None: reading or writing it), and the system's error.
    Io {
        path: PathBuf,
        doing: Option<&'static str>,
        source: std::io::Error,
    },
    /// The other half sent something this one cannot use.
    Protocol(String),
    /// The run's description (served by the sim side) cannot be used.
    RunInfo(crate::info::RunInfoError),
    /// The sim side's answer to a claim on `key` cannot be read.
    Answer {
        key: String,
        source: crate::owner::MessageError,
    },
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
            GatewayError::Usage { .. } | GatewayError::RunId(_) | GatewayError::Config { .. } => 2,
            _ => 1,
        }
    }

    /// A zenoh failure while doing `what`.
    pub fn zenoh(what: impl Into<String>, source: impl Into<zenoh::Error>) -> GatewayError {
        GatewayError::Zenoh {
            what: what.into(),
            source: source.into(),
        }
    }

    /// A file-system failure on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> GatewayError {
        GatewayError::Io {
            path: path.into(),
            doing: None,
            source,
        }
    }

    /// The message the user sees: this error and its sources, joined by ": ".
    pub fn message(&self) -> String {
        chain(self)
    }
}

/// `e` and its sources, joined by ": " (one definition for every process: `bus::error::chain`).
pub use bus::error::chain;

impl fmt::Display for GatewayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GatewayError::Usage { flag, why } => write!(f, "{flag}: {why}"),
            GatewayError::RunId(_) => write!(f, "--run-id"),
            GatewayError::Config { file, .. } => {
                write!(f, "--zenoh-config {}", file.display())
            }
            GatewayError::Zenoh { what, .. } => write!(f, "zenoh: {what}"),
            GatewayError::Timeout { waiting, seconds } => {
                write!(f, "no answer after {seconds} s while waiting {waiting}")
            }
            // The bus's and the scenario's errors say what failed themselves.
            GatewayError::Bus(e) => e.fmt(f),
            GatewayError::Scenario(e) => e.fmt(f),
            GatewayError::Law(_) => write!(f, "the control law cannot fly this run"),
            GatewayError::Thread { what, .. } => f.write_str(what),
            GatewayError::Io { path, doing, .. } => match doing {
                Some(doing) => write!(f, "{}: {doing}", path.display()),
                None => write!(f, "{}", path.display()),
            },
            GatewayError::Protocol(why) => write!(f, "{why}"),
            GatewayError::RunInfo(_) => write!(f, "the run's description"),
            GatewayError::Answer { key, .. } => write!(f, "the answer to the claim on {key}"),
            GatewayError::Stopped => write!(f, "stopped by a signal"),
            GatewayError::Gone(why) => write!(f, "{why}"),
            GatewayError::Refused(why) => write!(f, "the seat was refused: {why}"),
        }
    }
}

impl Error for GatewayError {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            GatewayError::RunId(e) => Some(e),
            GatewayError::Config { source, .. } | GatewayError::Zenoh { source, .. } => {
                Some(source.as_ref())
            }
            // Transparent: their Display is this one's, so the chain goes on from theirs.
            GatewayError::Bus(e) => e.source(),
            GatewayError::Scenario(e) => e.source(),
            GatewayError::Law(e) => Some(e),
            GatewayError::Thread { source, .. } => source.as_ref().map(|e| e as &dyn Error),
            GatewayError::Io { source, .. } => Some(source),
            GatewayError::RunInfo(e) => Some(e),
            GatewayError::Answer { source, .. } => Some(source),
            GatewayError::Usage { .. }
            | GatewayError::Timeout { .. }
            | GatewayError::Protocol(_)
            | GatewayError::Stopped
            | GatewayError::Gone(_)
            | GatewayError::Refused(_) => None,
        }
    }
}

impl From<bus::BusError> for GatewayError {
    fn from(e: bus::BusError) -> GatewayError {
        GatewayError::Bus(e)
    }
}

impl From<scenario::ScenarioError> for GatewayError {
    fn from(e: scenario::ScenarioError) -> GatewayError {
        GatewayError::Scenario(e)
    }
}

impl From<crate::info::RunInfoError> for GatewayError {
    fn from(e: crate::info::RunInfoError) -> GatewayError {
        GatewayError::RunInfo(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_keeps_the_chain_to_the_system_error() {
        let e = GatewayError::Io {
            path: "/nonexistent/dfav-controller".into(),
            doing: Some("cannot start the controller"),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        };
        assert_eq!(
            e.message(),
            "/nonexistent/dfav-controller: cannot start the controller: entity not found"
        );
        assert!(e.source().is_some());
        let z = GatewayError::zenoh("put command", "session closed");
        assert_eq!(z.message(), "zenoh: put command: session closed");
    }
}
