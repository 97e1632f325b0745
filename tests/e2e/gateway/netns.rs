//! The remote seat over a real network link (issue 32: "loopback is not a link"): the sim side
//! in one network namespace, `dfav attach` in another, joined by the link of scripts/netns.sh
//! with delay, jitter and loss on it (docs/remote.md, "Between two network namespaces").
//!
//! Each test makes its own pair (names and addresses from the test process's pid and a
//! counter, so tests running at once never share one) and removes it when it ends, passed or
//! failed (`Pair`'s Drop). The endpoint is not loopback, so the sim side authenticates who
//! connects, as a user must: user and password (zenoh's usrpwd), files made by the test.
//!
//! The link is a veth pair with tc netem where the kernel has the netem qdisc, else the
//! script's emulated link (a TUN device in each namespace, dfav-linkem carrying the packets
//! with the same delay, jitter and loss); `DFAV_NETNS_LINK=veth|emulated` forces one. A
//! machine where none can run (not root, no `ip` or `tc`, `veth` forced on a kernel without
//! netem) fails these tests with the script's reason: they never pass without running.
//!
//! Nothing here asserts wall-clock time but "latency ≥ the injected delay", which the link
//! guarantees (neither netem nor dfav-linkem sends a packet before its time).

use crate::common::*;
use dfav_report::{FailsafeCause, Report};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

fn script() -> PathBuf {
    repo().join("scripts/netns.sh")
}

fn said(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `scripts/netns.sh ARGS`, or the test fails with what the script said.
fn netns(args: &[&str]) -> String {
    let o = Command::new(script())
        .args(args)
        .output()
        .expect("scripts/netns.sh runs");
    assert!(
        o.status.success(),
        "scripts/netns.sh {}: exit {}: {}",
        args.join(" "),
        o.status,
        said(&o)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

static PAIRS: AtomicU32 = AtomicU32::new(0);

/// Two namespaces joined by a link (scripts/netns.sh up), removed on drop.
struct Pair {
    name: String,
    a: String,
    addr_a: String,
    b: String,
    link: String,
}

impl Pair {
    fn up() -> Pair {
        let pid = std::process::id();
        let n = PAIRS.fetch_add(1, Ordering::Relaxed);
        let name = format!("t{pid}x{n}");
        let net = format!("10.{}.{}", 100 + (pid / 256 + n) % 100, pid % 256);
        let link = std::env::var("DFAV_NETNS_LINK").unwrap_or_else(|_| "auto".into());
        let out = netns(&["up", &name, "--net", &net, "--link", &link]);
        let f: Vec<&str> = out.split_whitespace().collect();
        assert_eq!(f.len(), 5, "scripts/netns.sh up printed {out:?}");
        eprintln!(
            "netns: {} ({}) <-> {} ({}), link {}",
            f[0], f[1], f[2], f[3], f[4]
        );
        Pair {
            name,
            a: f[0].into(),
            addr_a: f[1].into(),
            b: f[2].into(),
            link: f[4].into(),
        }
    }

    /// Delay ± jitter and loss on both directions (scripts/netns.sh netem).
    fn netem(&self, delay: &str, jitter: &str, loss: &str) {
        netns(&["netem", &self.name, delay, jitter, loss]);
        eprintln!(
            "netns {}: {} link, each way delay {delay} jitter {jitter} loss {loss}",
            self.name, self.link
        );
    }

    fn endpoint(&self) -> String {
        // The namespaces are the test's own: a fixed port cannot collide.
        format!("tcp/{}:7447", self.addr_a)
    }

    /// `dfav` inside namespace `ns`.
    fn dfav(ns: &str) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns, env!("CARGO_BIN_EXE_dfav")]);
        c
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        let o = Command::new(script()).args(["down", &self.name]).output();
        match o {
            Ok(o) if o.status.success() => {}
            other => eprintln!("scripts/netns.sh down {}: {other:?}", self.name),
        }
    }
}

/// The user/password files: the sim side's dictionary and configuration, the seat's.
fn credentials(dir: &Path) -> (PathBuf, PathBuf) {
    let users = dir.join("users.txt");
    std::fs::write(&users, "board:b0ard-pw\n").unwrap();
    let sim = dir.join("sim.json5");
    std::fs::write(
        &sim,
        format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    )
    .unwrap();
    let board = dir.join("board.json5");
    std::fs::write(
        &board,
        "{ transport: { auth: { usrpwd: { user: \"board\", password: \"b0ard-pw\" } } } }",
    )
    .unwrap();
    (sim, board)
}

/// A child killed (SIGKILL) and reaped if the test lets go of it before it ended: a failing
/// assertion never leaves a `dfav run` or `dfav attach` behind in a namespace being removed.
struct Running(Option<Child>);

