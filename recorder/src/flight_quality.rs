//! report.json "flight_quality": the recorder feeds `model::flight_quality` one sample per trace
//! row (the same State, Mode and Command values trace.csv holds), and the report lists its
//! figures per phase with the phase's name and law ("phases") and the run-wide take-off and
//! landing figures ("mission"). No I/O here.

use crate::timeline::PhaseEntry;
use bus::{CommandMsg, ModeMsg, StateMsg};
use model::flight_quality::{FlightQuality, FlightSample, MissionFigures, PhaseQuality};
use model::signals::{Law, PlantMode, Pose};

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

    pub fn mission(&self) -> MissionFigures {
        self.quality.mission()
    }
}

/// report.json "flight_quality": per-phase entries and the run-wide figures.
pub fn flight_quality(
    quality: &[PhaseQuality],
    mission: &MissionFigures,
    phases: &[PhaseEntry],
) -> dfav_report::FlightQuality {
    dfav_report::FlightQuality {
        phases: phase_entries(quality, phases),
        mission: mission_quality(mission),
    }
}

/// The run-wide figures; None where the run has no such event (no lift-off, no touchdown).
pub fn mission_quality(f: &MissionFigures) -> dfav_report::MissionQuality {
    let lifted = f.liftoff.is_some();
    dfav_report::MissionQuality {
        liftoff_t_s: f.liftoff.map(|(t, _)| t),
        liftoff_tilt_rad: f.liftoff.map(|(_, phi)| phi),
        max_abs_phi_ff_rad: lifted.then_some(f.max_abs_phi_ff),
        max_abs_phi_ff_after_half_second_rad: lifted.then_some(f.max_abs_phi_ff_after_half_second),
        lateral_excursion_2s_m: lifted.then_some(f.lateral_excursion_2s),
        min_foot_clearance_m: f.min_foot_clearance,
        final_touchdown_t_s: f.final_touchdown.map(|(t, _)| t),
        final_touchdown_speed_m_s: f.final_touchdown.map(|(_, v)| v),
    }
}

/// The printed line of report.json "flight_quality"."mission", e.g. `mission: lift-off 0.118 s
/// at 0.253 rad, max |phi| in FF 0.255 rad, lateral 2 s 0.154 m, lowest foot 0.038 m, final
/// touchdown 0.088 m/s`; None when the run did not lift off.
pub fn mission_line(m: &dfav_report::MissionQuality) -> Option<String> {
    let (t, tilt) = (m.liftoff_t_s?, m.liftoff_tilt_rad?);
    let mut line = format!(
        "mission: lift-off {t:.3} s at {tilt:.3} rad, max |phi| in FF {:.3} rad, lateral 2 s {:.3} m",
        m.max_abs_phi_ff_rad.unwrap_or(f64::NAN),
        m.lateral_excursion_2s_m.unwrap_or(f64::NAN),
    );
    if let Some(c) = m.min_foot_clearance_m {
        line += &format!(", lowest foot {c:.3} m");
    }
    if let Some(v) = m.final_touchdown_speed_m_s {
        line += &format!(", final touchdown {v:.3} m/s");
    }
    Some(line)
}

/// One entry per phase flown, in order: the phase's index, name and law (as report.json
/// "phases" has them) and its figures; None where a figure does not apply (no position
/// reference, no touchdown) or is not finite.
fn phase_entries(
    quality: &[PhaseQuality],
    phases: &[PhaseEntry],
) -> Vec<dfav_report::PhaseQuality> {
    let finite = |v: f64| v.is_finite().then_some(v);
    quality
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let entry = phases
                .get(i)
                .filter(|e| e.phase == q.phase)
                .or_else(|| phases.iter().find(|e| e.phase == q.phase));
            dfav_report::PhaseQuality {
                phase: q.phase,
                name: entry.map(|e| e.name.clone()),
                law: entry.map(|e| e.law.clone()),
                t_start: q.t_start,
                t_end: q.t_end,
                max_position_error_m: q.max_position_error.and_then(finite),
                max_abs_phi_rad: finite(q.max_abs_phi),
                max_abs_u_f_n: finite(q.max_abs_u_f),
                saturation_s: finite(q.saturated_s),
                touchdown_speed_m_s: q.touchdown_speed.and_then(finite),
            }
        })
        .collect()
}

/// The printed line of one report.json "flight_quality"."phases" entry, e.g. `phase 2 free flight
/// 0.118-4.100 s: max pos err 0.154 m, max |phi| 0.255 rad, max |u_F| 0.35 N, saturated 0.08 s`.
pub fn phase_line(q: &dfav_report::PhaseQuality) -> String {
    let name = q.name.as_deref().filter(|n| !n.is_empty());
    let mut line = format!(
        "phase {}{} {:.3}-{:.3} s:",
        q.phase,
        name.map(|n| format!(" {n}")).unwrap_or_default(),
        q.t_start,
        q.t_end,
    );
    if let Some(e) = q.max_position_error_m {
        line += &format!(" max pos err {e:.3} m,");
    }
    line += &format!(
        " max |phi| {:.3} rad, max |u_F| {:.2} N, saturated {:.2} s",
        q.max_abs_phi_rad.unwrap_or(f64::NAN),
        q.max_abs_u_f_n.unwrap_or(f64::NAN),
        q.saturation_s.unwrap_or(f64::NAN),
    );
    if let Some(v) = q.touchdown_speed_m_s {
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
        let v = flight_quality(
            &[quality(2, Some(0.154), None), quality(3, None, Some(0.088))],
            &MissionFigures::default(),
            &phases,
        )
        .phases;
        assert_eq!(v[0].name.as_deref(), Some("free flight"));
        assert_eq!(v[0].law.as_deref(), Some("free_flight"));
        assert_eq!(v[0].max_position_error_m, Some(0.154));
        assert_eq!(v[0].touchdown_speed_m_s, None);
        assert_eq!(v[1].name, None);
        assert_eq!(v[1].max_position_error_m, None);
        assert_eq!(v[1].touchdown_speed_m_s, Some(0.088));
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

    #[test]
    fn mission_figures_and_their_line() {
        let f = MissionFigures {
            liftoff: Some((0.118, 0.2535)),
            max_abs_phi_ff: 0.2548,
            max_abs_phi_ff_after_half_second: 0.106,
            lateral_excursion_2s: 0.154,
            min_foot_clearance: Some(0.0376),
            final_touchdown: Some((25.837, 0.088)),
        };
        let m = flight_quality(&[], &f, &[]).mission;
        assert_eq!(m.liftoff_tilt_rad, Some(0.2535));
        assert_eq!(m.lateral_excursion_2s_m, Some(0.154));
        assert_eq!(m.min_foot_clearance_m, Some(0.0376));
        assert_eq!(m.final_touchdown_speed_m_s, Some(0.088));
        assert_eq!(
            mission_line(&m).as_deref(),
            Some(
                "mission: lift-off 0.118 s at 0.254 rad, max |phi| in FF 0.255 rad, lateral 2 s \
                 0.154 m, lowest foot 0.038 m, final touchdown 0.088 m/s"
            )
        );
        let grounded = mission_quality(&MissionFigures::default());
        assert!(grounded.liftoff_t_s.is_none() && grounded.lateral_excursion_2s_m.is_none());
        assert_eq!(mission_line(&grounded), None);
    }
}
