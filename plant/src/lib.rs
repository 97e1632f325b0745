//! Hybrid integrator of the DFAV (docs/model.md sections 2 and 5), pure Rust on top of `model`.
//!
//! * Modes L, ToL (pinned (8) or sliding (4)), FF (1), SS (7), and the terminal Fault, SING
//!   (and SEP when the scenario ends on it).
//! * One step = one control period with the command held (ZOH), `substeps` RK4 sub-steps,
//!   every guard located inside the step by bisection, impact maps at contact, guards
//!   evaluated again at the post-impact state. A wall contact inside the step resamples the
//!   control there ([`step_protocol`]: the one way the plant steps, in the plant process and
//!   in every in-process run).
//! * Motor: first-order with slew limit (docs/model.md section 4) integrated inside RK4, or instant.
//! * Deterministic (no randomness, no time source, fixed operation order) and allocation-free
//!   per step.
//!
//! Conventions a user should know:
//! * Rest angle: a run that starts in L ("Lb", P1 on z = 0, P2 on a bump at φ*) returns to L when
//!   a pivot within 5 cm of the foot's initial position brings φ back to φ*; any other pivot
//!   lands flat (φ = 0). The bump is only a rest support: in FF both feet see the flat ground.
//! * Only the bumper P1' can touch the wall (x = ᾱ on the +x side); feet only touch z = 0.
//! * Event poses are the pre-event (pre-impact) free-flight pose at the located instant.
//! * Contact rules (docs/contact.md): a touchdown with both feet within 1e-6 m of the ground is
//!   a level touchdown, resolved by the impulses (both feet stop: FF → L; or the foot whose
//!   impact alone lifts the other pivots); no foot and no bumper point may be more than 1e-6 m
//!   below the ground or beyond the wall, else the run ends in SING (`HybridPlant::violation`).

pub mod config;
pub mod contact;
pub mod draws;
pub mod fingerprint;
pub mod hybrid;
pub mod link;
pub mod sensors;
pub mod setup;
pub mod step_protocol;
pub mod watchdog;

pub use config::{GroundModel, InitError, InitialCondition, InitialState, ModeSet, PlantConfig};
pub use hybrid::HybridPlant;

#[cfg(test)]
mod tests;
