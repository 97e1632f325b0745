//! Whether each real-time option a setup asked for took effect in the loop processes, and why not.

use super::launch::LoopRun;
use super::procfs::ProcSeen;
use super::setup::Setup;
use serde_json::{json, Value};

/// Did pinning, SCHED_FIFO and mlockall take effect in the loop processes (seen in /proc), and
/// why not (the chain nodes apply the same options with the same functions and report errors)?
pub(super) fn option_report(setup: &Setup, run: &LoopRun, chain: &Value) -> Vec<Value> {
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
        let held = run.report.timing.pm_qos.as_deref().unwrap_or("");
        out.push(json!({"option": format!("pm-qos {cores}"), "took_effect": !held.is_empty(),
            "seen": held, "why_not": if held.is_empty() { "not held: see the run's warning (needs root for sysfs and /dev/cpu_dma_latency)" } else { "" }}));
    }
    for s in &setup.skipped {
        out.push(json!({"option": s, "took_effect": false, "seen": "", "why_not": "skipped by the bench"}));
    }
    out
}
