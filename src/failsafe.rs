//! Why the plant flew its failsafe over a step: the state flag bits the plant sets
//! (`bus::state_flags`) in a State flagged `FAILSAFE`, as a type. report.json names each cause by
//! [`FailsafeCause::name`]; a failsafe span lists every cause of its steps.

use serde::{Serialize, Serializer};
use std::fmt;

/// One reason the plant applied its failsafe instead of the controller's Command (or, for
/// [`FailsafeCause::CommandRejected`], a Command it rejected while the failsafe flew).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailsafeCause {
    /// The plant found the controller dead (`CONTROLLER_LOST`).
    ControllerDead,
    /// The plant found the supervisor dead (`SUPERVISOR_LOST`).
    SupervisorDead,
    /// No fresh Command for longer than watchdog.failsafe_ms (`PEER_SILENT`).
    ChainSilent,
    /// A Command k came during the failsafe and was not applied (`INPUT_REJECTED`: it failed the
    /// plant's check, was flagged rejected, or its seq was ahead of the step). A rejected Command
    /// counts as lost and never engages the failsafe by itself (the silence it adds to does, past
    /// watchdog.failsafe_ms), so this cause only comes beside another one.
    CommandRejected,
}

impl FailsafeCause {
    /// Every cause with its flag bit, in the order report.json lists them.
    const ALL: [(u32, FailsafeCause); 4] = [
        (
            bus::state_flags::CONTROLLER_LOST,
            FailsafeCause::ControllerDead,
        ),
        (
            bus::state_flags::SUPERVISOR_LOST,
            FailsafeCause::SupervisorDead,
        ),
        (bus::state_flags::PEER_SILENT, FailsafeCause::ChainSilent),
        (
            bus::state_flags::INPUT_REJECTED,
            FailsafeCause::CommandRejected,
        ),
    ];

    /// The causes whose bits are set in a State's flags.
    pub fn from_flags(flags: u32) -> Vec<FailsafeCause> {
        Self::ALL
            .into_iter()
            .filter(|(bit, _)| flags & bit != 0)
            .map(|(_, cause)| cause)
            .collect()
    }

    /// The cause that the death of `process` gives, if the plant watches that process.
    pub fn death_of(process: &str) -> Option<FailsafeCause> {
        match process {
            "controller" => Some(FailsafeCause::ControllerDead),
            "supervisor" => Some(FailsafeCause::SupervisorDead),
            _ => None,
        }
    }

    /// The name report.json gives the cause.
    pub fn name(self) -> &'static str {
        match self {
            FailsafeCause::ControllerDead => "controller dead",
            FailsafeCause::SupervisorDead => "supervisor dead",
            FailsafeCause::ChainSilent => "chain silent (watchdog.failsafe_ms)",
            FailsafeCause::CommandRejected => "command rejected",
        }
    }
}

impl fmt::Display for FailsafeCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for FailsafeCause {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus::state_flags as sf;

    #[test]
    fn causes_follow_the_flag_bits_in_order() {
        assert_eq!(FailsafeCause::from_flags(0), vec![]);
        assert_eq!(
            FailsafeCause::from_flags(sf::INPUT_REJECTED | sf::CONTROLLER_LOST),
            vec![
                FailsafeCause::ControllerDead,
                FailsafeCause::CommandRejected
            ]
        );
        assert_eq!(
            FailsafeCause::from_flags(sf::PEER_SILENT | sf::SUPERVISOR_LOST),
            vec![FailsafeCause::SupervisorDead, FailsafeCause::ChainSilent]
        );
        // Bits that name no cause are not causes.
        assert_eq!(
            FailsafeCause::from_flags(sf::FAILSAFE | sf::COMMAND_HELD),
            vec![]
        );
    }

    #[test]
    fn report_json_names_are_the_same_strings() {
        let names: Vec<String> = FailsafeCause::ALL
            .iter()
            .map(|(_, c)| {
                serde_json::to_value(c)
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .to_string()
            })
            .collect();
        assert_eq!(
            names,
            [
                "controller dead",
                "supervisor dead",
                "chain silent (watchdog.failsafe_ms)",
                "command rejected"
            ]
        );
        assert_eq!(
            FailsafeCause::death_of("controller"),
            Some(FailsafeCause::ControllerDead)
        );
        assert_eq!(
            FailsafeCause::death_of("supervisor"),
            Some(FailsafeCause::SupervisorDead)
        );
        assert_eq!(FailsafeCause::death_of("viewer-bridge"), None);
        assert_eq!(FailsafeCause::death_of("plant"), None);
    }
}