impl Running {
    /// Wait for the child, killing it once it outlives `limit` (then fail naming `what`).
    fn output(mut self, limit: Duration, what: &str) -> Output {
        let child = self.0.take().expect("a child");
        let pid = child.id();
        let t0 = Instant::now();
        let watchdog = std::thread::spawn(move || {
            while t0.elapsed() < limit {
                std::thread::sleep(Duration::from_millis(100));
                if !Path::new(&format!("/proc/{pid}")).exists() {
                    return;
                }
            }
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
        });
        let o = child.wait_with_output().expect("wait");
        let _ = watchdog.join();
        assert!(
            t0.elapsed() < limit,
            "{what} did not end within {limit:?}: {}",
            said(&o)
        );
        o
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The run `args` with the sim side in namespace a and `dfav attach` in namespace b, over the
/// pair's link, authenticated; both must exit 0. The run's report.
fn over_the_link(pair: &Pair, out: &Path, id: &str, args: &[&str]) -> Report {
    let (sim, board) = credentials(out);
    let ep = pair.endpoint();
    let run = Pair::dfav(&pair.a)
        .arg("run")
        .args(args)
        .args([
            "--no-bridge",
            "--remote",
            "controller",
            "--zenoh-listen",
            &ep,
        ])
        .arg("--zenoh-config")
        .arg(&sim)
        .args(["--run-id", id, "--out"])
        .arg(out.join("run"))
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map(|c| Running(Some(c)))
        .expect("dfav run starts");
    let attach = Pair::dfav(&pair.b)
        .args([
            "attach",
            "controller",
            "--zenoh-connect",
            &ep,
            "--run-id",
            id,
        ])
        .args(["--timeout", "60", "--zenoh-config"])
        .arg(&board)
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map(|c| Running(Some(c)))
        .expect("dfav attach starts");
    let o = run.output(Duration::from_secs(300), "the run in namespace a");
    let a = attach.output(Duration::from_secs(60), "dfav attach in namespace b");
    assert!(
        o.status.success(),
        "dfav run over the link: {}\n{}\nattach: {}",
        o.status,
        said(&o),
        said(&a)
    );
    assert!(
        a.status.success(),
        "dfav attach: {}\n{}",
        a.status,
        said(&a)
    );
    assert_no_processes_of(id);
    report(&out.join("run"))
}

/// Lockstep hover-step for `seconds` over the link (with `netem` on it, if any) and locally:
/// trace.csv byte for byte.
fn lockstep_is_byte_identical(test: &str, seconds: &str, netem: Option<(&str, &str, &str)>) {
    let pair = Pair::up();
    if let Some((d, j, l)) = netem {
        pair.netem(d, j, l);
    }
    let out = out_dir(test);
    let args = [&scenario("hover-step.toml"), "--duration", seconds];
    let local = out.join("local");
    run_ok(&local, &[args[0], args[1], args[2], "--no-bridge"]);
    let id = format!("{test}-{}", std::process::id());
    let r = over_the_link(&pair, &out, &id, &args);
    assert!(r.completed, "{}", r.reliability);
    assert!(r.reliability.failsafe.spans.is_empty(), "{}", r.reliability);
    let a = std::fs::read(local.join("trace.csv")).unwrap();
    let b = std::fs::read(out.join("run/trace.csv")).unwrap();
    assert!(a.len() > 1000, "a real trace");
    assert!(
        a == b,
        "trace.csv differs between the local run and the run over the {} link",
        pair.link
    );
}

#[test]
fn lockstep_over_a_link_between_namespaces_is_byte_identical_to_a_local_run() {
    let _one = realtime_slot();
    lockstep_is_byte_identical("netns_lockstep", "5", None);
}

/// 1 ms ± 0.2 ms each way and 1 % loss: zenoh is on TCP, so a lost segment is a retransmission,
/// a slower step, never a different one.
#[test]
fn lockstep_with_delay_jitter_and_loss_is_byte_identical_to_a_local_run() {
    let _one = realtime_slot();
    lockstep_is_byte_identical("netns_lockstep_netem", "3", Some(("1ms", "0.2ms", "1%")));
}

/// Realtime 1 kHz over the link with `delay_us` each way: the report and its closed loop.
fn realtime(test: &str, delay_us: u32) -> Report {
    let pair = Pair::up();
    pair.netem(&format!("{delay_us}us"), "0us", "0%");
    let out = out_dir(test);
    let id = format!("{test}-{}", std::process::id());
    let hover = scenario("hover-step.toml");
    let r = over_the_link(
        &pair,
        &out,
        &id,
        &[
            &hover,
            "--mode",
            "realtime",
            "--rate",
            "1000",
            "--duration",
            "3",
        ],
    );
    assert_eq!(r.timing_mode, "realtime");
    assert!(r.completed, "{}", r.reliability);
    // Every process healthy to the end, whatever the link did to the Commands (docs/remote.md:
    // a slow link is a silent controller, not a dead one).
    assert!(r.reliability.failures.is_empty(), "{}", r.reliability);
    r
}

/// The closed loop (State k out → Command k in) of every Command the plant took on time
/// crossed the link twice: none is faster than the round trip.
fn assert_closed_loop_at_least(r: &Report, round_trip_us: f64) {
    let lat = &r.timing.latency_us["closed_loop"];
    if lat.count > 0 {
        assert!(
            lat.p50_us >= round_trip_us,
            "closed loop p50 {} µs < the link's round trip {round_trip_us} µs: {lat}",
            lat.p50_us
        );
    }
}

/// What a failsafe over a slow link may be (docs/remote.md, "Semantics": a slow link is a silent
/// controller): only the watchdog's, after `failsafe_ms` of silence, never a dead controller's.
fn assert_failsafe_only_from_silence(r: &Report) {
    let w = &r.reliability.watchdog;
    for span in &r.reliability.failsafe.spans {
        assert_eq!(
            span.causes,
            [FailsafeCause::ChainSilent],
            "{}",
            r.reliability
        );
        assert!(
            w.longest_silence_ms >= w.failsafe_ms,
            "a failsafe without failsafe_ms of silence: {w:?}"
        );
    }
}

/// 0.3 ms each way at 1 kHz: a round trip of 0.6 ms, within the period. Every Command the plant
/// took on time crossed the link twice, so the closed loop is no shorter than 0.6 ms; what
/// missed the deadline was held and counted at the plant, as locally (docs/remote.md,
/// "Semantics"). How many miss is the machine's business (the figures are in
/// docs/performance.md), not this test's: on a loaded 2-core VM the link's own cost can push
/// most round trips past the period, so neither the count of on-time Commands nor the misses
/// are asserted, only printed.
#[test]
fn realtime_with_a_delay_within_the_period_shows_the_round_trip_in_the_closed_loop() {
    let _one = realtime_slot();
    let r = realtime("netns_realtime_300us", 300);
    let t = &r.timing;
    eprintln!(
        "netns_realtime_300us: closed loop {}; {} deadline misses, {} held steps, {} late Commands, {} failsafe spans",
        t.latency_us["closed_loop"],
        t.deadline_misses,
        t.held_steps,
        t.late_commands,
        r.reliability.failsafe.spans.len()
    );
    assert_closed_loop_at_least(&r, 600.0);
    assert!(
        t.held_steps >= t.deadline_misses,
        "every missed deadline is a held step: {t:?}"
    );
    assert_failsafe_only_from_silence(&r);
}

/// 2 ms each way at 1 kHz: every round trip (≥ 4 ms) is longer than the period, so no Command
/// can be on time when the plant keeps its deadlines. docs/remote.md, "A slow link": the plant
/// holds the last Command (deadline misses, held steps) and then flies its failsafe as for a
/// silent controller (cause "chain silent", from `watchdog.failsafe_ms` = 200 ms of silence),
/// every process alive to the end. A Command the plant still takes (after the plant itself
/// stalled, it catches up with Commands already there: docs/performance.md, "After a stall")
/// came over the link too: its closed loop is no shorter than the round trip.
#[test]
fn realtime_with_a_delay_longer_than_the_period_holds_then_flies_the_failsafe() {
    let _one = realtime_slot();
    let r = realtime("netns_realtime_2ms", 2000);
    assert_closed_loop_at_least(&r, 4000.0);
    let t = &r.timing;
    assert!(t.deadline_misses > 0 && t.held_steps > 0, "{t:?}");
    assert!(
        t.late_commands > 0,
        "the late Commands came, and were discarded: {t:?}"
    );
    let w = &r.reliability.watchdog;
    assert!(
        w.longest_silence_ms >= w.failsafe_ms,
        "a silence of at least failsafe_ms: {w:?}"
    );
    let spans = &r.reliability.failsafe.spans;
    assert!(!spans.is_empty(), "the failsafe flew: {}", r.reliability);
    assert_failsafe_only_from_silence(&r);
    // The failsafe comes after the hold: not before failsafe_ms of silence, 200 steps at 1 kHz
    // (step 0 is the first silent one, so step 199 the 200th: docs/faults.md).
    assert!(spans[0].from_step >= 199, "{spans:?}");
}

/// A test that fails with its pair up leaves nothing behind: the namespaces and the pair's
/// dfav-linkem go as the panic unwinds (`Pair`'s Drop runs `scripts/netns.sh down`).
#[test]
fn a_failing_test_leaves_no_namespace_behind() {
    let mut name = String::new();
    let failed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let pair = Pair::up();
        name = pair.name.clone();
        panic!("(expected) a test failing with its pair {} up", pair.name);
    }));
    assert!(failed.is_err() && !name.is_empty());
    let left = netns(&["list"]);
    assert!(
        !left.contains(&format!("dfav-{name}-")),
        "namespaces of {name} left: {left}"
    );
    let linkem = processes_with(&format!("dfav-{name}-a"));
    assert!(linkem.is_empty(), "left running: {linkem:?}");
}

/// The script refuses, exit 3 with the reason, where it cannot work: here `ip` and `tc` not on
/// PATH (what a test sees on a machine without iproute2, and why it then fails).
#[test]
fn the_script_says_what_is_missing() {
    let o = Command::new("/bin/bash")
        .arg(script())
        .args(["up", "nothing_made"])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", said(&o));
    assert!(said(&o).contains("`ip` is not on PATH"), "{}", said(&o));
}
