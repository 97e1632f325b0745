//! The bus error: what failed, on which service or path, and why, on one line.

use crate::location;
use protocol::RunIdError;
use std::fmt;
use std::path::PathBuf;

/// A bus error: what failed, on which service or path, and why, on one line.
#[derive(Clone, Debug, PartialEq)]
pub enum BusError {
    /// The iceoryx2 configuration file named by `DFAV_IOX2_CONFIG` cannot be used.
    Config { file: PathBuf, reason: String },
    /// iceoryx2 could not create or open what it needs at this process's location, and a check
    /// of the file system found why: `path` and `reason` (see [`location::Location::diagnose`]).
    Location {
        /// What failed ("cannot create the iceoryx2 node for recorder").
        context: String,
        path: PathBuf,
        reason: String,
        /// iceoryx2's own error.
        iceoryx2: String,
        /// [`location::Location::describe`] of the location in use.
        location: String,
    },
    /// A run id that cannot name services.
    RunId(RunIdError),
    /// A wait strategy that does not parse: what was given and why.
    WaitStrategy { given: String, reason: String },
    /// A SIGTERM, SIGINT or SIGHUP came while the process was `waiting` (for its peers, for the
    /// first sample).
    Stopped { waiting: &'static str },
    /// These peers announced no READY within `seconds` (run `run_id`).
    PeersNotReady {
        missing: Vec<&'static str>,
        seconds: f64,
        run_id: String,
    },
    /// Nothing arrived on `service` within `seconds` of start.
    NoData { service: String, seconds: f64 },
    /// Anything else: what failed, on which service, and why.
    Other(String),
}

impl fmt::Display for BusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusError::Config { file, reason } => write!(
                f,
                "iceoryx2 configuration file {} ({}): {reason}",
                file.display(),
                location::CONFIG_ENV
            ),
            BusError::Location {
                context,
                path,
                reason,
                iceoryx2,
                location,
            } => write!(
                f,
                "{context}: {} {reason}; iceoryx2: {iceoryx2}; this process uses {location} (docs/multi-user.md)",
                path.display()
            ),
            BusError::RunId(e) => e.fmt(f),
            BusError::WaitStrategy { given, reason } => {
                write!(f, "wait strategy `{given}`: {reason}")
            }
            BusError::Stopped { waiting } => write!(f, "stopped by a signal {waiting}"),
            BusError::PeersNotReady {
                missing,
                seconds,
                run_id,
            } => write!(
                f,
                "peers not ready after {seconds:.1} s: {} (run id {run_id})",
                missing.join(", ")
            ),
            BusError::NoData { service, seconds } => {
                write!(f, "no data on {service} within {seconds:.0} s of start")
            }
            BusError::Other(msg) => f.write_str(msg),
        }
    }
}

impl std::error::Error for BusError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BusError::RunId(e) => Some(e),
            _ => None,
        }
    }
}

impl From<RunIdError> for BusError {
    fn from(e: RunIdError) -> BusError {
        BusError::RunId(e)
    }
}

/// The message of a bus error, where a binary prints it.
impl From<BusError> for String {
    fn from(e: BusError) -> String {
        e.to_string()
    }
}

pub(crate) fn bus_err(msg: impl Into<String>) -> BusError {
    BusError::Other(msg.into())
}

/// The error of a failed iceoryx2 call at this process's location: [`BusError::Location`] when
/// a check of the directories and shared memory finds the cause, else `context`, iceoryx2's
/// error and the location in use.
pub(crate) fn location_err(context: String, iceoryx2: String) -> BusError {
    let loc = match location::location() {
        Ok(l) => l,
        Err(e) => return e,
    };
    match loc.diagnose() {
        Some(u) => BusError::Location {
            context,
            path: u.path,
            reason: u.reason,
            iceoryx2,
            location: loc.describe(),
        },
        None => bus_err(format!(
            "{context}: {iceoryx2} (this process uses {})",
            loc.describe()
        )),
    }
}

/// `e` and its sources, joined by ": " (the message the user sees). A source whose text the
/// message already ends with (an error that shows its source in its own Display, as
/// [`BusError::RunId`] does) is not repeated.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut next = e.source();
    while let Some(s) = next {
        let part = s.to_string();
        if !text.ends_with(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        next = s.source();
    }
    text
}
