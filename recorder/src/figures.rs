//! The key figures of a run (report.json "figures"), accumulated by the recorder row by row.

use bus::{CommandMsg, ModeMsg, StateMsg};
use model::signals::PlantMode;
use std::collections::BTreeMap;

/// Key figures accumulated row by row (names of docs/model.md section 7 where it names them).
///
/// Wall forces (min_F_X, min_N, F_X_plus_after_command) are sampled at the control instants in
/// SS, right after the inputs given there took effect (t_k+, and a wall contact where the control
/// was resampled): the plant reports them in the State after each (`StateMsg::start_forces`). That
/// is what a continuous-time reference reports at the control instants; the trace's F_X, N columns
/// are the plant's values at t_k- (with the inputs of the step that ended at t_k).
#[derive(Default)]
pub struct Figures {
    /// The seq and mode of the last State the plant logged (the loop's or one resampled at a
    /// contact).
    last_logged: Option<(u64, u32)>,
    pub last_sup_flags: u32,
    marks: Vec<f64>,
    contact_marks: Vec<f64>,
    values: BTreeMap<String, f64>,
    t_contact: Option<f64>,
    last_mode: Option<u32>,
}

impl Figures {
    pub fn new(s: &scenario::Scenario) -> Figures {
        Figures {
            marks: s.report.marks.clone(),
            contact_marks: s.report.contact_marks.clone(),
            ..Default::default()
        }
    }

    fn max(&mut self, name: &str, v: f64) {
        let e = self.values.entry(name.to_string()).or_insert(v);
        if v > *e {
            *e = v;
        }
    }
    fn min(&mut self, name: &str, v: f64) {
        let e = self.values.entry(name.to_string()).or_insert(v);
        if v < *e {
            *e = v;
        }
    }
    fn first(&mut self, name: &str, v: f64) {
        self.values.entry(name.to_string()).or_insert(v);
    }

    /// Every State the plant logged, in its order (the loop's, and those resampled at a wall
    /// contact inside a step): the wall forces at the control instant of the State before it,
    /// which this one carries, count if that State was in SS (and is the one before: none
    /// missing from the log). A resampled State's post-impact rates are exactly
    /// docs/model.md's θ̇⁺, β̇⁺, and the forces after it those under the wall law's first command,
    /// F_X⁺ (no half-step of flight).
    pub fn absorb_logged(&mut self, s: &StateMsg) {
        let resampled = s.flags & bus::state_flags::RESAMPLE != 0;
        if resampled && PlantMode::from_u32(s.mode) == Some(PlantMode::SS) {
            self.first("thetad_plus", s.thetad);
            self.first("betad_plus", s.betad);
        }
        let k = s.header.seq;
        let before = self.last_logged.replace((k, s.mode));
        let in_ss_just_before = before
            .is_some_and(|(seq, mode)| mode == PlantMode::SS as u32 && (seq == k || seq + 1 == k));
        if in_ss_just_before {
            let [f_x, n] = s.start_forces;
            self.first("F_X_plus_after_command", f_x);
            self.min("min_F_X", f_x);
            self.min("min_N", n);
        }
    }

