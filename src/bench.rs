//! `dfav bench`: the transport floor, the full closed loop and lockstep throughput, side by side,
//! with cyclictest's OS wake-up jitter when it is installed.
//!
//! The floor is a chain with the same hops between the same number of processes as a run
//! (source -> relay -> relay -> source, i.e. plant -> supervisor -> controller -> plant), the same
//! payload types and wait strategy, paced at the same rate on absolute deadlines, with no physics.

use crate::stats::TimingStats;
use bus::process::TimingMode;
use bus::{clock, Bus, CommandMsg, ModeMsg, Role, StateMsg, WaitStrategy};
use clap::Args;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::time::Duration;

#[derive(Args, Clone, Debug)]
pub struct BenchArgs {
    /// Seconds per realtime measurement.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Rates of the realtime closed loop (Hz).
    #[arg(long, value_delimiter = ',', default_value = "1000,10000")]
    pub rates: Vec<f64>,
    /// Wait strategies to compare.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "event,spin-then-wait:50,busy-poll"
    )]
    pub waits: Vec<String>,
    /// Steps of the lockstep throughput run.
    #[arg(long, default_value_t = 20_000)]
    pub lockstep_steps: u64,
    /// Write the table as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Hidden helper: one process of the raw floor chain.
#[derive(Args, Clone, Debug)]
pub struct ChainArgs {
    #[arg(long)]
    pub run_id: String,
    /// source | relay-state | relay-mode
    #[arg(long)]
    pub role: String,
    #[arg(long, value_parser = WaitStrategy::parse, default_value = "event")]
    pub wait: WaitStrategy,
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    #[arg(long, default_value_t = 10000)]
    pub steps: u64,
}

