//! `dfav bench`: the transport floor, the full closed loop and lockstep throughput, side by side,
//! with cyclictest's OS wake-up jitter at the same rate, peak RSS per process and whether each
//! real-time option (pinning, SCHED_FIFO, mlockall) took effect.
//!
//! The floor is a chain with the same hops between the same number of processes as a run
//! (source -> relay -> relay -> source, i.e. plant -> supervisor -> controller -> plant), the same
//! services and subscribers (the Mode relay, like the controller, also reads State k), the same
//! payload types, wait strategy, placement and real-time options, paced at the same rate on
//! absolute deadlines, with no physics. Every figure is the median of `--repeat` runs; each floor
//! run is paired with a loop run, the two taking turns to go first.

use crate::stats::{median, TimingStats};
use bus::process::{OptionOutcome, RtOptions, TimingMode};
use bus::{clock, Bus, CommandMsg, ModeMsg, Role, StateMsg, WaitStrategy};
use clap::Args;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::PathBuf;
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Args, Clone, Debug)]
pub struct BenchArgs {
    /// Seconds per realtime measurement of the matrix (rates x wait strategies).
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Seconds of the long realtime 1 kHz run of the first wait strategy, with a cyclictest of
    /// the same length right before it: the 1 kHz jitter and miss targets are judged on it
    /// (0 skips it, and they are judged on the matrix's shorter runs).
    #[arg(long, default_value_t = 60.0)]
    pub long_duration: f64,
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
    /// Steps of each lockstep throughput run.
    #[arg(long, default_value_t = 20_000)]
    pub lockstep_steps: u64,
    /// Repeat each measurement this many times, the floor and the loop taking turns to go
    /// first; the table shows medians.
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// CPU placement: `auto` (per wait strategy, see README "Performance"), `none`, or a fixed
    /// `plant=0,supervisor=1,controller=1` for every strategy.
    #[arg(long, default_value = "auto")]
    pub placement: String,
    /// SCHED_FIFO priority of the loop processes and of cyclictest (0: none). Not applied to
    /// busy-poll, whose pollers would starve the launcher's recorder.
    #[arg(long, default_value_t = 80)]
    pub fifo: i32,
    /// Do not lock memory (mlockall) in the loop processes and cyclictest.
    #[arg(long)]
    pub no_mlock: bool,
    /// CPU idle PM QoS held during every realtime measurement (loop, raw chain and cyclictest
    /// alike): `auto` = keep the cores the loop is pinned to out of halt, `off`, `all` (every
    /// core, /dev/cpu_dma_latency 0: cyclictest's own default), or cores such as `1`.
    #[arg(long, value_name = "auto|off|all|CORES", default_value = "auto", value_parser = crate::pmqos::parse_pm_qos)]
    pub pm_qos: crate::pmqos::PmQos,
    /// Seconds of the memory run (realtime 1 kHz, event, with the viewer-bridge saving a
    /// recording); 0 skips it.
    #[arg(long, default_value_t = 60.0)]
    pub memory_duration: f64,
    /// Give the raw chain the recorder's reads too: the source republishes each step on the log
    /// services once it has Command k, as the plant does, and an observer process on the
    /// launcher's core polls them as `dfav run`'s recorder does (every 1 ms, never listening).
    /// The floor is then the chain with a run's fan-out, and loop/floor what the three processes'
    /// own work adds; without it (the default) the floor is the bare three-process chain.
    #[arg(long)]
    pub floor_observer: bool,
    /// Write the whole table as JSON to this file.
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
    /// Pacing rate (Hz) of the source; ignored with --lockstep.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    #[arg(long, default_value_t = 10000)]
    pub steps: u64,
    /// Unpaced: the source sends State k+1 as soon as Command k arrives.
    #[arg(long)]
    pub lockstep: bool,
    /// Source: republish each step on the log services once Command k is in (as the plant).
    #[arg(long)]
    pub log: bool,
    #[command(flatten)]
    pub rt: RtOptions,
}

fn outcome_json(o: &OptionOutcome) -> Value {
    json!({"option": o.option, "applied": o.applied, "detail": o.detail})
}

/// Apply the chain node's real-time options with the same code the dfav processes use.
fn apply_chain_options(a: &ChainArgs) -> Vec<Value> {
    a.rt.apply().iter().map(outcome_json).collect()
}

pub fn chain_node(a: ChainArgs) -> Result<ExitCode, String> {
    let e = |e: bus::BusError| e.to_string();
    let options = apply_chain_options(&a);
    let silence = Duration::from_secs(5);
    match a.role.as_str() {
        "relay-state" => {
            let bus = Bus::join(&a.run_id, Role::Supervisor).map_err(e)?;
            let rx = bus.state().and_then(|t| t.receiver(16)).map_err(e)?;
            let tx = bus.mode().and_then(|t| t.sender()).map_err(e)?;
            while let Some(s) =
                relay_recv(|t| rx.recv_timeout(t, a.wait), &a, silence).map_err(e)?
            {
                let recv = clock::now_ns();
                let m = ModeMsg {
                    header: bus::Header::new(s.header.seq, clock::now_ns()),
                    state_stamp_ns: s.header.stamp_ns,
                    state_recv_ns: recv,
                    ..Default::default()
                };
                tx.send(&m).map_err(e)?;
                if s.is_terminal() {
                    break;
                }
            }
            println!("{}", json!({"role": a.role, "options": options}));
            Ok(ExitCode::SUCCESS)
        }
        "relay-mode" => {
            let bus = Bus::join(&a.run_id, Role::Controller).map_err(e)?;
            let rx = bus.mode().and_then(|t| t.receiver(16)).map_err(e)?;
            let tx = bus.command().and_then(|t| t.sender()).map_err(e)?;
            // As the controller, it also subscribes to State and reads State k once Mode k is
            // in: the loop's State service delivers to two subscribers, and so does the chain's.
            let states = bus.state().and_then(|t| t.receiver_polled(16)).map_err(e)?;
            // As the controller: busy-poll keeps the core's round-robin in the chain's order.
            let mut order = bus::yield_order::YieldOrder::new(a.wait);
            let period_ns = (!a.lockstep).then_some((1e9 / a.rate) as u64);
            while let Some(m) =
                relay_recv(|t| rx.recv_timeout(t, a.wait), &a, silence).map_err(e)?
            {
                let recv = clock::now_ns();
                while let Some(state) = states.try_recv().map_err(e)? {
                    if state.header.seq >= m.header.seq {
                        break;
                    }
                }
                let mut c = CommandMsg::from_actuation(
                    m.header.seq,
                    &m,
                    recv,
                    clock::now_ns(),
                    &Default::default(),
                );
                c.steps_out_of_order = order.steps_out_of_order;
                c.order_redraws = order.redraws;
                tx.send(&c).map_err(e)?;
                if m.header.seq + 1 >= a.steps {
                    break;
                }
                order.after_command(m.state_stamp_ns, rx.last_empty_poll_ns(), period_ns);
            }
            println!("{}", json!({"role": a.role, "options": options}));
            Ok(ExitCode::SUCCESS)
        }
        "source" => chain_source(&a, options),
        "observer" => chain_observer(&a, options),
        other => Err(format!("unknown chain role `{other}`")),
    }
}

