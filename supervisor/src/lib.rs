//! The discrete part of dfav: mode estimate, law selection, safety, mission phases
//! (docs/architecture.md section 1).
//!
//! [`Supervisor::step`] runs once per control step on the plant's State k and returns Decision k:
//! - the mode estimate from the paper's guards ([`estimate`], ToL = exactly one foot);
//! - safety: the take-off unsafe domain D_us = {φ̇ > φ̇^L(φ) − ε_φ} (III-A, closed-form φ̇^L with the
//!   controller variant's J_c) latches an abort (law off); φ ≥ φ^L latches a fault (law off);
//!   φ ≥ |γ_F'| in SS latches the allocation singularity (law off); leaving SS, or a contact whose
//!   guard fails at the post-impact state (a bounce), raises a separation;
//! - mission phases with their triggers (time, mode with hold, position, rise); MISSION_DONE when
//!   the last phase's trigger fires;
//! - the reference sample of the step ([`reference`]), phase-relative.
//!
//! [`check::check`] derives the design quantities a launcher verifies before a run.

pub mod check;
pub mod error;
pub mod estimate;
pub mod reference;

pub use check::{check, CheckReport};
pub use error::SupervisorError;

use estimate::{ContactFilter, Contacts, World};
use model::dynamics::ContactModel;
use model::handover::{flat_state, Handover};
use model::params::{ContactGeom, Params};
use model::signals::{flags, Decision, Law, PlantMode, PlantOutput, Pose, Reference};
use model::thresholds::limit_angular_velocity;
use scenario::{LawCfg, Phase, Scenario, Trigger};

/// Angles this close to a limit (φ^L, |γ_F'|) count as reached (rad): the plant stops exactly there.
pub const ANGLE_TOL: f64 = 1e-9;

/// Something the supervisor decided or detected, with the simulation time of the State it saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorEvent {
    pub t: f64,
    pub kind: SupervisorEventKind,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SupervisorEventKind {
    /// The estimated mode changed.
    ModeChange { from: PlantMode, to: PlantMode },
    /// Phase `index` started (index 0 at the first step).
    PhaseStart { index: u32 },
    /// (φ, φ̇) entered D_us during a hybrid take-off: inputs off, latched.
    Abort { phi: f64, phid: f64, u_m: f64 },
    /// φ reached the limit angle on the ground (overturn), latched.
    Fault,
    /// First State in SS after free flight (the impact).
    Contact,
    /// SS left by the guard, or a contact that bounced.
    Separation,
    /// φ reached |γ_F'| in SS: allocation singular, latched.
    Singular,
    /// The last phase's trigger fired.
    MissionDone,
}

impl SupervisorEventKind {
    pub fn name(&self) -> &'static str {
        match self {
            SupervisorEventKind::ModeChange { .. } => "mode_change",
            SupervisorEventKind::PhaseStart { .. } => "phase_start",
            SupervisorEventKind::Abort { .. } => "abort",
            SupervisorEventKind::Fault => "fault",
            SupervisorEventKind::Contact => "contact",
            SupervisorEventKind::Separation => "separation",
            SupervisorEventKind::Singular => "singular",
            SupervisorEventKind::MissionDone => "mission_done",
        }
    }
}

/// Where in a control step a State was taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatePoint {
    /// State k, at t_k: the step's start.
    StepStart,
    /// State k again, at a wall contact inside step k (the plant resamples the control there).
    Contact,
}

/// A phase trigger with its mode name parsed.
#[derive(Clone, Debug, PartialEq)]
struct ParsedTrigger {
    raw: Trigger,
    mode: Option<PlantMode>,
}

/// State captured when a phase starts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PhaseStart {
    t: f64,
    pose: Pose,
    /// z of the bumper P1' (β) at the phase start.
    bumper_z: f64,
    /// The free-flight hand-over from the measured state (phases entered by a switch).
    handover: Option<Handover>,
}

/// Latched supervisor flags.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Latches {
    abort: bool,
    fault: bool,
    singular: bool,
    separated: bool,
    mission_done: bool,
}

/// The hybrid automaton of one run.
#[derive(Clone, Debug)]
pub struct Supervisor {
    params: Params,
    foot: ContactModel,
    bumper: ContactGeom,
    world: World,
    phases: Vec<Phase>,
    triggers: Vec<ParsedTrigger>,
    phase: usize,
    start: Option<PhaseStart>,
    est: Option<PlantMode>,
    /// Since when the estimated mode has been what it is (for `hold`).
    est_since: f64,
    bumper_was_on_wall: bool,
    /// The contacts of the measured pose (the guards' hysteresis and confirmation).
    contacts: ContactFilter,
    /// A new estimated mode is taken once it held this many consecutive States (`[guards]`).
    confirm_steps: u32,
    /// The estimate that differs from the taken one, and for how many States in a row.
    candidate: Option<(PlantMode, u32)>,
    /// The scenario's initial mode, the estimate of State 0.
    initial_mode: Option<PlantMode>,
    latches: Latches,
    events: Vec<SupervisorEvent>,
}

