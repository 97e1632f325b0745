//! How a controller's seat pairs Mode k with State k (the step handshake's item 3), whatever
//! carries the messages: dfav-controller and the remote side's law ([`crate`]'s users through
//! `controller::step`), the seat library's local and zenoh seats (seat/src/lib.rs,
//! gateway/src/client.rs).
//!
//! State k is published before Mode k, but may arrive after it: the seat reads States on while
//! the one it holds is [`is_behind`] Mode k, for at most [`state_wait`]; a State k still missing
//! then is replaced by the last one held, and the Command is flagged `STATE_LOST`
//! ([`lost_flag`]).

use crate::messages::{chain_flags, state_flags, ModeMsg, StateMsg};
use std::time::{Duration, Instant};

/// How long a seat waits for State k once Mode k is in: lockstep, realtime.
pub const STATE_WAIT_LOCKSTEP: Duration = Duration::from_millis(500);
pub const STATE_WAIT_REALTIME: Duration = Duration::from_millis(1);

/// Is `held` behind what Mode k needs (an earlier State, or a step's first State where a
/// resampled Mode k needs the resample State k of the contact)? The transport reads on while it
/// is.
pub fn is_behind(mode: &ModeMsg, held: &StateMsg) -> bool {
    let k = mode.header.seq;
    let resample = mode.flags & chain_flags::RESAMPLE != 0;
    held.header.seq < k
        || (resample && held.header.seq == k && held.flags & state_flags::RESAMPLE == 0)
}

/// The flag Command k adds when it is computed on `state`: none for State k, `STATE_LOST` for
/// an earlier one.
pub fn lost_flag(k: u64, state: &StateMsg) -> u32 {
    if state.header.seq == k {
        0
    } else {
        chain_flags::STATE_LOST
    }
}

/// How long to wait for State k once Mode k is in: nothing when the supervisor already lost it
/// (Mode k flagged `STATE_LOST`), else [`STATE_WAIT_REALTIME`] or [`STATE_WAIT_LOCKSTEP`].
pub fn state_wait(mode: &ModeMsg, realtime: bool) -> Duration {
    if mode.flags & chain_flags::STATE_LOST != 0 {
        Duration::ZERO
    } else if realtime {
        STATE_WAIT_REALTIME
    } else {
        STATE_WAIT_LOCKSTEP
    }
}

/// Read States into `held` until it is not [`is_behind`] Mode k or [`state_wait`] has passed:
/// the State to answer Mode k on and its [`lost_flag`] (None: no State came at all). `recv(d)`
/// is the transport's next State: waiting up to `d`, or not at all for `Duration::ZERO`.
pub fn await_state<E>(
    held: &mut Option<StateMsg>,
    mode: &ModeMsg,
    realtime: bool,
    mut recv: impl FnMut(Duration) -> Result<Option<StateMsg>, E>,
) -> Result<Option<(StateMsg, u32)>, E> {
    let give_up = Instant::now() + state_wait(mode, realtime);
    while held.is_none_or(|s| is_behind(mode, &s)) {
        if let Some(s) = recv(Duration::ZERO)? {
            *held = Some(s);
            continue;
        }
        let left = give_up.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        if let Some(s) = recv(left)? {
            *held = Some(s);
        }
    }
    Ok(held.map(|s| (s, lost_flag(mode.header.seq, &s))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Header;

    fn state(seq: u64, flags: u32) -> StateMsg {
        StateMsg {
            header: Header::new(seq, 0),
            flags,
            ..Default::default()
        }
    }

    fn mode(seq: u64, flags: u32) -> ModeMsg {
        ModeMsg {
            header: Header::new(seq, 0),
            flags,
            ..Default::default()
        }
    }

    #[test]
    fn a_resampled_mode_waits_for_the_resample_state() {
        assert!(is_behind(&mode(3, 0), &state(2, 0)));
        assert!(!is_behind(&mode(3, 0), &state(3, 0)));
        let m = mode(3, chain_flags::RESAMPLE);
        assert!(is_behind(&m, &state(3, 0)));
        assert!(!is_behind(&m, &state(3, state_flags::RESAMPLE)));
    }

    #[test]
    fn state_k_is_read_on_to_and_a_missing_one_is_flagged_lost() {
        let mut queue = vec![state(2, 0), state(1, 0)];
        let mut held = None;
        let got = await_state::<()>(&mut held, &mode(2, 0), false, |_| Ok(queue.pop())).unwrap();
        assert_eq!(got.map(|(s, f)| (s.header.seq, f)), Some((2, 0)));
        // Mode 3 flagged STATE_LOST upstream: no wait, the last State, flagged.
        let m = mode(3, chain_flags::STATE_LOST);
        let got = await_state::<()>(&mut held, &m, false, |_| Ok(None)).unwrap();
        assert_eq!(
            got.map(|(s, f)| (s.header.seq, f)),
            Some((2, chain_flags::STATE_LOST))
        );
        let mut none = None;
        assert_eq!(
            await_state::<()>(&mut none, &m, true, |_| Ok(None)),
            Ok(None)
        );
    }
}
