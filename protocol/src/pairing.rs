//! State k, Mode k and Command k gathered into one step, as a subscriber of the three topics
//! receives them (in any order between the topics, each in its own order), with the sequence
//! gaps of each topic counted. The recorder (trace.csv's rows) and the viewer-bridge (its step
//! records) both pair this way; each decides when a step is ready ([`StepPairing::pop_first_if`]).
//!
//! Pure bookkeeping (no bus, no clock). The rules:
//!
//! - a message older than or equal to the newest of its topic is not taken (counted `stale`):
//!   the first Mode k and the first Command k are the step's, as they are what the controller
//!   and the plant took;
//! - a Mode or Command that comes before its State waits for it in the step's slot;
//! - once a step is popped, a Mode or Command of it, or of an older step, is an orphan (counted),
//!   and so is a slot popped without its State.

use crate::messages::{CommandMsg, ModeMsg, StateMsg};
use std::collections::BTreeMap;

/// Counts samples missing from one topic's sequence (the first expected sequence is 0).
#[derive(Clone, Copy, Debug, Default)]
pub struct SeqTracker {
    last: Option<u64>,
    /// Sequence numbers skipped (never received).
    pub gaps: u64,
    /// Samples not newer than the newest already seen (duplicates, out of order).
    pub stale: u64,
}

impl SeqTracker {
    /// Record `seq`; false if it is a duplicate or older than one already seen.
    pub fn see(&mut self, seq: u64) -> bool {
        match self.last {
            None => self.gaps += seq,
            Some(last) if seq > last => self.gaps += seq - last - 1,
            Some(_) => {
                self.stale += 1;
                return false;
            }
        }
        self.last = Some(seq);
        true
    }

    /// The newest sequence number seen.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

/// What arrived of one step so far; `X` is what the user keeps beside it (the recorder: the
/// contacts inside the step).
#[derive(Clone, Debug, Default)]
pub struct Slot<X> {
    pub state: Option<StateMsg>,
    pub mode: Option<ModeMsg>,
    pub command: Option<CommandMsg>,
    pub extra: X,
}

impl<X> Slot<X> {
    /// State, Mode and Command all in.
    pub fn is_complete(&self) -> bool {
        self.state.is_some() && self.mode.is_some() && self.command.is_some()
    }
}

/// One step popped with its State: Mode k and Command k if they came.
#[derive(Clone, Debug)]
pub struct Paired<X> {
    pub state: StateMsg,
    pub mode: Option<ModeMsg>,
    pub command: Option<CommandMsg>,
    pub extra: X,
}

/// The steps not yet popped, by sequence number, and the three topics' trackers.
#[derive(Debug)]
pub struct StepPairing<X = ()> {
    slots: BTreeMap<u64, Slot<X>>,
    pub states: SeqTracker,
    pub modes: SeqTracker,
    pub commands: SeqTracker,
    /// Modes and Commands that came after their step was popped, or whose State never came.
    pub orphans: u64,
    popped: Option<u64>,
}

impl<X> Default for StepPairing<X> {
    fn default() -> Self {
        StepPairing {
            slots: BTreeMap::new(),
            states: SeqTracker::default(),
            modes: SeqTracker::default(),
            commands: SeqTracker::default(),
            orphans: 0,
            popped: None,
        }
    }
}

impl<X: Default> StepPairing<X> {
    /// State k; false if it was not taken (not newer than the newest State).
    pub fn push_state(&mut self, s: StateMsg) -> bool {
        let k = s.header.seq;
        if !self.states.see(k) || self.already_popped(k) {
            return false;
        }
        self.slots.entry(k).or_default().state = Some(s);
        true
    }

    /// Mode k; false if it was not taken (stale, or an orphan).
    pub fn push_mode(&mut self, m: ModeMsg) -> bool {
        let k = m.header.seq;
        if !self.modes.see(k) {
            return false;
        }
        match self.open_slot(k) {
            Some(slot) => slot.mode = Some(m),
            None => return false,
        }
        true
    }

    /// Command k; false if it was not taken (stale, or an orphan).
    pub fn push_command(&mut self, c: CommandMsg) -> bool {
        let k = c.header.seq;
        if !self.commands.see(k) {
            return false;
        }
        match self.open_slot(k) {
            Some(slot) => slot.command = Some(c),
            None => return false,
        }
        true
    }

