//! What every dfav process shares: its command line, timing mode, lifecycle and signals.

use crate::{clock, messages::*, Bus, BusError, Receiver, Sender, WaitStrategy};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Timing mode (DESIGN.md section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum TimingMode {
    /// The plant waits for Command k before integrating step k: deterministic.
    #[default]
    Lockstep,
    /// The plant steps on absolute deadlines t0 + k h; a late command is replaced by the last one.
    Realtime,
}

impl TimingMode {
    pub fn name(self) -> &'static str {
        match self {
            TimingMode::Lockstep => "lockstep",
            TimingMode::Realtime => "realtime",
        }
    }
}

/// Options common to the plant, supervisor, controller and viewer-bridge processes.
#[derive(Args, Clone, Debug)]
pub struct ProcessArgs {
    /// Run id: services are named dfav/<run-id>/...
    #[arg(long)]
    pub run_id: String,
    /// Scenario file (TOML; `dfav run` writes the resolved one into the run folder).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Timing mode.
    #[arg(long, value_enum, default_value_t = TimingMode::Lockstep)]
    pub mode: TimingMode,
    /// Control rate in Hz (default: the scenario's sim.rate).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Wait strategy: event, busy-poll, spin-then-wait[:MICROS].
    #[arg(long, default_value = "event", value_parser = WaitStrategy::parse)]
    pub wait: WaitStrategy,
    #[command(flatten)]
    pub rt: RtOptions,
    /// Exit when the launching process dies (set by `dfav run`).
    #[arg(long)]
    pub die_with_parent: bool,
    /// A wait for a peer longer than this (ms) checks the peer's liveness (iceoryx2 node state)
    /// and its heartbeat: a dead peer is detected within one such slice.
    #[arg(long, default_value_t = DEFAULT_LOCKSTEP_TIMEOUT_MS)]
    pub lockstep_timeout_ms: u64,
    /// Fault injection: drop every N-th message this process publishes on its main service
    /// (plant: state, supervisor: mode, controller: command). 0: never.
    #[arg(long, default_value_t = 0)]
    pub drop_every: u64,
}

/// Realtime: how long the supervisor and the controller wait for their next message before they
/// check that the plant is still alive (in lockstep: `--lockstep-timeout-ms`, which also tells a
/// lost message from a slow one). Long on purpose, so that in a steady run the wait's timer is
/// never the core's next timer event: waking a receiver cancels its timer, and cancelling the
/// next event reprograms the core's timer device, a trip through the hypervisor on a VM. With the
/// controller's 2 ms and the supervisor's 3 periods, that cost 6-7 µs on the hop whose receiver
/// held the next timer (1 kHz spin-then-wait: Mode k stamp to the controller's return from
/// `select`, p50 15.9 against the raw chain relay's 8.2 µs; the relays waited 5 s). A dead peer is
/// still detected at once by the plant (its deadline) and the launcher; this only bounds how
/// long a supervisor or controller outlives a plant that died.
pub const REALTIME_LIVENESS_SLICE: Duration = Duration::from_millis(100);

/// `--lockstep-timeout-ms` unless given.
pub const DEFAULT_LOCKSTEP_TIMEOUT_MS: u64 = 2;

/// How long a wait for the upstream peer lasts before the peer's liveness is checked, in `mode`
/// with `--lockstep-timeout-ms` = `lockstep_timeout_ms` (the bench's chain relays use it too).
pub fn peer_wait_slice(mode: TimingMode, lockstep_timeout_ms: u64) -> Duration {
    match mode {
        TimingMode::Lockstep => Duration::from_millis(lockstep_timeout_ms.max(1)),
        TimingMode::Realtime => REALTIME_LIVENESS_SLICE,
    }
}

impl ProcessArgs {
    /// [`peer_wait_slice`] for this process.
    pub fn peer_wait_slice(&self) -> Duration {
        peer_wait_slice(self.mode, self.lockstep_timeout_ms)
    }
}