pub fn chain_node(a: ChainArgs) -> Result<ExitCode, String> {
    let e = |e: bus::BusError| e.to_string();
    match a.role.as_str() {
        "relay-state" => {
            let bus = Bus::join(&a.run_id, Role::Supervisor).map_err(e)?;
            let rx = bus.state().and_then(|t| t.receiver(16)).map_err(e)?;
            let tx = bus.mode().and_then(|t| t.sender()).map_err(e)?;
            loop {
                let Some(s) = rx.recv_timeout(Duration::from_secs(5), a.wait).map_err(e)? else {
                    return Ok(ExitCode::SUCCESS);
                };
                let recv = clock::now_ns();
                let m = ModeMsg {
                    header: bus::Header::new(s.header.seq, clock::now_ns()),
                    state_stamp_ns: s.header.stamp_ns,
                    state_recv_ns: recv,
                    ..Default::default()
                };
                tx.send(&m).map_err(e)?;
                if s.is_terminal() {
                    return Ok(ExitCode::SUCCESS);
                }
            }
        }
        "relay-mode" => {
            let bus = Bus::join(&a.run_id, Role::Controller).map_err(e)?;
            let rx = bus.mode().and_then(|t| t.receiver(16)).map_err(e)?;
            let tx = bus.command().and_then(|t| t.sender()).map_err(e)?;
            loop {
                let Some(m) = rx.recv_timeout(Duration::from_secs(5), a.wait).map_err(e)? else {
                    return Ok(ExitCode::SUCCESS);
                };
                let recv = clock::now_ns();
                let c = CommandMsg::from_actuation(
                    m.header.seq,
                    &m,
                    recv,
                    clock::now_ns(),
                    &Default::default(),
                );
                tx.send(&c).map_err(e)?;
            }
        }
        "source" => {
            let bus = Bus::join(&a.run_id, Role::Plant).map_err(e)?;
            let tx = bus.state().and_then(|t| t.sender()).map_err(e)?;
            let rx = bus.command().and_then(|t| t.receiver(16)).map_err(e)?;
            let states = bus.state().map_err(e)?;
            let commands = bus.command().map_err(e)?;
            let t_wait = clock::now_ns() + 10_000_000_000;
            while (states.number_of_subscribers() < 1 || commands.number_of_publishers() < 1)
                && clock::now_ns() < t_wait
            {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(Duration::from_millis(50));
            tx.update_connections();
            let h_ns = (1e9 / a.rate) as u64;
            let t0 = clock::now_ns() + 2 * h_ns;
            let mut stats = TimingStats::new();
            let mut misses = 0u64;
            for k in 0..a.steps {
                let deadline = t0 + k * h_ns;
                clock::sleep_until(deadline);
                let woke = clock::now_ns();
                let mut s = StateMsg {
                    header: bus::Header::new(k, clock::now_ns()),
                    ..Default::default()
                };
                if k + 1 == a.steps {
                    s.flags |= bus::state_flags::TERMINAL;
                }
                tx.send(&s).map_err(e)?;
                let mut timing = bus::StepTiming {
                    wake_jitter_ns: woke as i64 - deadline as i64,
                    ..Default::default()
                };
                loop {
                    match rx.recv_until(deadline + h_ns, a.wait).map_err(e)? {
                        Some(c) if c.header.seq == k => {
                            let now = clock::now_ns();
                            timing.loop_ns = (now - s.header.stamp_ns) as i64;
                            timing.hop_state_ns = c.state_recv_ns as i64 - c.state_stamp_ns as i64;
                            timing.hop_mode_ns = c.mode_recv_ns as i64 - c.mode_stamp_ns as i64;
                            timing.hop_command_ns = (now - c.header.stamp_ns) as i64;
                            break;
                        }
                        Some(_) => continue,
                        None => {
                            misses += 1;
                            break;
                        }
                    }
                }
                stats.record(&timing);
            }
            let p: serde_json::Map<String, Value> = stats
                .percentiles()
                .into_iter()
                .map(|(k, v)| {
                    (
                        k.to_string(),
                        serde_json::to_value(v).unwrap_or(Value::Null),
                    )
                })
                .collect();
            println!("{}", json!({"latency_us": p, "deadline_misses": misses}));
            Ok(ExitCode::SUCCESS)
        }
        other => Err(format!("unknown chain role `{other}`")),
    }
}

fn raw_chain(wait: &str, rate: f64, duration: f64) -> Result<Value, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let run_id = format!(
        "bench{}-{}",
        std::process::id(),
        clock::now_ns() % 1_000_000
    );
    let steps = ((duration * rate) as u64).max(100).to_string();
    let common = |role: &str| -> Vec<String> {
        [
            "chain-node",
            "--run-id",
            &run_id,
            "--role",
            role,
            "--wait",
            wait,
            "--rate",
            &rate.to_string(),
            "--steps",
            &steps,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let mut relays = vec![];
    for role in ["relay-state", "relay-mode"] {
        relays.push(
            Command::new(&exe)
                .args(common(role))
                .stdout(Stdio::null())
                .spawn()
                .map_err(|e| e.to_string())?,
        );
    }
    let out = Command::new(&exe)
        .args(common("source"))
        .output()
        .map_err(|e| e.to_string())?;
    for mut r in relays {
        let _ = r.kill();
        let _ = r.wait();
    }
    bus::cleanup_all_dead_nodes();
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).map_err(|_| {
        format!(
            "raw chain ({wait}) failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn full_loop(mode: TimingMode, wait: &str, rate: f64, duration: f64) -> Result<Value, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let out = std::env::temp_dir().join(format!(
        "dfav-bench-{}-{}",
        std::process::id(),
        clock::now_ns() % 1_000_000
    ));
    let scenario = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join("hover-step.toml");
    let mut cmd = Command::new(&exe);
    cmd.args(["run"])
        .arg(&scenario)
        .args([
            "--no-bridge",
            "--mode",
            mode.name(),
            "--wait",
            wait,
            "--rate",
            &rate.to_string(),
            "--duration",
            &duration.to_string(),
            "--out",
        ])
        .arg(&out);
    let o = cmd.output().map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(out.join("report.json"))
        .map_err(|e| format!("full loop: {e}: {}", String::from_utf8_lossy(&o.stderr)))?;
    let _ = std::fs::remove_dir_all(&out);
    serde_json::from_str(&text).map_err(|e| e.to_string())
}

fn cyclictest(rate: f64, duration: f64) -> Option<Value> {
    let interval_us = (1e6 / rate).round() as u64;
    let loops = (duration * rate) as u64;
    let o = Command::new("cyclictest")
        .args(["-m", "-p80", "-q", "-D"])
        .arg(format!("{}", duration.ceil() as u64))
        .arg(format!("-i{interval_us}"))
        .arg(format!("-l{loops}"))
        .args(["-h", "20000"])
        .output()
        .ok()?;
    if !o.status.success() {
        return Some(json!({"error": String::from_utf8_lossy(&o.stderr).trim()}));
    }
    // Histogram lines: "bucket_us count"; summary lines start with '#'.
    let text = String::from_utf8_lossy(&o.stdout);
    let mut hist = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 100_000_000, 3).ok()?;
    let mut over = 0u64;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            over = rest
                .split_whitespace()
                .filter_map(|v| v.parse::<u64>().ok())
                .sum();
        }
        if line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        if let (Some(b), Some(c)) = (
            it.next().and_then(|v| v.parse::<u64>().ok()),
            it.next().and_then(|v| v.parse::<u64>().ok()),
        ) {
            if c > 0 {
                let _ = hist.record_n(b.max(1) * 1000, c);
            }
        }
    }
    let q = |p: f64| hist.value_at_quantile(p) as f64 / 1000.0;
    Some(
        json!({"count": hist.len(), "p50_us": q(0.5), "p99_us": q(0.99), "p99_9_us": q(0.999), "max_us": hist.max() as f64 / 1000.0, "overflows_over_20ms": over}),
    )
}

