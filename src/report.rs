//! Stage 5 of `dfav run`, report: report.json as a pure function of the plan, what the
//! recorder recorded and what the watch saw: what a run did (scenario, parameters, modes,
//! events, final state, key figures), how well it kept time (latency percentiles, jitter,
//! deadline misses, drops) and what failed. No I/O here: the output stage writes and prints it.

use crate::failsafe::FailsafeCause;
use crate::figures::num;
use crate::flight_quality::flight_quality_json;
use crate::plan::Plan;
use crate::record::{FailsafeSpan, Hygiene, Recording};
use crate::watch::{ProcessRecord, WatchOutcome};
use bus::StateMsg;
use model::signals::PlantMode;
use serde_json::{json, Map, Value};

/// report.json.
pub fn report(plan: &Plan, rec: &Recording, o: &WatchOutcome) -> Value {
    let s = &plan.scenario;
    let scenario_value = serde_json::to_value(s).unwrap_or(Value::Null);
    let h = &rec.hygiene;
    let failure = o.failure();
    let exit_reason = match (&o.plant_end, &failure) {
        (Some(end), _) => end.clone(),
        (None, Some(f)) => format!("failed: {f}"),
        (None, None) => "completed".into(),
    };
    let mut reliability = reliability_json(plan, o, rec);
    if let Some(seat) = remote_seat_json(plan) {
        reliability["remote_seat"] = seat;
    }
    reliability["watchdog"] = json!({
        "hold_ms": s.watchdog.hold_ms,
        "failsafe_ms": s.watchdog.failsafe_ms,
        "silent_steps": h.silent_steps,
        "silences": h.silences,
        "longest_silence_steps": h.longest_silence_steps,
        "longest_silence_ms": h.longest_silence_steps as f64 * 1000.0 / s.sim.rate,
    });
    let wall = o.wall;
    json!({
        "dfav_version": env!("CARGO_PKG_VERSION"),
        "scenario": { "name": s.name, "description": s.description, "source": plan.origin, "resolved": scenario_value },
        "parameters": serde_json::to_value(&s.vehicle).unwrap_or(Value::Null),
        "model": serde_json::to_value(&s.model).unwrap_or(Value::Null),
        "timing_mode": plan.mode.name(),
        "rate_hz": s.sim.rate,
        "wait_strategy": plan.wait.name(),
        "run_id": plan.run_id,
        "steps": rec.steps,
        "sim_time_s": rec.final_state.map(|f| f.t).unwrap_or(0.0),
        "wall_time_s": wall.as_secs_f64(),
        "steps_per_second": if wall.as_secs_f64() > 0.0 { rec.steps as f64 / wall.as_secs_f64() } else { 0.0 },
        "exit_reason": exit_reason,
        "completed": failure.is_none(),
        "failure": failure,
        "modes": rec.modes,
        "estimated_modes": rec.estimated_modes,
        "laws": rec.laws,
        "phases": rec.phases,
        "events": rec.events,
        "final_state": rec.final_state.as_ref().map(state_json),
        "figures": rec.figures.to_json(rec.final_state.as_ref()),
        "flight_quality": flight_quality_json(
            rec.flight_quality.phases(),
            &rec.flight_quality.mission(),
            &rec.phases,
        ),
        "timing": {
            "latency_us": timing_json(rec),
            "deadline_misses": rec.deadline_misses,
            "held_steps": rec.held_steps,
            "dead_peer_waits": rec.dead_peer_waits,
            "late_steps": rec.late_steps,
            "stalls": rec.stalls,
            "late_commands": rec.late_commands,
            "rejected_commands": rec.rejected_commands,
            "busy_poll_order": {
                "steps_out_of_order": rec.steps_out_of_order,
                "redraws": rec.order_redraws,
                "fallbacks": u64::from(rec.order_fallback_at_step.is_some()),
                "fallback_at_step": rec.order_fallback_at_step,
                "out_of_order_at_end": rec.order_flags & bus::order_flags::OUT_OF_ORDER != 0,
            },
            "wait": plan.wait_choice.json(),
            "recorder_gaps": rec.gaps,
            "pm_qos": o.pm_qos,
        },
        "bridge": bridge_json(&reliability, o.bridge_summary.as_ref()),
        "reliability": reliability,
        "bridge_drops": o.bridge_summary.as_ref().and_then(|b| b.get("bridge_drops")).cloned().unwrap_or(Value::Null),
        "processes": o.processes.iter().map(process_json).collect::<Vec<_>>(),
        "external_seats": o.external.iter().map(|s| json!({"role": s.role.name(), "pid": s.pid})).collect::<Vec<_>>(),
    })
}

/// The bridge's own summary, or what became of it if it died.
fn bridge_json(reliability: &Value, summary: Option<&Value>) -> Value {
    let died = reliability["failures"]
        .as_array()
        .and_then(|fs| fs.iter().find(|f| f["process"] == "viewer-bridge"));
    match (died, summary) {
        (Some(f), _) => json!({
            "died": true,
            "status": f["status"],
            "at_step": f["detected_by_launcher"]["recorder_step"],
            "recording": "kept as written up to the bridge's death (the run went on without it)",
        }),
        (None, Some(summary)) => summary.clone(),
        (None, None) => Value::Null,
    }
}

fn process_json(p: &ProcessRecord) -> Value {
    json!({
        "name": p.name, "pid": p.pid,
        "status": p.status,
        "log": p.log.display().to_string(),
        "options": p.options,
    })
}

