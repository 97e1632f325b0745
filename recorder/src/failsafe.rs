//! Why the plant flew its failsafe over a step: the state flag bits the plant sets
//! (`bus::state_flags`) in a State flagged `FAILSAFE`, as report.json's [`FailsafeCause`]; a
//! failsafe span lists every cause of its steps.

pub use dfav_report::FailsafeCause;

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
pub fn causes_of(flags: u32) -> Vec<FailsafeCause> {
    ALL.into_iter()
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

#[cfg(test)]
mod tests {
    use super::*;
    use bus::state_flags as sf;

    #[test]
    fn causes_follow_the_flag_bits_in_order() {
        assert_eq!(causes_of(0), vec![]);
        assert_eq!(
            causes_of(sf::INPUT_REJECTED | sf::CONTROLLER_LOST),
            vec![
                FailsafeCause::ControllerDead,
                FailsafeCause::CommandRejected
            ]
        );
        assert_eq!(
            causes_of(sf::PEER_SILENT | sf::SUPERVISOR_LOST),
            vec![FailsafeCause::SupervisorDead, FailsafeCause::ChainSilent]
        );
        // Bits that name no cause are not causes.
        assert_eq!(causes_of(sf::FAILSAFE | sf::COMMAND_HELD), vec![]);
    }

    #[test]
    fn report_json_names_are_the_same_strings() {
        let names: Vec<String> = ALL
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
        assert_eq!(death_of("controller"), Some(FailsafeCause::ControllerDead));
        assert_eq!(death_of("supervisor"), Some(FailsafeCause::SupervisorDead));
        assert_eq!(death_of("viewer-bridge"), None);
        assert_eq!(death_of("plant"), None);
    }
}