    pub fn absorb(&mut self, s: &StateMsg, mode: Option<&ModeMsg>, cmd: Option<&CommandMsg>) {
        let m = PlantMode::from_u32(s.mode);
        let phi = s.pose[2];
        self.max("phi_max", phi);
        self.min("phi_min", phi);
        for e in s.events.iter().take(s.n_events as usize) {
            let kind = model::signals::EventKind::from_u32(e.kind)
                .map(|k| k.name())
                .unwrap_or("?");
            self.first(&format!("t_{kind}"), e.t);
            self.first(&format!("phid_at_{kind}"), e.pose[5]);
            self.first(&format!("phi_at_{kind}"), e.pose[2]);
            self.first(&format!("xd_at_{kind}"), e.pose[3]);
            if kind == "impact" {
                self.t_contact.get_or_insert(e.t);
            }
        }
        if let Some(md) = mode {
            if md.flags & model::signals::flags::ABORT != 0 && !self.values.contains_key("t_abort")
            {
                self.first("t_abort", s.t);
                self.first("phi_at_abort", phi);
                self.first("phid_at_abort", s.pose[5]);
                self.first("u_M_at_abort", s.u_m);
            }
        }
        if m == Some(PlantMode::SS) {
            self.t_contact.get_or_insert(s.t);
            self.first("t_contact", s.t);
            if self.last_mode != Some(PlantMode::SS as u32) {
                self.first("thetad_plus", s.thetad);
                self.first("betad_plus", s.betad);
                self.first("F_X_plus", s.f_x);
                self.first("N_plus", s.n_wall);
            }
            self.max("max_phi_in_SS", phi);
            if let Some(c) = cmd {
                self.max("max_abs_u_F_in_SS", c.u_f.abs());
                self.max("max_F1", c.f1);
                self.min("min_F1", c.f1);
                self.min("min_F2", c.f2);
            }
        }
        if let Some(c) = cmd {
            self.max("max_abs_u_F", c.u_f.abs());
            self.values.insert("lambda_hat_final".into(), c.lambda_hat);
            if m == Some(PlantMode::FF) && self.t_contact.is_none() {
                self.max("ff_max_abs_x_err_before_contact", c.err[0].abs());
            }
            let marks = self.marks.clone();
            for tm in marks {
                if (s.t - tm).abs() < 1e-9 {
                    self.values.insert(format!("e_theta_at_{tm}"), c.err[2]);
                    self.values.insert(format!("e_beta_at_{tm}"), c.err[3]);
                    self.values.insert(format!("e_x_at_{tm}"), c.err[0]);
                    self.values
                        .insert(format!("lambda_hat_at_{tm}"), c.lambda_hat);
                }
                if s.t >= tm - 1e-9 {
                    self.max(&format!("max_abs_e_theta_after_{tm}"), c.err[2].abs());
                    self.max(&format!("max_abs_e_beta_after_{tm}"), c.err[3].abs());
                }
            }
            if let Some(tc) = self.t_contact {
                let cmarks = self.contact_marks.clone();
                for dt in cmarks {
                    if s.t >= tc + dt - 1e-9 {
                        self.max(
                            &format!("max_abs_e_theta_after_contact_plus_{dt}"),
                            c.err[2].abs(),
                        );
                        self.max(
                            &format!("max_abs_e_beta_after_contact_plus_{dt}"),
                            c.err[3].abs(),
                        );
                    }
                }
            }
        }
        self.last_mode = Some(s.mode);
    }

    /// report.json "figures": each figure by name, None where it is not finite.
    pub fn values(&self, final_state: Option<&StateMsg>) -> BTreeMap<String, Option<f64>> {
        let mut map: BTreeMap<String, Option<f64>> = self
            .values
            .iter()
            .map(|(k, v)| (k.clone(), finite(*v)))
            .collect();
        if let Some(s) = final_state {
            for (name, v) in [
                ("t_end", s.t),
                ("beta_end", s.beta),
                ("theta_end", s.theta),
                ("u_M_end", s.u_m),
                ("x_end", s.pose[0]),
                ("z_end", s.pose[1]),
            ] {
                map.insert(name.into(), finite(v));
            }
        }
        map
    }
}

/// A number report.json can hold (JSON has no NaN or infinity: None is written null).
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_messages::state;

    fn logged(seq: u64, t: f64, mode: PlantMode, start_forces: [f64; 2]) -> StateMsg {
        let mut s = state(seq, t);
        s.mode = mode as u32;
        s.start_forces = start_forces;
        s
    }

    /// The wall forces a State carries count for the control instant of the State before it,
    /// when that one was in SS: a step's start, or a contact (a resampled State, whose rates are
    /// the post-impact ones); none across a State missing from the log.
    #[test]
    fn wall_forces_are_those_after_each_control_instant_in_ss() {
        let mut f = Figures::default();
        f.absorb_logged(&logged(0, 0.0, PlantMode::FF, [0.0, 0.0]));
        // Step 0 began in flight: its forces (carried by the contact's State) do not count.
        let mut contact = logged(0, 0.0005, PlantMode::SS, [-9.0, 0.0]);
        contact.flags |= bus::state_flags::RESAMPLE;
        contact.thetad = 0.25;
        f.absorb_logged(&contact);
        f.absorb_logged(&logged(1, 0.001, PlantMode::SS, [0.5, 0.25]));
        f.absorb_logged(&logged(2, 0.002, PlantMode::SS, [0.75, 0.125]));
        // State 3 is missing: what State 4 carries belongs to step 3, in an unknown mode.
        f.absorb_logged(&logged(4, 0.004, PlantMode::SS, [-5.0, -5.0]));
        f.absorb_logged(&logged(5, 0.005, PlantMode::FF, [0.25, 0.5]));
        f.absorb_logged(&logged(6, 0.006, PlantMode::FF, [-7.0, -7.0]));
        let v = f.values(None);
        assert_eq!(v["thetad_plus"], Some(0.25));
        assert_eq!(v["F_X_plus_after_command"], Some(0.5));
        assert_eq!(v["min_F_X"], Some(0.25));
        assert_eq!(v["min_N"], Some(0.125));
    }
}
