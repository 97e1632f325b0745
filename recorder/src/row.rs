//! One row of the trace: step k's State, Mode and Command as the step pairing matched them, and
//! the contacts inside the step.

use bus::{CommandMsg, ModeMsg, StateMsg};
use protocol::pairing::Paired;

/// Each contact inside a step: its instant and the inputs in force before it (from the resample
/// State the plant publishes there).
pub(crate) type Contacts = Vec<(f64, f64, f64)>;

pub(crate) struct Row {
    pub state: StateMsg,
    pub mode: Option<ModeMsg>,
    pub command: Option<CommandMsg>,
    pub resamples: Contacts,
}

impl From<Paired<Contacts>> for Row {
    fn from(p: Paired<Contacts>) -> Row {
        Row {
            state: p.state,
            mode: p.mode,
            command: p.command,
            resamples: p.extra,
        }
    }
}
