//! report.json "flight_quality": the recorder feeds `model::flight_quality` one sample per trace
//! row (the same State, Mode and Command values trace.csv holds), and the report lists its
//! figures per phase with the phase's name and law. No I/O here.

use crate::figures::num;
use crate::record::PhaseEntry;
use bus::{CommandMsg, ModeMsg, StateMsg};
use model::flight_quality::{FlightQuality, FlightSample, PhaseQuality};
use model::signals::{Law, PlantMode, Pose};
use serde_json::{json, Value};

/// The flight-quality accumulator of a run, fed row by row.
#[derive(Clone, Debug)]
pub struct FlightQualityFeed {
    quality: FlightQuality,
    /// The phase of the last row with a Mode (a row without one stays in it).
    phase: Option<u32>,
}

impl FlightQualityFeed {
    pub fn new(s: &scenario::Scenario) -> FlightQualityFeed {
        FlightQualityFeed {
            quality: FlightQuality::new(s.params(), s.step()),
            phase: None,
        }
    }

    /// Row k: State k, and Mode k and Command k when they arrived. The values are those of the
    /// trace columns mode, phase, x, z, phi, zd, x_r, z_r (free flight), u_F and sat. Rows
    /// before the first Mode (no phase known) or with an unknown plant mode are left out.
    pub fn absorb(&mut self, s: &StateMsg, mode: Option<&ModeMsg>, command: Option<&CommandMsg>) {
        if let Some(m) = mode {
            self.phase = Some(m.phase);
        }
        let (Some(phase), Some(plant_mode)) = (self.phase, PlantMode::from_u32(s.mode)) else {
            return;
        };
        let reference = mode
            .filter(|m| Law::from_u32(m.law) == Some(Law::FreeFlight))
            .map(|m| (m.reference[0], m.reference[5]));
        let p = &s.pose;
        self.quality.absorb(&FlightSample {
            t: s.t,
            mode: plant_mode,
            phase,
            pose: Pose {
                x: p[0],
                z: p[1],
                phi: p[2],
                xd: p[3],
                zd: p[4],
                phid: p[5],
            },
            reference,
            u_f: command.map_or(s.u_f, |c| c.u_f),
            sat: command.map_or(0, |c| c.sat),
        });
    }

    pub fn phases(&self) -> &[PhaseQuality] {
        self.quality.phases()
    }
}

/// One entry per phase flown, in order: the phase's index, name and law (as report.json
/// "phases" has them) and its figures; null where a figure does not apply (no position
/// reference, no touchdown).
pub fn flight_quality_json(quality: &[PhaseQuality], phases: &[PhaseEntry]) -> Value {
    let entries: Vec<Value> = quality
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let entry = phases
                .get(i)
                .filter(|e| e.phase == q.phase)
                .or_else(|| phases.iter().find(|e| e.phase == q.phase));
            json!({
                "phase": q.phase,
                "name": entry.map(|e| e.name.as_str()),
                "law": entry.map(|e| e.law.as_str()),
                "t_start": num(q.t_start),
                "t_end": num(q.t_end),
                "max_position_error_m": q.max_position_error.map_or(Value::Null, num),
                "max_abs_phi_rad": num(q.max_abs_phi),
                "max_abs_u_f_n": num(q.max_abs_u_f),
                "saturation_s": num(q.saturated_s),
                "touchdown_speed_m_s": q.touchdown_speed.map_or(Value::Null, num),
            })
        })
        .collect();
    Value::Array(entries)
}

/// The printed line of one report.json "flight_quality" entry, e.g. `phase 2 free flight
/// 0.118-4.100 s: max pos err 0.154 m, max |phi| 0.255 rad, max |u_F| 0.35 N, saturated 0.08 s`.
pub fn phase_line(q: &Value) -> String {
    let f = |key: &str| q[key].as_f64();
    let name = q["name"].as_str().filter(|n| !n.is_empty());
    let mut line = format!(
        "phase {}{} {:.3}-{:.3} s:",
        q["phase"],
        name.map(|n| format!(" {n}")).unwrap_or_default(),
        f("t_start").unwrap_or(f64::NAN),
        f("t_end").unwrap_or(f64::NAN),
    );
    if let Some(e) = f("max_position_error_m") {
        line += &format!(" max pos err {e:.3} m,");
    }
    line += &format!(
        " max |phi| {:.3} rad, max |u_F| {:.2} N, saturated {:.2} s",
        f("max_abs_phi_rad").unwrap_or(f64::NAN),
        f("max_abs_u_f_n").unwrap_or(f64::NAN),
        f("saturation_s").unwrap_or(f64::NAN),
    );
    if let Some(v) = f("touchdown_speed_m_s") {
        line += &format!(", touchdown {v:.3} m/s");
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quality(phase: u32, error: Option<f64>, touchdown: Option<f64>) -> PhaseQuality {
        PhaseQuality {
            phase,
            t_start: 0.118,
            t_end: 4.1,
            max_position_error: error,
            max_abs_phi: 0.2548,
            max_abs_u_f: 0.35,
            saturated_s: 0.08,
            touchdown_speed: touchdown,
        }
    }

    #[test]
    fn entries_carry_the_phase_name_and_law_and_null_where_nothing_applies() {
        let phases = [PhaseEntry {
            phase: 2,
            name: "free flight".into(),
            law: "free_flight".into(),
            t: 0.118,
        }];
        let v = flight_quality_json(
            &[quality(2, Some(0.154), None), quality(3, None, Some(0.088))],
            &phases,
        );
        assert_eq!(v[0]["name"], "free flight");
        assert_eq!(v[0]["law"], "free_flight");
        assert_eq!(v[0]["max_position_error_m"], 0.154);
        assert_eq!(v[0]["touchdown_speed_m_s"], Value::Null);
        assert_eq!(v[1]["name"], Value::Null);
        assert_eq!(v[1]["max_position_error_m"], Value::Null);
        assert_eq!(v[1]["touchdown_speed_m_s"], 0.088);
        assert_eq!(
            phase_line(&v[0]),
            "phase 2 free flight 0.118-4.100 s: max pos err 0.154 m, max |phi| 0.255 rad, \
             max |u_F| 0.35 N, saturated 0.08 s"
        );
        assert_eq!(
            phase_line(&v[1]),
            "phase 3 0.118-4.100 s: max |phi| 0.255 rad, max |u_F| 0.35 N, saturated 0.08 s, \
             touchdown 0.088 m/s"
        );
    }
}