/// The outcome of setting a real-time option: applied, or why not.
#[derive(Clone, Debug)]
pub struct OptionOutcome {
    pub option: String,
    pub applied: bool,
    pub detail: String,
}

/// Real-time options of a loop process (the dfav processes and the bench's chain nodes alike).
#[derive(Args, Clone, Debug, Default)]
pub struct RtOptions {
    /// Pin this process to a CPU core.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority (1-99); needs CAP_SYS_NICE.
    #[arg(long)]
    pub fifo: Option<i32>,
    /// Lock memory (mlockall).
    #[arg(long)]
    pub mlock: bool,
    /// Hold a CPU wake-up latency limit (PM QoS, /dev/cpu_dma_latency) in microseconds while
    /// this process lives; 0 keeps idle cores out of halt (as cyclictest does by default).
    #[arg(long)]
    pub cpu_dma_latency: Option<i32>,
}

impl RtOptions {
    /// Apply --cpu, --fifo, --mlock and --cpu-dma-latency. Failures are reported, not fatal.
    pub fn apply(&self) -> Vec<OptionOutcome> {
        let mut out = vec![];
        if let Some(cpu) = self.cpu {
            out.push(outcome(&format!("cpu={cpu}"), pin_to_cpu(cpu)));
        }
        if let Some(prio) = self.fifo {
            out.push(outcome(&format!("fifo={prio}"), set_fifo(prio)));
        }
        if self.mlock {
            let r = nix::sys::mman::mlockall(
                nix::sys::mman::MlockAllFlags::MCL_CURRENT
                    | nix::sys::mman::MlockAllFlags::MCL_FUTURE,
            );
            out.push(outcome(
                "mlockall",
                r.map(|_| String::new()).map_err(|e| e.to_string()),
            ));
        }
        if let Some(us) = self.cpu_dma_latency {
            out.push(outcome(
                &format!("cpu-dma-latency={us}"),
                hold_cpu_dma_latency(us),
            ));
        }
        out
    }
}

impl ProcessArgs {
    /// Apply --die-with-parent and the real-time options. Failures are reported, not fatal.
    pub fn apply_process_options(&self) -> Vec<OptionOutcome> {
        let mut out = vec![];
        if self.die_with_parent {
            let parent = nix::unistd::getppid();
            let r = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM);
            if nix::unistd::getppid() != parent {
                // The parent died before the death signal was armed.
                std::process::exit(3);
            }
            out.push(outcome(
                "die-with-parent",
                r.map(|_| String::new()).map_err(|e| e.to_string()),
            ));
        }
        out.extend(self.rt.apply());
        out
    }
}

const CPU_DMA_LATENCY: &str = "/dev/cpu_dma_latency";

/// The open PM QoS request of this process: the kernel keeps it while the file stays open.
static PM_QOS_REQUEST: std::sync::Mutex<Option<std::fs::File>> = std::sync::Mutex::new(None);

