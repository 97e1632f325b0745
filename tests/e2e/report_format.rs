//! report.json is `dfav_report::Report`, key for key: the report of real runs (with the
//! viewer-bridge and an injected fault, and a replay's) reads as the type and writes back to the
//! file's exact bytes, so the type names every key the launcher writes and drops none (serde
//! would skip an unknown key silently; the byte comparison does not). The parts the launcher
//! copies in from other programs read as their typed views, which refuse a key they do not know.
//! python/tests/test_report.py checks the Python definition (python/dfav/report.py) against such
//! runs the same way.

use crate::common::*;
use dfav_report::{Applied, Report};
use std::path::Path;

/// The file at `path` reads as a Report and serialises back to the same bytes (as the launcher
/// writes it: pretty, one newline at the end).
fn assert_round_trip(path: &Path) -> Report {
    let text = std::fs::read_to_string(path).unwrap();
    let r = Report::read(path).unwrap_or_else(|e| panic!("{e}"));
    let again = serde_json::to_string_pretty(&r).unwrap() + "\n";
    if again != text {
        let line = again
            .lines()
            .zip(text.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(0);
        panic!(
            "{} does not write back as it was read (line {}): {:?} vs {:?}",
            path.display(),
            line + 1,
            text.lines().nth(line),
            again.lines().nth(line)
        );
    }
    r
}

#[test]
fn a_runs_report_json_is_the_report_type_key_for_key() {
    let out = out_dir("report_format_run");
    run_ok(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--duration",
            "0.5",
            "--inject",
            "stall:controller@0.2:20",
        ],
    );
    let r = assert_round_trip(&out.join("report.json"));
    let b = r.bridge_summary().expect("the bridge's summary");
    assert_eq!(b.steps_logged, Some(r.steps), "{b}");
    assert_eq!(b.died, None, "{b}");
    assert_eq!(r.bridge_drops.as_u64(), b.bridge_drops);
    let [inj] = &r.injections()[..] else {
        panic!("one injection: {}", r.reliability)
    };
    assert_eq!(inj.spec, "stall:controller@0.2:20");
    assert_eq!(inj.applied, Applied::Launcher(true));
    assert!(r.remote_seat().is_none() && r.replay_verdict().is_none());

    let replayed = out_dir("report_format_replay");
    let o = dfav()
        .arg("replay")
        .arg(&out)
        .args(["--no-bridge", "--out"])
        .arg(&replayed)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = assert_round_trip(&replayed.join("report.json"));
    let v = r.replay_verdict().expect("the replay's verdict");
    assert!(v.exact && v.from.is_none(), "{v}");
    assert_eq!(v.compared.rows, 501, "{v}");
    assert!(r.bridge_summary().is_none() && r.bridge_drops.is_null());
}
