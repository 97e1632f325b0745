//! `dfav attach controller`: take a run's controller seat from another host. Waits for the sim
//! side to answer (up to `--timeout`), fetches the run's description (run id, timing mode,
//! resolved scenario), claims the seat, and flies it with the stock control law answering in
//! the zenoh callbacks ([`crate::remote`]) until the run ends.

use crate::info::RunInfo;
use crate::link::{self, Role as LinkRole};
use crate::owner::{Claim, Verdict};
use crate::{keys, remote, GatewayError};
use bus::clock;
use bus::process::StopFlag;
use std::path::PathBuf;
use std::time::Duration;
use zenoh::{Session, Wait};

#[derive(Clone, Debug)]
pub struct AttachOptions {
    pub connect: Vec<String>,
    pub run_id: Option<String>,
    pub timeout: Duration,
    pub config_file: Option<PathBuf>,
}

/// Attach, run the remote seat, and return once the run is over.
pub fn attach(opts: &AttachOptions) -> Result<(), GatewayError> {
    // Checked before anything runs: a bad value is a usage error (exit 2).
    for ep in &opts.connect {
        link::check_endpoint(ep, "--zenoh-connect")?;
    }
    if opts.connect.is_empty() {
        return Err(GatewayError::Usage {
            flag: "--zenoh-connect",
            why: "give the sim side's endpoint, e.g. tcp/127.0.0.1:7447".into(),
        });
    }
    if let Some(id) = &opts.run_id {
        protocol::validate_run_id(id).map_err(GatewayError::RunId)?;
    }
    let config = link::config(
        &LinkRole::Connect(opts.connect.clone()),
        opts.config_file.as_deref(),
    )?;
    let stop = StopFlag::install();
    let deadline = clock::now_ns() + opts.timeout.as_nanos() as u64;
    let session = open_when_reachable(config, opts, deadline, &stop)?;
    let info = fetch(&session, opts, deadline, &stop)?;
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "?".into());
    let token = claim(
        &session,
        &info,
        &format!("dfav attach (pid {} on {host})", std::process::id()),
    )?;
    eprintln!(
        "dfav-gateway: attached to run {} ({})",
        info.run_id,
        info.mode.name()
    );
    let flown = remote::fly(&session, &info, &token, &stop);
    close_within(session, SESSION_CLOSE);
    flown
}

/// How long the end of an attach waits for its zenoh session to close.
const SESSION_CLOSE: Duration = Duration::from_secs(2);

/// Close `session` in a thread of its own, waiting for it up to `limit`: a session whose other
/// end vanished (the sim side's gateway killed) may keep trying to reach it, and the remote side
/// ends in a bounded time all the same.
fn close_within(session: Session, limit: Duration) {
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

/// A client session, retried until the sim side listens or `deadline` passes.
fn open_when_reachable(
    config: zenoh::Config,
    opts: &AttachOptions,
    deadline: u64,
    stop: &StopFlag,
) -> Result<Session, GatewayError> {
    loop {
        match zenoh::open(config.clone()).wait() {
            Ok(s) => return Ok(s),
            Err(e) if clock::now_ns() > deadline || stop.stopped() => {
                return Err(GatewayError::Timeout {
                    waiting: format!("for {} to accept ({e})", opts.connect.join(", ")),
                    seconds: opts.timeout.as_secs_f64(),
                })
            }
            Err(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    }
}

/// The run's description from the sim side's queryable, asked again until it answers.
fn fetch(
    session: &Session,
    opts: &AttachOptions,
    deadline: u64,
    stop: &StopFlag,
) -> Result<RunInfo, GatewayError> {
    let key = match &opts.run_id {
        Some(id) => keys::run_info(id),
        None => keys::ANY_RUN_INFO.to_string(),
    };
    loop {
        let replies = session
            .get(&key)
            .timeout(Duration::from_millis(1000))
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
        if stop.stopped() {
            return Err(GatewayError::Stopped);
        }
        if clock::now_ns() > deadline {
            return Err(GatewayError::Timeout {
                waiting: format!("for a run to answer on {key}"),
                seconds: opts.timeout.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Claim the run's controller seat ([`crate::owner`]): the seat token, or the sim side's
/// refusal (another seat holds it).
pub fn claim(session: &Session, info: &RunInfo, name: &str) -> Result<String, GatewayError> {
    let key = keys::claim(&info.run_id);
    let request = Claim {
        protocol: protocol::PROTOCOL_VERSION,
        name: name.to_string(),
    };
    let replies = session
        .get(&key)
        .payload(request.to_json())
        .timeout(Duration::from_secs(5))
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
        seconds: 5.0,
    })
}