/// Ask the kernel to keep every CPU's wake-up latency at or under `us` microseconds (PM QoS,
/// `/dev/cpu_dma_latency`) for as long as this process lives. With 0 an idle core polls instead of
/// halting, so a timer or an event wakes it without the exit to the hypervisor that a halted vCPU
/// costs (on this VM: cyclictest's p99 38 us with it, 92 us without; cyclictest holds 0 by
/// default). Costs: idle cores spin. Returns the limit the kernel then applies (the minimum over
/// every holder), or why the request was refused (it needs write access to the device, i.e. root).
pub fn hold_cpu_dma_latency(us: i32) -> Result<String, String> {
    use std::io::Write;
    if us < 0 {
        return Err(format!("{us} us: the latency limit must be >= 0"));
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(CPU_DMA_LATENCY)
        .map_err(|e| format!("{CPU_DMA_LATENCY}: {e}"))?;
    f.write_all(&us.to_ne_bytes())
        .map_err(|e| format!("{CPU_DMA_LATENCY}: {e}"))?;
    *PM_QOS_REQUEST.lock().unwrap_or_else(|e| e.into_inner()) = Some(f);
    Ok(match current_cpu_dma_latency() {
        Some(now) => format!("in force: {now} us"),
        None => String::new(),
    })
}

/// The CPU wake-up latency limit the kernel applies now (the minimum of all PM QoS requests), in
/// microseconds; `None` when it cannot be read.
pub fn current_cpu_dma_latency() -> Option<i32> {
    use std::io::Read;
    let mut b = [0u8; 4];
    std::fs::File::open(CPU_DMA_LATENCY)
        .and_then(|mut f| f.read_exact(&mut b))
        .ok()?;
    Some(i32::from_ne_bytes(b))
}

fn outcome(option: &str, r: Result<String, String>) -> OptionOutcome {
    match r {
        Ok(detail) => OptionOutcome {
            option: option.into(),
            applied: true,
            detail,
        },
        Err(detail) => OptionOutcome {
            option: option.into(),
            applied: false,
            detail,
        },
    }
}

/// Pin the calling process to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Result<String, String> {
    let mut set = nix::sched::CpuSet::new();
    set.set(cpu).map_err(|e| format!("cpu {cpu}: {e}"))?;
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &set)
        .map_err(|e| format!("cpu {cpu}: {e}"))?;
    Ok(String::new())
}

/// SCHED_FIFO at `prio` through `chrt` semantics; this build uses the rlimit check and reports.
pub fn set_fifo(prio: i32) -> Result<String, String> {
    if !(1..=99).contains(&prio) {
        return Err(format!("priority {prio} outside 1..=99"));
    }
    // std/nix offer no safe sched_setscheduler; use the `chrt` utility on ourselves.
    let pid = std::process::id().to_string();
    let status = std::process::Command::new("chrt")
        .args(["-f", "-p", &prio.to_string(), &pid])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .output()
        .map_err(|e| format!("chrt not available: {e}"))?;
    if status.status.success() {
        Ok(String::new())
    } else {
        Err(String::from_utf8_lossy(&status.stderr).trim().to_string())
    }
}

