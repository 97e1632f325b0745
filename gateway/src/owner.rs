//! Who owns the controller's seat of a run served over zenoh: the claim protocol's decisions,
//! with no I/O (the sim side's queryable and subscribers call in; [`crate::seat`]).
//!
//! A remote seat claims with a query on `dfav/<run-id>/claim` (JSON `{"protocol": N, "name":
//! "..."}`). The first claimant is granted the seat with a secret **seat token** (128 random bits,
//! hex): it then declares its liveliness token on `dfav/<run-id>/alive/seat/<token>`, puts its
//! Commands on `dfav/<run-id>/command/<token>` and its lockstep heartbeats on
//! `dfav/<run-id>/beat/<token>`. Every later claimant is refused with a reply that names the run
//! and the holder; puts on any other Command key are ignored and counted. A grant whose liveliness
//! token has not appeared within [`GRANT_EXPIRES`] lapses (a claimant that crashed between the
//! claim and its token does not lock the run). Before the run starts, a holder whose token goes
//! away frees the seat; after, its loss is the seat's failure (the gateway ends, exit 1).
//!
//! The token is secret only as far as the link is: the sim side's access control
//! ([`crate::link`]) forwards no Command, heartbeat or seat token to other sessions, and a TLS
//! link keeps it off the wire.

use serde_json::{json, Value};
use std::time::Duration;

/// A grant whose seat has not declared its liveliness token within this time lapses.
pub const GRANT_EXPIRES: Duration = Duration::from_secs(10);

/// What a claimant asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    pub protocol: u32,
    /// Who the claimant says it is (shown to later claimants and in the report).
    pub name: String,
}

impl Claim {
    pub fn to_json(&self) -> String {
        json!({"protocol": self.protocol, "name": self.name}).to_string()
    }

    pub fn from_json(text: &str) -> Result<Claim, MessageError> {
        let v: Value = serde_json::from_str(text).map_err(MessageError::NotJson)?;
        let protocol = v
            .get("protocol")
            .and_then(Value::as_u64)
            .ok_or(MessageError::Invalid("no number `protocol`"))? as u32;
        let name = v
            .get("name")
            .and_then(Value::as_str)
            .ok_or(MessageError::Invalid("no string `name`"))?;
        if name.is_empty() || name.len() > 200 {
            return Err(MessageError::Invalid("`name` must be 1 to 200 bytes"));
        }
        Ok(Claim {
            protocol,
            name: name.to_string(),
        })
    }
}

/// A claim or a verdict that cannot be read: not JSON, or a field missing or out of range.
#[derive(Debug)]
pub enum MessageError {
    NotJson(serde_json::Error),
    /// What is missing or wrong, in words.
    Invalid(&'static str),
}

impl std::fmt::Display for MessageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MessageError::NotJson(_) => f.write_str("not JSON"),
            MessageError::Invalid(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for MessageError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MessageError::NotJson(e) => Some(e),
            MessageError::Invalid(_) => None,
        }
    }
}

/// The sim side's answer to a claim.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    Granted { token: String },
    Refused { why: String },
}

impl Verdict {
    pub fn to_json(&self, mode: &str) -> String {
        match self {
            Verdict::Granted { token } => {
                json!({"granted": true, "token": token, "mode": mode}).to_string()
            }
            Verdict::Refused { why } => json!({"granted": false, "why": why}).to_string(),
        }
    }

    pub fn from_json(text: &str) -> Result<Verdict, MessageError> {
        let v: Value = serde_json::from_str(text).map_err(MessageError::NotJson)?;
        match v.get("granted").and_then(Value::as_bool) {
            Some(true) => {
                let token = v
                    .get("token")
                    .and_then(Value::as_str)
                    .ok_or(MessageError::Invalid("a grant without `token`"))?;
                Ok(Verdict::Granted {
                    token: token.to_string(),
                })
            }
            Some(false) => Ok(Verdict::Refused {
                why: v
                    .get("why")
                    .and_then(Value::as_str)
                    .unwrap_or("no reason given")
                    .to_string(),
            }),
            None => Err(MessageError::Invalid("no boolean `granted`")),
        }
    }
}

