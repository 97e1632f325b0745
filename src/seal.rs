//! report.json `record`, the seal of a run folder: the protocol version, the physics
//! fingerprint and the checksum of trace.csv as the run left it. `dfav replay` checks it before
//! it flies a folder again (docs/replay.md).

use plant::fingerprint::{physics_fingerprint, Fnv1a};
use serde_json::{json, Value};
use std::path::Path;

/// report.json `record`: what a replay needs to know it can fly this folder again: the
/// protocol version, the physics fingerprint, and the checksum of trace.csv as written.
pub fn record_json(out: &Path) -> Value {
    let trace = out.join("trace.csv");
    let checksum = std::fs::read(&trace).ok().map(|bytes| {
        let mut h = Fnv1a::default();
        h.bytes(&bytes);
        json!({ "file": "trace.csv", "bytes": bytes.len(), "fnv1a64": hex(h.finish()) })
    });
    json!({
        "protocol_version": protocol::PROTOCOL_VERSION,
        "physics_fingerprint": hex(physics_fingerprint()),
        "trace": checksum,
    })
}

pub fn hex(v: u64) -> String {
    format!("{v:016x}")
}