pub fn state_json(s: &StateMsg) -> Value {
    json!({
        "t": num(s.t), "seq": s.header.seq,
        "mode": PlantMode::from_u32(s.mode).map(|m| m.name()).unwrap_or("?"),
        "x": num(s.pose[0]), "z": num(s.pose[1]), "phi": num(s.pose[2]),
        "xd": num(s.pose[3]), "zd": num(s.pose[4]), "phid": num(s.pose[5]),
        "alpha": num(s.alpha), "beta": num(s.beta), "theta": num(s.theta),
        "alphad": num(s.alphad), "betad": num(s.betad), "thetad": num(s.thetad),
        "u_M": num(s.u_m), "u_M_cmd": num(s.u_m_cmd), "u_F": num(s.u_f),
        "F_X": num(s.f_x), "F_Z": num(s.f_z), "N": num(s.n_wall), "N_g": num(s.n_ground),
    })
}

/// Timing section of the report.
pub fn timing_json(rec: &Recording) -> Value {
    let mut map = Map::new();
    for (name, p) in rec.timing.percentiles() {
        map.insert(
            name.to_string(),
            serde_json::to_value(p).unwrap_or(Value::Null),
        );
    }
    Value::Object(map)
}

/// report.json "reliability": what failed, when it was detected (by the launcher, and by the
/// plant in steps), which failsafe flew, the faults injected, and input hygiene counters.
fn reliability_json(plan: &Plan, o: &WatchOutcome, rec: &Recording) -> Value {
    let h = &rec.hygiene;
    let failures: Vec<Value> = o
        .failures
        .iter()
        .map(|f| {
            let mut v = f.to_json();
            let span = plant_detection(h, f.detected_step, f.process);
            let failsafe_t = span.map(|sp| sp.t_from);
            // The earlier of the two detections: the plant notices a dead peer at the first
            // step it failed to serve, the launcher when it reaps the process (5 ms polls).
            v["died_t"] = json!(failsafe_t.map_or(f.detected_t, |t| t.min(f.detected_t)));
            v["failsafe_t"] = json!(failsafe_t);
            v["landed_t"] = json!(failsafe_t.and_then(|t0| landed_after(rec, t0)));
            v["detected_by_plant"] = span.map_or(Value::Null, |sp| {
                let ms = f
                    .injected_ns
                    .map(|k| sp.flagged_stamp_ns.saturating_sub(k) as f64 / 1e6);
                json!({
                    "failsafe_from_step": sp.from_step,
                    "last_command_before": sp.last_command_before,
                    "delay_steps": sp.detection_delay_steps,
                    "ms_after_kill": ms,
                    "causes": sp.causes,
                })
            });
            v
        })
        .collect();
    json!({
        "failures": failures,
        "injections": plan.faults.iter().map(|f| {
            o.injections.iter().find(|p| p.fault == *f).map(|p| p.to_json())
                .unwrap_or_else(|| json!({"spec": f.spec(), "applied": "by the publishing process"}))
        }).collect::<Vec<_>>(),
        "restart_on_failure": plan.restart_on_failure,
        "failsafe": {
            "law": "model::failsafe, run in the plant: inputs off with a foot on the ground; in flight the flap levels the attitude and the thrust holds a vertical speed, u_M = m (g + 4/s (zd_des - zd)) / max(cos(phi), 0.2) within [0, u_M max]: zd_des = 0 for 1 s (braking a climb with less than hover thrust), then descend at 0.3 m/s",
            "steps": h.failsafe_steps,
            "spans": h.failsafe_spans,
        },
        "input_hygiene": {
            "plant_rejected_commands": h.plant_rejected_commands,
            "supervisor_rejected_states": h.supervisor_rejected_states,
            "controller_rejected_inputs": h.controller_rejected_inputs,
            "states_lost": h.states_lost,
            "modes_lost": h.modes_lost,
            "commands_lost": h.commands_lost,
            "recorder_invalid": { "state": h.recorder_invalid[0], "mode": h.recorder_invalid[1], "command": h.recorder_invalid[2] },
        },
    })
}

/// report.json "reliability.remote_seat": who held the seat served over zenoh and what the
/// sim side refused or ignored (the gateway's seat.json in the run folder), if it was served.
fn remote_seat_json(plan: &Plan) -> Option<Value> {
    let text = std::fs::read_to_string(plan.out.join("seat.json")).ok()?;
    Some(
        serde_json::from_str(&text).unwrap_or_else(|e| json!({"error": format!("seat.json: {e}")})),
    )
}

/// Sim time of the first entry into L (landed) at or after `t0`.
fn landed_after(rec: &Recording, t0: f64) -> Option<f64> {
    rec.modes
        .iter()
        .find(|m| m.mode == "L" && m.t >= t0)
        .map(|m| m.t)
}

/// The failsafe span that answered a failure of `process` noticed by the launcher at `step`:
/// the last one that started before the launcher noticed (plus the flow-control window).
fn plant_detection<'a>(h: &'a Hygiene, step: u64, process: &str) -> Option<&'a FailsafeSpan> {
    let cause = FailsafeCause::death_of(process)?;
    h.failsafe_spans
        .iter()
        .filter(|sp| sp.causes.contains(&cause))
        .min_by_key(|sp| sp.from_step.abs_diff(step))
}
