//! Can a scenario be run? The rules every process applies to its part of a scenario, as pure
//! functions of the scenario, so that `dfav run` and `dfav check` validate without building the
//! plant, the supervisor or the controller:
//!
//! - the run's own settings: horizon, rate, sub-steps;
//! - the vehicle parameters and the motor model (`model::params`);
//! - the watchdog thresholds ([`WatchdogLimits::validate`], which the plant's watchdog applies);
//! - the plant's mode names and initial condition ([`end_on_modes`], [`initial_mode`],
//!   [`check_initial_pose`]; the plant's setup reads the modes through the first two);
//! - the phases' trigger modes ([`until_mode`], which the supervisor parses its triggers with).

use crate::{Initial, Phase, Scenario, Sim};
use model::dynamics::{mirror, ContactModel};
use model::params::{ParamError, Warning};
use model::signals::{Foot, PlantMode, Pose};
use std::fmt;

/// Why a scenario cannot be run: the field and the reason, on one line.
#[derive(Clone, Debug, PartialEq)]
pub enum SettingError {
    /// `duration` is not in ]0, 86400] s.
    Duration(f64),
    /// `sim.rate` is not in [1, 100000] Hz.
    Rate(f64),
    /// `sim.substeps` is not in [1, 10000].
    Substeps(u32),
    /// A vehicle parameter or the motor model the model cannot use.
    Params(ParamError),
    /// Watchdog thresholds that cannot work.
    Watchdog(WatchdogError),
    /// `sim.end_on` names no mode.
    EndOn(String),
    /// `initial.mode` names no mode.
    InitialMode(String),
    /// `initial.mode` is a mode a run cannot start in (Fault, SEP, SING).
    CannotStartIn(PlantMode),
    /// `initial.u_m` is not finite.
    InitialThrust(f64),
    /// The initial free-flight pose is already past a contact: `guard` (a foot below the ground,
    /// the bumper beyond the wall) has the value `value` < 0.
    InitialPose { guard: &'static str, value: f64 },
    /// An initial pose on a support (L, ToL, SS) with a point past the ground or the wall.
    InitialContact {
        mode: PlantMode,
        guard: &'static str,
        value: f64,
    },
    /// `initial.mode = "SS"` without `world.wall_x`.
    WallNeeded,
    /// A phase's `until.mode` names no mode.
    UntilMode { phase: String, mode: String },
    /// A free-flight phase's `reference.handover` is not a finite duration ≥ 0 s.
    Handover { phase: String, value: f64 },
    /// `[link]` or `[sensors]` cannot be used.
    Imperfect(crate::imperfect::ImperfectError),
    /// A hybrid take-off's `law.fall_back.KEY` is out of its range.
    FallBack {
        phase: String,
        key: &'static str,
        value: f64,
        range: &'static str,
    },
}

impl fmt::Display for SettingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingError::Duration(d) => write!(f, "duration: {d} s is not in ]0, 86400]"),
            SettingError::Rate(r) => write!(f, "sim.rate: {r} Hz is not in [1, 100000]"),
            SettingError::Substeps(n) => write!(f, "sim.substeps: {n} is not in [1, 10000]"),
            SettingError::Params(e) => e.fmt(f),
            SettingError::Watchdog(e) => e.fmt(f),
            SettingError::Imperfect(e) => e.fmt(f),
            SettingError::EndOn(name) => write!(
                f,
                "sim.end_on: unknown mode `{name}` (expected L, ToL, FF, SS, Fault, SEP, SING)"
            ),
            SettingError::InitialMode(name) => write!(
                f,
                "initial.mode: unknown mode `{name}` (expected L, ToL, FF or SS)"
            ),
            SettingError::CannotStartIn(mode) => {
                write!(f, "initial.mode: a run cannot start in {}", mode.name())
            }
            SettingError::InitialThrust(u) => write!(f, "initial.u_m: {u} is not finite"),
            SettingError::InitialPose { guard, value } => write!(
                f,
                "initial: FF pose violates {guard} (guard {value:.3e} < 0): a foot below the ground or the bumper beyond the wall"
            ),
            SettingError::InitialContact { mode, guard, value } => write!(
                f,
                "initial: the {} pose violates {guard} by {:.3e} m (tolerance 1e-6 m): a foot below the ground or the bumper beyond the wall",
                mode.name(),
                -value
            ),
            SettingError::WallNeeded => {
                write!(f, "initial: initial mode SS needs world.wall_x")
            }
            SettingError::UntilMode { phase, mode } => write!(
                f,
                "phase `{phase}`: until.mode `{mode}` is not a mode (L, ToL, FF, SS)"
            ),
            SettingError::Handover { phase, value } => write!(
                f,
                "phase `{phase}`: law.reference.handover = {value} s is not a duration >= 0 (0: no hand-over)"
            ),
            SettingError::FallBack {
                phase,
                key,
                value,
                range,
            } => write!(
                f,
                "phase `{phase}`: law.fall_back.{key} = {value} is not {range}"
            ),
        }
    }
}