/// SIGTERM / SIGINT received?
#[derive(Clone)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// Register SIGTERM, SIGINT and SIGHUP.
    pub fn install() -> StopFlag {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [
            signal_hook::consts::SIGTERM,
            signal_hook::consts::SIGINT,
            signal_hook::consts::SIGHUP,
        ] {
            let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        }
        StopFlag(flag)
    }
    pub fn stopped(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Publishes this process's heartbeat.
///
/// What a beat says depends on the timing mode. Lockstep: "step k handled", right after the
/// step's message, every step ([`Heartbeat::handled`]); a reader that sees step k without the
/// message of step k knows that the message was lost. Realtime: the message of step k itself is
/// the liveness signal (State k, Mode k and Command k arrive every period, and the plant counts
/// a late Command as a miss and flies the failsafe after a few), so the supervisor and the
/// controller send no RUNNING beats there, only READY and DONE; the plant beats every
/// [`REALTIME_BEAT_PERIOD_S`] after its integration, when the chain is idle until the next step
/// ([`Heartbeat::after_step`]). A beat costs the core it runs on 2-7 µs (an iceoryx2 send, cold
/// every few ms), and a supervisor or controller has no idle moment of its own: right after the
/// step's message it sat on the loop's critical path (session 3: ~7 µs per hop, most of the 1 kHz
/// p99 samples); on a timer half a period later it still cost the 10 kHz loop its p99 (a short
/// timer on the loop's core, its interrupt, two more context switches and the send: 10 s 10 kHz
/// event, 825 of the 999 samples over p99 were beat steps; loop p99 86-91 µs, 66-70 µs without).
pub struct Heartbeat {
    sender: Sender<HeartbeatMsg>,
    role: Role,
    seq: u64,
    pid: u32,
    /// Realtime: the plant beats every this many steps ([`realtime_beat_every`]).
    every: u64,
}

impl Heartbeat {
    pub fn new(bus: &Bus) -> Result<Heartbeat, BusError> {
        let sender = bus.heartbeat(bus.role())?.sender()?;
        Ok(Heartbeat {
            sender,
            role: bus.role(),
            seq: 0,
            pid: std::process::id(),
            every: REALTIME_BEAT_EVERY,
        })
    }

    /// Realtime beats ([`Heartbeat::after_step`]) at `rate_hz`: one every
    /// [`REALTIME_BEAT_PERIOD_S`], and at most every [`REALTIME_BEAT_EVERY`] steps.
    pub fn paced(mut self, rate_hz: f64) -> Heartbeat {
        self.every = realtime_beat_every(rate_hz);
        self
    }

    /// Step `k` handled, right after publishing its message: lockstep beats now (the peers tell a
    /// lost message from a slow one by it); realtime does not (the message is the signal).
    pub fn handled(&mut self, k: u64, mode: TimingMode) {
        if mode == TimingMode::Lockstep {
            self.beat(life::RUNNING, k);
        }
    }

    /// Realtime plant, after integrating step `k` (the chain is idle until the next deadline):
    /// a RUNNING beat every [`realtime_beat_every`] steps.
    pub fn after_step(&mut self, k: u64, mode: TimingMode) {
        if mode == TimingMode::Realtime && k.is_multiple_of(self.every) {
            self.beat(life::RUNNING, k);
        }
    }

    /// Publish `life` and the last step this process handled (without a wake-up: heartbeat
    /// readers poll).
    pub fn beat(&mut self, life: u32, step: u64) {
        self.seq += 1;
        let msg = HeartbeatMsg {
            header: Header::new(self.seq, clock::now_ns()),
            role: self.role as u32,
            pid: self.pid,
            life,
            _pad: 0,
            step,
        };
        let _ = self.sender.send_silent(&msg);
    }
}

/// Realtime: the plant's RUNNING heartbeat at most every this many steps ...
pub const REALTIME_BEAT_EVERY: u64 = 32;
/// ... and at most this often (seconds): 32 steps at 1 kHz, 320 at 10 kHz.
pub const REALTIME_BEAT_PERIOD_S: f64 = 0.032;

/// Steps between two realtime RUNNING beats of the plant at `rate_hz`.
pub fn realtime_beat_every(rate_hz: f64) -> u64 {
    let by_time = (rate_hz * REALTIME_BEAT_PERIOD_S).round();
    if by_time.is_finite() && by_time > REALTIME_BEAT_EVERY as f64 {
        by_time as u64
    } else {
        REALTIME_BEAT_EVERY
    }
}

/// What one process knows of a peer: its heartbeat (life, pid, last step) and its iceoryx2 node.
pub struct PeerWatch {
    rx: Receiver<HeartbeatMsg>,
    role: Role,
    run_id: String,
    /// Last step the peer reported as handled (None before its first RUNNING beat).
    pub step: Option<u64>,
    /// Pid of the peer's latest READY beat (a new pid: the peer was restarted).
    pub pid: u32,
}

impl PeerWatch {
    pub fn new(bus: &Bus, role: Role) -> Result<PeerWatch, BusError> {
        Ok(PeerWatch {
            rx: bus.heartbeat(role)?.receiver(64)?,
            role,
            run_id: bus.run_id().to_string(),
            step: None,
            pid: 0,
        })
    }

    pub fn role(&self) -> Role {
        self.role
    }

    /// Read the beats received so far. Returns true when a new process of this role announced
    /// READY (it joined or rejoined the run).
    pub fn poll(&mut self) -> bool {
        let mut joined = false;
        while let Ok(Some(hb)) = self.rx.try_recv() {
            if hb.life == life::READY && hb.pid != self.pid {
                joined = true;
                self.pid = hb.pid;
                self.step = None;
            }
            if hb.life == life::DONE {
                self.pid = hb.pid;
            }
            if hb.life == life::RUNNING {
                self.pid = hb.pid;
                self.step = Some(self.step.map_or(hb.step, |s| s.max(hb.step)));
            }
        }
        joined
    }

    /// Has the peer reported step `k` as handled (its message for k was published or lost)?
    pub fn handled(&self, k: u64) -> bool {
        self.step.is_some_and(|s| s >= k)
    }

    /// Is the peer alive? Once its heartbeat named its pid: that process exists and is not a
    /// zombie (microseconds; a killed process is dead at once). Before: its iceoryx2 node is
    /// alive (`peer_alive`, milliseconds: it lists every node of the machine).
    pub fn alive(&self) -> bool {
        if self.pid != 0 {
            process_alive(self.pid)
        } else {
            crate::peer_alive(&self.run_id, self.role)
        }
    }
}

/// Does process `pid` exist and is it not a zombie (dead, not yet reaped)?
pub fn process_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // "pid (comm) S ...": the state follows the last ')'.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.trim_start().chars().next())
            .is_some_and(|state| !matches!(state, 'Z' | 'X' | 'x')),
        Err(_) => false,
    }
}

