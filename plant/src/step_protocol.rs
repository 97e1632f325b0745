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
    let mut paused = plant.begin_step(inputs.u_c, inputs.u_f, h);
    while paused {
        let again = resample(&plant.output())?;
        paused = plant.resume(again.u_c, again.u_f);
    }
    Ok(())
}