impl std::error::Error for SettingError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SettingError::Params(e) => Some(e),
            SettingError::Watchdog(e) => Some(e),
            SettingError::Imperfect(e) => Some(e),
            _ => None,
        }
    }
}

impl From<ParamError> for SettingError {
    fn from(e: ParamError) -> SettingError {
        SettingError::Params(e)
    }
}

impl From<WatchdogError> for SettingError {
    fn from(e: WatchdogError) -> SettingError {
        SettingError::Watchdog(e)
    }
}

/// The message of a setting error, where a binary prints it.
impl From<SettingError> for String {
    fn from(e: SettingError) -> String {
        e.to_string()
    }
}

/// The plant's watchdog thresholds in milliseconds (the scenario's `[watchdog]` table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WatchdogLimits {
    /// Longest silence flown on the last command without comment.
    pub hold_ms: f64,
    /// Silence from which the failsafe flies.
    pub failsafe_ms: f64,
}

/// Watchdog thresholds that cannot work.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WatchdogError {
    /// hold_ms is negative or not finite.
    Hold(f64),
    /// failsafe_ms is not positive and finite.
    Failsafe(f64),
    /// failsafe_ms is shorter than hold_ms.
    Order { hold_ms: f64, failsafe_ms: f64 },
}

impl fmt::Display for WatchdogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WatchdogError::Hold(v) => write!(f, "watchdog.hold_ms: {v} is not a duration >= 0"),
            WatchdogError::Failsafe(v) => {
                write!(f, "watchdog.failsafe_ms: {v} is not a duration > 0")
            }
            WatchdogError::Order {
                hold_ms,
                failsafe_ms,
            } => write!(
                f,
                "watchdog.failsafe_ms ({failsafe_ms}) is shorter than watchdog.hold_ms ({hold_ms}): \
                 the failsafe would fly before the hold ends"
            ),
        }
    }
}

impl std::error::Error for WatchdogError {}

impl WatchdogLimits {
    pub fn validate(&self) -> Result<(), WatchdogError> {
        if !(self.hold_ms.is_finite() && self.hold_ms >= 0.0) {
            return Err(WatchdogError::Hold(self.hold_ms));
        }
        if !(self.failsafe_ms.is_finite() && self.failsafe_ms > 0.0) {
            return Err(WatchdogError::Failsafe(self.failsafe_ms));
        }
        if self.failsafe_ms < self.hold_ms {
            return Err(WatchdogError::Order {
                hold_ms: self.hold_ms,
                failsafe_ms: self.failsafe_ms,
            });
        }
        Ok(())
    }
}

impl Scenario {
    /// The watchdog thresholds of `[watchdog]`.
    pub fn watchdog_limits(&self) -> WatchdogLimits {
        WatchdogLimits {
            hold_ms: self.watchdog.hold_ms,
            failsafe_ms: self.watchdog.failsafe_ms,
        }
    }

