//! The zenoh payloads: the bytes of the `#[repr(C)]` wire structs as they are in memory on a
//! little-endian host (x86-64, AArch64), the layout of the C header; nothing added, nothing
//! reordered (docs/remote.md lists the offsets).

use bytemuck::Pod;
use protocol::{CommandMsg, HeartbeatMsg, ModeMsg, StateMsg};
use std::fmt;

/// A payload whose length is not the struct's size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WrongSize {
    pub what: &'static str,
    pub expected: usize,
    pub got: usize,
}

impl fmt::Display for WrongSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a {} payload of {} bytes (the struct has {})",
            self.what, self.got, self.expected
        )
    }
}

impl std::error::Error for WrongSize {}

/// A wire struct carried over zenoh.
pub trait Payload: Pod {
    const WHAT: &'static str;

    /// The struct's bytes.
    fn bytes(&self) -> &[u8] {
        bytemuck::bytes_of(self)
    }

    /// The struct read from `bytes` (any alignment), which must be exactly its size.
    fn read(bytes: &[u8]) -> Result<Self, WrongSize> {
        bytemuck::try_pod_read_unaligned(bytes).map_err(|_| WrongSize {
            what: Self::WHAT,
            expected: std::mem::size_of::<Self>(),
            got: bytes.len(),
        })
    }
}

impl Payload for StateMsg {
    const WHAT: &'static str = "State";
}

impl Payload for ModeMsg {
    const WHAT: &'static str = "Mode";
}

impl Payload for CommandMsg {
    const WHAT: &'static str = "Command";
}

impl Payload for HeartbeatMsg {
    const WHAT: &'static str = "Heartbeat";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_goes_through_its_bytes_unchanged() {
        let mut s = StateMsg::default();
        s.header.seq = 42;
        s.t = 0.042;
        s.pose[2] = -0.25;
        s.flags = protocol::state_flags::TERMINAL;
        let b = s.bytes().to_vec();
        assert_eq!(b.len(), std::mem::size_of::<StateMsg>());
        // The header's protocol version leads, little-endian.
        assert_eq!(&b[0..4], &protocol::PROTOCOL_VERSION.to_le_bytes());
        assert_eq!(&b[8..16], &42u64.to_le_bytes());
        assert_eq!(StateMsg::read(&b).unwrap(), s);
    }

    /// The sizes and offsets docs/remote.md gives for a bare client.
    #[test]
    fn the_layout_docs_remote_md_gives() {
        use std::mem::{offset_of, size_of};
        assert_eq!(size_of::<StateMsg>(), 992);
        assert_eq!(size_of::<ModeMsg>(), 192);
        assert_eq!(size_of::<CommandMsg>(), 352);
        assert_eq!(offset_of!(StateMsg, t), 24);
        assert_eq!(offset_of!(StateMsg, mode), 32);
        assert_eq!(offset_of!(StateMsg, pose), 40);
        assert_eq!(offset_of!(StateMsg, alpha), 88);
        assert_eq!(offset_of!(StateMsg, u_m), 136);
        assert_eq!(offset_of!(StateMsg, flags), 192);
        assert_eq!(offset_of!(StateMsg, events), 200);
        assert_eq!(offset_of!(StateMsg, applied_command_seq), 456);
        assert_eq!(offset_of!(StateMsg, timing), 464);
        assert_eq!(offset_of!(StateMsg, deadline_misses), 528);
        assert_eq!(offset_of!(StateMsg, measured), 576);
        assert_eq!(offset_of!(StateMsg, applied_arrival_ns), 624);
        assert_eq!(offset_of!(StateMsg, link), 632);
        assert_eq!(offset_of!(StateMsg, start_inputs), 696);
        assert_eq!(offset_of!(StateMsg, n_arrivals), 712);
        assert_eq!(offset_of!(StateMsg, arrivals), 720);
        assert_eq!(offset_of!(StateMsg, start_forces), 976);
        assert_eq!(offset_of!(ModeMsg, est_mode), 40);
        assert_eq!(offset_of!(ModeMsg, flags), 52);
        assert_eq!(offset_of!(ModeMsg, phase_t0), 56);
        assert_eq!(offset_of!(ModeMsg, reference), 64);
        assert_eq!(offset_of!(CommandMsg, u_m_cmd), 56);
        assert_eq!(offset_of!(CommandMsg, u_f), 64);
        assert_eq!(offset_of!(CommandMsg, law), 72);
        assert_eq!(offset_of!(CommandMsg, flags), 80);
        assert_eq!(offset_of!(CommandMsg, f1), 88);
        assert_eq!(offset_of!(CommandMsg, err), 112);
        assert_eq!(offset_of!(CommandMsg, steps_out_of_order), 144);
        assert_eq!(offset_of!(CommandMsg, mode), 160);
    }

    #[test]
    fn a_short_payload_is_refused_with_its_sizes() {
        let c = CommandMsg::default();
        let e = CommandMsg::read(&c.bytes()[1..]).unwrap_err();
        assert_eq!(e.expected, std::mem::size_of::<CommandMsg>());
        assert_eq!(e.got, e.expected - 1);
        assert!(e.to_string().contains("Command payload"), "{e}");
    }
}