/// The holder of the seat.
#[derive(Clone, Debug, PartialEq)]
pub struct Holder {
    pub name: String,
    pub token: String,
    pub granted_ns: u64,
    /// Its liveliness token is there.
    pub present: bool,
    /// It was present once (a grant that never showed can lapse; a seat that was there cannot).
    pub joined: bool,
}

/// The seat's ownership, shared by the zenoh callbacks and the downlink.
pub(crate) type Owners = std::sync::Arc<std::sync::Mutex<Ownership>>;

pub(crate) fn lock_owners(o: &Owners) -> std::sync::MutexGuard<'_, Ownership> {
    o.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The seat's owner and what was refused, for the run.
#[derive(Debug)]
pub struct Ownership {
    run_id: String,
    protocol: u32,
    holder: Option<Holder>,
    /// The run has started: the holder is the seat's for good.
    started: bool,
    pub refused_claims: u64,
    pub foreign_commands: u64,
    pub foreign_tokens: u64,
}

impl Ownership {
    pub fn new(run_id: &str, protocol: u32) -> Ownership {
        Ownership {
            run_id: run_id.to_string(),
            protocol,
            holder: None,
            started: false,
            refused_claims: 0,
            foreign_commands: 0,
            foreign_tokens: 0,
        }
    }

    pub fn holder(&self) -> Option<&Holder> {
        self.holder.as_ref()
    }

    /// Decide `claim` at `now_ns`; `token` is the fresh secret a grant hands out.
    pub fn claim(&mut self, claim: &Claim, now_ns: u64, token: String) -> Verdict {
        if claim.protocol != self.protocol {
            self.refused_claims += 1;
            return Verdict::Refused {
                why: format!(
                    "run {} speaks dfav protocol v{}, the claimant v{}",
                    self.run_id, self.protocol, claim.protocol
                ),
            };
        }
        if let Some(h) = &self.holder {
            let lapsed =
                !h.joined && now_ns.saturating_sub(h.granted_ns) > GRANT_EXPIRES.as_nanos() as u64;
            if !lapsed {
                self.refused_claims += 1;
                return Verdict::Refused {
                    why: format!(
                        "run {}: the controller seat is held by {}",
                        self.run_id, h.name
                    ),
                };
            }
        }
        self.holder = Some(Holder {
            name: claim.name.clone(),
            token: token.clone(),
            granted_ns: now_ns,
            present: false,
            joined: false,
        });
        Verdict::Granted { token }
    }

    /// A seat liveliness token under `dfav/<run>/alive/seat/<token>` appeared or went: is it
    /// the holder's? A token of anyone else is counted and ignored.
    pub fn seat_token(&mut self, token: &str, present: bool) -> Option<SeatEvent> {
        let Some(h) = self.holder.as_mut().filter(|h| h.token == token) else {
            if present {
                self.foreign_tokens += 1;
            }
            return None;
        };
        if present == h.present {
            return None;
        }
        h.present = present;
        if present {
            h.joined = true;
            return Some(SeatEvent::Joined(h.name.clone()));
        }
        let name = h.name.clone();
        if !self.started {
            self.holder = None;
            return Some(SeatEvent::LeftBeforeStart(name));
        }
        Some(SeatEvent::Lost(name))
    }

    /// The run's first step went out: the holder owns the seat until the run ends.
    pub fn start(&mut self) {
        self.started = true;
    }

    /// Is `token` the holder's?
    pub fn holds(&self, token: Option<&str>) -> bool {
        matches!((&self.holder, token), (Some(h), Some(t)) if h.token == t)
    }

    /// Is a put on the Command key of `token` the holder's? Others are counted.
    pub fn is_holders(&mut self, token: Option<&str>) -> bool {
        let ok = self.holds(token);
        if !ok {
            self.foreign_commands += 1;
        }
        ok
    }

