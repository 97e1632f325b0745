//! The start gate of a pre-started process (`--gate`; `dfav run --prestart` starts its
//! processes so, and `dfav sweep` pre-starts its runs with it): the process joins the bus and
//! opens its ports, then holds here until its launcher writes the line `go` on its stdin. Only
//! then does it read the scenario, which the launcher writes once the run's point is known. An
//! end of stdin without `go` (the launcher gave the run up, or died) ends the process with
//! nothing run.
//!
//! A resident process (`--resident`, with `--gate`; a sweep's worker keeps its processes so
//! from one point to the next) comes back to its gate after each run that ended normally, its
//! ports still open, and holds for the next one. Each time it holds it writes [`HELD_REPLY`] on
//! its stdout (a pipe to the launcher): from then on it publishes nothing until the next `go`,
//! which is how the launcher knows that every message of the run before has been delivered.
//! Before `go` the launcher may write `scenario PATH` (the next run's scenario file, instead of
//! `--scenario`) and `log PATH` (the file its stderr goes to from then on: the next run's log).

use super::life::StopFlag;
use super::ProcessArgs;
use crate::BusError;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

/// What a held process writes to its log once its ports are open and it waits at the gate.
pub const HELD_LINE: &str = "ports open, held at the start gate";

/// What a resident process writes on its stdout each time it holds at its gate.
pub const HELD_REPLY: &str = "held";

/// What a resident process writes on its stdout once its gate opened and it forgot the run
/// before: the launcher releases the plant first and the others after this (a READY beat that
/// reached the plant before it forgot would be lost, and only come again 5 ms later).
pub const RELEASED_REPLY: &str = "released";

/// How often a wait at the gate looks at the stop flag.
const STOP_CHECK: Duration = Duration::from_millis(10);

/// The gate of one process: how many runs it may still pass to, and its stdin's lines.
pub struct Gate {
    held: bool,
    resident: bool,
    /// Runs passed to so far.
    runs: u64,
    default_scenario: PathBuf,
    /// stdin, a line at a time, read by a thread of its own (so that a signal is seen at once:
    /// std retries a read that a signal interrupted). Started at the first hold.
    lines: Option<mpsc::Receiver<String>>,
}

/// The run a gate opened to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GateRun {
    /// The scenario file to run.
    pub scenario: PathBuf,
}

impl ProcessArgs {
    /// This process's gate: without `--gate` it opens once, at once; with `--gate` it holds
    /// for `go`; with `--resident` too, again after every run.
    pub fn gate(&self) -> Gate {
        Gate {
            held: self.gate,
            resident: self.gate && self.resident,
            runs: 0,
            default_scenario: self.scenario.clone(),
            lines: None,
        }
    }
}

impl Gate {
    /// Wait for the next run. None: there is none (a one-run process after its run, or stdin
    /// ended without `go`). A SIGINT, SIGTERM or SIGHUP while held ends the wait with
    /// [`BusError::Stopped`]. With `--gate`, the real-time options are applied once the gate
    /// opens (a held process runs where its launcher runs until then, off the cores of the run
    /// in flight).
    ///
    /// `forget` is called when a resident process's gate opens to a run after the first: it
    /// throws away what the run before left in the process's subscribers (nothing is published
    /// while every process is held, which is when the launcher opens the gates).
    pub fn pass<E: std::fmt::Display>(
        &mut self,
        process: &str,
        args: &ProcessArgs,
        stop: &StopFlag,
        forget: impl FnOnce() -> Result<(), E>,
    ) -> Result<Option<GateRun>, BusError> {
        let first = self.runs == 0;
        if !first && !self.resident {
            return Ok(None);
        }
        self.runs += 1;
        if !self.held {
            return Ok(Some(GateRun {
                scenario: self.default_scenario.clone(),
            }));
        }
        if first {
            eprintln!("{process}: {HELD_LINE}");
        } else {
            eprintln!("{process}: back at the start gate, held for the next run");
        }
        if self.resident {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{HELD_REPLY}").and_then(|()| out.flush());
        }
        let lines = self.lines.get_or_insert_with(stdin_lines);
        let mut run = GateRun {
            scenario: self.default_scenario.clone(),
        };
        loop {
            let line = match lines.recv_timeout(STOP_CHECK) {
                Ok(line) => line,
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    eprintln!("{process}: the start gate closed without `go`: nothing more to run");
                    return Ok(None);
                }
                Err(mpsc::RecvTimeoutError::Timeout) if stop.stopped() => {
                    return Err(BusError::Stopped {
                        waiting: "at the start gate",
                    })
                }
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
            };
            match parse_line(&line, self.resident) {
                Ok(GateLine::Go) => break,
                Ok(GateLine::Scenario(path)) => run.scenario = path,
                Ok(GateLine::Log(path)) => redirect_stderr(&path)?,
                Err(why) => return Err(BusError::Other(format!("start gate: {why}"))),
            }
        }
        if !first {
            forget().map_err(|e| BusError::Other(format!("forgetting the run before: {e}")))?;
        }
        if self.resident {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{RELEASED_REPLY}").and_then(|()| out.flush());
        }
        super::report_options(process, &args.rt.apply());
        Ok(Some(run))
    }
}