fn p(v: &Value, path: &[&str]) -> f64 {
    let mut cur = v;
    for k in path {
        cur = &cur[*k];
    }
    cur.as_f64().unwrap_or(f64::NAN)
}

pub fn bench(a: BenchArgs) -> Result<ExitCode, String> {
    let mut rows = vec![];
    println!(
        "dfav bench: {} s per realtime measurement (release build recommended)",
        a.duration
    );
    for &rate in &a.rates {
        let cyc = cyclictest(rate, a.duration.min(30.0));
        for wait in &a.waits {
            WaitStrategy::parse(wait)?;
            let floor = raw_chain(wait, rate, a.duration)?;
            let full = full_loop(TimingMode::Realtime, wait, rate, a.duration)?;
            let floor_p99 = p(&floor, &["latency_us", "closed_loop", "p99_us"]);
            let loop_p99 = p(&full, &["timing", "latency_us", "closed_loop", "p99_us"]);
            let jitter_p99 = p(&full, &["timing", "latency_us", "period_jitter", "p99_us"]);
            let cyc_p99 = cyc.as_ref().map(|c| p(c, &["p99_us"])).unwrap_or(f64::NAN);
            let row = json!({
                "rate_hz": rate, "wait": wait,
                "floor": floor, "loop_closed_p50_us": p(&full, &["timing", "latency_us", "closed_loop", "p50_us"]),
                "loop_closed_p99_us": loop_p99, "loop_closed_p99_9_us": p(&full, &["timing", "latency_us", "closed_loop", "p99_9_us"]),
                "loop_closed_max_us": p(&full, &["timing", "latency_us", "closed_loop", "max_us"]),
                "floor_closed_p50_us": p(&floor, &["latency_us", "closed_loop", "p50_us"]),
                "floor_closed_p99_us": floor_p99,
                "period_jitter_p99_us": jitter_p99,
                "deadline_misses": full["timing"]["deadline_misses"], "steps": full["steps"],
                "floor_deadline_misses": floor["deadline_misses"],
                "cyclictest": cyc,
                "ratio_loop_over_floor_p99": loop_p99 / floor_p99,
                "ratio_jitter_over_cyclictest_p99": jitter_p99 / cyc_p99,
            });
            println!(
                "  {rate:>6} Hz {wait:<18} loop p50/p99 {:>8.1}/{:>8.1} us  floor p50/p99 {:>8.1}/{:>8.1} us  loop/floor {:>5.2}  jitter p99 {:>8.1} us  cyclictest p99 {:>8.1} us  misses {} (floor {})",
                row["loop_closed_p50_us"].as_f64().unwrap_or(f64::NAN), loop_p99,
                row["floor_closed_p50_us"].as_f64().unwrap_or(f64::NAN), floor_p99,
                loop_p99 / floor_p99, jitter_p99, cyc_p99, row["deadline_misses"], row["floor_deadline_misses"]
            );
            rows.push(row);
        }
    }
    let mut lockstep = vec![];
    for wait in &a.waits {
        let duration = a.lockstep_steps as f64 / 1000.0;
        let r = full_loop(TimingMode::Lockstep, wait, 1000.0, duration)?;
        let sps = r["steps_per_second"].as_f64().unwrap_or(0.0);
        println!(
            "  lockstep {wait:<18} {sps:>10.0} steps/s ({} steps)",
            r["steps"]
        );
        lockstep.push(json!({"wait": wait, "steps_per_second": sps, "steps": r["steps"]}));
    }
    let table = json!({"realtime": rows, "lockstep": lockstep});
    if let Some(path) = &a.json {
        std::fs::write(
            path,
            serde_json::to_string_pretty(&table).unwrap_or_default(),
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}