/// A relay's wait for its next message, in the slices of the process it stands for
/// (`bus::process::peer_wait_slice` with the default `--lockstep-timeout-ms`), so that its timers
/// are the loop's; None after `silence` without a message.
fn relay_recv<T>(
    recv_timeout: impl Fn(Duration) -> Result<Option<T>, bus::BusError>,
    a: &ChainArgs,
    silence: Duration,
) -> Result<Option<T>, bus::BusError> {
    let mode = if a.lockstep {
        TimingMode::Lockstep
    } else {
        TimingMode::Realtime
    };
    let slice = bus::process::peer_wait_slice(mode, bus::process::DEFAULT_LOCKSTEP_TIMEOUT_MS);
    let give_up = clock::now_ns() + silence.as_nanos() as u64;
    loop {
        if let Some(v) = recv_timeout(slice)? {
            return Ok(Some(v));
        }
        if clock::now_ns() >= give_up {
            return Ok(None);
        }
    }
}

/// The recorder's reads without the recorder: polls the log services (State, Mode and Command,
/// republished by the source with `--log`) as `dfav run`'s recorder does (every 1 ms when idle,
/// never listening). Ends with the terminal State, or after 5 s of silence.
fn chain_observer(a: &ChainArgs, options: Vec<Value>) -> Result<ExitCode, String> {
    let e = |e: bus::BusError| e.to_string();
    let bus = Bus::join(&a.run_id, Role::Recorder).map_err(e)?;
    let buffer = bus::SUBSCRIBER_BUFFER;
    let states = bus
        .log_state()
        .and_then(|t| t.receiver_polled(buffer))
        .map_err(e)?;
    let modes = bus
        .log_mode()
        .and_then(|t| t.receiver_polled(buffer))
        .map_err(e)?;
    let commands = bus
        .log_command()
        .and_then(|t| t.receiver_polled(buffer))
        .map_err(e)?;
    let (mut read, mut last_seen) = (0u64, clock::now_ns());
    // After the terminal State: until its Command (the chain's last message), or 1 s.
    let mut terminal: Option<(u64, u64)> = None;
    loop {
        let mut last_command = None;
        let got = states
            .drain(|s| {
                if s.is_terminal() {
                    terminal = Some((s.header.seq, clock::now_ns()));
                }
            })
            .map_err(e)?
            + modes.drain(|_| {}).map_err(e)?
            + commands
                .drain(|c| last_command = Some(c.header.seq))
                .map_err(e)?;
        read += got;
        let now = clock::now_ns();
        match terminal {
            Some((k, _)) if last_command == Some(k) => break,
            Some((_, at)) if now - at > 1_000_000_000 => break,
            _ => {}
        }
        if got > 0 {
            last_seen = now;
        } else if now - last_seen > 5_000_000_000 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    println!(
        "{}",
        json!({"role": a.role, "options": options, "read": read})
    );
    Ok(ExitCode::SUCCESS)
}

fn chain_source(a: &ChainArgs, options: Vec<Value>) -> Result<ExitCode, String> {
    let e = |e: bus::BusError| e.to_string();
    let bus = Bus::join(&a.run_id, Role::Plant).map_err(e)?;
    let tx = bus.state().and_then(|t| t.sender()).map_err(e)?;
    let rx = bus.command().and_then(|t| t.receiver(16)).map_err(e)?;
    let states = bus.state().map_err(e)?;
    let commands = bus.command().map_err(e)?;
    let log = if a.log {
        Some(bus::StepLog::new(&bus).map_err(e)?)
    } else {
        None
    };
    let t_wait = clock::now_ns() + 10_000_000_000;
    while (states.number_of_subscribers() < 2 || commands.number_of_publishers() < 1)
        && clock::now_ns() < t_wait
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(50));
    tx.update_connections();
    if let Some(log) = &log {
        log.update_connections();
    }
    let h_ns = (1e9 / a.rate) as u64;
    // Paced as the plant (pacing::StepClock): the kernel's tick where the chain is idle.
    let t0 = clock::first_realtime_deadline(h_ns);
    let mut stats = TimingStats::new();
    let mut misses = 0u64;
    let mut received = 0u64;
    // The Mode relay's busy-poll order watch (bus::yield_order), as of the last Command.
    let mut order = (0u64, 0u64);
    let started = clock::now_ns();
    for k in 0..a.steps {
        let deadline = t0 + k * h_ns;
        let mut timing = bus::StepTiming::default();
        if !a.lockstep {
            clock::wait_until(deadline, a.wait);
            timing.wake_jitter_ns = clock::now_ns() as i64 - deadline as i64;
        }
        let mut s = StateMsg {
            header: bus::Header::new(k, clock::now_ns()),
            ..Default::default()
        };
        if k + 1 == a.steps {
            s.flags |= bus::state_flags::TERMINAL;
        }
        tx.send(&s).map_err(e)?;
        let mut command = None;
        loop {
            let got = if a.lockstep {
                rx.recv_timeout(Duration::from_secs(1), a.wait)
            } else {
                // As the plant: until the next deadline, or one period after State k went
                // out if that is later (catching up after a stall).
                rx.recv_until((deadline + h_ns).max(s.header.stamp_ns + h_ns), a.wait)
            }
            .map_err(e)?;
            match got {
                Some(c) if c.header.seq == k => {
                    let now = clock::now_ns();
                    received += 1;
                    timing.loop_ns = (now - s.header.stamp_ns) as i64;
                    timing.hop_state_ns = c.state_recv_ns as i64 - c.state_stamp_ns as i64;
                    timing.hop_mode_ns = c.mode_recv_ns as i64 - c.mode_stamp_ns as i64;
                    timing.hop_command_ns = (now - c.header.stamp_ns) as i64;
                    order = (c.steps_out_of_order, c.order_redraws);
                    command = Some(c);
                    break;
                }
                Some(_) => continue,
                None => {
                    misses += 1;
                    break;
                }
            }
        }
        // As the plant (bus::StepLog): State k, and the Mode and Command that came for it.
        if let Some(log) = &log {
            log.step(Some(&s), command.as_ref()).map_err(e)?;
        }
        stats.record(&timing);
    }
    let elapsed_s = (clock::now_ns() - started) as f64 / 1e9;
    let p: Map<String, Value> = stats
        .percentiles()
        .into_iter()
        .map(|(k, v)| {
            (
                k.to_string(),
                serde_json::to_value(v).unwrap_or(Value::Null),
            )
        })
        .collect();
    println!(
        "{}",
        json!({
            "role": "source", "options": options, "latency_us": p, "deadline_misses": misses,
            "received": received, "steps": a.steps,
            "steps_per_second": if elapsed_s > 0.0 { a.steps as f64 / elapsed_s } else { 0.0 },
            "busy_poll_order": {"steps_out_of_order": order.0, "redraws": order.1},
        })
    );
    Ok(ExitCode::SUCCESS)
}

