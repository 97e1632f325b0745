//! Stage 5 of `dfav run`, report: report.json ([`dfav_report::Report`]) as a function of the
//! plan, what the recorder recorded and what the watch saw: what a run did (scenario,
//! parameters, modes, events, final state, key figures), how well it kept time (latency
//! percentiles, jitter, deadline misses, drops) and what failed. The output stage writes and
//! prints it; the only file read here is a remote seat's seat.json.

use crate::plan::Plan;
use crate::watch::{ProcessRecord, WatchOutcome};
use bus::StateMsg;
use dfav_recorder::flight_quality::flight_quality;
use dfav_recorder::record::{FailsafeSpan, Hygiene, Recording};
use dfav_report::{
    BusyPollOrder, ExternalSeat, FailsafeReport, Failure, FinalState, InputHygiene,
    LauncherDetection, PlantDetection, ProcessEntry, RecorderInvalid, Reliability, Report,
    ScenarioInfo, Timing, WatchdogReport,
};
use model::signals::PlantMode;
use serde_json::{json, Value};

/// report.json.
pub fn report(plan: &Plan, rec: &Recording, o: &WatchOutcome) -> Report {
    let s = &plan.scenario;
    let failure = o.failure();
    let exit_reason = exit_reason(o.plant_end.as_deref(), failure.as_deref());
    let reliability = reliability(plan, o, rec);
    let wall = o.wall.as_secs_f64();
    Report {
        dfav_version: env!("CARGO_PKG_VERSION").into(),
        scenario: ScenarioInfo {
            name: s.name.clone(),
            description: s.description.clone(),
            source: plan.origin.clone(),
            resolved: serde_json::to_value(s).unwrap_or(Value::Null),
        },
        parameters: serde_json::to_value(s.vehicle).unwrap_or(Value::Null),
        model: serde_json::to_value(&s.model).unwrap_or(Value::Null),
        timing_mode: plan.mode.name().into(),
        rate_hz: s.sim.rate,
        wait_strategy: plan.wait.name(),
        run_id: plan.run_id.clone(),
        steps: rec.steps,
        sim_time_s: rec.final_state.map(|f| f.t).unwrap_or(0.0),
        wall_time_s: wall,
        steps_per_second: if wall > 0.0 {
            rec.steps as f64 / wall
        } else {
            0.0
        },
        exit_reason,
        completed: failure.is_none(),
        failure,
        modes: rec.modes.clone(),
        estimated_modes: rec.estimated_modes.clone(),
        laws: rec.laws.clone(),
        phases: rec.phases.clone(),
        events: rec.events.clone(),
        final_state: rec.final_state.as_ref().map(final_state),
        figures: rec.figures.values(rec.final_state.as_ref()),
        flight_quality: flight_quality(
            rec.flight_quality.phases(),
            &rec.flight_quality.mission(),
            &rec.phases,
        ),
        timing: timing(plan, rec, o),
        bridge: bridge_json(&reliability, o.bridge_summary.as_ref()),
        bridge_drops: o
            .bridge_summary
            .as_ref()
            .and_then(|b| b.get("bridge_drops"))
            .cloned()
            .unwrap_or(Value::Null),
        reliability,
        processes: o.processes.iter().map(process_entry).collect(),
        external_seats: o
            .external
            .iter()
            .map(|s| ExternalSeat {
                role: s.role.name().into(),
                pid: s.pid,
            })
            .collect(),
        record: None,
        replay: None,
        link: dfav_recorder::imperfect_record::link_report(
            s,
            rec.final_state.as_ref().map(|f| &f.link),
        ),
        sensors: dfav_recorder::imperfect_record::sensors_report(s, &rec.noise),
    }
}

/// report.json `exit_reason`: the plant's own end as its log says it, else the failure, else
/// "completed".
fn exit_reason(plant_end: Option<&str>, failure: Option<&str>) -> String {
    match (plant_end, failure) {
        (Some(end), _) => end.to_string(),
        (None, Some(f)) => format!("failed: {f}"),
        (None, None) => "completed".into(),
    }
}

/// report.json "timing".
fn timing(plan: &Plan, rec: &Recording, o: &WatchOutcome) -> Timing {
    Timing {
        latency_us: rec
            .timing
            .percentiles()
            .into_iter()
            .map(|(name, p)| (name.to_string(), p))
            .collect(),
        deadline_misses: rec.deadline_misses,
        held_steps: rec.held_steps,
        dead_peer_waits: rec.dead_peer_waits,
        late_steps: rec.late_steps,
        stalls: rec.stalls,
        late_commands: rec.late_commands,
        rejected_commands: rec.rejected_commands,
        busy_poll_order: BusyPollOrder {
            steps_out_of_order: rec.steps_out_of_order,
            redraws: rec.order_redraws,
            fallbacks: u64::from(rec.order_fallback_at_step.is_some()),
            fallback_at_step: rec.order_fallback_at_step,
            out_of_order_at_end: rec.order_flags & bus::order_flags::OUT_OF_ORDER != 0,
        },
        wait: plan.wait_choice.report(),
        recorder_gaps: rec.gaps,
        pm_qos: o.pm_qos.clone(),
    }
}