/// Fault injection at the publisher: drops every N-th message (counted from 1).
#[derive(Clone, Copy, Debug, Default)]
pub struct Dropper {
    every: u64,
    count: u64,
    pub dropped: u64,
}

impl Dropper {
    pub fn new(every: u64) -> Dropper {
        Dropper {
            every,
            ..Dropper::default()
        }
    }

    /// Call once per message: true if this one is to be dropped.
    pub fn drop_this(&mut self) -> bool {
        self.count += 1;
        let drop = self.every > 0 && self.count.is_multiple_of(self.every);
        self.dropped += u64::from(drop);
        drop
    }
}

/// Wait until each role in `roles` has published a READY (or later) heartbeat.
pub fn wait_for_peers(
    bus: &Bus,
    roles: &[Role],
    timeout: Duration,
    stop: &StopFlag,
) -> Result<(), BusError> {
    let receivers = roles
        .iter()
        .map(|r| {
            bus.heartbeat(*r)
                .and_then(|t| t.receiver(4))
                .map(|rx| (*r, rx))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let deadline = clock::now_ns() + timeout.as_nanos() as u64;
    let mut ready = vec![false; roles.len()];
    while !ready.iter().all(|r| *r) {
        for (i, (_, rx)) in receivers.iter().enumerate() {
            while let Some(hb) = rx.try_recv()? {
                if hb.life >= life::READY {
                    ready[i] = true;
                }
            }
        }
        if stop.stopped() {
            return Err(BusError::Other(
                "stopped by a signal while waiting for peers".into(),
            ));
        }
        if clock::now_ns() > deadline {
            let missing: Vec<&str> = roles
                .iter()
                .zip(&ready)
                .filter(|(_, r)| !**r)
                .map(|(role, _)| role.name())
                .collect();
            return Err(BusError::Other(format!(
                "peers not ready after {:.1} s: {} (run id {})",
                timeout.as_secs_f64(),
                missing.join(", "),
                bus.run_id()
            )));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

/// Print a one-line error for `process` and return the exit code 1.
pub fn fail(process: &str, msg: impl std::fmt::Display) -> std::process::ExitCode {
    eprintln!("{process}: error: {msg}");
    std::process::ExitCode::from(1)
}

/// Before the first sample: announce READY every few milliseconds (a heartbeat subscriber that
/// joins later sees it), and wait for the first sample on `rx`.
pub fn announce_ready_until_first<
    T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static,
>(
    rx: &crate::Receiver<T>,
    heartbeat: &mut Heartbeat,
    wait: WaitStrategy,
    stop: &StopFlag,
    startup_timeout: Duration,
) -> Result<T, String> {
    let deadline = clock::now_ns() + startup_timeout.as_nanos() as u64;
    loop {
        heartbeat.beat(life::READY, 0);
        if let Some(first) = rx
            .recv_timeout(Duration::from_millis(5), wait)
            .map_err(|e| e.to_string())?
        {
            return Ok(first);
        }
        if stop.stopped() {
            return Err("stopped by a signal before the run started".into());
        }
        if clock::now_ns() > deadline {
            return Err(format!(
                "no data on {} within {:.0} s of start",
                rx.name(),
                startup_timeout.as_secs_f64()
            ));
        }
    }
}

/// Print each real-time option's outcome on stderr (the launcher copies them into report.json).
pub fn report_options(process: &str, outcomes: &[OptionOutcome]) {
    for o in outcomes {
        if o.applied {
            eprintln!("{process}: option {}: applied", o.option);
        } else {
            eprintln!(
                "{process}: warning: option {} not applied: {}",
                o.option, o.detail
            );
        }
    }
}

/// Keep `cpus` out of halt while the guard lives: each core's PM QoS resume-latency limit
/// (`/sys/devices/system/cpu/cpuN/power/pm_qos_resume_latency_us`) is set to `n/a` (no wake-up
/// latency tolerated: the idle loop polls) and restored when the last holder lets go.
///
/// Per core rather than `/dev/cpu_dma_latency` (which binds every core): on this 2-core VM
/// keeping both vCPUs polling made the hypervisor deschedule them for about 8 ms several times a
/// minute (cyclictest, 30 s runs: 5-14 wake-ups over 1 ms with the global limit, 0-1 with core 1
/// alone), while the core the loop sleeps on polling gives the same p99 (43-57 us vs 75-149 us
/// halting). The value outlives the process that set it, so holders share a ledger
/// (`/dev/shm/dfav-pm-qos`, under a file lock: core, original value, holder pids): the first
/// holder saves the original, the last live one restores it, holders that died are pruned.
/// Hold it from a process that ends however its parent ends (`dfav pm-qos-guard`).
pub struct CoresAwake {
    cpus: Vec<usize>,
}

const PM_QOS_LEDGER: &str = "/dev/shm/dfav-pm-qos";

fn resume_latency_path(cpu: usize) -> std::path::PathBuf {
    std::path::PathBuf::from(format!(
        "/sys/devices/system/cpu/cpu{cpu}/power/pm_qos_resume_latency_us"
    ))
}

/// One ledger line: core, its original value, the pids holding it.
struct LedgerEntry {
    cpu: usize,
    original: String,
    holders: Vec<u32>,
}

/// Run `f` on the ledger under an exclusive lock, and write back what it leaves.
fn with_ledger<R>(f: impl FnOnce(&mut Vec<LedgerEntry>) -> Result<R, String>) -> Result<R, String> {
    use std::io::{Read, Seek, Write};
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(PM_QOS_LEDGER)
        .map_err(|e| format!("{PM_QOS_LEDGER}: {e}"))?;
    file.lock()
        .map_err(|e| format!("{PM_QOS_LEDGER}: lock: {e}"))?;
    let mut text = String::new();
    file.read_to_string(&mut text)
        .map_err(|e| format!("{PM_QOS_LEDGER}: {e}"))?;
    let mut entries: Vec<LedgerEntry> = text
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let cpu = it.next()?.parse().ok()?;
            let original = it.next()?.to_string();
            let holders = it.filter_map(|p| p.parse().ok()).collect();
            Some(LedgerEntry {
                cpu,
                original,
                holders,
            })
        })
        .collect();
    // Holders that died (SIGKILL) hold nothing.
    for e in entries.iter_mut() {
        e.holders.retain(|&pid| process_alive(pid));
    }
    let out = f(&mut entries);
    let text: String = entries
        .iter()
        .map(|e| {
            let pids: Vec<String> = e.holders.iter().map(|p| p.to_string()).collect();
            format!("{} {} {}\n", e.cpu, e.original, pids.join(" "))
        })
        .collect();
    let _ = file.set_len(0);
    let _ = file.rewind();
    let _ = file.write_all(text.as_bytes());
    out
}

impl CoresAwake {
    pub fn hold(cpus: &[usize]) -> Result<CoresAwake, String> {
        let me = std::process::id();
        with_ledger(|entries| {
            for &cpu in cpus {
                let path = resume_latency_path(cpu);
                let now = std::fs::read_to_string(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                let i = match entries.iter().position(|e| e.cpu == cpu) {
                    Some(i) => i,
                    None => {
                        entries.push(LedgerEntry {
                            cpu,
                            original: now.trim().to_string(),
                            holders: vec![],
                        });
                        entries.len() - 1
                    }
                };
                if entries[i].holders.is_empty() {
                    // Nobody alive holds it: what is there now is the system's own value
                    // (unless a holder died and left `n/a`: then keep the original on record).
                    if now.trim() != "n/a" {
                        entries[i].original = now.trim().to_string();
                    }
                }
                std::fs::write(&path, "n/a").map_err(|e| format!("{}: {e}", path.display()))?;
                entries[i].holders.push(me);
            }
            Ok(())
        })?;
        Ok(CoresAwake {
            cpus: cpus.to_vec(),
        })
    }

    /// What each core is set to, e.g. `cpu1 n/a (was 0)`.
    pub fn describe(&self) -> String {
        let originals = with_ledger(|entries| {
            Ok(entries
                .iter()
                .map(|e| (e.cpu, e.original.clone()))
                .collect::<Vec<_>>())
        })
        .unwrap_or_default();
        self.cpus
            .iter()
            .map(|&cpu| {
                let now = core_resume_latency(cpu).unwrap_or_default();
                let was = originals
                    .iter()
                    .find(|(c, _)| *c == cpu)
                    .map(|(_, o)| o.clone())
                    .unwrap_or_default();
                format!("cpu{cpu} {now} (was {was})")
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl Drop for CoresAwake {
    fn drop(&mut self) {
        let me = std::process::id();
        let _ = with_ledger(|entries| {
            for e in entries.iter_mut().filter(|e| self.cpus.contains(&e.cpu)) {
                e.holders.retain(|&p| p != me);
                if e.holders.is_empty() {
                    let _ = std::fs::write(resume_latency_path(e.cpu), &e.original);
                }
            }
            entries.retain(|e| !e.holders.is_empty());
            Ok(())
        });
    }
}

/// The resume-latency limit of `cpu` now (`n/a`, `0` = none, or microseconds).
pub fn core_resume_latency(cpu: usize) -> Option<String> {
    std::fs::read_to_string(resume_latency_path(cpu))
        .ok()
        .map(|s| s.trim().to_string())
}

#[cfg(test)]
mod peer_wait_tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        common: ProcessArgs,
    }

    fn args(extra: &[&str]) -> ProcessArgs {
        let base = ["p", "--run-id", "r", "--scenario", "s.toml"];
        Cli::parse_from(base.iter().chain(extra)).common
    }

    #[test]
    fn realtime_waits_in_long_slices_lockstep_in_the_configured_ones() {
        let realtime = args(&["--mode", "realtime", "--lockstep-timeout-ms", "7"]);
        assert_eq!(realtime.peer_wait_slice(), REALTIME_LIVENESS_SLICE);
        // Longer than the slowest kernel tick (HZ = 100): with the tick running, the wait's timer
        // is never the core's next one.
        assert!(REALTIME_LIVENESS_SLICE >= Duration::from_millis(20));
        let lockstep = args(&["--mode", "lockstep", "--lockstep-timeout-ms", "7"]);
        assert_eq!(lockstep.peer_wait_slice(), Duration::from_millis(7));
        let zero = args(&["--lockstep-timeout-ms", "0"]);
        assert_eq!(zero.peer_wait_slice(), Duration::from_millis(1));
    }
}
