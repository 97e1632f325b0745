//! Scenario -> plant configuration and initial condition (the plant process and `dfav run`).

use crate::{GroundModel, InitialCondition, InitialState, ModeSet, PlantConfig};
use model::signals::{PlantMode, Pose};
use scenario::{GroundName, Scenario};

/// The plant configuration a scenario asks for.
pub fn plant_config(s: &Scenario) -> Result<PlantConfig, String> {
    let mut end_on = ModeSet::of(&[PlantMode::Fault, PlantMode::SING]);
    for name in &s.sim.end_on {
        let mode = PlantMode::parse(name).ok_or_else(|| {
            format!("sim.end_on: unknown mode `{name}` (expected L, ToL, FF, SS, Fault, SEP, SING)")
        })?;
        end_on = end_on.with(mode);
    }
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
pub fn initial_state(s: &Scenario) -> Result<InitialState, String> {
    let i = &s.initial;
    let mode = PlantMode::parse(&i.mode).ok_or_else(|| {
        format!(
            "initial.mode: unknown mode `{}` (expected L, ToL, FF or SS)",
            i.mode
        )
    })?;
    let condition = match mode {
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
        PlantMode::FF => InitialCondition::Free {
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
        PlantMode::SS => InitialCondition::Wall {
            beta: i.beta,
            theta: i.theta,
            betad: i.betad,
            thetad: i.thetad,
        },
        other => {
            return Err(format!(
                "initial.mode: a run cannot start in {}",
                other.name()
            ))
        }
    };
    Ok(InitialState {
        condition,
        u_m: i.u_m,
        t0: 0.0,
    })
}

/// Check that a scenario's plant side can be set up (mode names, initial condition, geometry).
pub fn validate(s: &Scenario) -> Result<(), String> {
    let config = plant_config(s)?;
    let initial = initial_state(s)?;
    crate::HybridPlant::new(config, initial)
        .map(|_| ())
        .map_err(|e| format!("initial: {e}"))
}