/// The bridge's own summary, or what became of it if it died.
fn bridge_json(reliability: &Reliability, summary: Option<&Value>) -> Value {
    let died = reliability
        .failures
        .iter()
        .find(|f| f.process == "viewer-bridge");
    match (died, summary) {
        (Some(f), _) => json!({
            "died": true,
            "status": f.status,
            "at_step": f.detected_by_launcher.recorder_step,
            "recording": "kept as written up to the bridge's death (the run went on without it)",
        }),
        (None, Some(summary)) => summary.clone(),
        (None, None) => Value::Null,
    }
}

fn process_entry(p: &ProcessRecord) -> ProcessEntry {
    ProcessEntry {
        name: p.name.into(),
        pid: p.pid,
        status: p.status.clone(),
        log: p.log.display().to_string(),
        options: p.options.clone(),
    }
}

/// report.json "final_state".
pub fn final_state(s: &StateMsg) -> FinalState {
    FinalState {
        t: s.t,
        seq: s.header.seq,
        mode: PlantMode::from_u32(s.mode)
            .map(|m| m.name())
            .unwrap_or("?")
            .into(),
        x: s.pose[0],
        z: s.pose[1],
        phi: s.pose[2],
        xd: s.pose[3],
        zd: s.pose[4],
        phid: s.pose[5],
        alpha: s.alpha,
        beta: s.beta,
        theta: s.theta,
        alphad: s.alphad,
        betad: s.betad,
        thetad: s.thetad,
        u_M: s.u_m,
        u_M_cmd: s.u_m_cmd,
        u_F: s.u_f,
        F_X: s.f_x,
        F_Z: s.f_z,
        N: s.n_wall,
        N_g: s.n_ground,
    }
}

/// The failsafe law the plant flies, in words (report.json `reliability.failsafe.law`).
const FAILSAFE_LAW: &str = "model::failsafe, run in the plant: inputs off with a foot on the ground; in flight the flap levels the attitude and the thrust holds a vertical speed, u_M = m (g + 4/s (zd_des - zd)) / max(cos(phi), 0.2) within [0, u_M max]: zd_des = 0 for 1 s (braking a climb with less than hover thrust), then descend at 0.3 m/s";

/// report.json "reliability": what failed, when it was detected (by the launcher, and by the
/// plant in steps), which failsafe flew, the faults injected, input hygiene, the watchdog, and
/// the seat served over zenoh.
fn reliability(plan: &Plan, o: &WatchOutcome, rec: &Recording) -> Reliability {
    let h = &rec.hygiene;
    let s = &plan.scenario;
    Reliability {
        failures: o.failures.iter().map(|f| failure(f, rec)).collect(),
        injections: plan
            .faults
            .iter()
            .map(|f| {
                o.injections
                    .iter()
                    .find(|p| p.fault == *f)
                    .map(|p| p.to_json())
                    .unwrap_or_else(
                        || json!({"spec": f.spec(), "applied": "by the publishing process"}),
                    )
            })
            .collect(),
        restart_on_failure: plan.restart_on_failure.clone(),
        failsafe: FailsafeReport {
            law: FAILSAFE_LAW.into(),
            steps: h.failsafe_steps,
            spans: h.failsafe_spans.clone(),
        },
        input_hygiene: InputHygiene {
            plant_rejected_commands: h.plant_rejected_commands,
            supervisor_rejected_states: h.supervisor_rejected_states,
            controller_rejected_inputs: h.controller_rejected_inputs,
            states_lost: h.states_lost,
            modes_lost: h.modes_lost,
            commands_lost: h.commands_lost,
            recorder_invalid: RecorderInvalid {
                state: h.recorder_invalid[0],
                mode: h.recorder_invalid[1],
                command: h.recorder_invalid[2],
            },
        },
        watchdog: WatchdogReport {
            hold_ms: s.watchdog.hold_ms,
            failsafe_ms: s.watchdog.failsafe_ms,
            silent_steps: h.silent_steps,
            silences: h.silences,
            longest_silence_steps: h.longest_silence_steps,
            longest_silence_ms: h.longest_silence_steps as f64 * 1000.0 / s.sim.rate,
        },
        remote_seat: remote_seat_json(plan),
    }
}

