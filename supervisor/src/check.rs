//! Pre-run design checks of a scenario (what `dfav check` prints and the launcher enforces):
//! take-off thresholds (9), (10) at φ*, φ^L and φ̇^L(φ*), Property 1, the wall equilibrium
//! (12), (13) at the wall reference φ^r, the signs of ā₁, ā₂ (16), the nominal virtual inputs
//! F₁^r < 0, F₂^r > 0 and Proposition 2's (18)-(20) (corrected reading).

use model::dynamics::ContactModel;
use model::equilibria::wall_equilibrium;
use model::params::{prop1_margin, Params};
use model::thermal_placeholder as _;
use serde::Serialize;
