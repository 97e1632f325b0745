//! Pure DFAV math of docs/model.md (Gentili, Marconi, Naldi 2008, corrected). No I/O, no allocation in
//! per-step functions. Equation numbers of the paper stand beside the code that implements them.

pub mod dynamics; // FF (1), ground (4), pinned take-off (8), wall (7), forces, reactions, guards
pub mod equilibria; // wall equilibria (12) (13), F_X from virtual inputs (16), a1, a2
pub mod failsafe; // the failsafe law (plant and controller) and the helpers it shares
pub mod flatness; // flatness inputs of II-C
pub mod flight_quality; // per-phase flight-quality figures and the mission bounds, from step samples
pub mod handover; // flat-output hand-over from the measured state at a phase switch (II-C)
pub mod impact; // impact maps FF->SS (21 corrected), FF->ToL pinned
pub mod params; // parameters, geometry (section 1 and 4), validation
pub mod signals; // plain data exchanged each step (State, Mode, Command contents)
pub mod thresholds; // (9) (10), limit angle, limit angular velocity (closed form)
pub mod turn_back; // the least sideways drift of a bang-bang turn-back from a tilted lift-off
pub mod wall_control; // virtual controls (14)/(15), tracking law (17), adaptive (22)-(23), allocation, Prop. 2 (18)-(20)

#[cfg(test)]
mod golden_tests; // docs/model.md section 4/7 numbers, conservation checks