/// One line the launcher writes to a held process.
#[derive(Debug, PartialEq, Eq)]
enum GateLine {
    Go,
    Scenario(PathBuf),
    Log(PathBuf),
}

/// A line the gate does not take: the line, and what it expected.
#[derive(Debug, PartialEq, Eq)]
struct UnexpectedLine {
    line: String,
    expected: &'static str,
}

impl std::fmt::Display for UnexpectedLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line `{}`: expected {}", self.line, self.expected)
    }
}

fn parse_line(line: &str, resident: bool) -> Result<GateLine, UnexpectedLine> {
    if line == "go" {
        return Ok(GateLine::Go);
    }
    let path = |rest: &str| (!rest.is_empty()).then(|| PathBuf::from(rest));
    let parsed = match line.split_once(' ') {
        Some(("scenario", rest)) if resident => path(rest).map(GateLine::Scenario),
        Some(("log", rest)) if resident => path(rest).map(GateLine::Log),
        _ => None,
    };
    parsed.ok_or_else(|| UnexpectedLine {
        line: line.to_string(),
        expected: if resident {
            "`scenario PATH`, `log PATH` or `go`"
        } else {
            "`go`"
        },
    })
}

/// From now on this process's stderr (its log) goes to `path`, appended to.
fn redirect_stderr(path: &std::path::Path) -> Result<(), BusError> {
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| BusError::Other(format!("start gate: log {}: {e}", path.display())))?;
    nix::unistd::dup2_stderr(&file)
        .map_err(|e| BusError::Other(format!("start gate: log {}: {e}", path.display())))
}

/// stdin's lines (without their line ends) through a channel, read by a thread of their own so that
/// a wait for the next one can also watch for a signal (std retries a read that a signal
/// interrupted); the channel ends with stdin, and so does the thread.
pub fn stdin_lines() -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { return };
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    rx
}

#[cfg(test)]
mod tests {
    use super::{parse_line, GateLine};
    use std::path::PathBuf;

    #[test]
    fn a_resident_gate_takes_a_scenario_and_a_log_before_go() {
        assert_eq!(parse_line("go", true), Ok(GateLine::Go));
        assert_eq!(
            parse_line("scenario /runs/000001/scenario.toml", true),
            Ok(GateLine::Scenario(PathBuf::from(
                "/runs/000001/scenario.toml"
            )))
        );
        assert_eq!(
            parse_line("log /runs/a b/logs/plant.log", true),
            Ok(GateLine::Log(PathBuf::from("/runs/a b/logs/plant.log")))
        );
        let err = parse_line("scenario ", true).unwrap_err().to_string();
        assert!(err.contains("`scenario PATH`"), "{err}");
    }

    #[test]
    fn a_one_run_gate_takes_go_alone() {
        assert_eq!(parse_line("go", false), Ok(GateLine::Go));
        let err = parse_line("scenario /s.toml", false).unwrap_err();
        assert_eq!(err.to_string(), "line `scenario /s.toml`: expected `go`");
    }
}
