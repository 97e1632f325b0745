//! Control part of a scenario: mission phases, the law each phase runs and the trigger that ends it,
//! and the plant's watchdog on the control chain.

use model::signals::Law;
use serde::{Deserialize, Serialize};

/// `[watchdog]`: what the plant does when no valid Command arrives while the controller and the
/// supervisor are alive (a stall, a slow or lost seat). Silences up to `hold_ms` fly the last
/// command; past it the chain is declared silent (flagged, reported) and still flies the last
/// command; from `failsafe_ms` on the plant flies its failsafe law until commands resume. A dead
/// peer (its process gone) gets the failsafe at once, whatever these say. docs/faults.md gives
/// the measurements the defaults come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogCfg {
    /// Longest silence (ms) held on the last command without comment.
    pub hold_ms: f64,
    /// Silence (ms) from which the failsafe flies.
    pub failsafe_ms: f64,
}

/// Longer than any scheduling gap a healthy realtime run showed on the 2-core reference VM.
pub const DEFAULT_HOLD_MS: f64 = 50.0;
/// Well under the ~1 s offboard-loss timeout of flight stacks: a vehicle pressed against a
/// wall has less to spare.
pub const DEFAULT_FAILSAFE_MS: f64 = 200.0;

impl Default for WatchdogCfg {
    fn default() -> Self {
        WatchdogCfg {
            hold_ms: DEFAULT_HOLD_MS,
            failsafe_ms: DEFAULT_FAILSAFE_MS,
        }
    }
}

/// One mission phase: a law, run until its trigger fires; then the next phase starts.
/// When the last phase's trigger fires the mission is done and the run ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    pub name: String,
    pub law: LawCfg,
    #[serde(default)]
    pub until: Trigger,
}

/// Phase end condition; the phase ends as soon as any given condition holds.
/// Times are relative to the phase start.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Trigger {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// Estimated mode (L, ToL, FF, SS) reached.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// ... and held for this long (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_ge: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z_ge: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z_le: Option<f64>,
    /// Wall contact point rose by this much since the phase start (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rise: Option<f64>,
}

/// A septic rest-to-rest move of `delta` over [t0, t1] (phase-relative times).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Move {
    pub t0: f64,
    pub t1: f64,
    pub delta: f64,
}

/// An acceleration that rises by a septic step from 0 to `accel` over [t0, t1], then stays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelStep {
    pub t0: f64,
    pub t1: f64,
    pub accel: f64,
}

/// Free-flight reference: starts at the position held at the phase start (or x0/z0 if given).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FfReference {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x0: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z0: Option<f64>,
    pub x_moves: Vec<Move>,
    pub z_moves: Vec<Move>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_accel: Option<AccelStep>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z_accel: Option<AccelStep>,
    /// Seconds over which the reference of a phase entered by a switch (not the first phase)
    /// goes from the measured state onto this path (`model::handover`); 0: no hand-over.
    /// Default [`DEFAULT_HANDOVER`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub handover: Option<f64>,
}

/// Default hand-over duration of a free-flight phase entered by a switch (s).
pub const DEFAULT_HANDOVER: f64 = 1.0;

impl FfReference {
    /// The hand-over duration (s).
    pub fn handover_duration(&self) -> f64 {
        self.handover.unwrap_or(DEFAULT_HANDOVER)
    }
}

/// The control law of a phase, with its parameters (docs/model.md section 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LawCfg {
    Off {},
    NaiveRamp {
        #[serde(default = "d_ramp_rate")]
        rate: f64,
        #[serde(default = "d_ramp_max")]
        max: f64,
        #[serde(default)]
        u_f: f64,
    },
    ThrustStep {
        /// Commanded thrust; default u_M* = min(u_M_max, kappa u_to(phi0, -u_F_max)).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        u_c: Option<f64>,
        #[serde(default = "d_kappa")]
        kappa: f64,
        #[serde(default)]
        u_f: f64,
    },
    HybridTakeoff {
        #[serde(default = "d_kappa")]
        kappa: f64,
        /// Margin of the unsafe domain D_us = {phid > phid^L(phi) - eps_phi}.
        #[serde(default = "d_eps_phi")]
        eps_phi: f64,
        /// Release the flap (u_F = 0) once the actual thrust is within 2 % of u_to(phi, -u_F_max):
        /// the vehicle then lifts off at u_to(phi, 0) with no flap torque, which in FF would spin it
        /// up and push foot P1 back into the ground (a lift-off/touchdown chatter). Off by default
        /// (docs/model.md's TO scenarios keep u_F = u_F* throughout).
        #[serde(default)]
        release_flap: bool,
        /// The fall-back take-off (docs/flight-quality.md); off when absent.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fall_back: Option<FallBack>,
    },
    FreeFlight {
        #[serde(default)]
        reference: FfReference,
        #[serde(default = "d_four")]
        kp: f64,
        #[serde(default = "d_four")]
        kd: f64,
        #[serde(default = "d_k_phi")]
        k_phi: f64,
        #[serde(default = "d_k_phid")]
        k_phid: f64,
    },
    Wall {
        #[serde(default = "d_one")]
        kp_theta: f64,
        #[serde(default = "d_one")]
        kd_theta: f64,
        #[serde(default = "d_one")]
        kp_beta: f64,
        #[serde(default = "d_one")]
        kd_beta: f64,
        /// theta^r = gamma' + phi_r.
        #[serde(default = "d_phi_r")]
        phi_r: f64,
        /// beta^r = beta0 + speed (t - t0).
        #[serde(default = "d_speed")]
        speed: f64,
        /// beta0; default: beta at the phase start (the contact).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        beta0: Option<f64>,
    },
    Adaptive {
        #[serde(default = "d_ten")]
        k1: f64,
        #[serde(default = "d_ten")]
        k2: f64,
        #[serde(default = "d_gamma")]
        gamma: f64,
        #[serde(default = "d_lambda_hat0")]
        lambda_hat0: f64,
        #[serde(default = "d_phi_r")]
        phi_r: f64,
        #[serde(default = "d_speed")]
        speed: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        beta0: Option<f64>,
    },
    Land {
        #[serde(default = "d_descent")]
        descent_speed: f64,
        #[serde(default = "d_phi_land")]
        phi_land: f64,
    },
}

