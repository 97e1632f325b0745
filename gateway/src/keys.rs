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

/// `dfav/<run-id>/command`: the prefix of the Command keys (seat → sim side).
pub fn command(run_id: &str) -> String {
    protocol::service_name(run_id, topic::COMMAND)
}

/// `dfav/<run-id>/command/<token>`: Command k of the seat that holds `token` ([`crate::owner`]).
pub fn command_of(run_id: &str, token: &str) -> String {
    format!("{}/{token}", command(run_id))
}

/// `dfav/<run-id>/command/**`: every Command key of the run, the holder's and any other.
pub fn any_command(run_id: &str) -> String {
    format!("{}/**", command(run_id))
}

/// `dfav/<run-id>/beat/<token>`: the holder's lockstep heartbeats ("step k handled").
pub fn beat_of(run_id: &str, token: &str) -> String {
    format!("{}/{token}", protocol::service_name(run_id, "beat"))
}

/// `dfav/<run-id>/beat/**`.
pub fn any_beat(run_id: &str) -> String {
    protocol::service_name(run_id, "beat/**")
}

/// `dfav/<run-id>/claim`: the queryable that grants or refuses the seat ([`crate::owner`]).
pub fn claim(run_id: &str) -> String {
    protocol::service_name(run_id, "claim")
}

/// The last chunk of `key` under `prefix/` (the seat token of a Command, beat or seat key).
pub fn token_in<'a>(key: &'a str, prefix: &str) -> Option<&'a str> {
    key.strip_prefix(prefix)?
        .strip_prefix('/')
        .filter(|t| !t.is_empty() && !t.contains('/'))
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

/// `dfav/<run-id>/alive/seat`: the prefix of the remote seat's liveliness token.
pub fn seat_alive(run_id: &str) -> String {
    protocol::service_name(run_id, "alive/seat")
}

/// `dfav/<run-id>/alive/seat/<token>`: the holder's liveliness token, declared once the seat
/// is ready to answer (its controller announced READY, its subscribers are declared).
pub fn seat_alive_of(run_id: &str, token: &str) -> String {
    format!("{}/{token}", seat_alive(run_id))
}

/// `dfav/<run-id>/alive/seat/**`.
pub fn any_seat_alive(run_id: &str) -> String {
    format!("{}/**", seat_alive(run_id))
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
        assert_eq!(super::command_of("r1", "ab"), "dfav/r1/command/ab");
        assert_eq!(super::any_command("r1"), "dfav/r1/command/**");
        assert_eq!(super::beat_of("r1", "ab"), "dfav/r1/beat/ab");
        assert_eq!(super::seat_alive_of("r1", "ab"), "dfav/r1/alive/seat/ab");
        assert_eq!(super::claim("r1"), "dfav/r1/claim");
    }

    #[test]
    fn the_token_is_the_one_chunk_after_the_prefix() {
        let p = super::command("r1");
        assert_eq!(super::token_in("dfav/r1/command/ab", &p), Some("ab"));
        assert_eq!(super::token_in("dfav/r1/command", &p), None);
        assert_eq!(super::token_in("dfav/r1/command/a/b", &p), None);
        assert_eq!(super::token_in("dfav/r1/commander/a", &p), None);
    }
}
