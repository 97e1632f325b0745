//! The end-to-end tests of dfav, in one test binary: each module runs the real `dfav` binary,
//! which starts the real processes over real iceoryx2 shared memory (and real zenoh, a real
//! Rerun CLI), and checks what they wrote. One binary instead of one per file: every test
//! binary links the whole dependency tree, so one link replaces twenty-one (docs/performance.md,
//! "Build"). `cargo test --test e2e MODULE::` runs one module, e.g. `watchdog::`.

mod common;

mod bench;
mod bridge;
mod bridge_support;
mod bridge_viewer;
mod build;
mod cli;
mod flight_quality;
mod foundation;
mod fuzz_scenarios;
mod gateway;
mod hil_seat;
mod imperfect_loop;
mod multi_user;
mod recording_end;
mod reliability;
mod replay;
mod report_format;
mod scenarios;
mod step_protocol;
mod sweep;
mod sweep_prestart;
mod third_party;
mod timing;
mod validation;
mod wait_auto;
mod watchdog;
