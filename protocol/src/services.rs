//! The names of one run on the bus: services `dfav/<run-id>/<topic>`, nodes
//! `dfav/<run-id>/<role>`, and the attribute that carries the protocol version.

use crate::messages::Role;
use std::fmt;

/// The service attribute whose value is [`crate::PROTOCOL_VERSION`] (in decimal): a process of
/// another version cannot open the service.
pub const PROTOCOL_ATTRIBUTE: &str = "dfav.protocol";

/// The topics of a run (the part of a service name after `dfav/<run-id>/`).
pub mod topic {
    /// State k, published by the plant (the loop's own service).
    pub const STATE: &str = "state";
    /// Mode k, published by the supervisor.
    pub const MODE: &str = "mode";
    /// Command k, published by the controller.
    pub const COMMAND: &str = "command";
    /// State k, Mode k and Command k as the plant saw them, republished for the recorder and the
    /// viewer-bridge.
    pub const LOG_STATE: &str = "log/state";
    pub const LOG_MODE: &str = "log/mode";
    pub const LOG_COMMAND: &str = "log/command";
    /// Prefix of the heartbeat topics: `heartbeat/<role>` ([`super::heartbeat_topic`]).
    pub const HEARTBEAT: &str = "heartbeat";
}

/// Suffix of the event service that wakes the readers of a publish-subscribe service.
pub const EVENT_SUFFIX: &str = "/ev";

/// The service name of `topic` in run `run_id`.
pub fn service_name(run_id: &str, topic: &str) -> String {
    format!("dfav/{run_id}/{topic}")
}

/// The heartbeat topic of `role` (one service per role, so each has a single publisher).
pub fn heartbeat_topic(role: Role) -> String {
    format!("{}/{}", topic::HEARTBEAT, role.name())
}

/// The node name of `role` in run `run_id`.
pub fn node_name(run_id: &str, role: Role) -> String {
    format!("dfav/{run_id}/{}", role.name())
}

/// The prefix shared by the node names of run `run_id`.
pub fn run_prefix(run_id: &str) -> String {
    format!("dfav/{run_id}/")
}

/// Longest run id.
pub const MAX_RUN_ID_LEN: usize = 64;

/// A run id that cannot be used in service names and file names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunIdError {
    pub run_id: String,
}

impl fmt::Display for RunIdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "run id `{}`: use 1-{MAX_RUN_ID_LEN} characters of [A-Za-z0-9_-]",
            self.run_id
        )
    }
}

impl std::error::Error for RunIdError {}

/// A run id must be usable in service names and file names: 1-64 characters of [A-Za-z0-9_-].
pub fn validate_run_id(run_id: &str) -> Result<(), RunIdError> {
    let ok = !run_id.is_empty()
        && run_id.len() <= MAX_RUN_ID_LEN
        && run_id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(RunIdError {
            run_id: run_id.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_of_a_run() {
        assert_eq!(service_name("r1", topic::LOG_STATE), "dfav/r1/log/state");
        assert_eq!(
            service_name("r1", &heartbeat_topic(Role::Bridge)),
            "dfav/r1/heartbeat/viewer-bridge"
        );
        assert_eq!(node_name("r1", Role::Plant), "dfav/r1/plant");
        assert!(node_name("r1", Role::Recorder).starts_with(&run_prefix("r1")));
    }

    #[test]
    fn run_ids() {
        assert!(validate_run_id("a-B_9").is_ok());
        assert!(validate_run_id(&"x".repeat(64)).is_ok());
        for bad in ["", "a/b", "a b", "ä", &"x".repeat(65)] {
            let e = validate_run_id(bad).unwrap_err();
            assert_eq!(e.run_id, bad);
            assert!(e.to_string().contains("[A-Za-z0-9_-]"), "{e}");
        }
    }
}
