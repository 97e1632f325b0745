//! `dfav replay` over the real processes: a run is flown, then flown again from its folder, and
//! the two trace.csv files are compared here, plant column by plant column, byte for byte (the
//! replay's own verdict in report.json is checked too, but not relied on). Lockstep and
//! realtime runs, faults and failsafe spans, a restarted controller, contacts inside a step, a
//! run cut short by SIGINT, foreign seats that misbehave (Python, on the local bus and over
//! zenoh: in misbehaving_seats.rs, which shares this file's checks); what-ifs twice; refusals.

use crate::common::*;
use dfav_report::Report;
use std::path::{Path, PathBuf};
use std::process::Output;

use protocol::applied::PLANT_COLUMNS;

/// The plant columns of a run folder's trace, one string per row, exactly as written.
pub fn plant_rows(out: &Path) -> Vec<String> {
    trace_columns(out, &PLANT_COLUMNS)
}

/// `dfav replay RUN --out OUT ARGS`.
pub fn replay(run: &Path, out: &Path, args: &[&str]) -> Output {
    let _ = std::fs::remove_dir_all(out);
    dfav()
        .arg("replay")
        .arg(run)
        .arg("--out")
        .arg(out)
        .args(args)
        .env("IOX2_LOG_LEVEL", "Error")
        .output()
        .expect("dfav replay runs")
}

/// Replay `run` into `<run>_replay` and check that it is exact: exit 0, the verdict, and every
/// plant column of every row compared here.
pub fn assert_replays_exactly(run: &Path) -> Report {
    let out = PathBuf::from(format!("{}_replay", run.display()));
    let o = replay(run, &out, &["--no-bridge"]);
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(0),
        "dfav replay {}: {said}",
        run.display()
    );
    assert!(said.contains(": exact:"), "{said}");
    let (a, b) = (plant_rows(run), plant_rows(&out));
    assert!(a.len() > 1, "{} has a trace", run.display());
    assert_eq!(a.len(), b.len(), "rows of {}", run.display());
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        panic!(
            "{}: row {i} differs\noriginal {}\nreplay   {}",
            run.display(),
            a[i],
            b[i]
        );
    }
    let r = report(&out);
    let v = r.replay_verdict().expect("the replay's verdict");
    assert!(v.exact, "{v}");
    assert_eq!(v.compared.rows, a.len() as u64, "{v}");
    assert_eq!(v.run_id, report(run).run_id, "{v}");
    r
}

fn flags_column(out: &Path) -> Vec<String> {
    let (header, rows) = trace(out);
    let i = header.iter().position(|h| h == "flags").unwrap();
    rows.iter().map(|r| r[i].clone()).collect()
}

#[test]
fn a_lockstep_run_with_contacts_inside_steps_replays_exactly() {
    let out = out_dir("replay_w3");
    run_ok(&out, &[&scenario("w3.toml"), "--no-bridge"]);
    let (header, rows) = trace(&out);
    let i = header.iter().position(|h| h == "resample_inputs").unwrap();
    let contacts = rows.iter().filter(|r| !r[i].is_empty()).count();
    assert!(contacts > 0, "w3 has a contact inside a step");
    let r = assert_replays_exactly(&out);
    assert!(r.completed);
}

#[test]
fn a_failsafe_span_and_a_restarted_controller_replay_exactly() {
    let out = out_dir("replay_restart");
    run_ok(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--inject",
            "kill:controller@1",
            "--restart-on-failure",
            "controller",
            "--inject",
            "corrupt-command@0.5",
            "--inject",
            "drop:command:500",
        ],
    );
    let flags = flags_column(&out);
    assert!(
        flags.iter().any(|f| f.contains("FAILSAFE")),
        "a failsafe span"
    );
    assert!(
        flags.iter().any(|f| f.contains("INPUT_REJECTED")),
        "the corrupt Command"
    );
    assert_replays_exactly(&out);
}

#[test]
fn a_run_the_failsafe_lands_replays_exactly() {
    let out = out_dir("replay_kill");
    let o = run(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--inject",
            "kill:controller@1",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = assert_replays_exactly(&out);
    // The replay's own run is whole: its seat never died.
    assert_eq!(r.reliability.failures.len(), 0);
}

#[test]
fn a_realtime_run_with_stalls_and_misses_replays_exactly() {
    let _slot = realtime_slot();
    let out = out_dir("replay_realtime");
    let o = run(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--mode",
            "realtime",
            "--duration",
            "3",
            "--inject",
            "stall:controller@1:30",
            "--inject",
            "stall:supervisor@2:5",
        ],
    );
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code().is_some(), "{said}");
    let flags = flags_column(&out);
    assert!(
        flags
            .iter()
            .any(|f| f.contains("COMMAND_HELD") || f.contains("COMMAND_LOST")),
        "a stalled controller makes the plant hold: {said}"
    );
    let r = assert_replays_exactly(&out);
    assert_eq!(r.replay_verdict().unwrap().timing_mode, "realtime");
    assert_eq!(r.timing_mode, "lockstep", "a replay flies in lockstep");
}

