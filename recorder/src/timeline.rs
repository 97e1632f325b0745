//! The run's timeline as the recorder collects it and report.json lists it: the plant's modes,
//! the supervisor's estimated modes and laws, the mission's phases, and the events with the
//! state at their instant (the types are report.json's, [`dfav_report`]).

pub use dfav_report::{EventEntry, ModeEntry, PhaseEntry};
