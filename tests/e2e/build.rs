//! The build itself: the two cargo invocations of scripts/build.sh (the mission's and the
//! gateway's) compile each crate they share once, with one set of features
//! (workspace-hack/Cargo.toml, kept by scripts/workspace-hack.py; docs/performance.md, "Build").

use crate::common::{out_dir, repo};
use std::process::Command;

/// A dependency added or updated without running scripts/workspace-hack.py would make the
/// gateway's build compile again crates the mission's build has (with other features), and
/// slow every first build of the gateway by up to minutes, silently: this says which.
#[test]
fn the_two_builds_share_every_crate_they_both_compile() {
    // Cargo's unit graphs compile nothing; a folder of its own keeps the check from waiting for
    // target/, which a build beside the tests may hold (scripts/test.sh builds the gateway).
    let target = out_dir("build_unit_graphs");
    let o = Command::new("python3")
        .arg(repo().join("scripts").join("workspace-hack.py"))
        .arg("--check")
        .env("CARGO_TARGET_DIR", &target)
        .env("CARGO", env!("CARGO"))
        .output()
        .expect("python3 runs scripts/workspace-hack.py");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\nstderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("compile every crate they share once"),
        "{stdout}"
    );
}
