//! The start gate of a pre-started process (`--gate`; `dfav run --prestart` starts its
//! processes so, and `dfav sweep` pre-starts its runs with it): the process joins the bus and
//! opens its ports, then holds here until its launcher writes the line `go` on its stdin. Only
//! then does it read the scenario, which the launcher writes once the run's point is known. An
//! end of stdin without `go` (the launcher gave the run up, or died) ends the process with
//! nothing run.

use super::life::StopFlag;
use super::ProcessArgs;
use crate::BusError;
use std::io::BufRead;
use std::sync::mpsc;
use std::time::Duration;

/// How a held process left its gate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GateExit {
    /// `go` came: run.
    Released,
    /// stdin ended without `go`: nothing to run.
    Closed,
}

/// What a held process writes to its log once its ports are open and it waits at the gate.
pub const HELD_LINE: &str = "ports open, held at the start gate";

/// How often a wait at the gate looks at the stop flag.
const STOP_CHECK: Duration = Duration::from_millis(10);

/// Hold until stdin gives the line `go` or ends. A SIGINT, SIGTERM or SIGHUP ends the wait
/// with [`BusError::Stopped`].
pub fn hold_at_gate(stop: &StopFlag) -> Result<GateExit, BusError> {
    let (tx, rx) = mpsc::channel();
    // A blocking read in a thread of its own, so that a signal is seen at once (std retries a
    // read that a signal interrupted). The thread ends with the process.
    std::thread::spawn(move || {
        let mut line = String::new();
        let released = matches!(std::io::stdin().lock().read_line(&mut line), Ok(n) if n > 0)
            && line.trim_end() == "go";
        let _ = tx.send(released);
    });
    loop {
        match rx.recv_timeout(STOP_CHECK) {
            Ok(true) => return Ok(GateExit::Released),
            Ok(false) | Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(GateExit::Closed),
            Err(mpsc::RecvTimeoutError::Timeout) if stop.stopped() => {
                return Err(BusError::Stopped {
                    waiting: "at the start gate",
                })
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
    }
}

impl ProcessArgs {
    /// `--gate`: hold at the gate ([`hold_at_gate`]), then apply the real-time options (a held
    /// process runs where its launcher runs until then, off the cores of the run in flight).
    /// Without `--gate`: nothing to wait for. True: run; false: the gate closed, nothing to run.
    pub fn pass_gate(&self, process: &str, stop: &StopFlag) -> Result<bool, BusError> {
        if !self.gate {
            return Ok(true);
        }
        eprintln!("{process}: {HELD_LINE}");
        match hold_at_gate(stop)? {
            GateExit::Released => {
                super::report_options(process, &self.rt.apply());
                Ok(true)
            }
            GateExit::Closed => {
                eprintln!("{process}: the start gate closed without `go`: nothing ran");
                Ok(false)
            }
        }
    }
}