    /// The slot of step `k` if it may still be filled (else an orphan is counted).
    fn open_slot(&mut self, k: u64) -> Option<&mut Slot<X>> {
        if self.already_popped(k) {
            self.orphans += 1;
            return None;
        }
        Some(self.slots.entry(k).or_default())
    }

    fn already_popped(&self, k: u64) -> bool {
        self.popped.is_some_and(|p| k <= p)
    }

    /// The slot of step `k`, if it is pending.
    pub fn slot(&self, k: u64) -> Option<&Slot<X>> {
        self.slots.get(&k)
    }

    /// What the user keeps beside step `k`, if its State is pending.
    pub fn extra_mut(&mut self, k: u64) -> Option<&mut X> {
        self.slots
            .get_mut(&k)
            .filter(|s| s.state.is_some())
            .map(|s| &mut s.extra)
    }

    /// Is step `k` pending with its State, Mode and Command?
    pub fn is_complete(&self, k: u64) -> bool {
        self.slots.get(&k).is_some_and(Slot::is_complete)
    }

    /// Sum of the sequence gaps of the three topics.
    pub fn bus_gaps(&self) -> u64 {
        self.states.gaps + self.modes.gaps + self.commands.gaps
    }

    /// The oldest pending step, if `ready(k, slot)` says so: slots without a State are dropped
    /// on the way (their Mode and Command counted as orphans).
    pub fn pop_first_if(&mut self, ready: impl Fn(u64, &Slot<X>) -> bool) -> Option<Paired<X>> {
        loop {
            let (&k, slot) = self.slots.first_key_value()?;
            if !ready(k, slot) {
                return None;
            }
            let slot = self.slots.pop_first().map(|(_, s)| s)?;
            self.popped = Some(k);
            match slot.state {
                Some(state) => {
                    return Some(Paired {
                        state,
                        mode: slot.mode,
                        command: slot.command,
                        extra: slot.extra,
                    })
                }
                None => {
                    self.orphans +=
                        u64::from(slot.mode.is_some()) + u64::from(slot.command.is_some())
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Header;

    fn state(k: u64) -> StateMsg {
        StateMsg {
            header: Header::new(k, 0),
            ..StateMsg::default()
        }
    }
    fn mode(k: u64, law: u32) -> ModeMsg {
        ModeMsg {
            header: Header::new(k, 0),
            law,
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
    fn a_mode_or_command_before_its_state_waits_for_it() {
        let mut p = StepPairing::<()>::default();
        assert!(p.push_mode(mode(0, 1)));
        assert!(p.push_command(command(0)));
        assert!(!p.is_complete(0));
        assert!(p.push_state(state(0)));
        assert!(p.is_complete(0));
        let row = p.pop_first_if(|_, s| s.is_complete()).unwrap();
        assert_eq!(row.state.header.seq, 0);
        assert_eq!(row.mode.unwrap().law, 1);
        assert_eq!(p.orphans, 0);
    }

    #[test]
    fn the_first_mode_of_a_step_is_its_own_and_duplicates_are_stale() {
        let mut p = StepPairing::<()>::default();
        p.push_state(state(0));
        assert!(p.push_mode(mode(0, 1)));
        assert!(!p.push_mode(mode(0, 2)));
        assert!(!p.push_state(state(0)));
        assert_eq!((p.modes.stale, p.states.stale), (1, 1));
        assert_eq!(p.slot(0).unwrap().mode.unwrap().law, 1);
    }

    #[test]
    fn steps_pop_in_order_and_late_parts_are_orphans() {
        let mut p = StepPairing::<u32>::default();
        for k in [0, 1, 3] {
            p.push_state(state(k));
        }
        *p.extra_mut(1).unwrap() = 7;
        assert!(p.extra_mut(2).is_none());
        p.push_mode(mode(2, 0)); // a slot without a State
        let seqs: Vec<(u64, u32)> = std::iter::from_fn(|| p.pop_first_if(|k, _| k < 3))
            .map(|r| (r.state.header.seq, r.extra))
            .collect();
        assert_eq!(seqs, vec![(0, 0), (1, 7)]);
        assert_eq!(p.orphans, 1, "Mode 2 without State 2");
        assert_eq!(p.states.gaps, 1);
        assert!(!p.push_command(command(1)));
        assert_eq!(p.orphans, 2, "Command 1 after step 1 was popped");
        assert_eq!(p.pop_first_if(|_, _| true).unwrap().state.header.seq, 3);
    }
}