/// Where each process runs and which real-time options it gets, for one wait strategy.
#[derive(Clone, Debug)]
struct Setup {
    wait: String,
    /// (plant, supervisor, controller) cores.
    cpus: Option<[usize; 3]>,
    fifo: Option<i32>,
    mlock: bool,
    /// Realtime: the cores kept out of halt (`dfav pm-qos-guard --cpus`: "1", "0,1" or "all").
    pm_qos: Option<String>,
    /// Why an option asked for was not used with this strategy.
    skipped: Vec<String>,
    /// The raw chain has an observer with the recorder's reads (`--floor-observer`).
    observer: bool,
}

impl Setup {
    /// The setup of `wait` at `rate` Hz.
    fn new(a: &BenchArgs, wait: &str, rate: f64) -> Result<Setup, String> {
        let strategy = WaitStrategy::parse(wait)?;
        let busy = strategy == WaitStrategy::BusyPoll;
        // Share of a core the three processes spend spinning per period.
        let spin_share = match strategy {
            WaitStrategy::SpinThenWait(d) => 3.0 * d.as_secs_f64() * rate,
            _ => 0.0,
        };
        let cpus = match a.placement.as_str() {
            "none" => None,
            // Event wake-ups on one core are a context switch, across cores an IPI through the
            // hypervisor (DESIGN.md section 7): keep the chain on core 1, the launcher (and its
            // recorder thread) on core 0. Busy-poll too: the three pollers share core 1 and hand
            // it over with sched_yield. (The plant polling alone on core 0 keeps both vCPUs busy,
            // and this VM's hypervisor then deschedules them for 4-8 ms a few times a second:
            // loop p99 439 us against 68 us on one core, README "Performance".)
            "auto" => Some([1, 1, 1]),
            fixed => {
                let get = |role: &str| {
                    fixed
                        .split(',')
                        .filter_map(|kv| kv.split_once('='))
                        .find(|(k, _)| *k == role)
                        .and_then(|(_, v)| v.parse::<usize>().ok())
                        .ok_or_else(|| format!("--placement `{fixed}`: no core for {role}"))
                };
                Some([get("plant")?, get("supervisor")?, get("controller")?])
            }
        };
        let mut skipped = vec![];
        let fifo = if a.fifo <= 0 {
            None
        } else if busy {
            skipped.push(format!(
                "fifo={}: not used with busy-poll (SCHED_FIFO pollers would starve the launcher's recorder)",
                a.fifo
            ));
            None
        } else {
            if spin_share > 0.5 {
                skipped.push(format!(
                    "fifo={}: not used with {wait} at {rate} Hz (the spinning would keep core 1 over {:.0} % busy with SCHED_FIFO: RT throttling, sched_rt_runtime_us, would stall the loop)",
                    a.fifo,
                    100.0 * spin_share.min(1.0)
                ));
                None
            } else {
                Some(a.fifo)
            }
        };
        Ok(Setup {
            wait: wait.to_string(),
            cpus,
            fifo,
            mlock: !a.no_mlock,
            pm_qos: a
                .pm_qos
                .guard_cpus(cpus.as_ref().map_or(&[][..], |c| &c[..])),
            skipped,
            observer: a.floor_observer,
        })
    }

    /// The launcher (and its recorder thread) goes to the core the plant does not use.
    fn pin_arg(&self) -> Option<String> {
        self.cpus.map(|[p, s, c]| {
            let launcher = Self::launcher_core(p);
            format!("plant={p},supervisor={s},controller={c},launcher={launcher}")
        })
    }

    /// The launcher's (and its recorder's) core beside a plant on core `plant`.
    fn launcher_core(plant: usize) -> usize {
        if plant == 0 {
            1
        } else {
            0
        }
    }

    fn describe(&self) -> String {
        let mut v = vec![self.pin_arg().unwrap_or_else(|| "unpinned".into())];
        if let Some(p) = self.fifo {
            v.push(format!("fifo {p}"));
        }
        if self.mlock {
            v.push("mlock".into());
        }
        if let Some(c) = &self.pm_qos {
            v.push(format!("pm-qos {c}"));
        }
        if self.observer {
            v.push("floor with observer".into());
        }
        v.join(", ")
    }

    fn chain_args(&self, role_index: usize) -> Vec<String> {
        let mut v = vec![];
        if let Some(cpus) = self.cpus {
            v.extend(["--cpu".into(), cpus[role_index].to_string()]);
        }
        if let Some(p) = self.fifo {
            v.extend(["--fifo".into(), p.to_string()]);
        }
        if self.mlock {
            v.push("--mlock".into());
        }
        v
    }

    fn run_args(&self) -> Vec<String> {
        let mut v = vec![];
        if let Some(pin) = self.pin_arg() {
            v.extend(["--pin".into(), pin]);
        }
        if let Some(p) = self.fifo {
            v.push("--process-arg=--fifo".into());
            v.push(format!("--process-arg={p}"));
        }
        if self.mlock {
            v.push("--process-arg=--mlock".into());
        }
        v.push("--pm-qos".into());
        v.push(self.pm_qos.clone().unwrap_or_else(|| "off".into()));
        v
    }

    /// Hold this setup's PM QoS (realtime measurements only).
    fn hold_pm_qos(&self) -> Result<Option<crate::pmqos::Guard>, String> {
        self.pm_qos
            .as_deref()
            .map(crate::pmqos::Guard::start)
            .transpose()
            .map_err(|e| format!("--pm-qos: {e}"))
    }
}

fn unique_id(tag: &str) -> String {
    format!(
        "bench{tag}{}-{}",
        std::process::id(),
        clock::now_ns() % 1_000_000_000
    )
}

fn raw_chain(setup: &Setup, rate: f64, steps: u64, lockstep: bool) -> Result<Value, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let run_id = unique_id("chain");
    // Realtime: the same PM QoS as the loop's run holds (held here, as `dfav run` does).
    let _pm_qos = if lockstep {
        None
    } else {
        // Not permitted (not root): measured without, as the loop's run will be (it warns too).
        setup.hold_pm_qos().unwrap_or_else(|e| {
            eprintln!("dfav bench: warning: {e}; the chain runs without it");
            None
        })
    };
    // A chain node's arguments, with its real-time `options`.
    let common = |role: &str, options: Vec<String>| -> Vec<String> {
        let mut v: Vec<String> = [
            "chain-node",
            "--run-id",
            &run_id,
            "--role",
            role,
            "--wait",
            &setup.wait,
            "--rate",
            &rate.to_string(),
            "--steps",
            &steps.to_string(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if lockstep {
            v.push("--lockstep".into());
        }
        v.extend(options);
        v
    };
    let mut relays: Vec<Child> = vec![];
    if setup.observer {
        // Where the recorder runs: the launcher's core, no real-time options.
        let cpu = setup.cpus.map(|[p, _, _]| Setup::launcher_core(p));
        let options = cpu.map_or(vec![], |c| vec!["--cpu".into(), c.to_string()]);
        relays.push(
            Command::new(&exe)
                .args(common("observer", options))
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| e.to_string())?,
        );
    }
    for (role, index) in [("relay-state", 1), ("relay-mode", 2)] {
        relays.push(
            Command::new(&exe)
                .args(common(role, setup.chain_args(index)))
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| e.to_string())?,
        );
    }
    let mut source_args = setup.chain_args(0);
    if setup.observer {
        source_args.push("--log".into());
    }
    let out = Command::new(&exe)
        .args(common("source", source_args))
        .output()
        .map_err(|e| e.to_string())?;
    let mut relay_outcomes = vec![];
    for mut r in relays {
        let t0 = Instant::now();
        while r.try_wait().ok().flatten().is_none() && t0.elapsed() < Duration::from_secs(3) {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = r.kill();
        let _ = r.wait();
        let mut text = String::new();
        if let Some(mut so) = r.stdout.take() {
            let _ = so.read_to_string(&mut text);
        }
        if let Some(v) = text
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str::<Value>(l).ok())
        {
            relay_outcomes.push(v);
        }
    }
    bus::cleanup_all_dead_nodes();
    let text = String::from_utf8_lossy(&out.stdout);
    let mut v: Value = text
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l).ok())
        .ok_or_else(|| {
            format!(
                "raw chain ({}) failed: {}",
                setup.wait,
                String::from_utf8_lossy(&out.stderr).trim()
            )
        })?;
    if let Some(o) = relay_outcomes.iter().find(|r| r["role"] == "observer") {
        v["observer_reads"] = o["read"].clone();
    }
    v["relays"] = Value::Array(relay_outcomes);
    Ok(v)
}

