//! `dfav run --external ROLE`: a seat (the controller or the supervisor) left free for a process
//! the launcher does not start: a user's controller in Python or C, a flight stack, a board.
//!
//! Before any process starts, the launcher opens the run's loop services (so that a joiner only
//! opens them, with the run's settings) and the seat services of `protocol::seat`, prints one
//! line saying how to attach, and starts every process but the plant. It then waits up to
//! `--external-timeout` for a claim of each free seat: a claim of this build's protocol version
//! and layout is granted, any other refused (both sides say both versions). Once every seat is
//! taken the plant starts, and the run goes on as with the built-in processes: the plant watches
//! the seat through its heartbeat (which names its pid), the launcher watches that pid
//! ([`crate::watch`]).

use bus::{
    seat_verdict, Bus, BusError, CommandMsg, HeartbeatMsg, ModeMsg, Receiver, Role, SeatMsg,
    Sender, StateMsg, Topic,
};
use std::fmt;
use std::time::{Duration, Instant};

/// `--external-timeout` unless given (seconds).
pub const DEFAULT_TIMEOUT_S: f64 = 60.0;

/// `--external ROLE`: the seats a user's process may take.
pub fn parse_external(s: &str) -> Result<Role, crate::value::ValueError> {
    match s {
        "controller" => Ok(Role::Controller),
        "supervisor" => Ok(Role::Supervisor),
        other => Err(crate::value::ValueError(format!(
            "`{other}` is no seat (expected controller or supervisor: the plant is the simulation itself)"
        ))),
    }
}

/// Why the free seats were not taken.
#[derive(Debug)]
pub enum SeatError {
    /// The seat services could not be opened.
    Bus(BusError),
    /// No process took these seats within the timeout.
    Timeout {
        roles: Vec<&'static str>,
        seconds: f64,
        run_id: String,
    },
    /// A process the launcher started ended while the seats were free.
    ProcessEnded(String),
    /// SIGINT/SIGTERM while waiting.
    Interrupted,
}

impl fmt::Display for SeatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SeatError::Bus(e) => write!(f, "cannot open the seat services: {e}"),
            SeatError::Timeout {
                roles,
                seconds,
                run_id,
            } => write!(
                f,
                "no external {} took its seat in run {run_id} within {seconds} s (--external-timeout); nothing was run",
                roles.join(" and ")
            ),
            SeatError::ProcessEnded(why) => {
                write!(f, "{why} while the external seats were free")
            }
            SeatError::Interrupted => write!(f, "interrupted while waiting for the external seats"),
        }
    }
}

impl std::error::Error for SeatError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SeatError::Bus(e) => Some(e),
            _ => None,
        }
    }
}

impl From<BusError> for SeatError {
    fn from(e: BusError) -> SeatError {
        SeatError::Bus(e)
    }
}

/// One free seat: its claims, the launcher's answers, and who took it.
struct Seat {
    role: Role,
    claims: Receiver<SeatMsg>,
    replies: Sender<SeatMsg>,
    pid: Option<u32>,
    /// The run's [`bus::seat_timing`], told to the claimant.
    timing: u32,
    /// Claimants refused so far (a joiner repeats its claim until answered: said once).
    refused: Vec<u32>,
}

/// An external process in a seat, for the watch and the report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExternalSeat {
    pub role: Role,
    pub pid: u32,
}

/// What an external seat's heartbeat said: whether its process announced DONE (it answered the
/// terminal step) before it left.
pub struct SeatLife {
    pub pid: u32,
    rx: Receiver<HeartbeatMsg>,
    done: bool,
}

impl SeatLife {
    /// Did the seat's process publish `life::DONE`?
    pub fn said_done(&mut self) -> bool {
        while let Ok(Some(hb)) = self.rx.try_recv() {
            if hb.pid == self.pid && hb.life == bus::life::DONE {
                self.done = true;
            }
        }
        self.done
    }
}

/// The launcher's side of the free seats, alive for the whole run (it keeps the run's loop
/// services open for the joiners).
pub struct SeatHost {
    seats: Vec<Seat>,
    /// The heartbeat watch of each taken seat (filled when every seat is taken).
    lives: Vec<SeatLife>,
    _loop_services: LoopServices,
    _bus: Bus,
}

/// The loop's services, opened (created if need be) with the run's settings.
struct LoopServices {
    _state: Topic<StateMsg>,
    _mode: Topic<ModeMsg>,
    _command: Topic<CommandMsg>,
    _heartbeats: Vec<Topic<HeartbeatMsg>>,
    _seat_topics: Vec<Topic<SeatMsg>>,
}

impl SeatHost {
    /// Open the loop services and the seat services of `roles` in run `run_id`.
    pub fn open(run_id: &str, roles: &[Role], realtime: bool) -> Result<SeatHost, SeatError> {
        let timing = if realtime {
            bus::seat_timing::REALTIME
        } else {
            bus::seat_timing::LOCKSTEP
        };
        // The launcher's node for the seats is the recorder's role: both are the launcher.
        let bus = Bus::join(run_id, Role::Recorder)?;
        let mut seat_topics = vec![];
        let mut seats = vec![];
        for &role in roles {
            let claims = bus.seat_claims(role)?;
            let replies = bus.seat_replies(role)?;
            seats.push(Seat {
                role,
                claims: claims.receiver(8)?,
                replies: replies.sender()?,
                pid: None,
                timing,
                refused: vec![],
            });
            seat_topics.extend([claims, replies]);
        }
        let heartbeats = [Role::Plant, Role::Supervisor, Role::Controller]
            .into_iter()
            .map(|r| bus.heartbeat(r))
            .collect::<Result<Vec<_>, _>>()?;
        let loop_services = LoopServices {
            _state: bus.state()?,
            _mode: bus.mode()?,
            _command: bus.command()?,
            _heartbeats: heartbeats,
            _seat_topics: seat_topics,
        };
        Ok(SeatHost {
            seats,
            lives: vec![],
            _loop_services: loop_services,
            _bus: bus,
        })
    }

