//! A third-party subscriber (the `dfav` Python package of python/: iceoryx2's Python binding with
//! the ctypes structures generated from the Rust types, `python -m dfav.log`) reads the State of
//! a running run from its log service.

use crate::common::*;
use std::process::Command;

#[test]
fn python_subscriber_reads_state_from_its_published_layout() {
    let python = repo().join(".venv").join("bin").join("python");
    assert!(
        python.exists(),
        "{} missing: run scripts/setup-venv.sh (it installs the dfav package)",
        python.display()
    );
    let out = out_dir("third_party");
    let run_id = format!("py{}", std::process::id());
    let mut run = spawn_run(
        &out,
        &run_id,
        &[
            &scenario("hover-step.toml"),
            "--mode",
            "realtime",
            "--duration",
            "8",
            "--no-bridge",
        ],
    );
    let reader = Command::new(&python)
        .args(["-m", "dfav.log", &run_id, "50"])
        .output()
        .unwrap();
    let _ = run.wait();
    let text = String::from_utf8_lossy(&reader.stdout);
    assert!(
        reader.status.success(),
        "reader failed: {text}{}",
        String::from_utf8_lossy(&reader.stderr)
    );
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 50);
    for pair in rows.windows(2) {
        assert!(
            pair[1]["seq"].as_u64() > pair[0]["seq"].as_u64(),
            "sequence increases"
        );
        assert!(
            pair[1]["t"].as_f64() > pair[0]["t"].as_f64(),
            "time increases"
        );
    }
    for r in &rows {
        assert_eq!(r["protocol"], bus::PROTOCOL_VERSION);
        assert_eq!(r["mode"], "FF");
        assert!(
            (r["z"].as_f64().unwrap() - 1.0).abs() < 0.05,
            "hovering at 1 m: {r}"
        );
    }
}
