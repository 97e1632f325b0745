//! Built-in fault injection (`dfav run --inject ...`, repeatable), in both timing modes:
//!
//! | spec                  | what happens                                                        |
//! |-----------------------|---------------------------------------------------------------------|
//! | `kill:PROCESS@T`      | the launcher sends SIGKILL to PROCESS once the recorder passes sim time T |
//! | `stall:PROCESS@T:MS`  | SIGSTOP at sim time T, SIGCONT MS milliseconds (wall clock) later    |
//! | `corrupt-command@T`   | the controller publishes one Command with a NaN thrust at the first step with t >= T (a flag passed to the controller process) |
//! | `mute:controller@T:MS` | the controller publishes no Command for the steps with t in [T, T + MS/1000) (sim time) but stays alive and keeps reporting its steps: a silent seat, exact in lockstep |
//! | `drop:SERVICE:N`      | the publisher of SERVICE (state, mode, command) skips every N-th message on the loop (a dropped State still reaches the recorder: the record is the plant's) |
//! | `order-stuck`         | busy-poll: the controller's order watch judges every step out of the core's round-robin order, as if no draw ever restored it, so it falls back to waiting for Mode by event after `bus::yield_order::FALLBACK_STEPS` steps (a flag passed to the controller) |
//!
//! PROCESS is plant, supervisor, controller or viewer-bridge (bridge). Sim time T is reached when
//! the recorder's progress passes it; in lockstep the plant may then be up to the flow-control
//! window (512 steps) ahead, so the step a kill lands at is reported, not assumed.

use crate::value::ValueError;
use serde_json::{json, Value};

#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    Kill {
        process: &'static str,
        at: f64,
    },
    Stall {
        process: &'static str,
        at: f64,
        ms: u64,
    },
    CorruptCommand {
        at: f64,
    },
    Mute {
        at: f64,
        ms: u64,
    },
    Drop {
        service: &'static str,
        every: u64,
    },
    OrderStuck,
}

const PROCESSES: [&str; 4] = ["plant", "supervisor", "controller", "viewer-bridge"];

impl Fault {
    /// Parse one `--inject` value.
    pub fn parse(spec: &str) -> Result<Fault, ValueError> {
        let bad = |why: &str| ValueError(format!("--inject {spec}: {why}"));
        if spec == "order-stuck" {
            return Ok(Fault::OrderStuck);
        }
        let (kind, rest) = spec.split_once([':', '@']).ok_or_else(|| {
            bad("expected kill:PROCESS@T, stall:PROCESS@T:MS, mute:controller@T:MS, corrupt-command@T, drop:SERVICE:N or order-stuck")
        })?;
        match kind {
            "kill" => {
                let (p, t) = rest
                    .split_once('@')
                    .ok_or_else(|| bad("expected kill:PROCESS@T"))?;
                Ok(Fault::Kill {
                    process: process(p).ok_or_else(|| bad(&unknown_process(p)))?,
                    at: sim_time(t).map_err(|e| bad(&e.0))?,
                })
            }
            "stall" => {
                let (p, rest) = rest
                    .split_once('@')
                    .ok_or_else(|| bad("expected stall:PROCESS@T:MS"))?;
                let (t, ms) = rest
                    .split_once(':')
                    .ok_or_else(|| bad("expected stall:PROCESS@T:MS"))?;
                Ok(Fault::Stall {
                    process: process(p).ok_or_else(|| bad(&unknown_process(p)))?,
                    at: sim_time(t).map_err(|e| bad(&e.0))?,
                    ms: count(ms, 600_000).map_err(|e| bad(&format!("MS: {e}")))?,
                })
            }
            "mute" => {
                let usage = "expected mute:controller@T:MS";
                let (p, rest) = rest.split_once('@').ok_or_else(|| bad(usage))?;
                if p != "controller" {
                    return Err(bad(&format!(
                        "only the controller can be muted (its Command is the step's input), not `{p}`"
                    )));
                }
                let (t, ms) = rest.split_once(':').ok_or_else(|| bad(usage))?;
                Ok(Fault::Mute {
                    at: sim_time(t).map_err(|e| bad(&e.0))?,
                    ms: count(ms, 86_400_000).map_err(|e| bad(&format!("MS: {e}")))?,
                })
            }
            "corrupt-command" => Ok(Fault::CorruptCommand {
                at: sim_time(rest).map_err(|e| bad(&e.0))?,
            }),
            "drop" => {
                let (svc, n) = rest
                    .split_once(':')
                    .ok_or_else(|| bad("expected drop:SERVICE:N"))?;
                let service = ["state", "mode", "command"]
                    .into_iter()
                    .find(|s| *s == svc)
                    .ok_or_else(|| {
                        bad(&format!("unknown service `{svc}` (state, mode, command)"))
                    })?;
                let every = count(n, u64::MAX).map_err(|e| bad(&format!("N: {e}")))?;
                if every < 2 {
                    return Err(bad("N must be at least 2 (N = 1 would drop everything)"));
                }
                Ok(Fault::Drop { service, every })
            }
            other => Err(bad(&format!(
                "unknown fault `{other}` (kill, stall, mute, corrupt-command, drop, order-stuck)"
            ))),
        }
    }

