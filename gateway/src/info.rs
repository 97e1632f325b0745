//! The run's description, served by the sim side's queryable (`dfav/<run-id>/run`) as JSON, so
//! that the remote side needs no files: the run id, the protocol version, the timing mode and
//! the resolved scenario (TOML text, as the run's processes read it).

use crate::GatewayError;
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
    pub fn from_json(text: &str) -> Result<RunInfo, GatewayError> {
        let bad = |why: String| GatewayError::Protocol(format!("the run's description: {why}"));
        let v: Value = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let field = |name: &str| v.get(name).ok_or_else(|| bad(format!("no field `{name}`")));
        let run_id = field("run_id")?
            .as_str()
            .ok_or_else(|| bad("`run_id` is not a string".into()))?
            .to_string();
        protocol::validate_run_id(&run_id).map_err(|e| bad(e.to_string()))?;
        let protocol = field("protocol")?
            .as_u64()
            .ok_or_else(|| bad("`protocol` is not a number".into()))? as u32;
        if protocol != protocol::PROTOCOL_VERSION {
            return Err(bad(format!(
                "run {run_id} speaks protocol {protocol}, this side {}",
                protocol::PROTOCOL_VERSION
            )));
        }
        let mode = match field("mode")?.as_str() {
            Some("lockstep") => TimingMode::Lockstep,
            Some("realtime") => TimingMode::Realtime,
            other => {
                return Err(bad(format!(
                    "`mode` {other:?} is neither lockstep nor realtime"
                )))
            }
        };
        let scenario = field("scenario")?
            .as_str()
            .ok_or_else(|| bad("`scenario` is not a string".into()))?
            .to_string();
        Ok(RunInfo {
            run_id,
            protocol,
            mode,
            scenario,
        })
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
        let e = RunInfo::from_json(text).unwrap_err();
        assert!(e.to_string().contains("speaks protocol 1"), "{e}");
    }
}