impl Supervisor {
    /// A supervisor for `scenario`. Fails on an invalid parameter set or an unknown trigger mode.
    pub fn new(scenario: &Scenario) -> Result<Self, SupervisorError> {
        let params = scenario.params();
        params.validate()?;
        let triggers = scenario
            .phases
            .iter()
            .map(parse_trigger)
            .collect::<Result<Vec<_>, _>>()?;
        let variant = scenario.model.controller.variant();
        let foot = ContactModel::foot(&params, variant);
        let bump = initial_bump(scenario, &foot.geom);
        let filter = scenario.guard_filter();
        Ok(Supervisor {
            params,
            foot,
            bumper: params.bumper_geom(),
            world: World::new(
                &params,
                scenario.world.wall_x,
                bump,
                scenario.model.guard.guard(),
            )
            .with_contact_band(filter.contact_in, filter.contact_out),
            phases: scenario.phases.clone(),
            triggers,
            phase: 0,
            start: None,
            est: None,
            est_since: 0.0,
            bumper_was_on_wall: false,
            contacts: ContactFilter::new(filter.confirm_steps),
            confirm_steps: filter.confirm_steps,
            candidate: None,
            initial_mode: PlantMode::parse(&scenario.initial.mode),
            latches: Latches::default(),
            events: Vec::new(),
        })
    }

    /// Every event raised so far.
    pub fn events(&self) -> &[SupervisorEvent] {
        &self.events
    }

    /// Takes the events raised since the last call.
    pub fn drain_events(&mut self) -> Vec<SupervisorEvent> {
        std::mem::take(&mut self.events)
    }

    /// Decision for a State of step k, taken where `at` says. A resample (the plant paused at a
    /// wall contact inside the step) is decided exactly as a step start: the automaton sees the
    /// contact State (mode SS, the impact event) and answers Mode k again, which the controller
    /// computes the contact's inputs from. The supervisor process and the in-process chain both
    /// decide through here.
    pub fn answer(&mut self, state: &PlantOutput, at: StatePoint) -> Decision {
        match at {
            StatePoint::StepStart | StatePoint::Contact => self.step(state),
        }
    }

    /// Index of the active phase.
    pub fn phase(&self) -> usize {
        self.phase
    }

    /// Decision k for State k at the start of step k, or for State k again at a wall contact
    /// inside step k (a resample, see [`Supervisor::answer`]).
    pub fn step(&mut self, state: &PlantOutput) -> Decision {
        let t = state.t;
        if self.start.is_none() {
            self.begin_phase(0, state);
        }
        let contacts = self.contacts.update(&self.world, &state.pose);
        let mut est = match (self.est, self.initial_mode) {
            // State 0 carries the inputs before the first command: the guards are not yet
            // meaningful, so the scenario's initial mode stands.
            (None, Some(m)) => m,
            _ => self.confirmed(self.world.estimate(state, &contacts)),
        };
        let prev = self.est;
        self.check_safety(state, &contacts, est);
        est = self.latched_mode(est);
        let contact_step = self.track_wall_contact(state, &contacts, prev, est);
        self.record_mode(t, prev, est);
        self.run_triggers(state, est);
        self.decide(state, est, contact_step)
    }

    /// The estimate to act on: `est` once it held `confirm_steps` States in a row (at once
    /// with 0, the paper's guards), else the one taken before.
    fn confirmed(&mut self, est: PlantMode) -> PlantMode {
        let Some(taken) = self.est.filter(|_| self.confirm_steps > 0) else {
            return est;
        };
        if est == taken {
            self.candidate = None;
            return taken;
        }
        let count = match self.candidate {
            Some((m, n)) if m == est => n + 1,
            _ => 1,
        };
        if count >= self.confirm_steps {
            self.candidate = None;
            est
        } else {
            self.candidate = Some((est, count));
            taken
        }
    }

    fn push(&mut self, t: f64, kind: SupervisorEventKind) {
        self.events.push(SupervisorEvent { t, kind });
    }

    fn begin_phase(&mut self, index: usize, state: &PlantOutput) {
        self.phase = index;
        let bumper_z = state.pose.z - self.bumper.l * (state.pose.phi + self.bumper.gamma).sin();
        let handover = match self.phases.get(index).map(|p| &p.law) {
            Some(LawCfg::FreeFlight { reference: cfg, .. })
                if index > 0 && cfg.handover_duration() > 0.0 =>
            {
                let start = (state.pose.x, state.pose.z);
                let path_x = reference::ff_reference(cfg, start, 0.0);
                Some(Handover::new(
                    &flat_state(&self.params, &state.pose, state.u_m),
                    &path_x.x,
                    &path_x.z,
                    (cfg.x0.is_some(), cfg.z0.is_some()),
                    cfg.handover_duration(),
                ))
            }
            _ => None,
        };
        self.start = Some(PhaseStart {
            t: state.t,
            pose: state.pose,
            bumper_z,
            handover,
        });
        self.push(
            state.t,
            SupervisorEventKind::PhaseStart {
                index: index as u32,
            },
        );
    }

