//! `dfav bench --remote`: the controller's seat over zenoh on loopback (docs/remote.md) at
//! 1 kHz realtime, beside the local loop and beside the floor, a raw zenoh round trip of the
//! same payloads (`dfav-gateway floor-ping` / `floor-echo`: State k and Mode k out, Command k
//! back, no iceoryx2, no controller), measured in the same run. Each repeat runs the three in
//! turn, in a rotating order; the table shows medians.

use super::args::BenchArgs;
use super::values::{med, num};
use bus::clock;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

/// The loop's rate of this comparison.
const RATE: f64 = 1000.0;

fn free_endpoint() -> Result<String, String> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| format!("bind: {e}"))?;
    let port = l.local_addr().map_err(|e| e.to_string())?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

fn bin(name: &str) -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    Ok(exe.with_file_name(name))
}

fn scenario() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join("hover-step.toml")
}

fn tag() -> String {
    format!("{}-{}", std::process::id(), clock::now_ns() % 1_000_000_000)
}

/// `dfav run hover-step` realtime 1 kHz for `duration` s; with `endpoint`, its controller seat
/// served there and taken by a `dfav attach` in a domain of its own. The report.
fn loop_run(wait: &str, duration: f64, endpoint: Option<&str>) -> Result<Value, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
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
    let run = cmd.spawn().map_err(|e| format!("dfav run: {e}"))?;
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
                .args([
                    "--domain",
                    &format!("b{}", clock::now_ns() % 1_000_000_000),
                    "--wait",
                    wait,
                ])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| format!("dfav attach: {e}"))?,
        ),
        None => None,
    };
    let o = run.wait_with_output().map_err(|e| e.to_string())?;
    if let Some(a) = attach.as_mut() {
        end_within(a, Duration::from_secs(10));
    }
    let text = std::fs::read_to_string(out.join("report.json")).map_err(|e| {
        format!(
            "loop run ({}): {e}: {}",
            if endpoint.is_some() {
                "remote"
            } else {
                "local"
            },
            String::from_utf8_lossy(&o.stderr).trim()
        )
    })?;
    let _ = std::fs::remove_dir_all(&out);
    serde_json::from_str(&text).map_err(|e| e.to_string())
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
fn floor_run(steps: u64, duration: f64) -> Result<Value, String> {
    let gateway = bin("dfav-gateway")?;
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
        .map_err(|e| format!("{}: {e}", gateway.display()))?;
    let mut echo = Command::new(&gateway)
        .args(["floor-echo", "--zenoh-connect", &ep])
        .args(["--seconds", &(duration + 40.0).to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("{}: {e}", gateway.display()))?;
    let o = ping.wait_with_output().map_err(|e| e.to_string())?;
    end_within(&mut echo, Duration::ZERO);
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l).ok())
        .ok_or_else(|| format!("floor: {}", String::from_utf8_lossy(&o.stderr).trim()))
}

/// The comparison: `--repeat` rounds of the local loop, the loop over zenoh and the floor.
pub(super) fn bench_remote(a: &BenchArgs) -> Result<ExitCode, String> {
    let wait = a.waits.first().cloned().unwrap_or_else(|| "event".into());
    let repeat = a.repeat.max(1);
    let steps = ((a.duration * RATE) as u64).max(100);
    println!(
        "dfav bench --remote: realtime {RATE} Hz, {} s each, {wait}, median of {repeat}; loopback, no placement",
        a.duration
    );
    let mut rows: Vec<(Value, Value, Value)> = vec![];
    for i in 0..repeat {
        let mut local = Value::Null;
        let mut remote = Value::Null;
        let mut floor = Value::Null;
        for turn in 0..3 {
            match (turn + i) % 3 {
                0 => local = loop_run(&wait, a.duration, None)?,
                1 => remote = loop_run(&wait, a.duration, Some(&free_endpoint()?))?,
                _ => floor = floor_run(steps, a.duration)?,
            }
        }
        rows.push((local, remote, floor));
    }
    let lat = |r: &Value, p: &str| num(r, &["timing", "latency_us", "closed_loop", p]);
    let m =
        |f: &dyn Fn(&(Value, Value, Value)) -> f64| med(&rows.iter().map(f).collect::<Vec<_>>());
    let figures = json!({
        "rate_hz": RATE,
        "duration_s": a.duration,
        "wait": wait,
        "repeat": repeat,
        "local": {
            "p50_us": m(&|r| lat(&r.0, "p50_us")),
            "p99_us": m(&|r| lat(&r.0, "p99_us")),
            "deadline_misses": m(&|r| num(&r.0, &["timing", "deadline_misses"])),
        },
        "remote": {
            "p50_us": m(&|r| lat(&r.1, "p50_us")),
            "p99_us": m(&|r| lat(&r.1, "p99_us")),
            "deadline_misses": m(&|r| num(&r.1, &["timing", "deadline_misses"])),
            "completed": rows.iter().all(|r| r.1["completed"] == true),
        },
        "floor": {
            "p50_us": m(&|r| num(&r.2, &["p50_us"])),
            "p99_us": m(&|r| num(&r.2, &["p99_us"])),
            "misses": m(&|r| num(&r.2, &["misses"])),
        },
        "runs": rows.iter().map(|r| json!({
            "local": {"p50_us": lat(&r.0, "p50_us"), "p99_us": lat(&r.0, "p99_us"), "misses": num(&r.0, &["timing", "deadline_misses"])},
            "remote": {"p50_us": lat(&r.1, "p50_us"), "p99_us": lat(&r.1, "p99_us"), "misses": num(&r.1, &["timing", "deadline_misses"])},
            "floor": r.2,
        })).collect::<Vec<_>>(),
    });
    let ratio = num(&figures, &["remote", "p99_us"]) / num(&figures, &["floor", "p99_us"]);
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
    println!("loop over zenoh / floor, p99: {ratio:.2} (target <= 1.3)");
    if let Some(path) = &a.json {
        write_json(path, &figures)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn write_json(path: &Path, v: &Value) -> Result<(), String> {
    let text = serde_json::to_string_pretty(v).map_err(|e| e.to_string())?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}
