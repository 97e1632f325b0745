//! Seats that misbehave on purpose (tests/seats/controller_under_test.py), on both paths: the
//! local bus (`--external controller`) and zenoh (`--remote controller`, the Python package's
//! ZenohControllerSeat). A wrong sequence number, a Command for a step already past, a NaN or
//! a wrong protocol version at step 1500 of hover-step in lockstep costs exactly Command 1500:
//! the plant's trace is byte for byte that of a seat that simply sent no Command 1500, on
//! either path, and the cost is counted in report.json and logged once with the step. A
//! duplicate costs nothing. A remote seat that leaves mid-run is the controller's failure; a
//! second claimant of a held seat is refused by name, and its Commands are ignored and counted.

use super::python;
use crate::common::*;
use dfav_report::Report;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

const HOVER: &str = "hover-step.toml";
const STEP: u64 = 1500;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Path2 {
    Local,
    Zenoh,
}

/// One lockstep run of hover-step with the test seat: the launcher's and the seat's output, and
/// the run folder.
struct Flown {
    run: Output,
    seat: Output,
    out: PathBuf,
}

impl Flown {
    fn report(&self) -> Report {
        report(&self.out)
    }

    fn said(&self) -> String {
        format!(
            "launcher: {}\nseat: {}{}",
            String::from_utf8_lossy(&self.run.stderr),
            String::from_utf8_lossy(&self.seat.stdout),
            String::from_utf8_lossy(&self.seat.stderr)
        )
    }

    fn plant_log(&self) -> String {
        std::fs::read_to_string(self.out.join("logs/plant.log")).unwrap_or_default()
    }
}

fn start_run(path: Path2, out: &Path, id: &str, ep: &str, extra: &[&str]) -> Child {
    let seat: Vec<&str> = match path {
        Path2::Local => vec!["--external", "controller"],
        Path2::Zenoh => vec!["--remote", "controller", "--zenoh-listen", ep],
    };
    dfav()
        .args(["run", &scenario(HOVER), "--no-bridge", "--run-id", id])
        .args(seat)
        .args(extra)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("dfav run starts")
}

fn start_seat(path: Path2, id: &str, ep: &str, args: &[&str]) -> Child {
    let mut c = Command::new(python());
    c.arg(repo().join("tests/seats/controller_under_test.py"))
        .arg(id)
        .args(args);
    if path == Path2::Zenoh {
        c.args(["--connect", ep]);
    }
    c.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python starts")
}

fn fly(path: Path2, test: &str, run_args: &[&str], seat_args: &[&str]) -> Flown {
    let name = format!("misbehave_{test}_{path:?}").to_lowercase();
    let out = out_dir(&name);
    let id = format!("mb-{test}-{}-{}", path as u8, std::process::id());
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let run = start_run(path, &out, &id, &ep, run_args);
    let seat = start_seat(path, &id, &ep, seat_args);
    let seat = seat.wait_with_output().unwrap();
    let run = run.wait_with_output().unwrap();
    assert_no_processes_of(&id);
    Flown { run, seat, out }
}

/// What the plant flew, row by row, exactly as trace.csv has it: the State's columns (the
/// others are the Mode and the Command the recorder saw, which a misbehaving seat changes).
fn flown_rows(out: &Path) -> Vec<String> {
    trace_columns(
        out,
        &[
            "t", "seq", "mode", "x", "z", "phi", "xd", "zd", "phid", "alpha", "alphad", "beta",
            "betad", "theta", "thetad", "u_M", "F_X", "F_Z", "N", "N_g",
        ],
    )
}

/// Row `k` of trace.csv: (applied_seq, applied_u_M, flags).
fn applied(out: &Path, k: usize) -> (String, String, String) {
    let (header, rows) = trace(out);
    let at = |name: &str| {
        let i = header.iter().position(|h| h == name).unwrap();
        rows[k][i].clone()
    };
    (at("applied_seq"), at("applied_u_M"), at("flags"))
}

fn spans(r: &Report) -> usize {
    r.reliability.failsafe.spans.len()
}

fn assert_flew(f: &Flown) {
    assert!(f.run.status.success(), "{}", f.said());
    assert!(f.seat.status.success(), "{}", f.said());
    let r = f.report();
    assert!(r.completed, "{}", f.said());
    assert_eq!(r.steps, 5001);
    assert_eq!(spans(&r), 0, "no failsafe: {}", r.reliability);
}

