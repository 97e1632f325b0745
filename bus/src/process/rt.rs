//! Real-time options of a loop process: core pinning, SCHED_FIFO, mlockall and PM QoS (the
//! global `/dev/cpu_dma_latency` request and the per-core resume-latency guard).

use super::life::process_alive;
use super::ProcessArgs;
use clap::Args;
use std::fmt;

/// A real-time option or PM QoS request that could not be applied: what (a device, a core, a
/// priority; may be empty) and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RtError {
    pub what: String,
    pub reason: String,
}

impl RtError {
    pub fn new(what: impl Into<String>, reason: impl fmt::Display) -> RtError {
        RtError {
            what: what.into(),
            reason: reason.to_string(),
        }
    }
}

impl fmt::Display for RtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.what.is_empty() {
            f.write_str(&self.reason)
        } else {
            write!(f, "{}: {}", self.what, self.reason)
        }
    }
}

impl std::error::Error for RtError {}

/// The message of a failed option, where a binary prints it.
impl From<RtError> for String {
    fn from(e: RtError) -> String {
        e.to_string()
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
                r.map(|_| String::new()).map_err(|e| RtError::new("", e)),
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
    /// Apply --die-with-parent and the real-time options (with `--gate`, those once the gate
    /// opens: [`Gate::pass`](super::Gate::pass)). Failures are reported, not fatal.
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
                r.map(|_| String::new()).map_err(|e| RtError::new("", e)),
            ));
        }
        if !self.gate {
            out.extend(self.rt.apply());
        }
        out
    }
}

const CPU_DMA_LATENCY: &str = "/dev/cpu_dma_latency";

/// The open PM QoS request of this process: the kernel keeps it while the file stays open.
static PM_QOS_REQUEST: std::sync::Mutex<Option<std::fs::File>> = std::sync::Mutex::new(None);

/// Ask the kernel to keep every CPU's wake-up latency at or under `us` microseconds (PM QoS,
/// `/dev/cpu_dma_latency`) for as long as this process lives. With 0 an idle core polls instead of
/// halting, so a timer or an event wakes it without the exit to the hypervisor that a halted vCPU
/// costs (docs/performance.md has cyclictest's p99 with it and without; cyclictest holds 0 by
/// default). Costs: idle cores spin. Returns the limit the kernel then applies (the minimum over
/// every holder), or why the request was refused (it needs write access to the device, i.e. root).
pub fn hold_cpu_dma_latency(us: i32) -> Result<String, RtError> {
    use std::io::Write;
    if us < 0 {
        return Err(RtError::new(
            format!("{us} us"),
            "the latency limit must be >= 0",
        ));
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(CPU_DMA_LATENCY)
        .map_err(|e| RtError::new(CPU_DMA_LATENCY, e))?;
    f.write_all(&us.to_ne_bytes())
        .map_err(|e| RtError::new(CPU_DMA_LATENCY, e))?;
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

fn outcome(option: &str, r: Result<String, RtError>) -> OptionOutcome {
    match r {
        Ok(detail) => OptionOutcome {
            option: option.into(),
            applied: true,
            detail,
        },
        Err(e) => OptionOutcome {
            option: option.into(),
            applied: false,
            detail: e.to_string(),
        },
    }
}

/// Pin the calling process to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Result<String, RtError> {
    let mut set = nix::sched::CpuSet::new();
    set.set(cpu)
        .map_err(|e| RtError::new(format!("cpu {cpu}"), e))?;
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), &set)
        .map_err(|e| RtError::new(format!("cpu {cpu}"), e))?;
    Ok(String::new())
}

/// The CPUs this process may run on (its affinity mask: all online CPUs, or the set a cpuset,
/// `taskset`, Slurm or Kubernetes gave it), lowest first; 0..available_parallelism if the mask
/// cannot be read.
pub fn allowed_cpus() -> Vec<usize> {
    let from_mask = nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0))
        .ok()
        .map(|set| {
            (0..nix::sched::CpuSet::count())
                .filter(|&c| set.is_set(c).unwrap_or(false))
                .collect::<Vec<_>>()
        })
        .filter(|cpus| !cpus.is_empty());
    from_mask.unwrap_or_else(|| {
        (0..std::thread::available_parallelism().map_or(1, |n| n.get())).collect()
    })
}

/// SCHED_FIFO at `prio` through `chrt` semantics; this build uses the rlimit check and reports.
pub fn set_fifo(prio: i32) -> Result<String, RtError> {
    if !(1..=99).contains(&prio) {
        return Err(RtError::new(format!("priority {prio}"), "outside 1..=99"));
    }
    // std/nix offer no safe sched_setscheduler; use the `chrt` utility on ourselves.
    let pid = std::process::id().to_string();
    let status = std::process::Command::new("chrt")
        .args(["-f", "-p", &prio.to_string(), &pid])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .output()
        .map_err(|e| RtError::new("chrt not available", e))?;
    if status.status.success() {
        Ok(String::new())
    } else {
        Err(RtError::new(
            "",
            String::from_utf8_lossy(&status.stderr).trim(),
        ))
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
fn with_ledger<R>(
    f: impl FnOnce(&mut Vec<LedgerEntry>) -> Result<R, RtError>,
) -> Result<R, RtError> {
    use std::io::{Read, Seek, Write};
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(PM_QOS_LEDGER)
        .map_err(|e| RtError::new(PM_QOS_LEDGER, e))?;
    file.lock()
        .map_err(|e| RtError::new(PM_QOS_LEDGER, format!("lock: {e}")))?;
    let mut text = String::new();
    file.read_to_string(&mut text)
        .map_err(|e| RtError::new(PM_QOS_LEDGER, e))?;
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
    pub fn hold(cpus: &[usize]) -> Result<CoresAwake, RtError> {
        let me = std::process::id();
        with_ledger(|entries| {
            for &cpu in cpus {
                let path = resume_latency_path(cpu);
                let now = std::fs::read_to_string(&path)
                    .map_err(|e| RtError::new(path.display().to_string(), e))?;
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
                std::fs::write(&path, "n/a")
                    .map_err(|e| RtError::new(path.display().to_string(), e))?;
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