/// What the bench saw of one process of a run in /proc while it ran.
#[derive(Clone, Debug, Default)]
struct ProcSeen {
    name: String,
    vm_hwm_kb: u64,
    vm_lck_kb: u64,
    cpus_allowed: String,
    policy: u32,
    rt_priority: u32,
}

impl ProcSeen {
    fn json(&self) -> Value {
        json!({
            "name": self.name, "peak_rss_mb": self.vm_hwm_kb as f64 / 1024.0,
            "locked_mb": self.vm_lck_kb as f64 / 1024.0, "cpus_allowed": self.cpus_allowed,
            "policy": match self.policy { 0 => "SCHED_OTHER".to_string(), 1 => "SCHED_FIFO".into(),
                2 => "SCHED_RR".into(), p => format!("policy {p}") },
            "rt_priority": self.rt_priority,
        })
    }
}

fn proc_name(comm: &str) -> String {
    match comm {
        "dfav-plant" => "plant".into(),
        "dfav-superviso" | "dfav-supervisor" => "supervisor".into(),
        "dfav-controlle" | "dfav-controller" => "controller".into(),
        c if c.starts_with("dfav-viewer") => "viewer-bridge".into(),
        "dfav" => "launcher".into(),
        c => c.to_string(),
    }
}

/// One /proc sample of `pid`: (ppid, ProcSeen) while it is alive.
fn sample_proc(pid: u32) -> Option<(u32, ProcSeen)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let open = stat.find('(')?;
    let close = stat.rfind(')')?;
    let comm = &stat[open + 1..close];
    let fields: Vec<&str> = stat[close + 1..].split_whitespace().collect();
    // Field 3 of proc(5) is fields[0].
    let ppid = fields.get(1)?.parse().ok()?;
    let rt_priority = fields.get(37).and_then(|v| v.parse().ok()).unwrap_or(0);
    let policy = fields.get(38).and_then(|v| v.parse().ok()).unwrap_or(0);
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    if !status.contains("VmRSS:") {
        // A zombie (exited, not yet reaped) has no memory lines: keep the last live sample.
        return None;
    }
    let kb = |key: &str| {
        status
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0)
    };
    let cpus = status
        .lines()
        .find(|l| l.starts_with("Cpus_allowed_list:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .unwrap_or("")
        .to_string();
    Some((
        ppid,
        ProcSeen {
            name: proc_name(comm),
            vm_hwm_kb: kb("VmHWM:"),
            vm_lck_kb: kb("VmLck:"),
            cpus_allowed: cpus,
            policy,
            rt_priority,
        },
    ))
}

/// Sample the launcher `root` and its children every 50 ms until `done`: peak RSS (VmHWM, a
/// high-water mark, so the last sample before exit is the peak up to 50 ms), and the scheduling
/// policy, affinity and locked memory each process ended up with.
fn sampler(root: u32, done: Arc<AtomicBool>) -> Arc<Mutex<BTreeMap<u32, ProcSeen>>> {
    let seen = Arc::new(Mutex::new(BTreeMap::new()));
    let out = Arc::clone(&seen);
    std::thread::spawn(move || {
        while !done.load(Ordering::Relaxed) {
            let mut pids = vec![root];
            if let Ok(dir) = std::fs::read_dir("/proc") {
                for entry in dir.flatten() {
                    if let Some(pid) = entry.file_name().to_str().and_then(|s| s.parse().ok()) {
                        pids.push(pid);
                    }
                }
            }
            for pid in pids {
                if let Some((ppid, p)) = sample_proc(pid) {
                    if pid == root || ppid == root {
                        let mut m = out.lock().unwrap_or_else(|e| e.into_inner());
                        let e = m.entry(pid).or_insert_with(ProcSeen::default);
                        let hwm = e.vm_hwm_kb.max(p.vm_hwm_kb);
                        *e = ProcSeen {
                            vm_hwm_kb: hwm,
                            ..p
                        };
                    }
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    });
    seen
}

struct LoopRun {
    report: Value,
    procs: Vec<ProcSeen>,
}

fn full_loop(
    setup: &Setup,
    mode: TimingMode,
    rate: f64,
    duration: f64,
    bridge: bool,
) -> Result<LoopRun, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let out = std::env::temp_dir().join(unique_id("-run"));
    let scenario = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join("hover-step.toml");
    let mut cmd = Command::new(&exe);
    cmd.args(["run"]).arg(&scenario);
    if !bridge {
        cmd.arg("--no-bridge");
    }
    cmd.args([
        "--mode",
        mode.name(),
        "--wait",
        &setup.wait,
        "--rate",
        &rate.to_string(),
        "--duration",
        &duration.to_string(),
        "--json",
        "--out",
    ])
    .arg(&out)
    .args(setup.run_args())
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    let mut child = cmd.spawn().map_err(|e| e.to_string())?;
    let done = Arc::new(AtomicBool::new(false));
    let seen = sampler(child.id(), Arc::clone(&done));
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    let _ = child.wait();
    done.store(true, Ordering::Relaxed);
    let text = std::fs::read_to_string(out.join("report.json"))
        .map_err(|e| format!("full loop: {e}: {}", stderr.trim()))?;
    let _ = std::fs::remove_dir_all(&out);
    let report: Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let procs = seen
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .values()
        .cloned()
        .collect();
    Ok(LoopRun { report, procs })
}

/// cyclictest at `interval_us` for `duration` s, with the loop's policy, memory lock and core.
fn cyclictest(
    interval_us: u64,
    duration: f64,
    fifo: i32,
    mlock: bool,
    pm_qos: Option<&str>,
    cpu: Option<usize>,
) -> Value {
    let loops = ((duration * 1e6 / interval_us as f64) as u64).max(100);
    let mut cmd = Command::new("cyclictest");
    cmd.args(["-q", "-h", "20000"])
        .arg(format!("-i{interval_us}"))
        .arg(format!("-l{loops}"))
        .arg(format!("-p{}", fifo.max(0)));
    if mlock {
        cmd.arg("-m");
    }
    // cyclictest holds /dev/cpu_dma_latency 0 unless told --laptop: give it the loop's PM QoS.
    let guard = match pm_qos {
        Some("all") => {
            cmd.arg("--latency=0");
            None
        }
        Some(cores) => {
            cmd.arg("--laptop");
            match crate::pmqos::Guard::start(cores) {
                Ok(g) => Some(g),
                Err(e) => {
                    eprintln!(
                        "dfav bench: warning: --pm-qos {cores}: {e}; cyclictest runs without it"
                    );
                    None
                }
            }
        }
        None => {
            cmd.arg("--laptop");
            None
        }
    };
    if let Some(c) = cpu {
        cmd.arg(format!("-a{c}"));
    }
    let guard_held = guard.is_some() || pm_qos == Some("all");
    let output = cmd.output();
    drop(guard);
    let o = match output {
        Ok(o) => o,
        Err(e) => {
            return json!({"available": false, "error": format!("cyclictest: {e} (scripts/install-bench-tools.sh installs it)")})
        }
    };
    if !o.status.success() {
        return json!({"available": false, "error": String::from_utf8_lossy(&o.stderr).trim()});
    }
    // Histogram lines: "bucket_us count"; summary lines start with '#'.
    let text = String::from_utf8_lossy(&o.stdout);
    let Ok(mut hist) = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 100_000_000, 3) else {
        return json!({"available": false, "error": "histogram"});
    };
    let mut overflows = 0u64;
    let mut over_period = 0u64;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflows = rest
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
                if b > interval_us {
                    over_period += c;
                }
            }
        }
    }
    let count = hist.len() + overflows;
    let q = |p: f64| hist.value_at_quantile(p) as f64 / 1000.0;
    json!({
        "available": true, "interval_us": interval_us, "count": count,
        "p50_us": q(0.5), "p99_us": q(0.99), "p99_9_us": q(0.999), "max_us": hist.max() as f64 / 1000.0,
        "overflows_over_20ms": overflows, "over_one_period": over_period + overflows,
        "fraction_over_one_period": if count > 0 { (over_period + overflows) as f64 / count as f64 } else { f64::NAN },
        "policy": if fifo > 0 { format!("SCHED_FIFO {fifo}") } else { "SCHED_OTHER".into() },
        "mlock": mlock, "cpu": cpu, "pm_qos": if guard_held { pm_qos } else { None },
    })
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut cur = v;
    for k in path {
        cur = &cur[*k];
    }
    cur.as_f64().unwrap_or(f64::NAN)
}