/// Every misbehaviour on `path`, each against the run whose Command 1500 was simply lost.
fn each_misbehaviour_costs_exactly_one_command(path: Path2) {
    let at = |kind: &str| format!("{kind}@{STEP}");
    let lost = fly(path, "skip", &[], &["--misbehave", &at("skip")]);
    assert_flew(&lost);
    let r = lost.report();
    assert_eq!(
        r.reliability.input_hygiene.commands_lost, 1,
        "{}",
        r.reliability
    );
    assert_eq!(r.reliability.input_hygiene.plant_rejected_commands, 0);
    let reference = flown_rows(&lost.out);
    // The record says what the plant applied: over step 1500, Command 1499 held.
    let (seq, u, flags) = applied(&lost.out, STEP as usize);
    assert_eq!(
        (seq.as_str(), flags.as_str()),
        ("1499", "COMMAND_LOST"),
        "{path:?}"
    );
    assert_eq!(
        u,
        applied(&lost.out, STEP as usize - 1).1,
        "the held thrust"
    );
    let (seq, _, flags) = applied(&lost.out, STEP as usize + 1);
    assert_eq!((seq.as_str(), flags.as_str()), ("1501", ""), "{path:?}");
    for kind in ["ahead", "past", "nan", "version"] {
        let f = fly(path, kind, &[], &["--misbehave", &at(kind)]);
        assert_flew(&f);
        assert!(
            flown_rows(&f.out) == reference,
            "{path:?} {kind}: the trace differs from the run whose Command {STEP} was lost"
        );
        let r = f.report();
        let log = f.plant_log();
        let mentions: Vec<&str> = log
            .lines()
            .filter(|l| l.contains(&format!("step {STEP}")))
            .collect();
        assert_eq!(mentions.len(), 1, "{path:?} {kind}: logged once: {log}");
        let (seq, _, flags) = applied(&f.out, STEP as usize);
        assert_eq!(seq, "1499", "{path:?} {kind}");
        let expected = if kind == "past" {
            "COMMAND_LOST"
        } else {
            "COMMAND_LOST|INPUT_REJECTED"
        };
        assert_eq!(flags, expected, "{path:?} {kind}");
        if kind == "past" {
            assert_eq!(r.timing.late_commands, 1, "{path:?} past: {}", r.timing);
            assert!(mentions[0].contains("not applied"), "{}", mentions[0]);
        } else {
            assert_eq!(
                r.reliability.input_hygiene.plant_rejected_commands, 1,
                "{path:?} {kind}: {}",
                r.reliability
            );
            assert!(
                mentions[0].contains("Command rejected") && mentions[0].contains("counted as lost"),
                "{path:?} {kind}: {}",
                mentions[0]
            );
        }
        if kind == "ahead" {
            assert!(
                mentions[0].contains(&format!("seq {}", STEP + 1000)),
                "{}",
                mentions[0]
            );
        }
        if kind == "nan" {
            // The foreign seat's run flies again from its folder, without the seat.
            crate::replay::assert_replays_exactly(&f.out);
        }
    }
    let clean = fly(path, "clean", &[], &[]);
    assert_flew(&clean);
    // A clean run applied Command k over every step k, and the last row has no step after it.
    let (header, rows) = trace(&clean.out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (seq, applied_seq, flags) = (col("seq"), col("applied_seq"), col("flags"));
    let last = rows.len() - 1;
    for r in &rows[..last] {
        assert_eq!(
            (&r[applied_seq], r[flags].as_str()),
            (&r[seq], ""),
            "{path:?}: {r:?}"
        );
    }
    assert_eq!(rows[last][applied_seq], "");
    let dup = fly(path, "duplicate", &[], &["--misbehave", &at("duplicate")]);
    assert_flew(&dup);
    assert!(
        flown_rows(&dup.out) == flown_rows(&clean.out),
        "{path:?}: a duplicate changed the flight"
    );
    assert_ne!(
        reference,
        flown_rows(&clean.out),
        "the lost Command is seen"
    );
    assert_eq!(dup.report().timing.late_commands, 1);
    assert_eq!(dup.report().reliability.input_hygiene.commands_lost, 0);
}

#[test]
fn on_the_local_bus_each_misbehaviour_costs_exactly_one_command() {
    each_misbehaviour_costs_exactly_one_command(Path2::Local);
}

#[test]
fn over_zenoh_each_misbehaviour_costs_exactly_one_command() {
    each_misbehaviour_costs_exactly_one_command(Path2::Zenoh);
}

/// The two paths lose Command 1500 the same way: the same flight, byte for byte.
#[test]
fn a_lost_command_is_flown_the_same_on_both_paths() {
    let skip = format!("skip@{STEP}");
    let local = fly(Path2::Local, "both", &[], &["--misbehave", &skip]);
    let zenoh = fly(Path2::Zenoh, "both", &[], &["--misbehave", &skip]);
    assert_flew(&local);
    assert_flew(&zenoh);
    let (a, b) = (flown_rows(&local.out), flown_rows(&zenoh.out));
    assert_eq!(a.len(), 5001);
    assert!(a == b, "a lost Command flies differently over zenoh");
}

/// A remote seat that leaves at step 1000 (its session closes) is the controller's failure:
/// exit 1, the failsafe from that very step, and a failure entry naming the remote seat.
#[test]
fn a_remote_seat_that_leaves_is_the_controllers_failure_from_that_step() {
    let f = fly(
        Path2::Zenoh,
        "leaves",
        // Long enough for the failsafe to land (1 s of braking, then 0.3 m/s down from 1 m).
        &["--duration", "8"],
        &["--exit-at-step", "1000", "--name", "bench-seat-7"],
    );
    assert_eq!(f.run.status.code(), Some(1), "{}", f.said());
    assert!(f.seat.status.success(), "{}", f.said());
    let r = f.report();
    assert!(!r.completed);
    let failure = &r.reliability.failures[0];
    assert_eq!(failure.process, "controller", "{failure}");
    let why = failure.last_error.as_deref().unwrap_or_default();
    assert!(
        why.contains("remote seat bench-seat-7 gone at step 1000"),
        "{failure}"
    );
    let s = &r.reliability.failsafe.spans[0];
    assert_eq!(s.from_step, 1000, "{}", r.reliability);
    let failsafe_t = failure.failsafe_t.unwrap();
    assert!((failsafe_t - 1.0).abs() < 1e-9, "{failure}");
    assert!(failure.died_t <= failsafe_t, "{failure}");
    assert_eq!(
        failure.detected_by_plant.as_ref().unwrap().delay_steps,
        Some(0),
        "{failure}"
    );
    assert!(failure.landed_t.is_some(), "{failure}");
    // The record: from step 1000 on the failsafe's inputs, from no Command.
    let (seq, _, flags) = applied(&f.out, 1000);
    assert_eq!(
        (seq.as_str(), flags.as_str()),
        ("", "FAILSAFE|CONTROLLER_LOST")
    );
    assert_eq!(applied(&f.out, 999).0, "999");
    assert_eq!(
        r.remote_seat().unwrap().holder.as_deref(),
        Some("bench-seat-7"),
        "{}",
        r.reliability
    );
    // Replayed from its folder: the remote seat's Commands, then the failsafe's landing.
    crate::replay::assert_replays_exactly(&f.out);
}

/// A realtime run whose Python seat misbehaves (a NaN Command, then a Command for a step far
/// ahead) flies again exactly from its folder, without the seat.
#[test]
fn a_realtime_run_of_a_misbehaving_python_seat_replays_exactly() {
    let _slot = realtime_slot();
    let f = fly(
        Path2::Local,
        "realtime",
        &["--mode", "realtime", "--duration", "3"],
        &["--misbehave", "nan@1500", "--misbehave", "ahead@2000"],
    );
    assert!(f.run.status.success(), "{}", f.said());
    let (_, _, flags) = applied(&f.out, STEP as usize);
    // Rejected, or late (then lost): never applied.
    assert!(flags.contains("COMMAND_"), "{flags}: {}", f.said());
    let r = crate::replay::assert_replays_exactly(&f.out);
    assert_eq!(r.replay_verdict().unwrap().timing_mode, "realtime");
}

/// A second claimant of a held seat is refused with the run and the holder's name; Commands put
/// on the run's Command keys by any other session are ignored and counted, and the flight is
/// the one of the holder alone.
#[test]
fn a_second_claimant_is_refused_by_name_and_foreign_commands_are_ignored() {
    let out = out_dir("misbehave_second_claimant");
    let id = format!("mb-second-{}", std::process::id());
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    // A longer run, so that the intruders come while it flies (hover-step lasts 5 s of sim time).
    let mut run = start_run(Path2::Zenoh, &out, &id, &ep, &["--duration", "30"]);
    // The holder stops at step 100 until the second claimant is answered (lockstep: the run
    // waits for it), so that a loaded machine cannot end the run before that claim.
    let resume = out.join("resume");
    let holder = start_seat(
        Path2::Zenoh,
        &id,
        &ep,
        &[
            "--name",
            "the-holder",
            "--pause-at-step",
            "100",
            "--resume-on",
            resume.to_str().unwrap(),
        ],
    );
    let mut reader = BufReader::new(run.stderr.take().unwrap());
    let rest = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut reader, &mut s);
        s
    });
    // The sim side's log says when the holder's seat is there (the run then starts).
    let log = out.join("logs/controller.log");
    let t0 = std::time::Instant::now();
    while !std::fs::read_to_string(&log)
        .unwrap_or_default()
        .contains("remote seat the-holder joined")
    {
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(60),
            "the holder never joined: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let second = start_seat(
        Path2::Zenoh,
        &id,
        &ep,
        &["--name", "intruder", "--timeout", "5"],
    )
    .wait_with_output()
    .unwrap();
    let said = String::from_utf8_lossy(&second.stdout).to_string();
    assert_eq!(second.status.code(), Some(3), "{said}");
    assert!(
        said.starts_with("SeatTaken:")
            && said.contains(&format!("run {id}"))
            && said.contains("held by the-holder"),
        "{said}"
    );
    std::fs::write(&resume, b"").unwrap();
    // A raw zenoh client puts zero-thrust Commands on the bare and on a made-up Command key.
    let raw = Command::new(python())
        .arg("-c")
        .arg(RAW_INTRUDER)
        .args([&ep, &id])
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(
        raw.status.success(),
        "{}",
        String::from_utf8_lossy(&raw.stderr)
    );
    let snooped = String::from_utf8_lossy(&raw.stdout).to_string();
    let counts: Vec<u64> = snooped
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(counts.len(), 2, "{snooped}");
    // The holder's Commands never reach it; the States do (the subscriber works).
    assert_eq!(counts[0], 0, "{snooped}");
    assert!(
        counts[1] > 0,
        "the snooper's subscriber saw nothing at all: {snooped}"
    );
    let holder = holder.wait_with_output().unwrap();
    assert!(run.wait().unwrap().success(), "{}", rest.join().unwrap());
    assert!(holder.status.success());
    let r = report(&out);
    assert!(r.completed);
    let seat = r.remote_seat().expect("reliability.remote_seat");
    assert_eq!(seat.holder.as_deref(), Some("the-holder"), "{seat}");
    assert_eq!(seat.refused_claims, 1, "{seat}");
    assert_eq!(seat.ignored_foreign_commands, 200, "{seat}");
    assert_eq!(r.reliability.input_hygiene.plant_rejected_commands, 0);
    assert_eq!(spans(&r), 0);
    let z = column(&trace(&out).0, &trace(&out).1, "z");
    let lowest = z.iter().skip(1000).copied().fold(f64::INFINITY, f64::min);
    assert!(
        lowest > 0.95,
        "the intruder's zero thrust was flown: z fell to {lowest}"
    );
}

