//! The in-process lockstep chain (`chain`) and the workspace's scenario files for the goldens.

#![allow(dead_code)]

#[allow(unused_imports)] // not every test crate that includes this module uses both
pub use chain::{Run, Sample};
use scenario::Scenario;
use std::path::PathBuf;

/// The scenario file `scenarios/<name>.toml` of the workspace, with `--set` overrides.
pub fn load(name: &str, sets: &[&str]) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(format!("{name}.toml"));
    let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    s.with_overrides(&sets).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `s` through the chain until its horizon, a terminal plant mode, or MISSION_DONE.
pub fn run(s: &Scenario) -> Run {
    chain::run(s).unwrap_or_else(|e| panic!("{}: {e}", s.name))
}