    /// The process whose publisher a `drop` acts on.
    pub fn drop_publisher(&self) -> Option<(&'static str, u64)> {
        match self {
            Fault::Drop { service, every } => Some((
                match *service {
                    "state" => "plant",
                    "mode" => "supervisor",
                    _ => "controller",
                },
                *every,
            )),
            _ => None,
        }
    }

    pub fn spec(&self) -> String {
        match self {
            Fault::Kill { process, at } => format!("kill:{process}@{at}"),
            Fault::Stall { process, at, ms } => format!("stall:{process}@{at}:{ms}"),
            Fault::CorruptCommand { at } => format!("corrupt-command@{at}"),
            Fault::Mute { at, ms } => format!("mute:controller@{at}:{ms}"),
            Fault::Drop { service, every } => format!("drop:{service}:{every}"),
            Fault::OrderStuck => "order-stuck".into(),
        }
    }

    /// Sim time at which the launcher acts (kill, stall), if it does.
    pub fn launcher_time(&self) -> Option<(f64, &'static str)> {
        match self {
            Fault::Kill { process, at } | Fault::Stall { process, at, .. } => Some((*at, process)),
            _ => None,
        }
    }
}

fn process(name: &str) -> Option<&'static str> {
    let name = if name == "bridge" {
        "viewer-bridge"
    } else {
        name
    };
    PROCESSES.into_iter().find(|p| *p == name)
}

fn unknown_process(p: &str) -> String {
    format!("unknown process `{p}` (plant, supervisor, controller, viewer-bridge)")
}

fn sim_time(t: &str) -> Result<f64, ValueError> {
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(ValueError(format!(
            "T `{t}` is not a sim time in seconds >= 0"
        ))),
    }
}

fn count(n: &str, max: u64) -> Result<u64, ValueError> {
    match n.parse::<u64>() {
        Ok(v) if v >= 1 && v <= max => Ok(v),
        _ => Err(ValueError(format!(
            "`{n}` is not a whole number in [1, {max}]"
        ))),
    }
}

/// A launcher-side fault (kill, stall) and what became of it.
pub struct Planned {
    pub fault: Fault,
    /// When it was applied: recorder step, sim time and CLOCK_MONOTONIC ns.
    pub applied: Option<(u64, f64, u64)>,
    pub pid: Option<u32>,
    /// Stall: when to send SIGCONT (CLOCK_MONOTONIC ns), until done.
    pub resume_at: Option<u64>,
    pub note: Option<String>,
}

impl Planned {
    pub fn new(fault: Fault) -> Planned {
        Planned {
            fault,
            applied: None,
            pid: None,
            resume_at: None,
            note: None,
        }
    }

    pub fn to_json(&self) -> Value {
        let (step, t, ns) = match self.applied {
            Some((k, t, ns)) => (json!(k), json!(t), json!(ns)),
            None => (Value::Null, Value::Null, Value::Null),
        };
        json!({
            "spec": self.fault.spec(),
            "applied": self.applied.is_some(),
            "recorder_step": step, "sim_time_s": t, "monotonic_ns": ns,
            "pid": self.pid, "note": self.note,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_kind() {
        assert_eq!(
            Fault::parse("kill:controller@1.5"),
            Ok(Fault::Kill {
                process: "controller",
                at: 1.5
            })
        );
        assert_eq!(
            Fault::parse("stall:bridge@2:300"),
            Ok(Fault::Stall {
                process: "viewer-bridge",
                at: 2.0,
                ms: 300
            })
        );
        assert_eq!(
            Fault::parse("corrupt-command@0.25"),
            Ok(Fault::CorruptCommand { at: 0.25 })
        );
        assert_eq!(
            Fault::parse("mute:controller@0.5:300"),
            Ok(Fault::Mute { at: 0.5, ms: 300 })
        );
        assert_eq!(
            Fault::parse("drop:mode:10"),
            Ok(Fault::Drop {
                service: "mode",
                every: 10
            })
        );
        assert_eq!(Fault::parse("order-stuck"), Ok(Fault::OrderStuck));
    }

    #[test]
    fn refuses_bad_specs_with_the_spec_in_the_message() {
        for bad in [
            "kill:nobody@1",
            "kill:plant",
            "kill:plant@-1",
            "kill:plant@nan",
            "stall:plant@1",
            "stall:plant@1:0",
            "drop:state:1",
            "drop:heartbeat:3",
            "mute:plant@1:10",
            "mute:controller@1",
            "mute:controller@1:0",
            "explode@1",
            "order-stuck@1",
            "",
        ] {
            let e = Fault::parse(bad).unwrap_err();
            assert!(e.contains(&format!("--inject {bad}")), "{e}");
        }
    }
}
