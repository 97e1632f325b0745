//! Scenario -> plant configuration and initial condition (the plant process and the in-process
//! harnesses). The rules on mode names and the initial mode are the scenario's
//! (`scenario::validate`), so that `dfav run` applies the same ones without building a plant.

use crate::{GroundModel, InitialCondition, InitialState, ModeSet, PlantConfig};
use model::signals::{PlantMode, Pose};
use scenario::{end_on_modes, initial_mode, GroundName, Scenario, SettingError};

/// The plant configuration a scenario asks for.
pub fn plant_config(s: &Scenario) -> Result<PlantConfig, SettingError> {
    let end_on = end_on_modes(&s.sim)?.into_iter().fold(
        ModeSet::of(&[PlantMode::Fault, PlantMode::SING]),
        ModeSet::with,
    );
    Ok(PlantConfig {
        params: s.params(),
        variant: s.model.plant.variant(),
        guard: s.model.guard.guard(),
        motor: s.motor.model(),
        ground: match s.model.ground {
            GroundName::Pinned => GroundModel::Pinned,
            GroundName::Sliding => GroundModel::Sliding,
        },
        substeps: s.sim.substeps.max(1),
        wall_x: s.world.wall_x,
        end_on,
    })
}

/// The initial condition of `[initial]`.
pub fn initial_state(s: &Scenario) -> Result<InitialState, SettingError> {
    let i = &s.initial;
    let condition = match initial_mode(i)? {
        PlantMode::L => InitialCondition::Rest {
            alpha: i.alpha,
            phi: i.phi,
        },
        PlantMode::ToL => InitialCondition::Pivot {
            foot: if i.phi >= 0.0 {
                model::signals::Foot::P1
            } else {
                model::signals::Foot::P2
            },
            alpha: i.alpha,
            phi: i.phi,
            phid: i.phid,
            alphad: 0.0,
        },
        PlantMode::SS => InitialCondition::Wall {
            beta: i.beta,
            theta: i.theta,
            betad: i.betad,
            thetad: i.thetad,
        },
        // `initial_mode` returns L, ToL, FF or SS only.
        _ => InitialCondition::Free {
            pose: Pose {
                x: i.x,
                z: i.z,
                phi: i.phi,
                xd: i.xd,
                zd: i.zd,
                phid: i.phid,
            },
            foot_height: i.foot_height,
        },
    };
    Ok(InitialState {
        condition,
        u_m: i.u_m,
        t0: 0.0,
    })
}

/// The command link a scenario asks for (None: `[link]` is off). Reads the run folder of a
/// `measured` jitter.
pub fn link_model(s: &Scenario) -> Result<Option<crate::link::LinkModel>, SettingError> {
    use crate::link::{JitterModel, LinkModel};
    use scenario::Jitter;
    let l = &s.link;
    if !l.is_on() {
        return Ok(None);
    }
    l.validate().map_err(SettingError::Imperfect)?;
    let ns = |s: f64| (s * 1e9).round() as u64;
    let jitter = match &l.jitter {
        Jitter::None => JitterModel::None,
        Jitter::Uniform { low, high } => JitterModel::Uniform {
            low_ns: ns(*low),
            high_ns: ns(*high),
        },
        Jitter::Normal { std } => JitterModel::Normal { std_s: *std },
        Jitter::Measured { run } => JitterModel::Measured(
            scenario::imperfect::measured_latencies(run).map_err(SettingError::Imperfect)?,
        ),
    };
    Ok(Some(LinkModel {
        delay_ns: ns(l.delay),
        jitter,
        loss: l.loss,
        seed: l.seed,
    }))
}

/// The sensor model a scenario asks for at `rate` (None: `[sensors]` is off).
pub fn sensor_model(
    s: &Scenario,
    rate: f64,
) -> Result<Option<crate::sensors::SensorModel>, SettingError> {
    use crate::sensors::{FieldNoise, SensorModel};
    let c = &s.sensors;
    if !c.is_on() {
        return Ok(None);
    }
    c.validate().map_err(SettingError::Imperfect)?;
    Ok(Some(SensorModel {
        delay_steps: c.delay_steps(rate),
        seed: c.seed,
        fields: c.fields().map(|n| FieldNoise {
            std: n.std,
            bias: n.bias,
            quantum: n.quantum,
        }),
    }))
}