#[test]
fn a_run_cut_short_by_sigint_replays_up_to_where_it_stopped() {
    let _slot = realtime_slot();
    let out = out_dir("replay_sigint");
    let id = format!("replay-sigint-{}", std::process::id());
    let child = spawn_run(
        &out,
        &id,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--mode",
            "realtime",
        ],
    );
    // Wait until the run is flying (rows in its trace), then cut it short.
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(out.join("trace.csv")).map_or(0, |t| t.lines().count()) < 500 {
        assert!(t0.elapsed().as_secs() < 60, "the run never flew");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let (o, said) = interrupt(child);
    assert_eq!(o.status.code(), Some(1), "{said}");
    let steps = report(&out).steps;
    assert!(steps < 5001, "cut short at {steps}");
    assert_replays_exactly(&out);
}

#[test]
fn a_what_if_matches_before_t_takes_over_from_t_and_is_the_same_twice() {
    let out = out_dir("replay_whatif");
    let o = run(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--inject",
            "kill:controller@2.5",
        ],
    );
    assert_eq!(o.status.code(), Some(1), "the failsafe lands the original");
    let fly = |name: &str| {
        let w = out.with_file_name(name);
        let o = replay(
            &out,
            &w,
            &["--no-bridge", "--from", "2", "--controller", "stock"],
        );
        let said = String::from_utf8_lossy(&o.stderr).into_owned();
        (w, o, said)
    };
    let (a, oa, said) = fly("replay_whatif_a");
    assert_eq!(oa.status.code(), Some(0), "{said}");
    assert!(said.contains("what-if"), "{said}");
    let (b, _, _) = fly("replay_whatif_b");
    assert_eq!(
        std::fs::read(a.join("trace.csv")).unwrap(),
        std::fs::read(b.join("trace.csv")).unwrap(),
        "two what-ifs with the same arguments are byte-identical"
    );
    let (orig, what_if) = (plant_rows(&out), plant_rows(&a));
    let (header, rows) = trace(&out);
    let t = header.iter().position(|h| h == "t").unwrap();
    let before = rows
        .iter()
        .take_while(|r| r[t].parse::<f64>().unwrap() < 2.0 - 0.0005)
        .count();
    assert_eq!(before, 2000);
    assert_eq!(orig[..before], what_if[..before], "identical before T");
    assert_ne!(
        orig[before..],
        what_if[before..],
        "the stock controller flies from T"
    );
    let r = report(&a);
    let verdict = r.replay_verdict().unwrap();
    assert!(verdict.exact, "{verdict}");
    // The stock controller flies the rest of the hover step: no failsafe, the horizon reached.
    assert!(r.completed);
    assert_eq!(what_if.len(), 5001);
    assert!(flags_column(&a)[before..]
        .iter()
        .all(|f| !f.contains("FAILSAFE")));
    let x = r.final_state.as_ref().unwrap().x;
    assert!((x - 0.5).abs() < 1e-2, "final x {x}");
}