fn med(values: &[f64]) -> f64 {
    median(values).unwrap_or(f64::NAN)
}

/// JSON cannot hold NaN: such figures become null.
fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

#[derive(Default)]
struct Peaks(BTreeMap<String, (f64, String)>);

impl Peaks {
    fn add(&mut self, procs: &[ProcSeen], context: &str) {
        for p in procs {
            let mb = p.vm_hwm_kb as f64 / 1024.0;
            let e = self
                .0
                .entry(p.name.clone())
                .or_insert((0.0, context.to_string()));
            if mb > e.0 {
                *e = (mb, context.to_string());
            }
        }
    }
}

/// Did pinning, SCHED_FIFO and mlockall take effect in the loop processes (seen in /proc), and
/// why not (the chain nodes apply the same options with the same functions and report errors)?
fn option_report(setup: &Setup, run: &LoopRun, chain: &Value) -> Vec<Value> {
    let procs = &run.procs;
    let loop_procs: Vec<&ProcSeen> = procs
        .iter()
        .filter(|p| ["plant", "supervisor", "controller"].contains(&p.name.as_str()))
        .collect();
    let mut reasons: Vec<Value> = chain["options"].as_array().cloned().unwrap_or_default();
    for r in chain["relays"].as_array().into_iter().flatten() {
        reasons.extend(r["options"].as_array().cloned().unwrap_or_default());
    }
    let why_not = |prefix: &str| -> String {
        reasons
            .iter()
            .filter(|o| {
                o["option"].as_str().unwrap_or("").starts_with(prefix) && o["applied"] == false
            })
            .filter_map(|o| o["detail"].as_str().map(str::to_string))
            .next()
            .unwrap_or_default()
    };
    let mut out = vec![];
    let verdict = |asked: String, ok: bool, seen: String, prefix: &str| {
        json!({"option": asked, "took_effect": ok, "seen": seen,
               "why_not": if ok { String::new() } else { why_not(prefix) }})
    };
    if let Some(cpus) = setup.cpus {
        let roles = ["plant", "supervisor", "controller"];
        let ok = roles.iter().zip(cpus).all(|(r, c)| {
            loop_procs
                .iter()
                .any(|p| p.name == *r && p.cpus_allowed == c.to_string())
        });
        let seen = loop_procs
            .iter()
            .map(|p| format!("{}:{}", p.name, p.cpus_allowed))
            .collect::<Vec<_>>()
            .join(" ");
        out.push(verdict(
            setup.pin_arg().unwrap_or_default(),
            ok,
            seen,
            "cpu=",
        ));
    }
    if let Some(prio) = setup.fifo {
        let ok = !loop_procs.is_empty()
            && loop_procs
                .iter()
                .all(|p| p.policy == 1 && p.rt_priority == prio as u32);
        let seen = loop_procs
            .iter()
            .map(|p| format!("{}:{}/{}", p.name, p.policy, p.rt_priority))
            .collect::<Vec<_>>()
            .join(" ");
        out.push(verdict(
            format!("SCHED_FIFO {prio}"),
            ok,
            format!("policy/prio {seen}"),
            "fifo=",
        ));
    }
    if setup.mlock {
        let ok = !loop_procs.is_empty() && loop_procs.iter().all(|p| p.vm_lck_kb > 0);
        let seen = loop_procs
            .iter()
            .map(|p| format!("{}:{:.1}MB", p.name, p.vm_lck_kb as f64 / 1024.0))
            .collect::<Vec<_>>()
            .join(" ");
        out.push(verdict(
            "mlockall".into(),
            ok,
            format!("locked {seen}"),
            "mlockall",
        ));
    }
    if let Some(cores) = &setup.pm_qos {
        // The run's guard reads each value back after setting it (report.json timing.pm_qos).
        let held = run.report["timing"]["pm_qos"].as_str().unwrap_or("");
        out.push(json!({"option": format!("pm-qos {cores}"), "took_effect": !held.is_empty(),
            "seen": held, "why_not": if held.is_empty() { "not held: see the run's warning (needs root for sysfs and /dev/cpu_dma_latency)" } else { "" }}));
    }
    for s in &setup.skipped {
        out.push(json!({"option": s, "took_effect": false, "seen": "", "why_not": "skipped by the bench"}));
    }
    out
}

/// cyclictest right before the loop, on the plant's core, with the loop's policy and PM QoS.
fn cyclictest_for(a: &BenchArgs, setups: &[Setup], rate: f64, duration: f64) -> Value {
    let interval_us = (1e6 / rate).round() as u64;
    let cyc_cpu = setups.first().and_then(|s| s.cpus.map(|c| c[0]));
    cyclictest(
        interval_us,
        duration,
        a.fifo.max(0),
        !a.no_mlock,
        setups.first().and_then(|s| s.pm_qos.as_deref()),
        cyc_cpu,
    )
}

