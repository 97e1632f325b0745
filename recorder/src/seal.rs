//! report.json `record`, the seal of a run folder: the protocol version, the physics
//! fingerprint and the checksum of trace.csv as the run left it. `dfav replay` checks it before
//! it flies a folder again (docs/replay.md).

use dfav_report::{Seal, TraceChecksum};
use plant::fingerprint::{physics_fingerprint, Fnv1a};
use std::path::Path;

/// report.json `record`: what a replay needs to know it can fly this folder again: the
/// protocol version, the physics fingerprint, and the checksum of trace.csv as written.
pub fn seal(out: &Path) -> Seal {
    let trace = std::fs::read(out.join("trace.csv"))
        .ok()
        .map(|bytes| TraceChecksum {
            file: "trace.csv".into(),
            bytes: bytes.len() as u64,
            fnv1a64: checksum(&bytes),
        });
    Seal {
        protocol_version: u64::from(protocol::PROTOCOL_VERSION),
        physics_fingerprint: hex(physics_fingerprint()),
        trace,
    }
}

/// The FNV-1a checksum of `bytes`, as the seal writes it.
pub fn checksum(bytes: &[u8]) -> String {
    let mut h = Fnv1a::default();
    h.bytes(bytes);
    hex(h.finish())
}

pub fn hex(v: u64) -> String {
    format!("{v:016x}")
}