fn d_ramp_rate() -> f64 {
    6.0
}
fn d_ramp_max() -> f64 {
    13.0
}
fn d_kappa() -> f64 {
    1.3
}
fn d_eps_phi() -> f64 {
    1.6
}
fn d_four() -> f64 {
    4.0
}
fn d_k_phi() -> f64 {
    100.0
}
fn d_k_phid() -> f64 {
    20.0
}
fn d_one() -> f64 {
    1.0
}
fn d_phi_r() -> f64 {
    0.05
}
fn d_speed() -> f64 {
    0.05
}
fn d_ten() -> f64 {
    10.0
}
fn d_gamma() -> f64 {
    5.0
}
fn d_lambda_hat0() -> f64 {
    0.75
}
fn d_descent() -> f64 {
    0.3
}
fn d_phi_land() -> f64 {
    0.03
}

impl LawCfg {
    /// The law this configuration runs.
    pub fn law(&self) -> Law {
        match self {
            LawCfg::Off {} => Law::Off,
            LawCfg::NaiveRamp { .. } => Law::NaiveRamp,
            LawCfg::ThrustStep { .. } => Law::ThrustStep,
            LawCfg::HybridTakeoff { .. } => Law::HybridTakeoff,
            LawCfg::FreeFlight { .. } => Law::FreeFlight,
            LawCfg::Wall { .. } => Law::Wall,
            LawCfg::Adaptive { .. } => Law::Adaptive,
            LawCfg::Land { .. } => Law::Land,
        }
    }

    /// The configuration a file gets for `kind = "<law>"` with every parameter defaulted
    /// (None for the failsafe, which has no scenario configuration).
    pub fn default_for(law: Law) -> Option<LawCfg> {
        Some(match law {
            Law::Off => LawCfg::Off {},
            Law::NaiveRamp => LawCfg::NaiveRamp {
                rate: d_ramp_rate(),
                max: d_ramp_max(),
                u_f: 0.0,
            },
            Law::ThrustStep => LawCfg::ThrustStep {
                u_c: None,
                kappa: d_kappa(),
                u_f: 0.0,
            },
            Law::HybridTakeoff => LawCfg::HybridTakeoff {
                kappa: d_kappa(),
                eps_phi: d_eps_phi(),
                release_flap: false,
                fall_back: None,
            },
            Law::FreeFlight => LawCfg::FreeFlight {
                reference: FfReference::default(),
                kp: d_four(),
                kd: d_four(),
                k_phi: d_k_phi(),
                k_phid: d_k_phid(),
            },
            Law::Wall => LawCfg::Wall {
                kp_theta: d_one(),
                kd_theta: d_one(),
                kp_beta: d_one(),
                kd_beta: d_one(),
                phi_r: d_phi_r(),
                speed: d_speed(),
                beta0: None,
            },
            Law::Adaptive => LawCfg::Adaptive {
                k1: d_ten(),
                k2: d_ten(),
                gamma: d_gamma(),
                lambda_hat0: d_lambda_hat0(),
                phi_r: d_phi_r(),
                speed: d_speed(),
                beta0: None,
            },
            Law::Land => LawCfg::Land {
                descent_speed: d_descent(),
                phi_land: d_phi_land(),
            },
            Law::Failsafe => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_for_matches_file_defaults() {
        for law in Law::ALL {
            let Some(cfg) = LawCfg::default_for(law) else {
                assert_eq!(law, Law::Failsafe);
                continue;
            };
            assert_eq!(cfg.law(), law);
            let text = format!("kind = \"{}\"", law.name());
            let parsed: LawCfg = toml::from_str(&text).unwrap();
            assert_eq!(parsed, cfg, "{text}");
        }
    }
}

/// The fall-back take-off of a hybrid take-off (`law.fall_back`, off when absent): pivot up,
/// fall back towards the bump, lift off while rotating back (controller::takeoff::fall_back).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FallBack {
    /// Pivot thrust command as a fraction of u_to(|phi*|, -u_F_max), in ]0, 1[.
    pub pivot_thrust: f64,
    /// Tilt above |phi*| (rad) at which the thrust is cut, in ]0, 0.5].
    pub pivot: f64,
    /// Pivot rate (rad/s, < 0: falling back) at which the thrust rises to u_M*.
    pub rise_phid: f64,
}
