//! How a remote side joins a run, whatever then flies the seat (`dfav attach`'s stock law,
//! [`crate::attach`]; the caller's law through the pull-style [`crate::client`] seat): a zenoh
//! client session retried until the sim side accepts it, the run's description, the claim of
//! the seat, the sim side watched while the run goes on, and the session closed in bounded
//! time. Every failure is a [`GatewayError`].

use crate::info::RunInfo;
use crate::owner::{Claim, Verdict};
use crate::{keys, GatewayError};
use bus::clock;
use std::time::Duration;
use zenoh::{Session, Wait};

/// How long one query of the run's description waits for its answers.
const QUERY_TIMEOUT: Duration = Duration::from_millis(1000);
/// How long after a failed attempt (a session, an unanswered query) the next one is made.
const RETRY_EVERY: Duration = Duration::from_millis(200);
/// How long the claim waits for the sim side's verdict.
const CLAIM_TIMEOUT: Duration = Duration::from_secs(5);
/// How long the end of a remote side waits for its zenoh session to close.
pub const SESSION_CLOSE: Duration = Duration::from_secs(2);
/// How long one liveliness query of the sim side's gateway waits.
const LIVELINESS_QUERY_TIMEOUT: Duration = Duration::from_millis(500);

/// After this long without State or Mode, the watcher asks whether the sim side's liveliness
/// token is still there (a client whose router vanished is not always told of the token's end).
pub const QUIET_CHECK: Duration = Duration::from_secs(1);
/// How many liveliness queries in a row must go unanswered before the sim side counts as gone.
pub const QUIET_CHECKS_TO_GIVE_UP: u32 = 3;

/// Where and how long to look for the sim side.
pub struct Reach<'a> {
    /// The endpoints the session connects to, for the messages.
    pub endpoints: &'a [String],
    /// How long, from `deadline_ns` back, the search may take (for the messages).
    pub timeout: Duration,
    /// CLOCK_MONOTONIC ns after which the search gives up.
    pub deadline_ns: u64,
    /// Asked between attempts: true ends the search with [`GatewayError::Stopped`].
    pub stopped: &'a dyn Fn() -> bool,
}

impl Reach<'_> {
    fn timed_out(&self, waiting: String) -> GatewayError {
        GatewayError::Timeout {
            waiting,
            seconds: self.timeout.as_secs_f64(),
        }
    }
}

/// A client session on `config`, retried until the sim side accepts it.
pub fn open_when_reachable(config: zenoh::Config, reach: &Reach) -> Result<Session, GatewayError> {
    loop {
        match zenoh::open(config.clone()).wait() {
            Ok(s) => return Ok(s),
            Err(e) if clock::now_ns() > reach.deadline_ns || (reach.stopped)() => {
                return Err(reach.timed_out(format!(
                    "for {} to accept ({e})",
                    reach.endpoints.join(", ")
                )))
            }
            Err(_) => std::thread::sleep(RETRY_EVERY),
        }
    }
}

/// The description of run `run_id` (None: of the one run that answers) from the sim side's
/// queryable, asked again until it answers.
pub fn fetch(
    session: &Session,
    run_id: Option<&str>,
    reach: &Reach,
) -> Result<RunInfo, GatewayError> {
    let key = match run_id {
        Some(id) => keys::run_info(id),
        None => keys::ANY_RUN_INFO.to_string(),
    };
    loop {
        let replies = session
            .get(&key)
            .timeout(QUERY_TIMEOUT)
            .wait()
            .map_err(|e| GatewayError::zenoh(format!("query {key}"), e))?;
        let mut runs: Vec<RunInfo> = vec![];
        while let Ok(reply) = replies.recv() {
            let Ok(sample) = reply.result() else { continue };
            let bytes = sample.payload().to_bytes();
            let text = std::str::from_utf8(&bytes)
                .map_err(|_| GatewayError::Protocol("the run's description is not UTF-8".into()))?;
            let info = RunInfo::from_json(text)?;
            if !runs.iter().any(|r| r.run_id == info.run_id) {
                runs.push(info);
            }
        }
        match runs.len() {
            1 => return Ok(runs.remove(0)),
            0 => {}
            _ => {
                let ids: Vec<&str> = runs.iter().map(|r| r.run_id.as_str()).collect();
                return Err(GatewayError::Usage {
                    flag: "--run-id",
                    why: format!("several runs answer ({}): name one", ids.join(", ")),
                });
            }
        }
        if (reach.stopped)() {
            return Err(GatewayError::Stopped);
        }
        if clock::now_ns() > reach.deadline_ns {
            return Err(reach.timed_out(format!("for a run to answer on {key}")));
        }
        std::thread::sleep(RETRY_EVERY);
    }
}