/// One realtime comparison: `repeat` pairs of a raw chain run and a full loop run, medians.
struct Measured {
    row: Value,
    options: Vec<Value>,
    last_procs: Vec<ProcSeen>,
}

fn measure_realtime(
    setup: &Setup,
    rate: f64,
    duration: f64,
    repeat: usize,
    cyc: &Value,
) -> Result<Measured, String> {
    let cyc_p99 = num(cyc, &["p99_us"]);
    let cyc_frac = num(cyc, &["fraction_over_one_period"]);
    let steps = ((duration * rate) as u64).max(100);
    // Every figure of every repeat, by its name in the row; the row has their medians.
    let mut runs: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut add = |key: String, v: f64| runs.entry(key).or_default().push(v);
    let mut last = None;
    for i in 0..repeat {
        // Floor and loop alternate which goes first (floor-loop, loop-floor, ...): a host whose
        // load drifts over the minutes of a measurement weighs on both alike.
        let (floor, run) = if i % 2 == 0 {
            let floor = raw_chain(setup, rate, steps, false)?;
            (
                floor,
                full_loop(setup, TimingMode::Realtime, rate, duration, false)?,
            )
        } else {
            let run = full_loop(setup, TimingMode::Realtime, rate, duration, false)?;
            (raw_chain(setup, rate, steps, false)?, run)
        };
        let r = &run.report;
        let lat = |q: &str, p: &str| num(r, &["timing", "latency_us", q, p]);
        let floor_lat = |q: &str, p: &str| num(&floor, &["latency_us", q, p]);
        add(
            "floor_closed_p50_us".into(),
            floor_lat("closed_loop", "p50_us"),
        );
        add(
            "floor_closed_p99_us".into(),
            floor_lat("closed_loop", "p99_us"),
        );
        add(
            "floor_deadline_misses".into(),
            num(&floor, &["deadline_misses"]),
        );
        if setup.observer {
            add(
                "floor_observer_reads".into(),
                num(&floor, &["observer_reads"]),
            );
            add("floor_steps".into(), num(&floor, &["steps"]));
        }
        add("loop_closed_p50_us".into(), lat("closed_loop", "p50_us"));
        add("loop_closed_p99_us".into(), lat("closed_loop", "p99_us"));
        add(
            "loop_closed_p99_9_us".into(),
            lat("closed_loop", "p99_9_us"),
        );
        add(
            "period_jitter_p50_us".into(),
            lat("period_jitter", "p50_us"),
        );
        add(
            "period_jitter_p99_us".into(),
            lat("period_jitter", "p99_us"),
        );
        add(
            "period_jitter_p99_9_us".into(),
            lat("period_jitter", "p99_9_us"),
        );
        add(
            "deadline_misses".into(),
            num(r, &["timing", "deadline_misses"]),
        );
        add("late_steps".into(), num(r, &["timing", "late_steps"]));
        add("stalls".into(), num(r, &["timing", "stalls"]));
        add("steps".into(), num(r, &["steps"]));
        // Busy-poll: how often the core's round-robin was out of the chain's order, and redrawn.
        for (side, v) in [("loop", &r["timing"]), ("floor", &floor)] {
            for q in ["steps_out_of_order", "redraws"] {
                add(format!("{side}_{q}"), num(v, &["busy_poll_order", q]));
            }
        }
        // Per hop and per compute, p50 and p99, of the loop and of its floor: where the gap is.
        for q in HOPS.iter().chain(&COMPUTES) {
            for p in ["p50", "p99"] {
                add(format!("loop_hop_{p}_us/{q}"), lat(q, &format!("{p}_us")));
                if HOPS.contains(q) {
                    add(
                        format!("floor_hop_{p}_us/{q}"),
                        floor_lat(q, &format!("{p}_us")),
                    );
                }
            }
        }
        last = Some((floor, run));
    }
    let (floor, run) = last.ok_or("no repeat")?;
    let options = option_report(setup, &run, &floor);
    let m = |key: &str| runs.get(key).map_or(f64::NAN, |v| med(v));
    let (floor99, loop99, jit99) = (
        m("floor_closed_p99_us"),
        m("loop_closed_p99_us"),
        m("period_jitter_p99_us"),
    );
    let n = m("steps");
    let mut row = json!({
        "rate_hz": rate, "wait": setup.wait, "setup": setup.describe(), "repeats": repeat,
        "duration_s": duration,
        "cyclictest_p99_us": finite(cyc_p99),
        "cyclictest_expected_misses": finite(cyc_frac * n),
        "ratio_loop_over_floor_p99": finite(loop99 / floor99),
        "ratio_jitter_over_cyclictest_p99": finite(jit99 / cyc_p99),
        "runs": {"floor_p99_us": runs["floor_closed_p99_us"], "loop_p99_us": runs["loop_closed_p99_us"],
                 "jitter_p99_us": runs["period_jitter_p99_us"], "misses": runs["deadline_misses"],
                 "loop_steps_out_of_order": runs["loop_steps_out_of_order"], "loop_redraws": runs["loop_redraws"],
                 "floor_steps_out_of_order": runs["floor_steps_out_of_order"], "floor_redraws": runs["floor_redraws"]},
    });
    for (key, values) in &runs {
        let v = finite(med(values));
        match key.split_once('/') {
            Some((table, quantity)) => row[table][quantity] = v,
            None => row[key.as_str()] = v,
        }
    }
    Ok(Measured {
        row,
        options,
        last_procs: run.procs,
    })
}

/// The chain's hops (in the loop and in the floor) and the loop's computes, as report.json names
/// them.
const HOPS: [&str; 3] = [
    "hop_state_to_supervisor",
    "hop_mode_to_controller",
    "hop_command_to_plant",
];
const COMPUTES: [&str; 3] = ["plant_compute", "supervisor_compute", "controller_compute"];