/// A client that snoops on every key of the run (the holder's Commands must not reach it, the
/// States do) and puts 100 zero-thrust Commands on `dfav/<run>/command` and 100 on
/// `dfav/<run>/command/guess`; prints "snooped C commands S states" (C: Commands not its own).
const RAW_INTRUDER: &str = r#"
import sys, time, zenoh
sys.path.insert(0, "python")
from dfav import wire
ep, run = sys.argv[1], sys.argv[2]
c = zenoh.Config()
c.insert_json5("mode", '"client"')
c.insert_json5("connect/endpoints", f'["{ep}"]')
c.insert_json5("scouting/multicast/enabled", "false")
s = zenoh.open(c)
seen = {"command": 0, "state": 0}
MINE = 10**9
def on(sample):
    k = str(sample.key_expr)
    if k.startswith(f"dfav/{run}/state"):
        seen["state"] += 1
    elif k.startswith(f"dfav/{run}/command"):
        b = sample.payload.to_bytes()
        if len(b) != wire.ctypes.sizeof(wire.Command) or wire.Command.from_buffer_copy(b).header.seq < MINE:
            seen["command"] += 1
sub = s.declare_subscriber(f"dfav/{run}/**", on)
time.sleep(0.3)
for k in (f"dfav/{run}/command", f"dfav/{run}/command/guess"):
    p = s.declare_publisher(k)
    for i in range(100):
        m = wire.Command()
        m.header.protocol = wire.PROTOCOL_VERSION
        m.header.seq = MINE + i
        p.put(bytes(m))
        time.sleep(0.001)
time.sleep(0.5)
print(f"snooped {seen['command']} commands {seen['state']} states", flush=True)
sub.undeclare()
s.close()
"#;
