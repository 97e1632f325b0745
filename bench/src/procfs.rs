//! What /proc shows of a run's processes while it runs: peak RSS, scheduling policy, affinity
//! and locked memory, sampled from a thread; and the peak RSS of each process over all runs.

use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What the bench saw of one process of a run in /proc while it ran.
#[derive(Clone, Debug, Default)]
pub(super) struct ProcSeen {
    pub(super) name: String,
    pub(super) vm_hwm_kb: u64,
    pub(super) vm_lck_kb: u64,
    pub(super) cpus_allowed: String,
    pub(super) policy: u32,
    pub(super) rt_priority: u32,
}

impl ProcSeen {
    pub(super) fn json(&self) -> Value {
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
pub(super) fn sampler(root: u32, done: Arc<AtomicBool>) -> Arc<Mutex<BTreeMap<u32, ProcSeen>>> {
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

#[derive(Default)]
pub(super) struct Peaks(pub(super) BTreeMap<String, (f64, String)>);

impl Peaks {
    pub(super) fn add(&mut self, procs: &[ProcSeen], context: &str) {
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
