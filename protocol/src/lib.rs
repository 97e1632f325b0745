//! The dfav wire protocol: what the plant, supervisor, controller, viewer-bridge and recorder
//! exchange, independent of how it is carried and of how the processes are run.
//!
//! - [`messages`]: the `#[repr(C)]` payloads (State, Mode, Command, Heartbeat), their flags,
//!   [`PROTOCOL_VERSION`] and the input hygiene of each message (`validate`);
//! - [`seat_pairing`]: how a controller's seat pairs Mode k with State k (the step handshake's
//!   3.);
//! - [`seat`]: the handshake by which a process `dfav run` did not start takes a role;
//! - [`layout`]: every message's layout and the constants as data, from which [`generate`]
//!   writes the C header `include/dfav.h` and the Python structures `python/dfav/wire.py`;
//! - [`pairing`]: State k, Mode k and Command k gathered into one step as a subscriber receives
//!   them (the recorder's rows, the viewer-bridge's records);
//! - [`applied`]: the inputs a recorded run's plant applied, read back from its trace.csv (what
//!   `dfav replay` flies again);
//! - [`services`]: the service names of one run (`dfav/<run-id>/<topic>`), the node names, the
//!   run-id rule and the service attribute that carries the protocol version.
//!
//! The crate knows nothing of shared memory, ports or processes: the `bus` crate carries these
//! messages over iceoryx2, and a C header, a Python reader or a gateway can be written from this
//! crate alone. The message types derive iceoryx2's `ZeroCopySend` (a marker trait with a
//! derive, no runtime), which the transport requires of a shared-memory payload.
//!
//! # The step handshake
//!
//! One control step k of period h, t_k = k h:
//!
//! 1. The plant publishes **State k** (`state`): the vehicle at t_k, the events located inside
//!    step k−1, the counters, and `applied_command_seq`, the Command it held over step k−1.
//! 2. The supervisor takes State k, runs its automaton and publishes **Mode k** (`mode`) with the
//!    same seq: the estimated mode, the active law, the reference sample and its flags.
//! 3. The controller takes Mode k and State k (the State arrives first; a State k missing when
//!    Mode k comes is replaced by the last one, flagged `chain_flags::STATE_LOST`) and publishes
//!    **Command k** (`command`), which carries the stamps of the chain and Mode k itself.
//! 4. The plant takes Command k and holds it over [t_k, t_k + h]. In lockstep it waits for
//!    Command k before integrating; in realtime it waits until the deadline t0 + (k+1) h and
//!    holds the previous command if Command k is late (`state_flags::COMMAND_HELD`).
//! 5. The plant republishes State k, Mode k and Command k on the log services (`log/state`,
//!    `log/mode`, `log/command`) for the recorder and the viewer-bridge, which never read the
//!    loop's own services.
//!
//! **Resample at a contact.** When a wall impact happens inside step k at t_c, the plant stops the
//! step there and publishes a State with the same seq k, t = t_c and `state_flags::RESAMPLE`.
//! The supervisor and the controller answer it as any State, with Mode k and Command k flagged
//! `chain_flags::RESAMPLE`; the plant applies that Command over the rest of the step. Readers that
//! keep one row per step ignore the resample State.
//!
//! **Rejection.** A receiver that finds its input invalid (the `validate` methods) does not use it:
//! the supervisor holds its decision and flags Mode k `STATE_REJECTED`, the controller sends zero
//! inputs flagged `MODE_REJECTED`; the plant never applies a Command that fails its own check,
//! carries `chain_flags::REJECTED` or has a `header.seq` ahead of the step. Such a Command k
//! counts as lost (`state_flags::COMMAND_LOST | INPUT_REJECTED`): the last command is held and
//! the watchdog counts the step, so the failsafe flies only once the misses in a row reach
//! watchdog.failsafe_ms. A Command of a step already past is discarded at no cost.
//!
//! **End.** The State with `state_flags::TERMINAL` is the last one; every process then publishes
//! its heartbeat `life::DONE`.
//!
//! **Heartbeats.** Each role publishes [`HeartbeatMsg`] on `heartbeat/<role>` (history 1, so a late
//! subscriber sees the last one): `life::READY` before step 0, `RUNNING` with the last step
//! processed, then `DONE` or `FAILED`. In lockstep the heartbeat step of a reader that must lose
//! nothing (the recorder, a saving bridge) is the plant's flow control: the plant stays a bounded
//! number of steps ahead of it.
//!
//! **Versioning.** Every message starts with a [`Header`] carrying [`PROTOCOL_VERSION`]; every
//! service carries the attribute [`services::PROTOCOL_ATTRIBUTE`] with that version, and every
//! payload type has a versioned iceoryx2 type name: processes of different versions refuse to
//! connect.

pub mod applied;
pub mod generate;
pub mod layout;
pub mod messages;
pub mod pairing;
pub mod seat;
pub mod seat_pairing;
pub mod services;

pub use messages::*;
pub use seat::{seat_reply_topic, seat_timing, seat_topic, seat_verdict, SeatMsg, SEAT_MAGIC};
pub use services::{
    node_name, service_name, topic, validate_run_id, RunIdError, PROTOCOL_ATTRIBUTE,
};
