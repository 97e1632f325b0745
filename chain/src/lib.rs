//! The lockstep chain in one process: plant → supervisor → controller → plant, one control step
//! at a time, through the same library calls the processes make, without the bus.
//!
//! Step k: the supervisor decides on State k ([`Supervisor::answer`]), the controller computes
//! Command k over the dt its [`LawClock`] gives, and the plant advances through the step
//! protocol ([`plant::step_protocol::advance`]); a wall contact inside the step is answered by
//! the same supervisor → controller pair on the contact State. Deterministic.
//!
//! What a run records matches what `dfav run` reports: the plant's mode sequence and events
//! are read from the States at the steps' starts (a contact State is no step of its own).

use controller::{Controller, ControllerError, LawClock};
use model::signals::{flags, Actuation, Decision, Event, EventKind, PlantMode, PlantOutput};
use plant::setup::{initial_state, plant_config};
use plant::step_protocol::{self, Inputs};
use plant::HybridPlant;
use scenario::Scenario;
use std::convert::Infallible;
use std::fmt;
use supervisor::{StatePoint, Supervisor, SupervisorError, SupervisorEvent, SupervisorEventKind};

/// Why a chain could not be built for a scenario.
#[derive(Debug)]
pub enum ChainError {
    /// The scenario's plant settings are invalid (modes, initial condition).
    Setting(scenario::SettingError),
    /// The plant rejected the configuration or the initial state.
    Plant(plant::InitError),
    Supervisor(SupervisorError),
    Controller(ControllerError),
}

impl fmt::Display for ChainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChainError::Setting(e) => write!(f, "plant: {e}"),
            ChainError::Plant(e) => write!(f, "plant: {e}"),
            ChainError::Supervisor(e) => write!(f, "supervisor: {e}"),
            ChainError::Controller(e) => write!(f, "controller: {e}"),
        }
    }
}

impl std::error::Error for ChainError {}

impl From<SupervisorError> for ChainError {
    fn from(e: SupervisorError) -> Self {
        ChainError::Supervisor(e)
    }
}

impl From<ControllerError> for ChainError {
    fn from(e: ControllerError) -> Self {
        ChainError::Controller(e)
    }
}

/// One State the chain computed on: State k (at a step's start or at a contact inside step k),
/// the decision and the command for it.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub out: PlantOutput,
    pub dec: Decision,
    pub act: Actuation,
    pub at: StatePoint,
}

/// A finished closed-loop run.
#[derive(Debug)]
pub struct Run {
    /// Every State computed on, in order (contact States included, flagged by `at`).
    pub samples: Vec<Sample>,
    pub last: PlantOutput,
    /// Plant events, as the States at the steps' starts report them.
    pub plant_events: Vec<Event>,
    pub sup_events: Vec<SupervisorEvent>,
    /// Plant (truth) mode sequence with the time each mode was first reported at a step's start.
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
    /// Step-start samples with t in [from, to].
    pub fn window(&self, from: f64, to: f64) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(move |s| {
            s.at == StatePoint::StepStart && s.out.t >= from - 1e-12 && s.out.t <= to + 1e-12
        })
    }
    /// The samples taken at wall contacts inside a step.
    pub fn contacts(&self) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(|s| s.at == StatePoint::Contact)
    }
}

/// The supervisor and the controller of a chain: what answers a State.
struct Control {
    sup: Supervisor,
    ctl: Controller,
    clock: LawClock,
}

impl Control {
    fn answer(&mut self, out: &PlantOutput, at: StatePoint) -> Sample {
        let dec = self.sup.answer(out, at);
        let dt = self.clock.dt(out.t, at == StatePoint::Contact);
        let act = self.ctl.compute(out, &dec, dt);
        Sample {
            out: *out,
            dec,
            act,
            at,
        }
    }
}

fn inputs(act: &Actuation) -> Inputs {
    Inputs::new(act.u_m_cmd, act.u_f)
}

/// Runs `s` until its horizon, a terminal plant mode, or MISSION_DONE.
pub fn run(s: &Scenario) -> Result<Run, ChainError> {
    let config = plant_config(s).map_err(ChainError::Setting)?;
    let mut plant = HybridPlant::new(config, initial_state(s).map_err(ChainError::Setting)?)
        .map_err(ChainError::Plant)?;
    let h = s.step();
    let mut control = Control {
        sup: Supervisor::new(s)?,
        ctl: Controller::new(s)?,
        clock: LawClock::new(h),
    };
    let mut run = Run {
        samples: Vec::new(),
        last: plant.output(),
        plant_events: Vec::new(),
        sup_events: Vec::new(),
        modes: Vec::new(),
        mission_done: false,
    };
    // The State at the end of the horizon is recorded too; a run that ended before it
    // (a terminal mode, MISSION_DONE) recorded its last State already.
    let mut horizon = true;
    for _ in 0..s.steps() {
        let out = plant.output();
        record_plant(&mut run, &out);
        let start = control.answer(&out, StatePoint::StepStart);
        run.samples.push(start);
        if plant.finished() {
            horizon = false;
            break;
        }
        if start.dec.flags & flags::MISSION_DONE != 0 {
            run.mission_done = true;
            horizon = false;
            break;
        }
        let samples = &mut run.samples;
        let Ok(()) =
            step_protocol::advance::<Infallible>(&mut plant, inputs(&start.act), h, |at| {
                let contact = control.answer(at, StatePoint::Contact);
                samples.push(contact);
                Ok(inputs(&contact.act))
            });
    }
    let out = plant.output();
    if horizon {
        record_plant(&mut run, &out);
    }
    run.last = out;
    run.sup_events = control.sup.drain_events();
    Ok(run)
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
