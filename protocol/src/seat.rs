//! The seat handshake: how a process that `dfav run` did not start (an external controller or
//! supervisor, `--external ROLE`) takes its role in a run.
//!
//! The launcher creates two services per free seat, without the protocol attribute, so that a
//! process of any protocol version can open them:
//!
//! - `dfav/<run-id>/seat/<role>`: the joiner publishes one [`SeatMsg`] claim (verdict
//!   [`seat_verdict::CLAIM`]) naming its protocol version, its pid and the sizes of the payloads
//!   it was built with. The service has one publisher at most: a second process that tries to
//!   claim a taken seat cannot create its publisher and is refused at once.
//! - `dfav/<run-id>/seat/<role>/reply`: the launcher answers with a [`SeatMsg`] carrying the
//!   run's own version and sizes, the claimant's pid, and [`seat_verdict::GRANTED`] or
//!   [`seat_verdict::REFUSED`].
//!
//! [`SeatMsg`] never changes layout or type name, whatever [`crate::PROTOCOL_VERSION`] becomes:
//! it is the one message two versions can exchange, so that both sides can name both versions.

use crate::messages::{CommandMsg, HeartbeatMsg, ModeMsg, Role, StateMsg, PROTOCOL_VERSION};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// `SeatMsg::magic`: "DFAV" in ASCII, little-endian.
pub const SEAT_MAGIC: u32 = u32::from_le_bytes(*b"DFAV");

/// `SeatMsg::verdict`.
pub mod seat_verdict {
    /// A joiner's claim of the seat.
    pub const CLAIM: u32 = 0;
    /// The launcher gave the seat to the claimant.
    pub const GRANTED: u32 = 1;
    /// The launcher refused the claimant (another protocol version or payload layout).
    pub const REFUSED: u32 = 2;
}

/// `SeatMsg::timing` of a reply: how the run is paced (docs/protocol.md, "The step handshake").
pub mod seat_timing {
    /// The plant waits for each Command: deterministic, as fast as the chain answers.
    pub const LOCKSTEP: u32 = 0;
    /// The plant steps on absolute deadlines; a late Command is replaced by the last one.
    pub const REALTIME: u32 = 1;
}

/// A claim of a seat, or the launcher's answer to one. Layout and type name are frozen.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("dfav::Seat")]
pub struct SeatMsg {
    /// [`SEAT_MAGIC`].
    pub magic: u32,
    /// The sender's [`PROTOCOL_VERSION`].
    pub protocol: u32,
    /// The seat's [`Role`] number.
    pub role: u32,
    /// Claim: the claimant's pid. Reply: the pid of the claim answered.
    pub pid: u32,
    /// [`seat_verdict`].
    pub verdict: u32,
    /// Reply: the run's timing mode, [`seat_timing`] (a claim sends 0).
    pub timing: u32,
    /// The sender's sizes of State, Mode, Command and Heartbeat, in bytes.
    pub state_size: u32,
    pub mode_size: u32,
    pub command_size: u32,
    pub heartbeat_size: u32,
}

impl SeatMsg {
    /// A message of this build's version and sizes.
    pub fn new(role: Role, pid: u32, verdict: u32) -> SeatMsg {
        SeatMsg {
            magic: SEAT_MAGIC,
            protocol: PROTOCOL_VERSION,
            role: role as u32,
            pid,
            verdict,
            timing: 0,
            state_size: core::mem::size_of::<StateMsg>() as u32,
            mode_size: core::mem::size_of::<ModeMsg>() as u32,
            command_size: core::mem::size_of::<CommandMsg>() as u32,
            heartbeat_size: core::mem::size_of::<HeartbeatMsg>() as u32,
        }
    }

    /// The four payload sizes, in the order State, Mode, Command, Heartbeat.
    pub fn sizes(&self) -> [u32; 4] {
        [
            self.state_size,
            self.mode_size,
            self.command_size,
            self.heartbeat_size,
        ]
    }

    /// Does a claim speak this build's protocol with this build's layout? `Err` says how not.
    pub fn matches_this_build(&self) -> Result<(), ClaimMismatch> {
        let own = SeatMsg::new(Role::Plant, 0, 0);
        if self.magic != SEAT_MAGIC {
            return Err(ClaimMismatch::Magic(self.magic));
        }
        if self.protocol != own.protocol || self.sizes() != own.sizes() {
            return Err(ClaimMismatch::Protocol {
                joiner: (self.protocol, self.sizes()),
                run: (own.protocol, own.sizes()),
            });
        }
        Ok(())
    }
}

/// Why a seat claim does not fit this build.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ClaimMismatch {
    /// Not a dfav seat message.
    Magic(u32),
    /// Another protocol version or payload layout: (version, State/Mode/Command/Heartbeat sizes)
    /// of the joiner and of this run.
    Protocol {
        joiner: (u32, [u32; 4]),
        run: (u32, [u32; 4]),
    },
}

impl std::fmt::Display for ClaimMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ClaimMismatch::Magic(m) => write!(f, "bad magic {m:#010x}"),
            ClaimMismatch::Protocol { joiner, run } => write!(
                f,
                "the joiner speaks dfav protocol v{} (State/Mode/Command/Heartbeat {:?} bytes), this run speaks v{} ({:?} bytes)",
                joiner.0, joiner.1, run.0, run.1
            ),
        }
    }
}

impl std::error::Error for ClaimMismatch {}

/// The topic a joiner claims seat `role` on (`seat/<role>`).
pub fn seat_topic(role: Role) -> String {
    format!("seat/{}", role.name())
}

/// The topic the launcher answers claims of seat `role` on (`seat/<role>/reply`).
pub fn seat_reply_topic(role: Role) -> String {
    format!("seat/{}/reply", role.name())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_of_this_build_matches_and_another_version_is_named() {
        let claim = SeatMsg::new(Role::Controller, 42, seat_verdict::CLAIM);
        assert_eq!(claim.matches_this_build(), Ok(()));
        let other = SeatMsg {
            protocol: PROTOCOL_VERSION + 1,
            ..claim
        };
        let why = other.matches_this_build().unwrap_err().to_string();
        assert!(why.contains(&format!("v{}", PROTOCOL_VERSION + 1)), "{why}");
        assert!(why.contains(&format!("v{PROTOCOL_VERSION}")), "{why}");
        let resized = SeatMsg {
            command_size: 8,
            ..claim
        };
        assert!(resized.matches_this_build().is_err());
        assert_eq!(seat_topic(Role::Controller), "seat/controller");
        assert_eq!(seat_reply_topic(Role::Supervisor), "seat/supervisor/reply");
    }

    #[test]
    fn the_seat_message_is_frozen() {
        assert_eq!(core::mem::size_of::<SeatMsg>(), 40);
        assert_eq!(core::mem::align_of::<SeatMsg>(), 4);
        assert_eq!(&SEAT_MAGIC.to_le_bytes(), b"DFAV");
    }
}