/// One failure, with the plant's detection from the recorded failsafe spans.
fn failure(f: &crate::watch::Failure, rec: &Recording) -> Failure {
    let span = plant_detection(&rec.hygiene, f.detected_step, f.process);
    let failsafe_t = span.map(|sp| sp.t_from);
    let after_kill = |stamp_ns: u64| {
        f.injected_ns
            .map(|k| stamp_ns.saturating_sub(k) as f64 / 1e6)
    };
    Failure {
        process: f.process.into(),
        pid: f.pid,
        status: f.status.clone(),
        last_error: f.last_error.clone(),
        detected_by_launcher: LauncherDetection {
            recorder_step: f.detected_step,
            sim_time_s: f.detected_t,
            monotonic_ns: f.detected_ns,
            ms_after_kill: after_kill(f.detected_ns),
        },
        handling: f.handling().into(),
        restarted_pid: f.restarted_pid,
        // The earlier of the two detections: the plant notices a dead peer at the first step
        // it failed to serve, the launcher when it reaps the process (5 ms polls).
        died_t: failsafe_t.map_or(f.detected_t, |t| t.min(f.detected_t)),
        failsafe_t,
        landed_t: failsafe_t.and_then(|t0| landed_after(rec, t0)),
        detected_by_plant: span.map(|sp| PlantDetection {
            failsafe_from_step: sp.from_step,
            last_command_before: sp.last_command_before,
            delay_steps: sp.detection_delay_steps,
            ms_after_kill: after_kill(sp.flagged_stamp_ns),
            causes: sp.causes.clone(),
        }),
    }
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
    let cause = dfav_recorder::failsafe::death_of(process)?;
    h.failsafe_spans
        .iter()
        .filter(|sp| sp.causes.contains(&cause))
        .min_by_key(|sp| sp.from_step.abs_diff(step))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dfav_recorder::failsafe::FailsafeCause;

    #[test]
    fn the_exit_reason_is_the_plants_end_else_the_failure() {
        assert_eq!(
            exit_reason(Some("terminal state (landed)"), Some("supervisor died")),
            "terminal state (landed)"
        );
        assert_eq!(
            exit_reason(None, Some("interrupted by a signal")),
            "failed: interrupted by a signal"
        );
        assert_eq!(exit_reason(None, None), "completed");
    }

    #[test]
    fn the_final_state_names_its_mode_and_copies_its_values() {
        let mut s = StateMsg {
            t: 4.5,
            mode: 1,
            pose: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            alpha: 0.1,
            u_m: 7.0,
            u_m_cmd: 7.5,
            f_x: -2.0,
            n_wall: 3.5,
            n_ground: 0.25,
            ..Default::default()
        };
        s.header.seq = 4500;
        let f = final_state(&s);
        assert_eq!(f.mode, PlantMode::ALL[1].name());
        assert_eq!((f.t, f.seq), (4.5, 4500));
        assert_eq!(
            [f.x, f.z, f.phi, f.xd, f.zd, f.phid],
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        );
        assert_eq!((f.alpha, f.u_M, f.u_M_cmd), (0.1, 7.0, 7.5));
        assert_eq!((f.F_X, f.N, f.N_g), (-2.0, 3.5, 0.25));
        s.mode = 999;
        assert_eq!(final_state(&s).mode, "?");
    }

    fn span(from_step: u64, cause: FailsafeCause) -> FailsafeSpan {
        FailsafeSpan {
            from_step,
            to_step: from_step + 5,
            t_from: from_step as f64 * 1e-3,
            causes: vec![cause],
            last_command_before: Some(from_step - 1),
            detection_delay_steps: Some(0),
            flagged_stamp_ns: from_step * 1000,
        }
    }

    #[test]
    fn the_plants_detection_is_the_span_of_that_death_nearest_the_launchers() {
        let mut h = Hygiene::default();
        h.failsafe_spans = vec![
            span(100, FailsafeCause::ControllerDead),
            span(480, FailsafeCause::SupervisorDead),
            span(520, FailsafeCause::ControllerDead),
            span(900, FailsafeCause::ControllerDead),
        ];
        let found = |step, p| plant_detection(&h, step, p).map(|sp| sp.from_step);
        assert_eq!(found(500, "controller"), Some(520));
        assert_eq!(found(500, "supervisor"), Some(480));
        assert_eq!(found(100_000, "controller"), Some(900));
        // The plant watches no bridge: no failsafe answers its death.
        assert_eq!(found(500, "viewer-bridge"), None);
        assert_eq!(plant_detection(&Hygiene::default(), 5, "controller"), None);
    }

    #[test]
    fn a_process_entry_is_the_record_as_it_ended() {
        let p = ProcessRecord {
            name: "plant",
            pid: 77,
            status: "exited with code 0".into(),
            log: "/runs/r/logs/plant.log".into(),
            options: vec!["plant: option --mlock".into()],
            exited_cleanly: true,
        };
        let e = process_entry(&p);
        assert_eq!(e.name, "plant");
        assert_eq!(e.pid, 77);
        assert_eq!(e.status, "exited with code 0");
        assert_eq!(e.log, "/runs/r/logs/plant.log");
        assert_eq!(e.options, ["plant: option --mlock"]);
    }
}
