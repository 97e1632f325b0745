//! The recording of a dfav run, and what its report is made of.
//!
//! - [`record`]: the recorder, a thread of the launcher subscribed to the run's log services
//!   (`log/state`, `log/mode`, `log/command`): it pairs each step's State, Mode and Command,
//!   writes trace.csv and timing.csv, and collects the [`record::Recording`] the report is
//!   built from;
//! - `csv`: trace.csv's and timing.csv's columns, each name beside the code of its cell;
//! - [`timeline`]: the mode, event and phase entries of the report (the types of
//!   `dfav_report`);
//! - [`figures`]: the scenario's key figures, fed step by step;
//! - [`flight_quality`]: the per-phase and mission flight-quality figures;
//! - [`imperfect_record`]: trace.csv's and report.json's parts for the command link and the
//!   sensors (`[link]`, `[sensors]`);
//! - [`stats`]: the latency histograms and percentiles;
//! - [`failsafe`]: the causes of a failsafe from the plant's flags and from a process's death;
//! - [`seal`]: report.json `record`, the physics fingerprint and the trace checksum a replay
//!   checks;
//! - [`compare`]: how a replay's record compares with the original's (the plant's columns of
//!   trace.csv and its events), and the steps a trace holds.
//!
//! report.json itself is a type of the lighter crate `dfav-report` (serde only), which the
//! readers of a run (sweeps, bench, the tests) use without linking the bus.

pub mod compare;
mod csv;
pub mod failsafe;
pub mod figures;
pub mod flight_quality;
pub mod imperfect_record;
pub mod record;
mod row;
pub mod seal;
pub mod stats;
#[cfg(test)]
mod test_messages;
pub mod timeline;
