//! The key figures of a run (report.json "figures"), accumulated by the recorder row by row.

use bus::{CommandMsg, ModeMsg, StateMsg};
use model::signals::PlantMode;
use std::collections::BTreeMap;

/// Key figures accumulated row by row (names of docs/model.md section 7 where it names them).
///
/// Wall forces (min_F_X, min_N) are sampled at t_k+, the instant Command k takes effect: F_X of
/// (1) and the true reaction N from the pose at t_k and the inputs held over [t_k, t_k + h]. That
/// is what a continuous-time reference reports at the control instants; the trace's F_X, N columns
/// are the plant's values at t_k- (with the inputs of the step that ended at t_k).
#[derive(Default)]
pub struct Figures {
    physics: Option<(model::params::Params, model::params::Variant, bool)>,
    pub last_sup_flags: u32,
    marks: Vec<f64>,
    contact_marks: Vec<f64>,
    values: BTreeMap<String, f64>,
    t_contact: Option<f64>,
    last_mode: Option<u32>,
}

impl Figures {
    pub fn new(s: &scenario::Scenario) -> Figures {
        let instant = s.motor.model == scenario::MotorKind::Instant;
        Figures {
            physics: Some((s.params(), s.model.plant.variant(), instant)),
            marks: s.report.marks.clone(),
            contact_marks: s.report.contact_marks.clone(),
            ..Default::default()
        }
    }

    /// (F_X, N) at t_k+ in SS: the pose at t_k with Command k's inputs.
    fn wall_forces_after_command(&self, s: &StateMsg, c: &CommandMsg) -> Option<(f64, f64)> {
        let (p, variant, instant) = self.physics?;
        let u_m = if instant {
            p.clamp_thrust(c.u_m_cmd)
        } else {
            s.u_m
        };
        let u_f = p.clamp_flap(c.u_f);
        let (f_x, _) = model::dynamics::resultant_forces(&p, s.pose[2], u_m, u_f);
        let wall = model::dynamics::WallCoords {
            beta: s.beta,
            theta: s.theta,
            betad: s.betad,
            thetad: s.thetad,
        };
        let n = model::dynamics::ContactModel::bumper(&p, variant).wall_reaction(&wall, u_m, u_f);
        Some((f_x, n))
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

    /// A wall contact inside a step: the State at the contact (right after the impact map) and
    /// the Command resampled there. The post-impact rates and the wall forces under the wall
    /// law's first command are exactly docs/model.md's θ̇⁺, β̇⁺ and F_X⁺ (no half-step of flight).
    pub fn absorb_contact(&mut self, s: &StateMsg, c: &CommandMsg) {
        if PlantMode::from_u32(s.mode) != Some(PlantMode::SS) {
            return;
        }
        self.first("thetad_plus", s.thetad);
        self.first("betad_plus", s.betad);
        if let Some((f_x, n)) = self.wall_forces_after_command(s, c) {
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
            if let Some((f_x, n)) = cmd.and_then(|c| self.wall_forces_after_command(s, c)) {
                if self.last_mode != Some(PlantMode::SS as u32) {
                    self.first("F_X_plus_after_command", f_x);
                }
                self.min("min_F_X", f_x);
                self.min("min_N", n);
            }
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
