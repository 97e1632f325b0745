//! The C ABI of [`Seat`](crate::Seat), declared in `include/dfav_seat.h` ([`crate::SEAT_HEADER`]).
//!
//! Every function takes what C gives it: NUL-terminated strings and pointers that may be NULL.
//! A NULL or negative return always leaves a message for `dfav_seat_last_error()`, kept per
//! thread until the next failing call. This module is the library's only `unsafe` code: reading
//! C strings and writing through the caller's pointers, each checked for NULL first.

use crate::{Seat, SeatError};
use bus::{ModeMsg, StateMsg};
use std::cell::RefCell;
use std::ffi::{c_char, c_double, c_int, CStr};
use std::path::Path;
use std::time::Duration;

/// The environment variable `dfav_seat_open_zenoh` reads a zenoh configuration file's path
/// from (unset or empty: none).
pub const ZENOH_CONFIG_ENV: &str = "DFAV_ZENOH_CONFIG";

/// The last error's text, NUL-terminated, in a buffer that lives as long as its thread: the
/// pointer `dfav_seat_last_error` returns never dangles (C may evaluate it before or after the
/// call that fails, in one expression), only its text changes with the next failure.
const LAST_ERROR_BYTES: usize = 1024;

thread_local! {
    static LAST_ERROR: RefCell<[u8; LAST_ERROR_BYTES]> = const { RefCell::new([0; LAST_ERROR_BYTES]) };
}

fn fail(why: impl std::fmt::Display) {
    let text = why.to_string().replace('\0', " ");
    let mut end = text.len().min(LAST_ERROR_BYTES - 1);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    LAST_ERROR.with(|e| {
        let mut buf = e.borrow_mut();
        buf[..end].copy_from_slice(&text.as_bytes()[..end]);
        buf[end] = 0;
    });
}

/// An argument of a C call that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ArgError {
    /// A string argument (named) is NULL.
    Null(&'static str),
    /// A string argument (named) is not UTF-8.
    NotUtf8(&'static str),
    /// `timeout_s` is negative, NaN or too large for a duration.
    Timeout(f64),
}

impl std::fmt::Display for ArgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ArgError::Null(what) => write!(f, "{what} is NULL"),
            ArgError::NotUtf8(what) => write!(f, "{what} is not UTF-8"),
            ArgError::Timeout(t) => write!(f, "timeout_s {t} is not a duration in seconds"),
        }
    }
}

impl std::error::Error for ArgError {}

/// Why `dfav_seat_open` returns NULL: an argument, or the seat itself.
#[derive(Debug)]
enum OpenError {
    Arg(ArgError),
    Seat(SeatError),
}

impl std::fmt::Display for OpenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpenError::Arg(e) => e.fmt(f),
            OpenError::Seat(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for OpenError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            OpenError::Arg(e) => Some(e),
            OpenError::Seat(e) => Some(e),
        }
    }
}

/// A C string argument, or why not.
///
/// # Safety
/// `s` is NULL or points to a NUL-terminated string that outlives the call.
unsafe fn text<'a>(s: *const c_char, what: &'static str) -> Result<&'a str, ArgError> {
    if s.is_null() {
        return Err(ArgError::Null(what));
    }
    // SAFETY: not NULL, and NUL-terminated by the caller's contract.
    unsafe { CStr::from_ptr(s) }
        .to_str()
        .map_err(|_| ArgError::NotUtf8(what))
}

fn timeout(timeout_s: c_double) -> Result<Duration, ArgError> {
    Duration::try_from_secs_f64(timeout_s).map_err(|_| ArgError::Timeout(timeout_s))
}

/// `DfavSeatHandle *dfav_seat_open(const char *run_id, const char *role, double timeout_s)`: claim
/// seat `role` ("controller" or "supervisor") of run `run_id` over iceoryx2, waiting up to
/// `timeout_s` for the run; NULL on failure.
///
/// # Safety
/// `run_id` and `role` are NULL or NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_open(
    run_id: *const c_char,
    role: *const c_char,
    timeout_s: c_double,
) -> *mut Seat {
    // SAFETY: forwarded from the caller's contract.
    let args = unsafe { (text(run_id, "run_id"), text(role, "role")) };
    open_with(args, timeout_s, Seat::open)
}

