//! `dfav bench --remote`: the controller's seat over zenoh on loopback (docs/remote.md) at
//! 1 kHz realtime, beside the local loop and beside the floor, a raw zenoh round trip of the
//! same payloads (`dfav-gateway floor-ping` / `floor-echo`: State k and Mode k out, Command k
//! back, no iceoryx2, no controller), and beside cyclictest at the same rate (the machine's own
//! late wake-ups), measured in the same run. Each repeat runs the four in turn, in a rotating
//! order; the table shows medians, and where the loop's time goes (its hops on the sim side's
//! bus; the rest is the link and the remote side).

use super::args::BenchOptions;
use super::cyclictest::cyclictest_plain;
use super::error::BenchError;
use super::values::{med, num};
use bus::clock;
use dfav_report::Report;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

/// The loop's rate of this comparison.
const RATE: f64 = 1000.0;

fn free_endpoint() -> Result<String, BenchError> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(BenchError::Bind)?;
    let port = l.local_addr().map_err(BenchError::Endpoint)?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

fn scenario() -> PathBuf {
    super::launch::repo()
        .join("scenarios")
        .join("hover-step.toml")
}

fn tag() -> String {
    format!("{}-{}", std::process::id(), clock::now_ns() % 1_000_000_000)
}

/// `dfav run hover-step` realtime 1 kHz for `duration` s; with `endpoint`, its controller seat
/// served there and taken by a `dfav attach`, which flies the stock law in its zenoh callback.
/// The report.
fn loop_run(wait: &str, duration: f64, endpoint: Option<&str>) -> Result<Report, BenchError> {
    let exe = std::env::current_exe().map_err(BenchError::Executable)?;
    let t = tag();
    let out = std::env::temp_dir().join(format!("dfav-bench-remote-{t}"));
    let run_id = format!("benchremote{t}");
    let mut cmd = Command::new(&exe);
    cmd.arg("run")
        .arg(scenario())
        .args(["--no-bridge", "--mode", "realtime", "--wait", wait])
        .args([
            "--rate",
            &RATE.to_string(),
            "--duration",
            &duration.to_string(),
        ])
        .args(["--run-id", &run_id, "--json", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(ep) = endpoint {
        cmd.args(["--remote", "controller", "--zenoh-listen", ep]);
    }
    let run = cmd.spawn().map_err(|source| BenchError::Start {
        program: "dfav run".into(),
        source,
    })?;
    let mut attach = match endpoint {
        Some(ep) => Some(
            Command::new(&exe)
                .args([
                    "attach",
                    "controller",
                    "--zenoh-connect",
                    ep,
                    "--run-id",
                    &run_id,
                ])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|source| BenchError::Start {
                    program: "dfav attach".into(),
                    source,
                })?,
        ),
        None => None,
    };
    let o = run.wait_with_output().map_err(BenchError::Process)?;
    if let Some(a) = attach.as_mut() {
        end_within(a, Duration::from_secs(10));
    }
    let text = std::fs::read_to_string(out.join("report.json")).map_err(|source| {
        BenchError::NoReport {
            run: format!(
                "loop run ({})",
                if endpoint.is_some() {
                    "remote"
                } else {
                    "local"
                }
            ),
            source,
            stderr: String::from_utf8_lossy(&o.stderr).trim().to_string(),
        }
    })?;
    let _ = std::fs::remove_dir_all(&out);
    Report::parse(&text).map_err(BenchError::Report)
}

fn end_within(child: &mut Child, limit: Duration) {
    let t0 = Instant::now();
    while child.try_wait().ok().flatten().is_none() && t0.elapsed() < limit {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// The floor: `steps` paced round trips of the loop's payloads over zenoh on loopback.
fn floor_run(steps: u64, duration: f64) -> Result<Value, BenchError> {
    let gateway =
        dfav_run::children::built(dfav_run::children::GATEWAY).map_err(BenchError::Gateway)?;
    let ep = free_endpoint()?;
    let ping = Command::new(&gateway)
        .args([
            "floor-ping",
            "--zenoh-listen",
            &ep,
            "--rate",
            &RATE.to_string(),
        ])
        .args(["--steps", &steps.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| BenchError::Start {
            program: gateway.display().to_string(),
            source,
        })?;
    let mut echo = Command::new(&gateway)
        .args(["floor-echo", "--zenoh-connect", &ep])
        .args(["--seconds", &(duration + 40.0).to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| BenchError::Start {
            program: gateway.display().to_string(),
            source,
        })?;
    let o = ping.wait_with_output().map_err(BenchError::Process)?;
    end_within(&mut echo, Duration::ZERO);
    let echo_err = echo
        .stderr
        .take()
        .map(|mut e| {
            let mut text = String::new();
            let _ = std::io::Read::read_to_string(&mut e, &mut text);
            text
        })
        .unwrap_or_default();
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l).ok())
        .ok_or_else(|| BenchError::Floor {
            stderr: String::from_utf8_lossy(&o.stderr).trim().to_string(),
            echo: echo_err.trim().to_string(),
        })
}

/// One round: the local loop's report, the remote loop's report, the floor, cyclictest.
#[derive(Default)]
struct Round(Report, Report, Value, Value);

/// The comparison: `--repeat` rounds of the local loop, the loop over zenoh and the floor.
pub(super) fn bench_remote(a: &BenchOptions) -> Result<ExitCode, BenchError> {
    let wait = a.waits.first().cloned().unwrap_or_else(|| "event".into());
    let repeat = a.repeat.max(1);
    let steps = ((a.duration * RATE) as u64).max(100);
    println!(
        "dfav bench --remote: realtime {RATE} Hz, {} s each, {wait}, median of {repeat}; loopback, no placement",
        a.duration
    );
    let mut rows: Vec<Round> = vec![];
    for i in 0..repeat {
        let mut r = Round::default();
        for turn in 0..4 {
            match (turn + i) % 4 {
                0 => r.0 = loop_run(&wait, a.duration, None)?,
                1 => r.1 = loop_run(&wait, a.duration, Some(&free_endpoint()?))?,
                2 => r.2 = floor_run(steps, a.duration)?,
                _ => r.3 = cyclictest_plain(RATE, a.duration),
            }
        }
        rows.push(r);
    }
    let lat = |r: &Report, p: &str| r.latency("closed_loop", p);
    let m = |f: &dyn Fn(&Round) -> f64| med(&rows.iter().map(f).collect::<Vec<_>>());
    let hop = |r: &Report, name: &str| r.latency(name, "p50_us");
    // Where the closed loop's p50 goes, stage by stage, locally and over zenoh. On one host the
    // stamps share one clock, so the two hops that cross the link (Mode to the controller,
    // Command to the plant) carry it whole: the sim side's gateway callbacks and zenoh both ways.
    let stages = |side: fn(&Round) -> &Report| -> Vec<Value> {
        STAGES
            .iter()
            .map(|(name, _)| json!(m(&|r| hop(side(r), name))))
            .collect()
    };
    let cyclic_ok = rows.iter().all(|r| r.3["available"] == true);
    let figures = json!({
        "rate_hz": RATE,
        "duration_s": a.duration,
        "wait": wait,
        "repeat": repeat,
        "local": {
            "p50_us": m(&|r| lat(&r.0, "p50_us")),
            "p99_us": m(&|r| lat(&r.0, "p99_us")),
            "deadline_misses": m(&|r| r.0.timing.deadline_misses as f64),
        },
        "remote": {
            "p50_us": m(&|r| lat(&r.1, "p50_us")),
            "p99_us": m(&|r| lat(&r.1, "p99_us")),
            "deadline_misses": m(&|r| r.1.timing.deadline_misses as f64),
            "completed": rows.iter().all(|r| r.1.completed),
        },
        "stages_p50_us": {
            "names": STAGES.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
            "local": stages(|r| &r.0),
            "remote": stages(|r| &r.1),
        },
        "floor": {
            "p50_us": m(&|r| num(&r.2, &["p50_us"])),
            "p99_us": m(&|r| num(&r.2, &["p99_us"])),
            "misses": m(&|r| num(&r.2, &["misses"])),
        },
        "cyclictest": {
            "available": cyclic_ok,
            "p50_us": m(&|r| num(&r.3, &["p50_us"])),
            "p99_us": m(&|r| num(&r.3, &["p99_us"])),
            "late_wakeups": m(&|r| num(&r.3, &["over_one_period"])),
            "error": rows.iter().find_map(|r| r.3.get("error").cloned()),
        },
        "runs": rows.iter().map(|r| json!({
            "local": {"p50_us": lat(&r.0, "p50_us"), "p99_us": lat(&r.0, "p99_us"), "misses": r.0.timing.deadline_misses as f64},
            "remote": {"p50_us": lat(&r.1, "p50_us"), "p99_us": lat(&r.1, "p99_us"), "misses": r.1.timing.deadline_misses as f64},
            "floor": r.2,
            "cyclictest": {"p50_us": r.3["p50_us"], "p99_us": r.3["p99_us"], "late_wakeups": r.3["over_one_period"]},
        })).collect::<Vec<_>>(),
    });
    let ratio = |p: &str| num(&figures, &["remote", p]) / num(&figures, &["floor", p]);
    println!(
        "{:<28} {:>10} {:>10} {:>8}",
        "closed loop, 1 kHz", "p50 µs", "p99 µs", "misses"
    );
    for (name, key, misses) in [
        ("local (iceoryx2)", "local", "deadline_misses"),
        ("seat over zenoh (loopback)", "remote", "deadline_misses"),
        ("zenoh floor (raw round trip)", "floor", "misses"),
    ] {
        println!(
            "{name:<28} {:>10.1} {:>10.1} {:>8}",
            num(&figures, &[key, "p50_us"]),
            num(&figures, &[key, "p99_us"]),
            num(&figures, &[key, misses])
        );
    }
    if cyclic_ok {
        println!(
            "{:<28} {:>10.1} {:>10.1} {:>8}  (wake-up latency, late wake-ups)",
            "cyclictest (SCHED_OTHER)",
            num(&figures, &["cyclictest", "p50_us"]),
            num(&figures, &["cyclictest", "p99_us"]),
            num(&figures, &["cyclictest", "late_wakeups"])
        );
    } else {
        println!(
            "cyclictest: not available ({})",
            figures["cyclictest"]["error"].as_str().unwrap_or("?")
        );
    }
    print_stages(&figures);
    println!(
        "loop over zenoh / floor: p50 {:.2}, p99 {:.2} (target <= 1.3 each)",
        ratio("p50_us"),
        ratio("p99_us")
    );
    if wait != "busy-poll" {
        // Each event wake-up on the path costs about one local hop (docs/performance.md).
        println!(
            "  (waits: {wait}; `--waits busy-poll` measures the loop with pollers, as a bench with cores to spare runs it)"
        );
    }
    if let Some(path) = &a.json {
        write_json(path, &figures)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The closed loop's stages (report.json's names) and what each is, for the table.
const STAGES: [(&str, &str); 6] = [
    ("plant_compute", "plant compute"),
    ("hop_state_to_supervisor", "State to the supervisor"),
    ("supervisor_compute", "supervisor compute"),
    ("hop_mode_to_controller", "Mode to the controller"),
    ("controller_compute", "controller compute"),
    ("hop_command_to_plant", "Command to the plant"),
];

/// The p50 of each stage locally and over zenoh, and the two link legs against the floor.
fn print_stages(figures: &Value) {
    let at = |side: &str, i: usize| {
        figures["stages_p50_us"][side][i]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    println!("where the p50 goes        local µs   over zenoh µs");
    for (i, (_, label)) in STAGES.iter().enumerate() {
        println!(
            "  {label:<24} {:>8.1} {:>14.1}",
            at("local", i),
            at("remote", i)
        );
    }
    // Mode to the controller and Command to the plant are the legs that cross the link.
    let legs = at("remote", 3) + at("remote", 5);
    let floor = num(figures, &["floor", "p50_us"]);
    println!(
        "  the two link legs: {legs:.1} µs against the floor's round trip {floor:.1}: the gateway's callbacks and the remote side's law add {:.1}",
        legs - floor
    );
}

fn write_json(path: &Path, v: &Value) -> Result<(), BenchError> {
    let text = serde_json::to_string_pretty(v).map_err(BenchError::Json)?;
    std::fs::write(path, text).map_err(|source| BenchError::Write {
        path: path.to_path_buf(),
        source,
    })
}