#[test]
fn a_folder_that_cannot_be_replayed_exactly_is_refused_before_anything_runs() {
    let out = out_dir("replay_refused");
    run_ok(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--duration",
            "0.5",
        ],
    );
    let refused = |dir: &Path, args: &[&str], says: &[&str]| {
        let o = replay(dir, &out.with_file_name("replay_refused_out"), args);
        let said = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{said}");
        for s in says {
            assert!(said.contains(s), "`{s}` in: {said}");
        }
        assert!(
            !out.with_file_name("replay_refused_out")
                .join("trace.csv")
                .exists(),
            "nothing ran"
        );
    };
    refused(
        &out,
        &["--from", "999", "--controller", "stock"],
        &["--from", "999 s is outside the run"],
    );
    refused(
        &out,
        &["--from=-1", "--controller", "stock"],
        &["outside the run"],
    );

    let copy = |name: &str| {
        let d = out.with_file_name(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for f in ["report.json", "trace.csv", "scenario.toml"] {
            std::fs::copy(out.join(f), d.join(f)).unwrap();
        }
        d
    };
    let edited = copy("replay_refused_edited");
    let text = std::fs::read_to_string(edited.join("trace.csv")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let row = lines[100].replacen(",", ",1", 1);
    lines[100] = &row;
    std::fs::write(edited.join("trace.csv"), lines.join("\n") + "\n").unwrap();
    refused(&edited, &[], &["trace.csv", "edited or cut"]);

    let cut = copy("replay_refused_cut");
    std::fs::write(cut.join("trace.csv"), lines[..50].join("\n") + "\n").unwrap();
    refused(&cut, &[], &["trace.csv", "checksum"]);

    let missing = copy("replay_refused_missing");
    std::fs::remove_file(missing.join("trace.csv")).unwrap();
    refused(&missing, &[], &["trace.csv"]);

    let patch = |name: &str, edit: &dyn Fn(&mut dfav_report::Seal)| {
        let d = copy(name);
        let mut r = report(&d);
        edit(r.record.as_mut().expect("report.json record"));
        std::fs::write(d.join("report.json"), r.to_string()).unwrap();
        d
    };
    let old = patch("replay_refused_protocol", &|s| s.protocol_version = 1);
    refused(&old, &[], &["report.json", "protocol_version is 1"]);
    let physics = patch("replay_refused_physics", &|s| {
        s.physics_fingerprint = "0123456789abcdef".into()
    });
    refused(
        &physics,
        &[],
        &[
            "report.json",
            "physics",
            "would not integrate the run the same way",
        ],
    );

    // A trace with a step missing (a recorder that fell behind), checksum and all: what the
    // plant applied over the step before the hole travelled in the lost row's State. Refused,
    // naming the steps.
    let gapped = copy("replay_refused_gapped");
    let text = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let kept: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(i, _)| *i != 100)
        .map(|(_, l)| l)
        .collect();
    let holed = kept.join("\n") + "\n";
    std::fs::write(gapped.join("trace.csv"), &holed).unwrap();
    let mut r = report(&gapped);
    let mut h = plant::fingerprint::Fnv1a::default();
    h.bytes(holed.as_bytes());
    let seal = r.record.as_mut().expect("report.json record");
    seal.trace.as_mut().expect("record.trace").fnv1a64 = format!("{:016x}", h.finish());
    std::fs::write(gapped.join("report.json"), r.to_string()).unwrap();
    refused(
        &gapped,
        &[],
        &["trace.csv", "the recorder lost steps 99..99"],
    );

    let o = dfav()
        .args(["replay"])
        .arg(&out)
        .args(["--controller", "stock"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "--controller needs --from");
    refused(
        &out,
        &["--from", "0.2"],
        &["--from needs the controller that takes the seat"],
    );
    refused(
        &out,
        &[
            "--from",
            "0.2",
            "--controller",
            "stock",
            "--external",
            "controller",
        ],
        &["--controller stock and --external controller name two different controllers"],
    );
}

/// The fix, tried where the run broke: a Python seat that sent a NaN and then died flies
/// again, and from t = 2.5 s a well-behaved Python seat (started by the test, as any
/// `--external` seat) has the controller's seat. It flew every step from the start on the
/// replayed States; the plant took its Commands from 2.5 s on.
/// States the loop lost (`--inject drop:state:N`) are still the plant's: the record has their
/// rows, so the run replays exactly.
#[test]
fn a_run_whose_loop_lost_states_replays_exactly() {
    let out = out_dir("replay_drop_state");
    let r = run_ok(
        &out,
        &[
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--inject",
            "drop:state:100",
        ],
    );
    assert_eq!(r.reliability.input_hygiene.states_lost, 50);
    assert_replays_exactly(&out);
}

#[test]
fn a_what_if_hands_the_seat_to_an_external_python_controller() {
    let python = venv_python("dfav, zenoh");
    let seat = |id: &str, args: &[&str]| {
        std::process::Command::new(&python)
            .arg(repo().join("tests/seats/controller_under_test.py"))
            .arg(id)
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("python starts")
    };
    let out = out_dir("replay_external");
    let id = format!("replay-ext-{}", std::process::id());
    let run = dfav()
        .args([
            "run",
            &scenario("hover-step.toml"),
            "--no-bridge",
            "--external",
            "controller",
        ])
        .args(["--run-id", &id, "--out"])
        .arg(&out)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let _ = seat(&id, &["--misbehave", "nan@1500", "--kill-at", "3"]).wait_with_output();
    let o = run.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "the seat died: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_replays_exactly(&out);

    let what_if = |name: &str| {
        let w = out.with_file_name(name);
        let _ = std::fs::remove_dir_all(&w);
        let wid = format!("{id}-{name}");
        let replay = dfav()
            .arg("replay")
            .arg(&out)
            .args(["--from", "2.5", "--external", "controller", "--no-bridge"])
            .args(["--run-id", &wid, "--out"])
            .arg(&w)
            .env("IOX2_LOG_LEVEL", "Error")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let s = seat(&wid, &[]).wait_with_output().unwrap();
        let o = replay.wait_with_output().unwrap();
        let said = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{said}\nseat: {}",
            String::from_utf8_lossy(&s.stderr)
        );
        assert!(
            said.contains("(external controller, stock supervisor): exact"),
            "{said}"
        );
        w
    };
    let (a, b) = (what_if("replay_external_a"), what_if("replay_external_b"));
    assert_eq!(
        std::fs::read(a.join("trace.csv")).unwrap(),
        std::fs::read(b.join("trace.csv")).unwrap(),
        "two what-ifs with the same seat are byte-identical"
    );
    let (orig, flown) = (plant_rows(&out), plant_rows(&a));
    assert_eq!(orig[..2500], flown[..2500], "identical before T");
    assert_ne!(orig[2500..], flown[2500..]);
    let r = report(&a);
    assert_eq!(
        r.replay_verdict().unwrap().controller.as_deref(),
        Some("external")
    );
    assert!(r.completed, "the seat flew to the horizon");
    assert_eq!(flown.len(), 5001);
    let flags = flags_column(&a);
    assert!(
        flags.iter().all(|f| f.is_empty()),
        "every Command applied as it came"
    );
}
