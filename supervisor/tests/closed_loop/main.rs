//! The supervisor, controller and plant closed loop in one process (the `chain` crate), against
//! the model's golden numbers and properties, in one test binary (one link, not six).

mod common;

mod check;
mod errors;
mod flight_bounds;
mod golden;
mod mirror;
mod mission;