    /// Every rule of a runnable scenario (the module's list), first failure first. Returns the
    /// parameter warnings (design assumptions of the paper the parameters violate).
    pub fn validate(&self) -> Result<Vec<Warning>, SettingError> {
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= 86_400.0) {
            return Err(SettingError::Duration(self.duration));
        }
        if !(self.sim.rate.is_finite() && self.sim.rate >= 1.0 && self.sim.rate <= 100_000.0) {
            return Err(SettingError::Rate(self.sim.rate));
        }
        if self.sim.substeps == 0 || self.sim.substeps > 10_000 {
            return Err(SettingError::Substeps(self.sim.substeps));
        }
        let warnings = self.params().validate()?;
        self.watchdog_limits().validate()?;
        self.link.validate().map_err(SettingError::Imperfect)?;
        self.sensors.validate().map_err(SettingError::Imperfect)?;
        self.guards.validate().map_err(SettingError::Imperfect)?;
        end_on_modes(&self.sim)?;
        let mode = initial_mode(&self.initial)?;
        self.motor.model().validate()?;
        if !self.initial.u_m.is_finite() {
            return Err(SettingError::InitialThrust(self.initial.u_m));
        }
        match mode {
            PlantMode::FF => check_initial_pose(self)?,
            PlantMode::SS if self.world.wall_x.is_none() => return Err(SettingError::WallNeeded),
            other => check_initial_contact_pose(self, other)?,
        }
        for phase in &self.phases {
            until_mode(phase)?;
            if let crate::LawCfg::HybridTakeoff {
                fall_back: Some(fb),
                ..
            } = &phase.law
            {
                check_fall_back(&phase.name, fb)?;
            }
            if let crate::LawCfg::FreeFlight { reference, .. } = &phase.law {
                let value = reference.handover_duration();
                if !(value.is_finite() && value >= 0.0) {
                    return Err(SettingError::Handover {
                        phase: phase.name.clone(),
                        value,
                    });
                }
            }
        }
        Ok(warnings)
    }
}

/// The ranges of `law.fall_back`: pivot_thrust in ]0, 1[ (below u_to, so the vehicle pivots
/// before it lifts off), pivot in ]0, 0.5] rad, rise_phid < 0 rad/s (rising while falling back).
fn check_fall_back(phase: &str, fb: &crate::FallBack) -> Result<(), SettingError> {
    let checks: [(&'static str, f64, bool, &'static str); 3] = [
        (
            "pivot_thrust",
            fb.pivot_thrust,
            fb.pivot_thrust > 0.0 && fb.pivot_thrust < 1.0,
            "in ]0, 1[ (a fraction of u_to(phi*, -u_F_max))",
        ),
        (
            "pivot",
            fb.pivot,
            fb.pivot > 0.0 && fb.pivot <= 0.5,
            "in ]0, 0.5] rad",
        ),
        (
            "rise_phid",
            fb.rise_phid,
            fb.rise_phid.is_finite() && fb.rise_phid < 0.0,
            "a finite rate < 0 rad/s (the thrust rises while the vehicle falls back)",
        ),
    ];
    match checks.into_iter().find(|c| !c.2) {
        Some((key, value, _, range)) => Err(SettingError::FallBack {
            phase: phase.to_string(),
            key,
            value,
            range,
        }),
        None => Ok(()),
    }
}

/// The modes of `sim.end_on`.
pub fn end_on_modes(sim: &Sim) -> Result<Vec<PlantMode>, SettingError> {
    sim.end_on
        .iter()
        .map(|name| PlantMode::parse(name).ok_or_else(|| SettingError::EndOn(name.clone())))
        .collect()
}

/// The mode of `[initial]`: L, ToL, FF or SS.
pub fn initial_mode(i: &Initial) -> Result<PlantMode, SettingError> {
    let mode =
        PlantMode::parse(&i.mode).ok_or_else(|| SettingError::InitialMode(i.mode.clone()))?;
    match mode {
        PlantMode::L | PlantMode::ToL | PlantMode::FF | PlantMode::SS => Ok(mode),
        other => Err(SettingError::CannotStartIn(other)),
    }
}

/// The initial free-flight pose of `[initial]`: with `foot_height`, z puts foot P1 that high
/// above the ground.
pub fn initial_free_pose(s: &Scenario) -> Pose {
    let i = &s.initial;
    let mut pose = Pose {
        x: i.x,
        z: i.z,
        phi: i.phi,
        xd: i.xd,
        zd: i.zd,
        phid: i.phid,
    };
    if let Some(h) = i.foot_height {
        let geom = s.params().foot_geom();
        pose.z = h + geom.l * geom.theta(pose.phi).sin();
    }
    pose
}

