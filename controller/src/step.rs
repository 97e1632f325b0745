//! One step of the controller's seat, whatever carries its messages: Mode k and the State it is
//! paired with in, Command k out. dfav-controller runs it on the run's iceoryx2 bus
//! (src/main.rs); the remote side of `dfav attach controller` runs it in the zenoh callback
//! that receives Mode k (gateway/src/attach.rs). The transport finds State k; this decides what
//! is computed on, and computes.
//!
//! A Mode or State that fails validation is never computed on: the step's Command is
//! [`rejected_command`], zero inputs flagged `MODE_REJECTED`, which sends the plant to its
//! failsafe for that step. A State k that did not come is replaced by the last one held, and
//! the Command is flagged `STATE_LOST`.

use crate::{Controller, ControllerError, LawClock};
use bus::messages::Invalid;
use bus::{chain_flags, clock, seat_pairing, CommandMsg, ModeMsg, StateMsg};
use model::signals::{Actuation, Law};
use scenario::Scenario;
use std::fmt;

/// Why step k gets no computed Command.
#[derive(Clone, Debug, PartialEq)]
pub enum Rejected {
    /// Mode k fails validation.
    Mode { k: u64, why: Invalid },
    /// No State k came and none is held (the run's first step).
    StateMissing { k: u64 },
    /// The State paired with Mode k fails validation.
    State { seq: u64, why: Invalid },
}

impl fmt::Display for Rejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejected::Mode { k, why } => write!(f, "rejected Mode {k}: {why}"),
            Rejected::StateMissing { k } => write!(f, "State {k} missing and none held"),
            Rejected::State { seq, why } => write!(f, "rejected State {seq}: {why}"),
        }
    }
}

impl std::error::Error for Rejected {}

/// The laws of one run and what they hold between steps.
pub struct SeatLaw {
    laws: Controller,
    /// The dt each law evaluation integrates over (shorter around a resample).
    law_clock: LawClock,
    /// The last valid Mode (a lost Mode is replaced by it, flagged `MODE_LOST`).
    mode: Option<ModeMsg>,
}

impl SeatLaw {
    /// The laws of `scenario` at control period `h` (s).
    pub fn new(scenario: &Scenario, h: f64) -> Result<SeatLaw, ControllerError> {
        Ok(SeatLaw {
            laws: Controller::new(scenario)?,
            law_clock: LawClock::new(h),
            mode: None,
        })
    }

    /// Check Mode k and keep it as the last decision.
    pub fn accept_mode(&mut self, mode: &ModeMsg) -> Result<(), Rejected> {
        let k = mode.header.seq;
        mode.validate().map_err(|why| Rejected::Mode { k, why })?;
        self.mode = Some(*mode);
        Ok(())
    }

    /// The last valid Mode, if any.
    pub fn last_mode(&self) -> Option<ModeMsg> {
        self.mode
    }

    /// The State to compute Command k on and the flags it adds: `held`, the newest State the
    /// transport has (State k, or an earlier one when State k was lost).
    pub fn pair_state(k: u64, held: Option<StateMsg>) -> Result<(StateMsg, u32), Rejected> {
        let state = held.ok_or(Rejected::StateMissing { k })?;
        state.validate().map_err(|why| Rejected::State {
            seq: state.header.seq,
            why,
        })?;
        Ok((state, seat_pairing::lost_flag(k, &state)))
    }

    /// Command k from the law Mode k selects, on `state` (from [`SeatLaw::pair_state`], with
    /// its `extra` flags); `received_ns`: when Mode k arrived.
    pub fn compute(
        &mut self,
        mode: &ModeMsg,
        state: &StateMsg,
        extra: u32,
        received_ns: u64,
    ) -> CommandMsg {
        let resample = mode.flags & chain_flags::RESAMPLE != 0;
        let dt = self.law_clock.dt(state.t, resample);
        let actuation = self.laws.compute(&state.output(), &mode.decision(), dt);
        let mut c = CommandMsg::from_actuation(
            mode.header.seq,
            mode,
            received_ns,
            clock::now_ns(),
            &actuation,
        );
        c.flags |= extra;
        c
    }

    /// Command k for Mode k and the newest State held: [`SeatLaw::accept_mode`],
    /// [`SeatLaw::pair_state`], [`SeatLaw::compute`] in one, for a transport that already has
    /// every State that came before Mode k.
    pub fn command(
        &mut self,
        mode: &ModeMsg,
        held: Option<StateMsg>,
        received_ns: u64,
    ) -> Result<CommandMsg, Rejected> {
        self.accept_mode(mode)?;
        let (state, extra) = SeatLaw::pair_state(mode.header.seq, held)?;
        Ok(self.compute(mode, &state, extra, received_ns))
    }
}

/// Zero inputs for step `k`, flagged so that the plant applies its failsafe instead.
pub fn rejected_command(k: u64, mode: &ModeMsg, received_ns: u64) -> CommandMsg {
    let off = Actuation {
        law: Law::Failsafe,
        ..Default::default()
    };
    let mut c = CommandMsg::from_actuation(k, mode, received_ns, clock::now_ns(), &off);
    c.flags |= chain_flags::MODE_REJECTED;
    c
}