    fn phase_law(&self) -> Option<&LawCfg> {
        self.phases.get(self.phase).map(|p| &p.law)
    }

    /// D_us abort, overturn fault, allocation singularity.
    fn check_safety(&mut self, s: &PlantOutput, c: &Contacts, est: PlantMode) {
        let (phi, phid) = (s.pose.phi, s.pose.phid);
        let on_ground = c.p1_ground || c.p2_ground;
        if !self.latches.fault && on_ground && phi.abs() >= self.foot.geom.limit_angle() - ANGLE_TOL
        {
            self.latches.fault = true;
            self.push(s.t, SupervisorEventKind::Fault);
        }
        if let Some(LawCfg::HybridTakeoff { eps_phi, .. }) = self.phase_law() {
            let eps = *eps_phi;
            let grounded = matches!(est, PlantMode::L | PlantMode::ToL);
            let side = takeoff_side(self.start.map_or(phi, |st| st.pose.phi));
            if !self.latches.abort
                && grounded
                && self.in_unsafe_domain(side * phi, side * phid, eps)
            {
                self.latches.abort = true;
                self.push(
                    s.t,
                    SupervisorEventKind::Abort {
                        phi,
                        phid,
                        u_m: s.u_m,
                    },
                );
            }
        }
        let in_ss = est == PlantMode::SS || (c.bumper_wall && self.est == Some(PlantMode::SS));
        if !self.latches.singular && in_ss && phi >= self.bumper.gamma_F.abs() - ANGLE_TOL {
            self.latches.singular = true;
            self.push(s.t, SupervisorEventKind::Singular);
        }
    }

    /// D_us = {φ̇ > φ̇^L(φ) − ε_φ} (III-A) with the closed-form φ̇^L of the controller's J_c, in
    /// the pivot frame of foot P1 (for a take-off on P2 pass the mirror image −φ, −φ̇).
    pub fn in_unsafe_domain(&self, phi: f64, phid: f64, eps_phi: f64) -> bool {
        phid > limit_angular_velocity(&self.foot, phi) - eps_phi
    }

    fn latched_mode(&self, est: PlantMode) -> PlantMode {
        if self.latches.fault {
            PlantMode::Fault
        } else if self.latches.singular {
            PlantMode::SING
        } else {
            est
        }
    }

    /// Contact (first SS after FF) and separation (SS left, or a contact whose guard already fails).
    fn track_wall_contact(
        &mut self,
        s: &PlantOutput,
        c: &Contacts,
        prev: Option<PlantMode>,
        est: PlantMode,
    ) -> bool {
        let was_ss = prev == Some(PlantMode::SS);
        let new_touch = c.bumper_wall && !self.bumper_was_on_wall;
        self.bumper_was_on_wall = c.bumper_wall;
        let contact_step = est == PlantMode::SS && prev.is_some() && !was_ss;
        if contact_step {
            self.push(s.t, SupervisorEventKind::Contact);
        }
        let bounced = new_touch && est != PlantMode::SS && !was_ss;
        let left = was_ss && est != PlantMode::SS && est != PlantMode::SING;
        if bounced || left {
            self.latches.separated = true;
            self.push(s.t, SupervisorEventKind::Separation);
        }
        contact_step
    }

    fn record_mode(&mut self, t: f64, prev: Option<PlantMode>, est: PlantMode) {
        match prev {
            Some(p) if p == est => {}
            Some(p) => {
                self.push(t, SupervisorEventKind::ModeChange { from: p, to: est });
                self.est_since = t;
            }
            None => self.est_since = t,
        }
        self.est = Some(est);
    }

    /// Fires the active phase's trigger: next phase, or MISSION_DONE after the last.
    fn run_triggers(&mut self, s: &PlantOutput, est: PlantMode) {
        if self.latches.mission_done || self.phases.is_empty() {
            return;
        }
        if !self.trigger_fired(s, est) {
            return;
        }
        if self.phase + 1 < self.phases.len() {
            self.begin_phase(self.phase + 1, s);
        } else {
            self.latches.mission_done = true;
            self.push(s.t, SupervisorEventKind::MissionDone);
        }
    }