    /// The heartbeat watches of the taken seats, for the launcher's watch.
    pub fn take_lives(&mut self) -> Vec<SeatLife> {
        std::mem::take(&mut self.lives)
    }

    /// The one line that says how to attach: the run id, and for each free seat the iceoryx2
    /// services a joiner claims it on, reads and publishes (docs/protocol.md), and the Python
    /// package's seat that does all of it.
    pub fn attach_line(&self, run_id: &str, timeout: Duration) -> String {
        use protocol::topic;
        let service = |topic: &str| format!("\"{}\"", protocol::service_name(run_id, topic));
        let seats: Vec<String> = self
            .seats
            .iter()
            .map(|s| {
                let (reads, publishes, python) = match s.role {
                    Role::Supervisor => (service(topic::STATE), topic::MODE, "SupervisorSeat"),
                    _ => (
                        format!("{} and {}", service(topic::STATE), service(topic::MODE)),
                        topic::COMMAND,
                        "ControllerSeat",
                    ),
                };
                format!(
                    "{role}: claim {claim} (answer on {reply}), read {reads}, publish {out} (dfav.{python}(\"{run_id}\") does all this)",
                    role = s.role.name(),
                    claim = service(&protocol::seat_topic(s.role)),
                    reply = service(&protocol::seat_reply_topic(s.role)),
                    out = service(publishes),
                )
            })
            .collect();
        let roles: Vec<&str> = self.seats.iter().map(|s| s.role.name()).collect();
        let example = if self.seats.iter().any(|s| s.role == Role::Controller) {
            format!("e.g. .venv/bin/python examples/python/hover.py {run_id}; ")
        } else {
            String::new()
        };
        format!(
            "dfav: run {run_id}: waiting up to {} s for the external {} on iceoryx2 services {}: {} ({example}docs/protocol.md)",
            timeout.as_secs_f64(),
            roles.join(" and "),
            service("..."),
            seats.join("; "),
        )
    }

    /// Wait until every seat is taken by a process of this build's protocol. `started_ok` says
    /// whether the processes started so far still run (None) or why not.
    pub fn wait_taken(
        &mut self,
        run_id: &str,
        timeout: Duration,
        stop: &bus::process::StopFlag,
        mut started_ok: impl FnMut() -> Option<String>,
    ) -> Result<Vec<ExternalSeat>, SeatError> {
        let t0 = Instant::now();
        loop {
            for seat in self.seats.iter_mut().filter(|s| s.pid.is_none()) {
                while let Some(claim) = seat.claims.try_recv()? {
                    answer(seat, &claim)?;
                }
            }
            if self.seats.iter().all(|s| s.pid.is_some()) {
                self.lives = self
                    .seats
                    .iter()
                    .map(|s| {
                        Ok(SeatLife {
                            pid: s.pid.unwrap_or_default(),
                            rx: self._bus.heartbeat(s.role)?.receiver(64)?,
                            done: false,
                        })
                    })
                    .collect::<Result<Vec<_>, BusError>>()?;
                return Ok(self
                    .seats
                    .iter()
                    .map(|s| ExternalSeat {
                        role: s.role,
                        pid: s.pid.unwrap_or_default(),
                    })
                    .collect());
            }
            if let Some(why) = started_ok() {
                return Err(SeatError::ProcessEnded(why));
            }
            if stop.stopped() {
                return Err(SeatError::Interrupted);
            }
            if t0.elapsed() >= timeout {
                return Err(SeatError::Timeout {
                    roles: self
                        .seats
                        .iter()
                        .filter(|s| s.pid.is_none())
                        .map(|s| s.role.name())
                        .collect(),
                    seconds: timeout.as_secs_f64(),
                    run_id: run_id.to_string(),
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Grant or refuse one claim; say so on stderr (once per claimant).
fn answer(seat: &mut Seat, claim: &SeatMsg) -> Result<(), SeatError> {
    let role = seat.role.name();
    let said = seat.refused.contains(&claim.pid);
    let verdict = if claim.role != seat.role as u32 {
        if !said {
            eprintln!(
                "dfav: refused a claim of the {role} seat by pid {}: it names role {}",
                claim.pid, claim.role
            );
        }
        seat_verdict::REFUSED
    } else {
        match claim.matches_this_build() {
            Ok(()) => {
                eprintln!(
                    "dfav: the external {role} (pid {}) took its seat",
                    claim.pid
                );
                seat.pid = Some(claim.pid);
                seat_verdict::GRANTED
            }
            Err(why) => {
                if !said {
                    eprintln!(
                        "dfav: refused the external {role} (pid {}): {why}",
                        claim.pid
                    );
                }
                seat_verdict::REFUSED
            }
        }
    };
    seat.replies.update_connections();
    if verdict == seat_verdict::REFUSED && !said {
        seat.refused.push(claim.pid);
    }
    let reply = SeatMsg {
        timing: seat.timing,
        ..SeatMsg::new(seat.role, claim.pid, verdict)
    };
    seat.replies.send(&reply)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_controller_and_the_supervisor_are_seats() {
        assert_eq!(parse_external("controller"), Ok(Role::Controller));
        assert_eq!(parse_external("supervisor"), Ok(Role::Supervisor));
        let e = parse_external("plant").unwrap_err();
        assert!(e.contains("controller or supervisor"), "{e}");
    }
}