    pub fn to_json(&self) -> Value {
        json!({
            "holder": self.holder.as_ref().map(|h| h.name.clone()),
            "refused_claims": self.refused_claims,
            "ignored_foreign_commands": self.foreign_commands,
            "ignored_foreign_seat_tokens": self.foreign_tokens,
        })
    }
}

/// What a change of the holder's liveliness token means.
#[derive(Clone, Debug, PartialEq)]
pub enum SeatEvent {
    Joined(String),
    /// Before the run started: the seat is free again.
    LeftBeforeStart(String),
    /// During the run: the seat's failure.
    Lost(String),
}

/// A fresh seat token: 128 bits from the kernel's CSPRNG, hex.
pub fn new_token() -> Result<String, std::io::Error> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut bytes)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claim(name: &str) -> Claim {
        Claim {
            protocol: 4,
            name: name.into(),
        }
    }

    #[test]
    fn the_first_claimant_owns_the_seat_and_a_second_is_refused_by_name() {
        let mut o = Ownership::new("w3-1", 4);
        assert_eq!(
            o.claim(&claim("board-a"), 0, "t1".into()),
            Verdict::Granted { token: "t1".into() }
        );
        let Verdict::Refused { why } = o.claim(&claim("board-b"), 1, "t2".into()) else {
            panic!("a second claimant was granted the seat");
        };
        assert_eq!(why, "run w3-1: the controller seat is held by board-a");
        assert_eq!(o.refused_claims, 1);
    }

    #[test]
    fn a_grant_that_never_showed_lapses_and_a_present_one_does_not() {
        let mut o = Ownership::new("r", 4);
        o.claim(&claim("a"), 0, "t1".into());
        let late = GRANT_EXPIRES.as_nanos() as u64 + 1;
        assert_eq!(
            o.claim(&claim("b"), late, "t2".into()),
            Verdict::Granted { token: "t2".into() }
        );
        assert_eq!(
            o.seat_token("t2", true),
            Some(SeatEvent::Joined("b".into()))
        );
        assert!(matches!(
            o.claim(&claim("c"), 10 * late, "t3".into()),
            Verdict::Refused { .. }
        ));
    }

    #[test]
    fn a_holder_gone_before_the_start_frees_the_seat_and_after_it_is_lost() {
        let mut o = Ownership::new("r", 4);
        o.claim(&claim("a"), 0, "t1".into());
        o.seat_token("t1", true);
        assert_eq!(
            o.seat_token("t1", false),
            Some(SeatEvent::LeftBeforeStart("a".into()))
        );
        assert!(o.holder().is_none());
        o.claim(&claim("b"), 1, "t2".into());
        o.seat_token("t2", true);
        o.start();
        assert_eq!(o.seat_token("t2", false), Some(SeatEvent::Lost("b".into())));
    }

    #[test]
    fn puts_and_tokens_of_anyone_but_the_holder_are_counted() {
        let mut o = Ownership::new("r", 4);
        assert!(!o.is_holders(Some("x")));
        o.claim(&claim("a"), 0, "t1".into());
        assert!(o.is_holders(Some("t1")));
        assert!(!o.is_holders(None));
        assert!(!o.is_holders(Some("t2")));
        assert_eq!(o.seat_token("t9", true), None);
        assert_eq!((o.foreign_commands, o.foreign_tokens), (3, 1));
    }

    #[test]
    fn another_protocol_is_refused_and_claims_read_back() {
        let mut o = Ownership::new("r", 4);
        let c = Claim {
            protocol: 3,
            name: "old".into(),
        };
        assert_eq!(Claim::from_json(&c.to_json()).unwrap(), c);
        let v = o.claim(&c, 0, "t".into());
        assert_eq!(Verdict::from_json(&v.to_json("lockstep")).unwrap(), v);
        assert!(matches!(v, Verdict::Refused { why } if why.contains("v4, the claimant v3")));
        assert!(Claim::from_json(r#"{"protocol": 4}"#).is_err());
    }

    #[test]
    fn tokens_are_fresh_128_bit_hex() {
        let (a, b) = (new_token().unwrap(), new_token().unwrap());
        assert_eq!(a.len(), 32);
        assert!(a.chars().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
