//! A dfav run as a library: one [`Session`] built from a plain [`RunRequest`] (what `dfav run`
//! is asked; the `dfav` binary parses its command line into one), carried through
//! plan → launch → watch → record → report → outputs.
//!
//! - [`request`]: the run request, plain data;
//! - [`args_check`]: the rules of a request that its types do not express (flags that
//!   contradict each other, `--pin`);
//! - [`plan`]: the request resolved and checked into a [`plan::Plan`] (scenario, run id,
//!   processes and their arguments, placement, wait strategy); nothing starts before it is made;
//! - [`children`]: the processes of a run, spawned, watched and ended; [`seat`] the seats left
//!   to a foreign process (`--external`), [`remote`] the controller's seat over zenoh;
//! - [`launch`]: the run folder, the recorder thread (`dfav_recorder`), the processes in order;
//! - [`watch`]: faults, restarts and the end of a run; [`inject`] the faults it injects;
//! - [`report`]: report.json built from the plan, the recording and the watch (pure);
//!   [`output`] writes it with latency_histogram.csv and prints the summary;
//! - [`run`]: the pipeline, one way; [`prestart`]: a run started before its point is known,
//!   and the resident runs of a sweep's worker;
//! - [`pin`], [`pmqos`], [`wait_choice`]: placement, CPU idle PM QoS, the wait strategy.

pub mod args_check;
pub mod children;
pub mod inject;
pub mod launch;
pub mod output;
pub mod pin;
pub mod plan;
pub mod pmqos;
pub mod prestart;
pub mod remote;
pub mod report;
pub mod request;
pub mod run;
pub mod seat;
pub mod session;
pub mod value;
pub mod wait_choice;
pub mod watch;

pub use request::{RemoteRequest, RunRequest, ScenarioRequest};
pub use run::RunError;
pub use session::Session;
pub use value::ValueError;
