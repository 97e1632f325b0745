//! The one way into a run: a [`Session`] built from a [`RunRequest`].

use crate::request::RunRequest;
use crate::run::RunError;
use std::process::ExitCode;

/// One `dfav run`, as asked: [`Session::run`] carries it through (plan, launch, watch, record,
/// report, outputs) and gives its exit code. A run whose process failed is no error: it has
/// a report and exit code 1; an error is a run that could not be carried through (its
/// request refused, its folder or recorder not set up, its outputs not written).
pub struct Session {
    request: RunRequest,
}

impl Session {
    pub fn new(request: RunRequest) -> Session {
        Session { request }
    }

    /// Run it: a pre-started run (`prestart`, `dfav sweep`'s workers) reads its point, or its
    /// points, on stdin ([`crate::prestart`]); any other runs at once ([`crate::run`]).
    pub fn run(self) -> Result<ExitCode, RunError> {
        if self.request.prestart {
            crate::prestart::run(self.request)
        } else {
            self.run_code().map(ExitCode::from)
        }
    }

    /// [`Session::run`] of a run that is not pre-started, the exit code as a number: 0 every
    /// process stayed healthy, 1 the run ended with a failure.
    pub fn run_code(self) -> Result<u8, RunError> {
        crate::run::run_code(self.request)
    }
}