/// An initial free-flight pose must not be past a contact: both feet at or above the ground, the
/// bumper at or before the wall (the plant's free-flight guards, in the same order).
pub fn check_initial_pose(s: &Scenario) -> Result<(), SettingError> {
    let p = s.params();
    let variant = s.model.plant.variant();
    let foot = ContactModel::foot(&p, variant);
    let pose = initial_free_pose(s);
    let foot_z = |f: Foot| match f {
        Foot::P1 => foot.contact_point(&pose).1,
        Foot::P2 => foot.contact_point(&mirror(&pose)).1,
    };
    let mut guards = vec![
        ("Touchdown(P1)", foot_z(Foot::P1)),
        ("Touchdown(P2)", foot_z(Foot::P2)),
    ];
    if let Some(wall_x) = s.world.wall_x {
        let bumper = ContactModel::bumper(&p, variant);
        guards.push(("Impact", wall_x - bumper.contact_point(&pose).0));
    }
    match guards.into_iter().find(|(_, v)| *v < 0.0) {
        Some((guard, value)) => Err(SettingError::InitialPose { guard, value }),
        None => Ok(()),
    }
}

/// An initial pose on a support (L, ToL: a foot on the ground; SS: the bumper on the wall) must
/// have no foot below the ground and no bumper behind the wall by more than the plant's contact
/// tolerance (1e-6 m), the rule the plant checks at every step. The pose is the plant's: L and ToL
/// stand on foot P1 if φ ≥ 0, else on P2 (mirrored), at x = α; SS is the bumper on the wall at
/// (β, θ).
pub fn check_initial_contact_pose(s: &Scenario, mode: PlantMode) -> Result<(), SettingError> {
    use model::dynamics::{GroundCoords, WallCoords};
    const CONTACT_TOL: f64 = 1e-6;
    let p = s.params();
    let variant = s.model.plant.variant();
    let foot = ContactModel::foot(&p, variant);
    let bumper = ContactModel::bumper(&p, variant);
    let i = &s.initial;
    let pose = match mode {
        PlantMode::SS => {
            let Some(wall_x) = s.world.wall_x else {
                return Err(SettingError::WallNeeded);
            };
            let wall = WallCoords {
                beta: i.beta,
                theta: i.theta,
                betad: i.betad,
                thetad: i.thetad,
            };
            bumper.wall_pose(&wall, wall_x)
        }
        _ => {
            let sign = if i.phi >= 0.0 { 1.0 } else { -1.0 };
            let g = GroundCoords {
                alpha: sign * i.alpha,
                theta: foot.geom.theta(sign * i.phi),
                alphad: 0.0,
                thetad: 0.0,
            };
            let pose = foot.ground_pose(&g, 0.0);
            if sign < 0.0 {
                mirror(&pose)
            } else {
                pose
            }
        }
    };
    let mut guards = vec![
        ("Touchdown(P1)", foot.contact_point(&pose).1),
        ("Touchdown(P2)", foot.contact_point(&mirror(&pose)).1),
    ];
    if let Some(wall_x) = s.world.wall_x {
        guards.push(("Impact", wall_x - bumper.contact_point(&pose).0));
    }
    match guards
        .into_iter()
        .find(|(_, v)| *v < -CONTACT_TOL || v.is_nan())
    {
        Some((guard, value)) => Err(SettingError::InitialContact { mode, guard, value }),
        None => Ok(()),
    }
}

/// The mode a phase's trigger waits for (None: the trigger names no mode).
pub fn until_mode(p: &Phase) -> Result<Option<PlantMode>, SettingError> {
    match &p.until.mode {
        Some(name) => PlantMode::parse(name)
            .map(Some)
            .ok_or_else(|| SettingError::UntilMode {
                phase: p.name.clone(),
                mode: name.clone(),
            }),
        None => Ok(None),
    }
}
