//! The run's timeline as the recorder collects it and report.json lists it: the plant's modes,
//! the supervisor's estimated modes and laws, the mission's phases, and the events with the
//! state at their instant.

use serde::Serialize;

#[derive(Serialize, Clone, Debug)]
pub struct ModeEntry {
    pub mode: String,
    pub t: f64,
}

#[derive(Serialize, Clone, Debug)]
pub struct EventEntry {
    pub kind: String,
    pub t: f64,
    pub source: &'static str,
    pub x: f64,
    pub z: f64,
    pub phi: f64,
    pub xd: f64,
    pub zd: f64,
    pub phid: f64,
}

#[derive(Serialize, Clone, Debug)]
pub struct PhaseEntry {
    pub phase: u32,
    pub name: String,
    pub law: String,
    pub t: f64,
}
