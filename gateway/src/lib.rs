//! dfav gateway: the controller's seat of a run carried over zenoh, so that the controller (or
//! any zenoh client: a board running zenoh-pico, a Python script) can sit on another host.
//!
//! Two halves, one per host (docs/remote.md):
//!
//! - **sim side** ([`seat`], `dfav-gateway seat`, started by `dfav run --remote controller`):
//!   takes the controller's seat on the run's iceoryx2 bus (subscribes State and Mode, publishes
//!   Command and the controller's heartbeat, exactly as dfav-controller does) and relays the seat
//!   over zenoh; it also answers a queryable with the run id and the resolved scenario;
//! - **remote side** ([`attach`], [`remote`], `dfav attach controller`): fetches the run, claims
//!   the seat and flies it with the stock control law (the controller crate's
//!   [`controller::step::SeatLaw`]) computing Command k in the zenoh callback that receives
//!   Mode k: no iceoryx2 and no second process on that host;
//! - **a client seat** ([`client`]): the remote side with the caller's law instead of the stock
//!   one, pull-style (`next_step()`, `reply()`), which the C seat library's `dfav_seat_open_zenoh`
//!   flies. Both join a run by the same steps ([`join`]).
//!
//! The payloads are the wire structs' bytes ([`wire`]), under the key expressions of [`keys`];
//! [`link`] builds the zenoh sessions (nothing listens unless told, no multicast, no gossip).

#[cfg(target_endian = "big")]
compile_error!(
    "the zenoh payloads are the little-endian layout of the wire structs (docs/remote.md)"
);

pub mod attach;
pub mod client;
pub mod downlink;
pub mod error;
pub mod floor;
pub mod info;
pub mod join;
pub mod keys;
pub mod link;
pub mod owner;
pub mod remote;
pub mod seat;
pub mod wire;

pub use error::GatewayError;
