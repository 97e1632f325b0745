//! The run's description, served by the sim side's queryable (`dfav/<run-id>/run`) as JSON, so
//! that the remote side needs no files: the run id, the protocol version, the timing mode and
//! the resolved scenario (TOML text, as the run's processes read it).

use bus::process::TimingMode;
use serde_json::{json, Value};

#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    pub run_id: String,
    pub protocol: u32,
    pub mode: TimingMode,
    /// The resolved scenario, TOML.
    pub scenario: String,
}

impl RunInfo {
    pub fn to_json(&self) -> String {
        json!({
            "run_id": self.run_id,
            "protocol": self.protocol,
            "mode": self.mode.name(),
            "scenario": self.scenario,
        })
        .to_string()
    }

    /// Read a reply; a run of another protocol version is refused here, before anything starts.
    pub fn from_json(text: &str) -> Result<RunInfo, RunInfoError> {
        let v: Value = serde_json::from_str(text).map_err(RunInfoError::NotJson)?;
        let field = |name: &'static str| v.get(name).ok_or(RunInfoError::NoField(name));
        let string = |name: &'static str| {
            field(name)?.as_str().ok_or(RunInfoError::NotA {
                field: name,
                kind: "a string",
            })
        };
        let run_id = string("run_id")?.to_string();
        protocol::validate_run_id(&run_id).map_err(RunInfoError::RunId)?;
        let protocol = field("protocol")?.as_u64().ok_or(RunInfoError::NotA {
            field: "protocol",
            kind: "a number",
        })? as u32;
        if protocol != protocol::PROTOCOL_VERSION {
            return Err(RunInfoError::OtherProtocol { run_id, protocol });
        }
        let mode = match field("mode")?.as_str() {
            Some("lockstep") => TimingMode::Lockstep,
            Some("realtime") => TimingMode::Realtime,
            other => return Err(RunInfoError::Mode(other.map(str::to_string))),
        };
        let scenario = string("scenario")?.to_string();
        Ok(RunInfo {
            run_id,
            protocol,
            mode,
            scenario,
        })
    }
}

/// Why a run's description cannot be used.
#[derive(Debug)]
pub enum RunInfoError {
    NotJson(serde_json::Error),
    NoField(&'static str),
    NotA {
        field: &'static str,
        kind: &'static str,
    },
    RunId(protocol::RunIdError),
    /// The run speaks another protocol version than this side.
    OtherProtocol {
        run_id: String,
        protocol: u32,
    },
    /// `mode` is neither lockstep nor realtime (None: not a string).
    Mode(Option<String>),
}

impl std::fmt::Display for RunInfoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunInfoError::NotJson(_) => f.write_str("not JSON"),
            RunInfoError::NoField(name) => write!(f, "no field `{name}`"),
            RunInfoError::NotA { field, kind } => write!(f, "`{field}` is not {kind}"),
            RunInfoError::RunId(_) => f.write_str("`run_id`"),
            RunInfoError::OtherProtocol { run_id, protocol } => write!(
                f,
                "run {run_id} speaks protocol {protocol}, this side {}",
                protocol::PROTOCOL_VERSION
            ),
            RunInfoError::Mode(other) => {
                write!(f, "`mode` {other:?} is neither lockstep nor realtime")
            }
        }
    }
}

impl std::error::Error for RunInfoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RunInfoError::NotJson(e) => Some(e),
            RunInfoError::RunId(e) => Some(e),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_description_reads_back() {
        let i = RunInfo {
            run_id: "w3-1".into(),
            protocol: protocol::PROTOCOL_VERSION,
            mode: TimingMode::Realtime,
            scenario: "name = \"w3\"\n".into(),
        };
        assert_eq!(RunInfo::from_json(&i.to_json()).unwrap(), i);
    }

    #[test]
    fn another_protocol_version_is_refused() {
        let text = r#"{"run_id":"a","protocol":1,"mode":"lockstep","scenario":""}"#;
        let e = crate::GatewayError::from(RunInfo::from_json(text).unwrap_err());
        assert!(
            e.message()
                .starts_with("the run's description: run a speaks protocol 1"),
            "{e}"
        );
    }
}
