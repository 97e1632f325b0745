//! dfav bus: the transport of the dfav protocol over iceoryx2, and the life of a dfav process.
//!
//! The protocol itself (messages, flags, version, service names, the step handshake) is the
//! `protocol` crate; this crate re-exports it so that `bus::StateMsg` and `protocol::StateMsg`
//! are one type. Two parts beside it, each with its own modules:
//!
//! Transport (carries the protocol's messages):
//! - [`Bus`], [`Topic`], [`Sender`] / [`Receiver`] ([`transport`]): a run's iceoryx2 node, one shared
//!   function per service kind (every process creates or opens each service with identical
//!   settings; the creator fixes them), publish-subscribe ports paired with an event service for
//!   wake-ups, with the wait strategies of docs/architecture.md section 3 (event, busy-poll, spin-then-wait);
//! - [`location`]: where iceoryx2 keeps a user's files: the configuration every node uses;
//! - [`clock`]: CLOCK_MONOTONIC stamps and absolute-deadline sleeping (the pacing clock);
//! - [`StepLog`]: the plant's republication of each step on the log services;
//! - [`BusError`] ([`error`]).
//!
//! Process life (uses the transport, never the other way round):
//! - [`process`]: the command line of a loop process, heartbeats, the peer watch, signals and
//!   the real-time options;
//! - [`yield_order`]: busy-poll on one shared core, kept in the loop's round-robin order.

pub mod clock;
pub mod error;
pub mod location;
pub mod process;
mod steplog;
pub mod transport;

pub use process::yield_order;

pub use protocol::applied;
pub use protocol::messages;
pub use protocol::messages::*;
pub use protocol::seat_pairing;
pub use protocol::{seat_timing, seat_verdict, service_name, validate_run_id, SeatMsg};

pub use error::BusError;
pub use location::{iceoryx2_config, CREATION_TIMEOUT};
pub use steplog::StepLog;
pub use transport::*;
