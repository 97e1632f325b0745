//! The zenoh key expressions of one run: the seat's three topics, the run's description and the
//! liveliness tokens of the two halves.

use protocol::topic;

/// `dfav/<run-id>/state`: State k, the plant's (sim side → seat).
pub fn state(run_id: &str) -> String {
    protocol::service_name(run_id, topic::STATE)
}

/// `dfav/<run-id>/mode`: Mode k, the supervisor's (sim side → seat).
pub fn mode(run_id: &str) -> String {
    protocol::service_name(run_id, topic::MODE)
}

/// `dfav/<run-id>/command`: Command k (seat → sim side).
pub fn command(run_id: &str) -> String {
    protocol::service_name(run_id, topic::COMMAND)
}

/// `dfav/<run-id>/run`: the queryable that answers with the run's description ([`crate::info`]).
pub fn run_info(run_id: &str) -> String {
    protocol::service_name(run_id, "run")
}

/// Every run's description (`dfav/*/run`), for a remote side that was given no run id.
pub const ANY_RUN_INFO: &str = "dfav/*/run";

/// `dfav/<run-id>/alive/gateway`: the sim side's liveliness token.
pub fn gateway_alive(run_id: &str) -> String {
    protocol::service_name(run_id, "alive/gateway")
}

/// `dfav/<run-id>/alive/seat`: the remote seat's liveliness token, declared once the seat is
/// ready to answer (its controller announced READY, its subscribers are declared).
pub fn seat_alive(run_id: &str) -> String {
    protocol::service_name(run_id, "alive/seat")
}

#[cfg(test)]
mod tests {
    #[test]
    fn keys_of_a_run() {
        assert_eq!(super::state("r1"), "dfav/r1/state");
        assert_eq!(super::mode("r1"), "dfav/r1/mode");
        assert_eq!(super::command("r1"), "dfav/r1/command");
        assert_eq!(super::run_info("r1"), "dfav/r1/run");
        assert_eq!(super::seat_alive("r1"), "dfav/r1/alive/seat");
    }
}
