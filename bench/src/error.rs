//! Why a bench could not measure (exit 2): [`BenchError`], each variant with its source.

use std::fmt;
use std::path::PathBuf;

/// Why `dfav bench` (or one of its chain nodes) could not carry a measurement through. Each
/// Display carries its source's message (what `dfav` prints after `dfav: error:`); `source()`
/// gives the chain.
#[derive(Debug)]
pub enum BenchError {
    /// `--placement` does not parse.
    Placement {
        text: String,
        source: dfav_run::pin::PinError,
    },
    /// `--placement` leaves a loop process without a core.
    PlacementRole { text: String, role: &'static str },
    /// A `--waits` entry is not a wait strategy (nor `auto`).
    Wait(dfav_run::ValueError),
    /// The PM QoS a setup asked for could not be held.
    PmQos(dfav_run::pmqos::PmQosError),
    /// A chain node's bus (iceoryx2) failed.
    Bus(bus::BusError),
    /// `dfav chain-node --role` names no role of the chain.
    ChainRole(String),
    /// The running executable (`dfav`, which the bench starts again) cannot be located.
    Executable(std::io::Error),
    /// A process the bench starts (a chain node, `dfav run`) did not start or could not be
    /// waited for.
    Process(std::io::Error),
    /// A program the bench starts (the Python seat, `dfav run`, `dfav attach`, the gateway)
    /// did not start or could not be waited for: the program and why.
    Start {
        program: String,
        source: std::io::Error,
    },
    /// The gateway binary is not there (`dfav bench --remote`).
    Gateway(dfav_run::children::SpawnError),
    /// The raw chain's source printed no figures: its stderr.
    RawChain { wait: String, stderr: String },
    /// A loop run left no report.json: which run, why, and what it said on stderr.
    NoReport {
        run: String,
        source: std::io::Error,
        stderr: String,
    },
    /// A loop run's report.json is not a report.
    Report(dfav_report::ParseError),
    /// The zenoh floor printed no figures: the ping's and the echo's stderr.
    Floor { stderr: String, echo: String },
    /// No free TCP port on loopback for the zenoh floor or the remote seat.
    Bind(std::io::Error),
    /// The bound port cannot be read back.
    Endpoint(std::io::Error),
    /// A measurement was asked for zero times.
    NoRepeat,
    /// The table could not be written as JSON.
    Json(serde_json::Error),
    /// A file could not be written.
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A plot could not be drawn or written.
    Plot(dfav_plot::PlotError),
}

impl fmt::Display for BenchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BenchError::Placement { text, source } => write!(f, "--placement `{text}`: {source}"),
            BenchError::PlacementRole { text, role } => {
                write!(f, "--placement `{text}`: no core for {role}")
            }
            BenchError::Wait(e) => write!(f, "{e}"),
            BenchError::PmQos(e) => write!(f, "--pm-qos: {e}"),
            BenchError::Bus(e) => write!(f, "{e}"),
            BenchError::ChainRole(role) => write!(f, "unknown chain role `{role}`"),
            BenchError::Executable(e) | BenchError::Process(e) | BenchError::Endpoint(e) => {
                write!(f, "{e}")
            }
            BenchError::Start { program, source } => write!(f, "{program}: {source}"),
            BenchError::Gateway(e) => write!(f, "{e}"),
            BenchError::RawChain { wait, stderr } => {
                write!(f, "raw chain ({wait}) failed: {stderr}")
            }
            BenchError::NoReport {
                run,
                source,
                stderr,
            } => write!(f, "{run}: {source}: {stderr}"),
            BenchError::Report(e) => write!(f, "{e}"),
            BenchError::Floor { stderr, echo } => write!(f, "floor: {stderr} (the echo: {echo})"),
            BenchError::Bind(e) => write!(f, "bind: {e}"),
            BenchError::NoRepeat => write!(f, "no repeat"),
            BenchError::Json(e) => write!(f, "{e}"),
            BenchError::Write { path, source } => write!(f, "{}: {source}", path.display()),
            BenchError::Plot(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for BenchError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BenchError::Placement { source, .. } => Some(source),
            BenchError::Wait(e) => Some(e),
            BenchError::PmQos(e) => Some(e),
            BenchError::Bus(e) => Some(e),
            BenchError::Executable(e)
            | BenchError::Process(e)
            | BenchError::Bind(e)
            | BenchError::Endpoint(e)
            | BenchError::Start { source: e, .. }
            | BenchError::NoReport { source: e, .. }
            | BenchError::Write { source: e, .. } => Some(e),
            BenchError::Gateway(e) => Some(e),
            BenchError::Report(e) => Some(e),
            BenchError::Json(e) => Some(e),
            BenchError::Plot(e) => Some(e),
            BenchError::PlacementRole { .. }
            | BenchError::ChainRole(_)
            | BenchError::RawChain { .. }
            | BenchError::Floor { .. }
            | BenchError::NoRepeat => None,
        }
    }
}

impl From<bus::BusError> for BenchError {
    fn from(e: bus::BusError) -> BenchError {
        BenchError::Bus(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error;

    #[test]
    fn messages_carry_their_source_and_source_gives_it() {
        let e = BenchError::Placement {
            text: "foo".into(),
            source: dfav_run::pin::Pinning::parse("foo").unwrap_err(),
        };
        assert_eq!(
            e.to_string(),
            "--placement `foo`: `foo` is not ROLE=CORE (e.g. plant=0,controller=1)"
        );
        assert!(e.source().is_some());
        let e = BenchError::NoReport {
            run: "full loop".into(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
            stderr: "dfav: error: x".into(),
        };
        assert_eq!(e.to_string(), "full loop: entity not found: dfav: error: x");
        assert_eq!(e.source().unwrap().to_string(), "entity not found");
        let e = BenchError::PlacementRole {
            text: "plant=0".into(),
            role: "supervisor",
        };
        assert_eq!(
            e.to_string(),
            "--placement `plant=0`: no core for supervisor"
        );
        assert!(e.source().is_none());
    }
}