    fn trigger_fired(&self, s: &PlantOutput, est: PlantMode) -> bool {
        let Some(trig) = self.triggers.get(self.phase) else {
            return false;
        };
        let start = self.start.unwrap_or_default();
        let r = &trig.raw;
        let t_phase = s.t - start.t;
        let pose = &s.pose;
        let bumper_z = pose.z - self.bumper.l * (pose.phi + self.bumper.gamma).sin();
        let by_time = r.time.is_some_and(|tt| t_phase >= tt - 1e-9);
        let held = s.t - self.est_since.max(start.t) >= r.hold.unwrap_or(0.0) - 1e-9;
        let by_mode = trig.mode.is_some_and(|m| m == est && held);
        let by_x = r.x_ge.is_some_and(|x| pose.x >= x);
        let by_z = r.z_ge.is_some_and(|z| pose.z >= z) || r.z_le.is_some_and(|z| pose.z <= z);
        let by_rise = r.rise.is_some_and(|d| bumper_z - start.bumper_z >= d);
        by_time || by_mode || by_x || by_z || by_rise
    }

    fn decide(&self, s: &PlantOutput, est: PlantMode, contact_step: bool) -> Decision {
        let start = self.start.unwrap_or_default();
        let law = self.active_law();
        Decision {
            est_mode: est,
            law,
            phase: self.phase as u32,
            phase_t0: start.t,
            flags: self.flags(contact_step),
            reference: self.reference(s.t - start.t, &start),
        }
    }

    /// The phase law, unless a latch (abort, fault, singularity) has switched the inputs off.
    fn active_law(&self) -> Law {
        let l = &self.latches;
        if l.abort || l.fault || l.singular {
            return Law::Off;
        }
        self.phase_law().map(LawCfg::law).unwrap_or(Law::Off)
    }

    fn flags(&self, contact_step: bool) -> u32 {
        let l = &self.latches;
        let bit = |on: bool, f: u32| if on { f } else { 0 };
        bit(l.abort, flags::ABORT)
            | bit(l.fault, flags::FAULT_LATCHED)
            | bit(l.mission_done, flags::MISSION_DONE)
            | bit(contact_step, flags::CONTACT_STEP)
            | bit(l.separated, flags::SEPARATED)
            | bit(l.singular, flags::SINGULAR)
    }

    /// Reference sample at phase time `tp`: the phase's free-flight trajectory or wall reference;
    /// otherwise the phase start position held.
    fn reference(&self, tp: f64, start: &PhaseStart) -> Reference {
        let hold = Reference {
            x: [start.pose.x, 0.0, 0.0, 0.0, 0.0],
            z: [start.pose.z, 0.0, 0.0, 0.0, 0.0],
            ..Reference::default()
        };
        let gamma = self.bumper.gamma;
        match self.phase_law() {
            Some(LawCfg::FreeFlight { reference, .. }) => {
                let mut r = reference::ff_reference(reference, (start.pose.x, start.pose.z), tp);
                if let Some(h) = &start.handover {
                    h.apply(tp, &mut r.x, &mut r.z);
                }
                r
            }
            Some(LawCfg::Wall {
                phi_r,
                speed,
                beta0,
                ..
            })
            | Some(LawCfg::Adaptive {
                phi_r,
                speed,
                beta0,
                ..
            }) => {
                let (theta, beta) = reference::wall_reference(
                    gamma,
                    *phi_r,
                    beta0.unwrap_or(start.bumper_z),
                    *speed,
                    tp,
                );
                Reference {
                    theta,
                    beta,
                    ..hold
                }
            }
            _ => hold,
        }
    }
}

fn parse_trigger(p: &Phase) -> Result<ParsedTrigger, SupervisorError> {
    let mode = scenario::until_mode(p).map_err(|_| SupervisorError::UnknownMode {
        phase: p.name.clone(),
        mode: p.until.mode.clone().unwrap_or_default(),
    })?;
    Ok(ParsedTrigger {
        raw: p.until.clone(),
        mode,
    })
}

/// The side a take-off tilts to, from the attitude at rest: +1 when foot P1 is the pivot (φ ≥ 0,
/// as the plant decides), −1 when P2 is (the mirror image: x, φ, u_F → −x, −φ, −u_F).
pub fn takeoff_side(phi_rest: f64) -> f64 {
    if phi_rest >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// A tilted landed start (mode L, φ ≠ 0) rests the upper foot on a bump: its top position (under
/// P2 for φ > 0; the mirror image, under P1 with P2 the pivot at x = α, for φ < 0).
fn initial_bump(s: &Scenario, foot: &ContactGeom) -> Option<(f64, f64)> {
    let i = &s.initial;
    let landed = i.mode.eq_ignore_ascii_case("L") || i.mode.eq_ignore_ascii_case("Lb");
    if !landed || i.phi == 0.0 {
        return None;
    }
    let side = takeoff_side(i.phi);
    let (bx, bz) = World::bump_under_p2(foot, side * i.alpha, side * i.phi);
    Some((side * bx, bz))
}