pub fn bench(a: BenchArgs) -> Result<ExitCode, String> {
    let repeat = a.repeat.max(1);
    let setups_at = |rate: f64| {
        a.waits
            .iter()
            .map(|w| Setup::new(&a, w, rate))
            .collect::<Result<Vec<_>, _>>()
    };
    let lockstep_setups = setups_at(1000.0)?;
    println!(
        "dfav bench: {} s per realtime measurement, median of {repeat}; release build recommended",
        a.duration
    );
    let mut peaks = Peaks::default();
    let mut rows = vec![];
    let mut cyclic = Map::new();
    let mut options = Map::new();
    for &rate in &a.rates {
        let setups = setups_at(rate)?;
        let cyc = cyclictest_for(&a, &setups, rate, a.duration);
        cyclic.insert(format!("{rate}"), cyc.clone());
        for setup in &setups {
            let m = measure_realtime(setup, rate, a.duration, repeat, &cyc)?;
            peaks.add(&m.last_procs, &format!("realtime {rate} Hz {}", setup.wait));
            options.insert(
                format!("{} at {rate} Hz", setup.wait),
                Value::Array(m.options),
            );
            rows.push(m.row);
        }
    }
    // The 60 s check: one long realtime 1 kHz run of the first strategy, with its own cyclictest.
    let mut long = Value::Null;
    if a.long_duration > 0.0 {
        let setups = setups_at(1000.0)?;
        let setup = &setups[0];
        let cyc = cyclictest_for(&a, &setups[..1], 1000.0, a.long_duration);
        let m = measure_realtime(setup, 1000.0, a.long_duration, 1, &cyc)?;
        peaks.add(
            &m.last_procs,
            &format!("realtime 1000 Hz {} for {} s", setup.wait, a.long_duration),
        );
        long = json!({"duration_s": a.long_duration, "cyclictest": cyc, "row": m.row});
    }
    // Lockstep: the raw chain unpaced, and the full loop as fast as the chain allows.
    let mut lockstep = vec![];
    for setup in &lockstep_setups {
        let mut floor_sps = vec![];
        let mut loop_sps = vec![];
        let mut loop_marginal = vec![];
        for _ in 0..repeat {
            let floor = raw_chain(setup, 1000.0, a.lockstep_steps, true)?;
            floor_sps.push(num(&floor, &["steps_per_second"]));
            // Startup (processes, bus, peers) is in the wall time: a short run measures it, and
            // the marginal rate (steps difference over wall-time difference) removes it.
            let small = full_loop(setup, TimingMode::Lockstep, 1000.0, 0.05, false)?;
            let duration = a.lockstep_steps as f64 / 1000.0;
            let big = full_loop(setup, TimingMode::Lockstep, 1000.0, duration, false)?;
            peaks.add(&big.procs, &format!("lockstep {}", setup.wait));
            loop_sps.push(num(&big.report, &["steps_per_second"]));
            let ds = num(&big.report, &["steps"]) - num(&small.report, &["steps"]);
            let dt = num(&big.report, &["wall_time_s"]) - num(&small.report, &["wall_time_s"]);
            loop_marginal.push(if dt > 0.0 { ds / dt } else { f64::NAN });
        }
        lockstep.push(json!({
            "wait": setup.wait, "setup": setup.describe(), "steps": a.lockstep_steps,
            "floor_steps_per_second": finite(med(&floor_sps)),
            "loop_steps_per_second": finite(med(&loop_marginal)),
            "loop_steps_per_second_with_startup": finite(med(&loop_sps)),
            "runs": {"floor": floor_sps, "loop": loop_marginal},
        }));
    }
    // Memory: a realtime 1 kHz run with the viewer-bridge saving its recording.
    let memory_duration = a.memory_duration;
    let mut memory = Value::Null;
    if memory_duration > 0.0 {
        let setup = Setup::new(&a, "event", 1000.0)?;
        let run = full_loop(&setup, TimingMode::Realtime, 1000.0, memory_duration, true)?;
        peaks.add(&run.procs, &format!("memory run {memory_duration} s"));
        memory = json!({
            "duration_s": memory_duration, "rate_hz": 1000.0, "wait": "event",
            "processes": run.procs.iter().map(ProcSeen::json).collect::<Vec<_>>(),
            "bridge_drops": run.report["bridge_drops"],
        });
    }
    let rss: Vec<Value> = peaks
        .0
        .iter()
        .map(|(name, (mb, ctx))| {
            let limit = match name.as_str() {
                "viewer-bridge" => 300.0,
                "launcher" => f64::NAN,
                _ => 30.0,
            };
            json!({"process": name, "peak_rss_mb": mb, "during": ctx, "limit_mb": finite(limit),
                   "met": if limit.is_finite() { Value::Bool(*mb <= limit) } else { Value::Null }})
        })
        .collect();
    let targets = evaluate_targets(&rows, &long, &lockstep, &rss, memory_duration);
    let table = json!({
        "config": {"duration_s": a.duration, "rates_hz": a.rates, "waits": a.waits, "repeat": repeat,
                   "lockstep_steps": a.lockstep_steps, "placement": a.placement, "fifo": a.fifo,
                   "mlock": !a.no_mlock, "pm_qos": format!("{:?}", a.pm_qos), "floor_observer": a.floor_observer, "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
                   "kernel": std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default().trim()},
        "cyclictest": cyclic,
        "realtime": rows,
        "long_run": long,
        "lockstep": lockstep,
        "options": options,
        "peak_rss": rss,
        "memory_run": memory,
        "targets": targets,
    });
    print_table(&table);
    if let Some(path) = &a.json {
        std::fs::write(
            path,
            serde_json::to_string_pretty(&table).unwrap_or_default() + "\n",
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn evaluate_targets(
    rows: &[Value],
    long: &Value,
    lockstep: &[Value],
    rss: &[Value],
    memory_duration: f64,
) -> Vec<Value> {
    let mut t = vec![];
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    for r in rows {
        let ratio = f(r, "ratio_loop_over_floor_p99");
        t.push(json!({
            "target": format!("closed-loop p99 <= 1.3 x raw chain p99 ({} Hz, {})", r["rate_hz"], r["wait"].as_str().unwrap_or("")),
            "value": finite(ratio), "limit": 1.3, "met": ratio <= 1.3,
        }));
    }
    let best = lockstep
        .iter()
        .max_by(|x, y| f(x, "loop_steps_per_second").total_cmp(&f(y, "loop_steps_per_second")))
        .cloned()
        .unwrap_or(Value::Null);
    let event = lockstep
        .iter()
        .find(|l| l["wait"] == "event")
        .map(|l| f(l, "loop_steps_per_second"))
        .unwrap_or(f64::NAN);
    let best_sps = f(&best, "loop_steps_per_second");
    t.push(json!({
        "target": format!("lockstep >= 20000 steps/s with the best strategy ({}; event: {:.0})", best["wait"].as_str().unwrap_or("?"), event),
        "value": finite(best_sps), "limit": 20000.0, "met": best_sps >= 20000.0,
    }));
    // Judged on the long run when there is one, else on the matrix's 1 kHz rows.
    let judged: Vec<&Value> = if long.is_null() {
        rows.iter().filter(|r| f(r, "rate_hz") == 1000.0).collect()
    } else {
        vec![&long["row"]]
    };
    for r in judged {
        let d = f(r, "duration_s");
        let short = if d < 60.0 {
            format!(" [measured over {d} s, the target is for 60 s]")
        } else {
            format!(" [{d} s]")
        };
        let ratio = f(r, "ratio_jitter_over_cyclictest_p99");
        t.push(json!({
            "target": format!("1 kHz period-jitter p99 <= 1.2 x cyclictest p99 ({}){short}", r["wait"].as_str().unwrap_or("")),
            "value": finite(ratio), "limit": 1.2, "met": ratio <= 1.2,
        }));
        let misses = f(r, "deadline_misses");
        let allowed = f(r, "cyclictest_expected_misses").ceil();
        t.push(json!({
            "target": format!("1 kHz deadline misses <= cyclictest's wake-ups over 1 ms, scaled to the steps ({}){short}", r["wait"].as_str().unwrap_or("")),
            "value": finite(misses), "limit": finite(allowed), "met": misses <= allowed,
        }));
    }
    for r in rows.iter().filter(|r| f(r, "rate_hz") == 10000.0) {
        t.push(json!({
            "target": format!("10 kHz sustained, misses reported ({})", r["wait"].as_str().unwrap_or("")),
            "value": r["deadline_misses"], "limit": finite(f(r, "cyclictest_expected_misses").ceil()),
            "met": Value::Null,
        }));
    }
    for p in rss.iter().filter(|p| p["limit_mb"].is_number()) {
        let bridge_short = p["process"] == "viewer-bridge" && memory_duration < 60.0;
        t.push(json!({
            "target": format!("peak RSS of {} <= {} MB{}", p["process"].as_str().unwrap_or(""), p["limit_mb"],
                if bridge_short { format!(" [memory run {memory_duration} s, the target is for 60 s]") } else { String::new() }),
            "value": p["peak_rss_mb"], "limit": p["limit_mb"], "met": p["met"],
        }));
    }
    t
}

fn fmt(v: &Value, digits: usize) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.digits$}"),
        None => "-".into(),
    }
}