/// `DfavSeatHandle *dfav_seat_open_zenoh(const char *run_id, const char *endpoint, double
/// timeout_s)`: claim the controller's seat of run `run_id` over zenoh from the sim side at
/// `endpoint`, with the zenoh configuration file named by `DFAV_ZENOH_CONFIG` if that is set
/// and not empty; NULL on failure.
///
/// # Safety
/// `run_id` and `endpoint` are NULL or NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_open_zenoh(
    run_id: *const c_char,
    endpoint: *const c_char,
    timeout_s: c_double,
) -> *mut Seat {
    let config = std::env::var_os(ZENOH_CONFIG_ENV).filter(|v| !v.is_empty());
    // SAFETY: forwarded from the caller's contract.
    let args = unsafe { (text(run_id, "run_id"), text(endpoint, "endpoint")) };
    open_with(args, timeout_s, |run_id, endpoint, t| {
        Seat::open_zenoh(run_id, endpoint, config.as_deref().map(Path::new), t)
    })
}

/// `DfavSeatHandle *dfav_seat_open_zenoh_config(const char *run_id, const char *endpoint, const char
/// *config_path, double timeout_s)`: as `dfav_seat_open_zenoh`, with the zenoh JSON5
/// configuration file `config_path` (NULL: none; `DFAV_ZENOH_CONFIG` is not read).
///
/// # Safety
/// `run_id`, `endpoint` and `config_path` are NULL or NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_open_zenoh_config(
    run_id: *const c_char,
    endpoint: *const c_char,
    config_path: *const c_char,
    timeout_s: c_double,
) -> *mut Seat {
    // SAFETY: forwarded from the caller's contract.
    let args = unsafe { (text(run_id, "run_id"), text(endpoint, "endpoint")) };
    let config = if config_path.is_null() {
        Ok(None)
    } else {
        // SAFETY: not NULL, NUL-terminated by the caller's contract.
        unsafe { text(config_path, "config_path") }.map(Some)
    };
    match config {
        Ok(config) => open_with(args, timeout_s, |run_id, endpoint, t| {
            Seat::open_zenoh(run_id, endpoint, config.map(Path::new), t)
        }),
        Err(e) => {
            fail(e);
            std::ptr::null_mut()
        }
    }
}

/// A seat opened by `open` on two string arguments and the timeout, as a handle; NULL (and
/// the reason for `dfav_seat_last_error`) when an argument or the opening fails.
fn open_with(
    args: (Result<&str, ArgError>, Result<&str, ArgError>),
    timeout_s: c_double,
    open: impl FnOnce(&str, &str, Duration) -> Result<Seat, SeatError>,
) -> *mut Seat {
    let opened = match (args, timeout(timeout_s)) {
        ((Ok(a), Ok(b)), Ok(t)) => open(a, b, t).map_err(OpenError::Seat),
        ((Err(e), _), _) | ((_, Err(e)), _) | (_, Err(e)) => Err(OpenError::Arg(e)),
    };
    match opened {
        Ok(seat) => Box::into_raw(Box::new(seat)),
        Err(why) => {
            fail(why);
            std::ptr::null_mut()
        }
    }
}

/// The seat behind a handle, or why not.
///
/// # Safety
/// `seat` is NULL or a handle from `dfav_seat_open*` not yet closed.
unsafe fn seat<'a>(seat: *mut Seat) -> Result<&'a mut Seat, SeatError> {
    // SAFETY: a live handle from Box::into_raw, by the caller's contract.
    unsafe { seat.as_mut() }.ok_or_else(|| SeatError::OutOfTurn("seat is NULL".into()))
}

fn code(r: Result<c_int, SeatError>) -> c_int {
    r.unwrap_or_else(|e| {
        fail(&e);
        match e {
            SeatError::RunEnded(_) => -2,
            _ => -1,
        }
    })
}

