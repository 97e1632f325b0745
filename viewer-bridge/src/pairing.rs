//! The bridge's step records: State k, Mode k and Command k paired by [`protocol::pairing`]
//! (the recorder's pairing too), with what the bridge adds: the period since State k-1, and
//! whether something discrete happened at the step.
//!
//! Pure bookkeeping (no bus, no clock), so it is unit-tested on its own.

use protocol::pairing::{Paired, SeqTracker, StepPairing};
use protocol::{CommandMsg, ModeMsg, StateMsg};

/// Everything the bridge knows about control step k.
#[derive(Clone, Copy, Debug)]
pub struct StepRecord {
    pub state: StateMsg,
    /// Mode k of the supervisor (None: lost, late, or no supervisor in this run).
    pub mode: Option<ModeMsg>,
    /// Command k of the controller (None: lost, late, or no controller).
    pub command: Option<CommandMsg>,
    /// Publish stamp of State k minus that of State k-1 (None when k-1 was not received).
    pub period_ns: Option<i64>,
    /// Something discrete happened at this step (a plant event, a change of mode, estimate, law,
    /// phase or flags): every stream gets it, whatever its decimation.
    pub notable: bool,
}

impl StepRecord {
    pub fn seq(&self) -> u64 {
        self.state.header.seq
    }
}

/// A record is emitted when its State, Mode and Command are all in, or when a State this many steps
/// newer has arrived (the missing parts are then taken as lost).
pub const PAIRING_LAG: u64 = 3;

#[derive(Default)]
pub struct Pairing {
    steps: StepPairing,
    prev_stamp: Option<(u64, u64)>,
    prev_plant: Option<(u32, u32)>,
    prev_sup: Option<(u32, u32, u32, u32)>,
}

impl Pairing {
    pub fn push_state(&mut self, s: StateMsg) {
        self.steps.push_state(s);
    }

    pub fn push_mode(&mut self, m: ModeMsg) {
        self.steps.push_mode(m);
    }

    pub fn push_command(&mut self, c: CommandMsg) {
        self.steps.push_command(c);
    }

    /// The sequence of each topic: States, Modes, Commands.
    pub fn states(&self) -> &SeqTracker {
        &self.steps.states
    }
    pub fn modes(&self) -> &SeqTracker {
        &self.steps.modes
    }
    pub fn commands(&self) -> &SeqTracker {
        &self.steps.commands
    }

    /// Sum of the sequence gaps of the three topics.
    pub fn bus_gaps(&self) -> u64 {
        self.steps.bus_gaps()
    }

    /// Is step `k` complete (State, Mode and Command in)?
    pub fn is_complete(&self, k: u64) -> bool {
        self.steps.is_complete(k)
    }

    /// Move the records that are ready (in sequence order) to `out`; with `all`, everything pending.
    pub fn emit(&mut self, out: &mut Vec<StepRecord>, all: bool) {
        let newest_state = self.steps.states.last();
        while let Some(step) = self.steps.pop_first_if(|k, slot| {
            all || slot.is_complete() || newest_state.is_some_and(|n| n >= k + PAIRING_LAG)
        }) {
            out.push(self.record(step));
        }
    }

    fn record(&mut self, step: Paired<()>) -> StepRecord {
        let Paired {
            state,
            mode,
            command,
            ..
        } = step;
        let k = state.header.seq;
        let period_ns = match self.prev_stamp {
            Some((pk, ps)) if pk + 1 == k => Some(state.header.stamp_ns as i64 - ps as i64),
            _ => None,
        };
        self.prev_stamp = Some((k, state.header.stamp_ns));
        let plant = (state.mode, state.flags);
        let sup = mode.map(|m| (m.est_mode, m.law, m.phase, m.flags));
        // A missing Mode is not a change: the supervisor side compares only steps that have one.
        let changed = self.prev_plant != Some(plant) || (sup.is_some() && sup != self.prev_sup);
        self.prev_plant = Some(plant);
        if sup.is_some() {
            self.prev_sup = sup;
        }
        StepRecord {
            state,
            mode,
            command,
            period_ns,
            notable: changed || state.n_events > 0 || state.is_terminal(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Header;

    fn state(k: u64) -> StateMsg {
        StateMsg {
            header: Header::new(k, 1000 * k),
            ..StateMsg::default()
        }
    }
    fn mode(k: u64) -> ModeMsg {
        ModeMsg {
            header: Header::new(k, 0),
            ..ModeMsg::default()
        }
    }
    fn command(k: u64) -> CommandMsg {
        CommandMsg {
            header: Header::new(k, 0),
            ..CommandMsg::default()
        }
    }

    #[test]
    fn complete_steps_are_emitted_in_order() {
        let mut p = Pairing::default();
        let mut out = vec![];
        for k in 0..5 {
            p.push_state(state(k));
            p.emit(&mut out, false);
            p.push_mode(mode(k));
            p.push_command(command(k));
            p.emit(&mut out, false);
        }
        assert_eq!(
            out.iter().map(|r| r.seq()).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4]
        );
        assert!(out.iter().all(|r| r.mode.is_some() && r.command.is_some()));
        assert_eq!(out[1].period_ns, Some(1000));
        assert!(out[0].notable && !out[1].notable);
        assert_eq!(p.bus_gaps(), 0);
    }

    #[test]
    fn missing_parts_are_given_up_after_the_lag_and_gaps_counted() {
        let mut p = Pairing::default();
        let mut out = vec![];
        for k in [0, 1, 2, 5, 6, 7, 8] {
            p.push_state(state(k));
            if k != 1 {
                p.push_mode(mode(k));
                p.push_command(command(k));
            }
            p.emit(&mut out, false);
        }
        assert_eq!(
            out.iter().map(|r| r.seq()).collect::<Vec<_>>(),
            vec![0, 1, 2, 5, 6, 7, 8]
        );
        assert!(out[1].mode.is_none());
        assert_eq!(p.states().gaps, 2);
        assert_eq!(p.modes().gaps, 1 + 2);
        assert_eq!(out[3].period_ns, None);
        // A command arriving after its step was emitted is an orphan, not a record.
        p.push_command(command(1));
        assert_eq!(p.commands().stale, 1);
    }

    #[test]
    fn without_supervisor_states_flow_after_the_lag_and_at_the_end() {
        let mut p = Pairing::default();
        let mut out = vec![];
        for k in 0..10 {
            p.push_state(state(k));
            p.emit(&mut out, false);
        }
        assert_eq!(out.len(), 10 - PAIRING_LAG as usize);
        p.emit(&mut out, true);
        assert_eq!(out.len(), 10);
    }

    #[test]
    fn mode_changes_make_a_step_notable() {
        let mut p = Pairing::default();
        let mut out = vec![];
        for k in 0..4 {
            let mut s = state(k);
            s.mode = if k >= 2 { 2 } else { 0 };
            p.push_state(s);
            p.push_mode(mode(k));
            p.push_command(command(k));
            p.emit(&mut out, false);
        }
        assert_eq!(
            out.iter().map(|r| r.notable).collect::<Vec<_>>(),
            vec![true, false, true, false]
        );
    }
}