fn print_table(t: &Value) {
    println!();
    println!("cyclictest (same rate, right before the loop):");
    let long_cyc = t["long_run"]["cyclictest"].clone();
    let long_label = format!("{} s", fmt(&t["long_run"]["duration_s"], 0));
    let cycs = t["cyclictest"]
        .as_object()
        .into_iter()
        .flatten()
        .map(|(r, c)| (r.clone(), c))
        .chain((!long_cyc.is_null()).then(|| (format!("1000 ({long_label})"), &long_cyc)));
    for (rate, c) in cycs {
        if c["available"] == true {
            println!(
                "  {rate:>6} Hz  {}, {}  p50 {} us  p99 {} us  p99.9 {} us  max {} us  over one period {} of {}",
                c["policy"].as_str().unwrap_or(""),
                match c["pm_qos"].as_str() {
                    Some(cores) => format!("pm-qos {cores}"),
                    None => "pm-qos off".into(),
                },
                fmt(&c["p50_us"], 0),
                fmt(&c["p99_us"], 0),
                fmt(&c["p99_9_us"], 0),
                fmt(&c["max_us"], 0),
                c["over_one_period"],
                c["count"]
            );
        } else {
            println!(
                "  {rate:>6} Hz  not available: {}",
                c["error"].as_str().unwrap_or("")
            );
        }
    }
    println!();
    println!("realtime closed loop vs raw iceoryx2 chain (3 hops, 3 processes), medians, us:");
    println!(
        "  {:>6} {:<18} {:>9} {:>9} {:>9} {:>9} {:>7} {:>9} {:>9} {:>7} {:>13} {:>13}",
        "rate",
        "wait",
        "floor p50",
        "floor p99",
        "loop p50",
        "loop p99",
        "l/f p99",
        "jitter99",
        "cyclic99",
        "j/c p99",
        "misses l/f/c",
        "late (stalls)"
    );
    let long_row = t["long_run"]["row"].clone();
    let rows = t["realtime"]
        .as_array()
        .into_iter()
        .flatten()
        .chain((!long_row.is_null()).then_some(&long_row));
    for r in rows {
        let mut wait = r["wait"].as_str().unwrap_or("").to_string();
        if r["repeats"] == 1 && r["duration_s"].as_f64().unwrap_or(0.0) >= 60.0 {
            wait = format!("{wait} {} s", fmt(&r["duration_s"], 0));
        }
        println!(
            "  {:>6} {:<18} {:>9} {:>9} {:>9} {:>9} {:>7} {:>9} {:>9} {:>7} {:>13} {:>13}",
            fmt(&r["rate_hz"], 0),
            wait,
            fmt(&r["floor_closed_p50_us"], 1),
            fmt(&r["floor_closed_p99_us"], 1),
            fmt(&r["loop_closed_p50_us"], 1),
            fmt(&r["loop_closed_p99_us"], 1),
            fmt(&r["ratio_loop_over_floor_p99"], 2),
            fmt(&r["period_jitter_p99_us"], 1),
            fmt(&r["cyclictest_p99_us"], 1),
            fmt(&r["ratio_jitter_over_cyclictest_p99"], 2),
            format!(
                "{}/{}/{}",
                fmt(&r["deadline_misses"], 0),
                fmt(&r["floor_deadline_misses"], 0),
                fmt(&r["cyclictest_expected_misses"], 0)
            ),
            format!("{} ({})", fmt(&r["late_steps"], 0), fmt(&r["stalls"], 0)),
        );
    }
    println!("  (misses l/f/c: loop, raw chain, cyclictest's wake-ups later than one period scaled to the loop's steps;");
    println!("   late (stalls): loop steps started over one period late, caught up with real commands, and the stalls they form)");
    let busy: Vec<&Value> = t["realtime"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|r| r["wait"] == "busy-poll")
        .collect();
    if !busy.is_empty() {
        println!("  busy-poll order (bus::yield_order), steps out of order per run [redraws]:");
        let per_run = |r: &Value, side: &str| {
            let list = |q: &str| {
                r["runs"][format!("{side}_{q}")]
                    .as_array()
                    .cloned()
                    .unwrap_or_default()
            };
            list("steps_out_of_order")
                .iter()
                .zip(list("redraws").iter())
                .map(|(n, d)| format!("{} [{}]", fmt(n, 0), fmt(d, 0)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for r in busy {
            println!(
                "  {:>6} Hz  loop {}; floor {}",
                fmt(&r["rate_hz"], 0),
                per_run(r, "loop"),
                per_run(r, "floor")
            );
        }
    }
    println!();
    println!("lockstep throughput, steps/s (medians):");
    for l in t["lockstep"].as_array().into_iter().flatten() {
        println!(
            "  {:<18} raw chain {:>8}  full loop {:>8}  (with startup {:>6})  [{}]",
            l["wait"].as_str().unwrap_or(""),
            fmt(&l["floor_steps_per_second"], 0),
            fmt(&l["loop_steps_per_second"], 0),
            fmt(&l["loop_steps_per_second_with_startup"], 0),
            l["setup"].as_str().unwrap_or("")
        );
    }
    println!();
    println!("real-time options (seen in /proc of the loop processes):");
    for (wait, list) in t["options"].as_object().into_iter().flatten() {
        for o in list.as_array().into_iter().flatten() {
            let ok = o["took_effect"] == true;
            println!(
                "  {:<28} {:<36} {}{}",
                wait,
                o["option"].as_str().unwrap_or(""),
                if ok { "took effect" } else { "NOT in effect" },
                if ok {
                    String::new()
                } else {
                    format!(": {}", o["why_not"].as_str().unwrap_or(""))
                }
            );
        }
    }
    println!();
    println!("peak RSS (VmHWM):");
    for p in t["peak_rss"].as_array().into_iter().flatten() {
        println!(
            "  {:<14} {:>7} MB  (limit {} MB, during {})",
            p["process"].as_str().unwrap_or(""),
            fmt(&p["peak_rss_mb"], 1),
            fmt(&p["limit_mb"], 0),
            p["during"].as_str().unwrap_or("")
        );
    }
    println!();
    println!("targets:");
    for g in t["targets"].as_array().into_iter().flatten() {
        let verdict = match g["met"].as_bool() {
            Some(true) => "met    ",
            Some(false) => "NOT met",
            None => "report ",
        };
        println!(
            "  {verdict} {}: {} (limit {})",
            g["target"].as_str().unwrap_or(""),
            fmt(&g["value"], 2),
            fmt(&g["limit"], 2)
        );
    }
}