/// `int dfav_seat_next(DfavSeatHandle *seat, DfavState *state, DfavMode *mode)`: wait for the next
/// step and copy State k (and, for the controller, Mode k; `mode` may be NULL) out. 1: a step,
/// 0: the run ended (its terminal step was answered), -1: an error, -2: the run is gone.
///
/// # Safety
/// `seat` is a live handle; `state` and `mode` are NULL or point to writable `DfavState` and
/// `DfavMode` (include/dfav.h).
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_next(
    seat_: *mut Seat,
    state: *mut StateMsg,
    mode: *mut ModeMsg,
) -> c_int {
    code((|| {
        // SAFETY: the caller's contract.
        let s = unsafe { seat(seat_) }?;
        if state.is_null() {
            return Err(SeatError::OutOfTurn("state is NULL".into()));
        }
        let Some(step) = s.next_step()? else {
            return Ok(0);
        };
        // SAFETY: not NULL, writable by the caller's contract; the types are include/dfav.h's
        // (protocol/src/layout.rs, checked against the C compiler's layout by the tests).
        unsafe {
            state.write(step.state);
            if let (Some(m), false) = (step.mode, mode.is_null()) {
                mode.write(m);
            }
        }
        Ok(1)
    })())
}

/// `int dfav_seat_reply(DfavSeatHandle *seat, double u_c, double u_f)`: the controller's Command for
/// this step. 0, or -1 (out of turn, or a supervisor seat).
///
/// # Safety
/// `seat` is a live handle.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_reply(seat_: *mut Seat, u_c: c_double, u_f: c_double) -> c_int {
    // SAFETY: the caller's contract.
    code(unsafe { seat(seat_) }.and_then(|s| s.reply_command(u_c, u_f).map(|()| 0)))
}

/// `int dfav_seat_reply_mode(DfavSeatHandle *seat, uint32_t est_mode, uint32_t law, const double
/// reference[16], uint32_t phase, double phase_t0, uint32_t flags)`: the supervisor's Mode for
/// this step (`reference` may be NULL: all zero). 0, or -1.
///
/// # Safety
/// `seat` is a live handle; `reference` is NULL or points to 16 doubles.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_reply_mode(
    seat_: *mut Seat,
    est_mode: u32,
    law: u32,
    reference: *const c_double,
    phase: u32,
    phase_t0: c_double,
    flags: u32,
) -> c_int {
    let r = if reference.is_null() {
        [0.0; 16]
    } else {
        // SAFETY: 16 readable doubles by the caller's contract.
        unsafe { reference.cast::<[f64; 16]>().read_unaligned() }
    };
    // SAFETY: the caller's contract.
    code(unsafe { seat(seat_) }.and_then(|s| {
        s.reply_mode(est_mode, law, &r, phase, phase_t0, flags)
            .map(|()| 0)
    }))
}

/// `int dfav_seat_realtime(const DfavSeatHandle *seat)`: 1 if the run steps in realtime, 0 in
/// lockstep, -1 for NULL.
///
/// # Safety
/// `seat` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_realtime(seat_: *mut Seat) -> c_int {
    // SAFETY: the caller's contract.
    code(unsafe { seat(seat_) }.map(|s| c_int::from(s.realtime())))
}

/// `void dfav_seat_close(DfavSeatHandle *seat)`: leave the run (NULL: nothing).
///
/// # Safety
/// `seat` is NULL or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn dfav_seat_close(seat: *mut Seat) {
    if !seat.is_null() {
        // SAFETY: a handle from Box::into_raw, closed once by the caller's contract.
        drop(unsafe { Box::from_raw(seat) });
    }
}

/// `const char *dfav_seat_last_error(void)`: why the last failing call of this thread failed
/// ("" if none has). The pointer stays valid for the thread's life; the text is replaced by the
/// next failing call (long messages are cut at 1023 bytes).
#[no_mangle]
pub extern "C" fn dfav_seat_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.as_ptr().cast::<c_char>().cast_const())
}
