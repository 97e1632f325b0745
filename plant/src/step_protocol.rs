//! The step protocol: how the hybrid plant advances one control step, the same for the plant
//! process and for every in-process run.
//!
//! Step k starts at t_k with the inputs computed on State k and held (ZOH) over [t_k, t_k + h].
//! A wall impact (FF → SS) inside the step pauses it right after the impact map, before the
//! contact's entry guard (separation) is evaluated: the control is resampled there (the caller
//! answers with the inputs the chain computes on the contact state), and the step goes on with
//! them to t_k + h. The entry guard thus sees the inputs the controller gives the contact, as in
//! the continuous-time reference: a contact whose guard fails right after the hit bounces at the
//! impact instant. Several contacts in one step are answered one after the other.
//!
//! [`advance`] is the only way a plant steps: [`HybridPlant::step`] is this protocol with the
//! step's own inputs given again at every contact.

use crate::HybridPlant;
use model::signals::PlantOutput;

/// The inputs held over (part of) a control step: commanded thrust u_c and flap u_F, before
/// saturation (the plant saturates them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    pub u_c: f64,
    pub u_f: f64,
}

impl Inputs {
    pub fn new(u_c: f64, u_f: f64) -> Inputs {
        Inputs { u_c, u_f }
    }
}

/// Advances `plant` one control period `h` from its current time with `inputs` held. At each
/// wall contact inside the step, `resample` is called with the plant's output there (mode SS,
/// the impact event among the step's events, t the impact instant) and returns the inputs held
/// from there on.
///
/// An error of `resample` is returned as is and leaves the step paused at the contact
/// ([`HybridPlant::is_paused`]); the plant is then not to be stepped further.
pub fn advance<E>(
    plant: &mut HybridPlant,
    inputs: Inputs,
    h: f64,
    mut resample: impl FnMut(&PlantOutput) -> Result<Inputs, E>,
) -> Result<(), E> {
    advance_switching(plant, inputs, h, None, |pause| match pause {
        Pause::Contact(at) => Ok((resample(at)?, None)),
        Pause::Switch(_) => unreachable!("no switch was asked for"),
    })
}

/// Where a step paused: at a wall contact (the output there), or at an input switch asked for
/// (its instant).
pub enum Pause<'a> {
    Contact(&'a PlantOutput),
    Switch(f64),
}

/// [`advance`] with input switches inside the step (Commands arriving over the link,
/// `crate::link`): the step also pauses at `first_switch` (absolute time), and at each pause
/// `at_pause` returns the inputs from there on and the next switch, if any (None: none before
/// the step ends). Without switches this is [`advance`], to the bit.
pub fn advance_switching<E>(
    plant: &mut HybridPlant,
    inputs: Inputs,
    h: f64,
    first_switch: Option<f64>,
    mut at_pause: impl FnMut(Pause<'_>) -> Result<(Inputs, Option<f64>), E>,
) -> Result<(), E> {
    plant.pause_at(first_switch);
    let mut paused = plant.begin_step(inputs.u_c, inputs.u_f, h);
    while paused {
        let (again, next) = if plant.is_at_switch() {
            at_pause(Pause::Switch(plant.time()))?
        } else {
            at_pause(Pause::Contact(&plant.output()))?
        };
        plant.pause_at(next);
        paused = plant.resume(again.u_c, again.u_f);
    }
    Ok(())
}
