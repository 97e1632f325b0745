//! In-process closed loop: plant → supervisor → controller → plant, one control step at a time,
//! exactly the lockstep chain of DESIGN.md section 2 without the bus. Deterministic.

#![allow(dead_code)]

use controller::Controller;
use model::signals::{flags, Actuation, Decision, Event, EventKind, PlantMode, PlantOutput};
use plant::setup::{initial_state, plant_config};
use plant::HybridPlant;
use scenario::Scenario;
use std::path::PathBuf;
use supervisor::{Supervisor, SupervisorEvent, SupervisorEventKind};

/// One recorded step: State k, Decision k, Command k.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub out: PlantOutput,
    pub dec: Decision,
    pub act: Actuation,
}

/// A finished closed-loop run.
#[derive(Debug)]
pub struct Run {
    pub samples: Vec<Sample>,
    pub last: PlantOutput,
    pub plant_events: Vec<Event>,
    pub sup_events: Vec<SupervisorEvent>,
    /// Plant (truth) mode sequence with the time each mode was first reported.
    pub modes: Vec<(PlantMode, f64)>,
    pub mission_done: bool,
}

impl Run {
    pub fn mode_names(&self) -> Vec<&'static str> {
        self.modes.iter().map(|(m, _)| m.name()).collect()
    }
    pub fn plant_event(&self, kind: EventKind) -> Option<&Event> {
        self.plant_events.iter().find(|e| e.kind == kind)
    }
    pub fn sup_event(&self, name: &str) -> Option<&SupervisorEvent> {
        self.sup_events.iter().find(|e| e.kind.name() == name)
    }
    pub fn abort(&self) -> Option<(f64, f64, f64, f64)> {
        self.sup_events.iter().find_map(|e| match e.kind {
            SupervisorEventKind::Abort { phi, phid, u_m } => Some((e.t, phi, phid, u_m)),
            _ => None,
        })
    }
    /// Samples with t in [from, to].
    pub fn window(&self, from: f64, to: f64) -> impl Iterator<Item = &Sample> {
        self.samples
            .iter()
            .filter(move |s| s.out.t >= from - 1e-12 && s.out.t <= to + 1e-12)
    }
}

/// The scenario file `scenarios/<name>.toml` of the workspace, with `--set` overrides.
pub fn load(name: &str, sets: &[&str]) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(format!("{name}.toml"));
    let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    s.with_overrides(&sets).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `s` until its horizon, a terminal plant mode, or MISSION_DONE.
pub fn run(s: &Scenario) -> Run {
    let mut plant = HybridPlant::new(plant_config(s).unwrap(), initial_state(s).unwrap()).unwrap();
    let mut sup = Supervisor::new(s).unwrap();
    let mut ctl = Controller::new(s).unwrap();
    let h = s.step();
    let mut run = Run {
        samples: Vec::new(),
        last: plant.output(),
        plant_events: Vec::new(),
        sup_events: Vec::new(),
        modes: Vec::new(),
        mission_done: false,
    };
    for _ in 0..s.steps() {
        let out = plant.output();
        record_plant(&mut run, &out);
        let dec = sup.step(&out);
        let act = ctl.compute(&out, &dec, h);
        run.samples.push(Sample { out, dec, act });
        if plant.finished() {
            break;
        }
        if dec.flags & flags::MISSION_DONE != 0 {
            run.mission_done = true;
            break;
        }
        plant.step(act.u_m_cmd, act.u_f, h);
    }
    let out = plant.output();
    if !run.mission_done {
        record_plant(&mut run, &out);
    }
    run.last = out;
    run.sup_events = sup.drain_events();
    run
}

fn record_plant(run: &mut Run, out: &PlantOutput) {
    for e in out.events.iter().take(out.n_events as usize).flatten() {
        if run.plant_events.last().is_none_or(|l| l != e) {
            run.plant_events.push(*e);
        }
    }
    if run.modes.last().map(|m| m.0) != Some(out.mode) {
        run.modes.push((out.mode, out.t));
    }
}
