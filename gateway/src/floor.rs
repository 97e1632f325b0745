//! The floor of the remote seat: a raw zenoh round trip of the loop's own payloads, with no
//! iceoryx2, no controller and no plant. The **ping** (sim side: a peer listening where told)
//! puts State k and Mode k at each deadline t0 + k h and waits for Command k; the **echo** (remote
//! side: a client) puts a Command k from its Mode callback, at once. The round trip is State k
//! put → Command k received, the span the loop's `loop_ns` measures at the plant.

use crate::link::{self, Role as LinkRole};
use crate::seat::loop_publisher;
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::{clock, CommandMsg, ModeMsg, StateMsg};
use std::path::Path;
use std::time::Duration;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// The run id of the floor's key expressions.
pub const FLOOR_RUN: &str = "floor";

/// Round trips (ns) of `steps` paced steps at `rate_hz`, and the steps whose Command did not
/// come before the next deadline.
#[derive(Clone, Debug, Default)]
pub struct Floor {
    pub round_trips_ns: Vec<u64>,
    pub misses: u64,
}

impl Floor {
    /// The q-quantile of the round trips (0..=1), nearest rank; None without samples.
    pub fn quantile_ns(&self, q: f64) -> Option<u64> {
        let mut v = self.round_trips_ns.clone();
        v.sort_unstable();
        let n = v.len();
        if n == 0 {
            return None;
        }
        let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
        Some(v[rank - 1])
    }

    pub fn to_json(&self) -> String {
        let us = |q: f64| self.quantile_ns(q).map(|ns| ns as f64 / 1e3);
        serde_json::json!({
            "samples": self.round_trips_ns.len(),
            "p50_us": us(0.5),
            "p99_us": us(0.99),
            "max_us": us(1.0),
            "misses": self.misses,
        })
        .to_string()
    }
}

/// The ping: wait (up to `timeout`) for an echo, then `steps` paced round trips.
pub fn ping(
    listen: &[String],
    config_file: Option<&Path>,
    rate_hz: f64,
    steps: u64,
    timeout: Duration,
) -> Result<Floor, GatewayError> {
    let session = link::open(
        link::config(&LinkRole::Listen(listen.to_vec()), config_file)?,
        "for the floor's ping",
    )?;
    let (tx, rx) = crossbeam_channel::bounded::<u64>(256);
    let (seat_tx, seat_rx) = crossbeam_channel::bounded::<()>(4);
    let _sub = session
        .declare_subscriber(keys::command(FLOOR_RUN))
        .callback(move |s| {
            if let Ok(c) = CommandMsg::read(&s.payload().to_bytes()) {
                let _ = tx.send(c.header.seq);
            }
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("floor command subscriber", e))?;
    let _seat = session
        .liveliness()
        .declare_subscriber(keys::seat_alive(FLOOR_RUN))
        .history(true)
        .callback(move |s| {
            if s.kind() == SampleKind::Put {
                let _ = seat_tx.try_send(());
            }
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("floor liveliness subscriber", e))?;
    let state_pub = loop_publisher(&session, keys::state(FLOOR_RUN))?;
    let mode_pub = loop_publisher(&session, keys::mode(FLOOR_RUN))?;
    seat_rx
        .recv_timeout(timeout)
        .map_err(|_| GatewayError::Timeout {
            waiting: "for the floor's echo".into(),
            seconds: timeout.as_secs_f64(),
        })?;
    let h_ns = (1e9 / rate_hz).round() as u64;
    let mut floor = Floor {
        round_trips_ns: Vec::with_capacity(steps as usize),
        misses: 0,
    };
    let mut state = StateMsg::default();
    let mut mode = ModeMsg::default();
    let t0 = clock::now_ns() + 10 * h_ns;
    for k in 0..steps {
        let deadline = t0 + k * h_ns;
        clock::sleep_until(deadline);
        state.header.seq = k;
        mode.header.seq = k;
        let sent = clock::now_ns();
        let put = |p: &zenoh::pubsub::Publisher<'_>, b: &[u8]| {
            p.put(b)
                .wait()
                .map_err(|e| GatewayError::zenoh("floor put", e))
        };
        put(&state_pub, state.bytes())?;
        put(&mode_pub, mode.bytes())?;
        let next = deadline + h_ns;
        loop {
            let left = next.saturating_sub(clock::now_ns());
            match rx.recv_timeout(Duration::from_nanos(left)) {
                Ok(seq) if seq == k => {
                    floor.round_trips_ns.push(clock::now_ns() - sent);
                    break;
                }
                Ok(_) => continue,
                Err(_) => {
                    floor.misses += 1;
                    break;
                }
            }
        }
    }
    let _ = session.close().wait();
    Ok(floor)
}

/// How often the echo tries again to reach a ping that does not listen yet.
const ECHO_RETRY: Duration = Duration::from_millis(20);

/// The echo: answer each Mode k with a Command k from the callback, until `seconds` pass. The
/// ping is started at the same time and may not listen yet: a client session that cannot
/// connect is opened again every [`ECHO_RETRY`] until it can, within `seconds`.
pub fn echo(
    connect: &[String],
    config_file: Option<&Path>,
    seconds: f64,
) -> Result<(), GatewayError> {
    let config = link::config(&LinkRole::Connect(connect.to_vec()), config_file)?;
    let until = std::time::Instant::now() + Duration::from_secs_f64(seconds);
    let session = loop {
        match link::open(config.clone(), "for the floor's echo") {
            Ok(s) => break s,
            Err(_) if std::time::Instant::now() + ECHO_RETRY < until => {
                std::thread::sleep(ECHO_RETRY)
            }
            Err(e) => return Err(e),
        }
    };
    let command_pub = loop_publisher(&session, keys::command(FLOOR_RUN))?;
    let _state = session
        .declare_subscriber(keys::state(FLOOR_RUN))
        .callback(|_| {})
        .wait()
        .map_err(|e| GatewayError::zenoh("floor state subscriber", e))?;
    let _mode = session
        .declare_subscriber(keys::mode(FLOOR_RUN))
        .callback(move |s| {
            if let Ok(m) = ModeMsg::read(&s.payload().to_bytes()) {
                let mut c = CommandMsg::default();
                c.header.seq = m.header.seq;
                let _ = command_pub.put(c.bytes()).wait();
            }
        })
        .wait()
        .map_err(|e| GatewayError::zenoh("floor mode subscriber", e))?;
    let _token = session
        .liveliness()
        .declare_token(keys::seat_alive(FLOOR_RUN))
        .wait()
        .map_err(|e| GatewayError::zenoh("floor liveliness token", e))?;
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let _ = session.close().wait();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let f = Floor {
            round_trips_ns: (1..=100).rev().collect(),
            misses: 0,
        };
        assert_eq!(f.quantile_ns(0.5), Some(50));
        assert_eq!(f.quantile_ns(0.99), Some(99));
        assert_eq!(f.quantile_ns(1.0), Some(100));
        assert_eq!(Floor::default().quantile_ns(0.5), None);
    }
}
