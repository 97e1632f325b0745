//! The log services (`Bus::log_state`): once the plant (or the raw chain's source, `dfav bench
//! --floor-observer`) has Command k, it republishes State k, Mode k (carried inside Command k) and
//! Command k there, for the recorder and the viewer-bridge. They never subscribe to the loop's
//! own services, so the loop's sends have exactly the receivers of the chain (one per hop, plus
//! the controller's State) and the launcher's core never holds the loop's cache lines. Published
//! without a wake-up: the readers poll.

use crate::{Bus, BusError, Sender};
use protocol::{chain_flags, CommandMsg, ModeMsg, StateMsg};

pub struct StepLog {
    states: Sender<StateMsg>,
    modes: Sender<ModeMsg>,
    commands: Sender<CommandMsg>,
}

impl StepLog {
    pub fn new(bus: &Bus) -> Result<StepLog, BusError> {
        Ok(StepLog {
            states: bus.log_state()?.sender()?,
            modes: bus.log_mode()?.sender()?,
            commands: bus.log_command()?.sender()?,
        })
    }

    /// State k as published (None: the drop injection took it, so it leaves no trace either),
    /// then the Mode k and the Command k that came for it. A Mode the controller never received
    /// (its held copy, flagged MODE_LOST) is not logged as Mode k: the supervisor's was lost.
    pub fn step(
        &self,
        state: Option<&StateMsg>,
        command: Option<&CommandMsg>,
    ) -> Result<(), BusError> {
        if let Some(s) = state {
            self.states.send_silent(s)?;
        }
        if let Some(c) = command {
            if c.mode.flags & chain_flags::MODE_LOST == 0 {
                self.modes.send_silent(&c.mode)?;
            }
            self.commands.send_silent(c)?;
        }
        Ok(())
    }

    /// Commands (and their Modes) that came after their step's deadline, as they arrived.
    pub fn late(&self, commands: &[CommandMsg]) -> Result<(), BusError> {
        for c in commands {
            self.step(None, Some(c))?;
        }
        Ok(())
    }

    pub fn update_connections(&self) {
        self.states.update_connections();
        self.modes.update_connections();
        self.commands.update_connections();
    }
}