/// Claim the run's controller seat ([`crate::owner`]) as `name`: the seat token, or the sim
/// side's refusal (another seat holds it).
pub fn claim(session: &Session, info: &RunInfo, name: &str) -> Result<String, GatewayError> {
    let key = keys::claim(&info.run_id);
    let request = Claim {
        protocol: protocol::PROTOCOL_VERSION,
        name: name.to_string(),
    };
    let replies = session
        .get(&key)
        .payload(request.to_json())
        .timeout(CLAIM_TIMEOUT)
        .wait()
        .map_err(|e| GatewayError::zenoh(format!("query {key}"), e))?;
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let text = String::from_utf8_lossy(&sample.payload().to_bytes()).into_owned();
        return match Verdict::from_json(&text).map_err(|source| GatewayError::Answer {
            key: key.clone(),
            source,
        })? {
            Verdict::Granted { token } => Ok(token),
            Verdict::Refused { why } => Err(GatewayError::Refused(why)),
        };
    }
    Err(GatewayError::Timeout {
        waiting: format!("for the sim side to answer the claim on {key}"),
        seconds: CLAIM_TIMEOUT.as_secs_f64(),
    })
}

/// The name a seat of this process shows the sim side and later claimants by default:
/// `WHAT (pid P on HOST)`.
pub fn seat_name(what: &str) -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default();
    let host = if host.is_empty() { "?".into() } else { host };
    format!("{what} (pid {} on {host})", std::process::id())
}

/// Is the sim side's gateway of `run` still on the link (its liveliness token answers)?
pub fn sim_side_alive(session: &Session, run: &str) -> Result<bool, GatewayError> {
    let replies = session
        .liveliness()
        .get(keys::gateway_alive(run))
        .timeout(LIVELINESS_QUERY_TIMEOUT)
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness query", e))?;
    let mut alive = false;
    while let Ok(reply) = replies.recv() {
        alive |= reply.result().is_ok();
    }
    Ok(alive)
}

/// The sim side of `run` left: its liveliness token went away.
pub fn sim_side_left(run: &str) -> GatewayError {
    GatewayError::Gone(format!(
        "the sim side of run {run} went away (its gateway left the link)"
    ))
}

/// The watch on the sim side while the run goes on: after [`QUIET_CHECK`] without a message
/// its liveliness token is asked for, and [`QUIET_CHECKS_TO_GIVE_UP`] unanswered queries in a
/// row are its end (one is not: on a loaded host an answer can take longer than the query's
/// timeout, and a slow lockstep step is quiet).
pub struct SimWatch {
    unanswered: u32,
    checked_ns: u64,
}

impl Default for SimWatch {
    fn default() -> SimWatch {
        SimWatch::new()
    }
}

impl SimWatch {
    pub fn new() -> SimWatch {
        SimWatch {
            unanswered: 0,
            checked_ns: clock::now_ns(),
        }
    }

    /// `heard_ns`: when the last State or Mode came. [`GatewayError::Gone`] once the sim side
    /// of `run` counts as gone.
    pub fn check(
        &mut self,
        session: &Session,
        run: &str,
        heard_ns: u64,
    ) -> Result<(), GatewayError> {
        let now = clock::now_ns();
        if now.saturating_sub(heard_ns.max(self.checked_ns)) <= QUIET_CHECK.as_nanos() as u64 {
            return Ok(());
        }
        self.unanswered = if sim_side_alive(session, run)? {
            0
        } else {
            self.unanswered + 1
        };
        if self.unanswered >= QUIET_CHECKS_TO_GIVE_UP {
            return Err(GatewayError::Gone(format!(
                "the sim side of run {run} went away (its liveliness token did not answer {} queries in a row)",
                self.unanswered
            )));
        }
        self.checked_ns = clock::now_ns();
        Ok(())
    }
}

/// Close `session` in a thread of its own, waiting for it up to `limit`: a session whose other
/// end vanished (the sim side's gateway killed) may keep trying to reach it, and the remote side
/// ends in a bounded time all the same.
pub fn close_within(session: Session, limit: Duration) {
    let (done_tx, done_rx) = crossbeam_channel::bounded::<()>(1);
    let spawned = std::thread::Builder::new()
        .name("zenoh-close".into())
        .spawn(move || {
            let _ = session.close().wait();
            let _ = done_tx.send(());
        });
    if spawned.is_ok() && done_rx.recv_timeout(limit).is_err() {
        eprintln!(
            "dfav-gateway: the zenoh session did not close within {} s; ending without it",
            limit.as_secs_f64()
        );
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_seat_name_says_pid_and_host() {
        let n = super::seat_name("libdfav_seat");
        assert!(
            n.starts_with(&format!("libdfav_seat (pid {} on ", std::process::id())),
            "{n}"
        );
    }
}
