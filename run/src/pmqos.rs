//! CPU idle PM QoS for realtime runs and benchmarks: keep the cores the loop sleeps on out of
//! halt (`bus::process::CoresAwake`), from a guard process that restores them however the
//! launcher ends (a pipe's EOF reaches it even after a SIGKILL).

use crate::value::ValueError;
use bus::process::RtError;
use std::fmt;
use std::io::{BufRead, Read, Write};
use std::process::{Child, Command, Stdio};

/// Why cores could not be kept out of halt.
#[derive(Debug)]
pub enum PmQosError {
    /// `--cpus` is neither `all` nor a list of cores.
    Cpus(String),
    /// The system refused (bus::process::CoresAwake, /dev/cpu_dma_latency).
    Hold(RtError),
    /// The running executable, to start the guard with, cannot be located.
    Executable(std::io::Error),
    /// The guard process did not start.
    Start(std::io::Error),
    /// The guard started but did not hold: what it said on stderr.
    Refused(String),
}

impl fmt::Display for PmQosError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PmQosError::Cpus(cpus) => write!(f, "--cpus `{cpus}`: a list of cores"),
            PmQosError::Hold(e) => write!(f, "{e}"),
            PmQosError::Executable(e) => write!(f, "{e}"),
            PmQosError::Start(e) => write!(f, "pm-qos guard: {e}"),
            PmQosError::Refused(why) => write!(f, "{why}"),
        }
    }
}

impl std::error::Error for PmQosError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PmQosError::Hold(e) => Some(e),
            PmQosError::Executable(e) | PmQosError::Start(e) => Some(e),
            PmQosError::Cpus(_) | PmQosError::Refused(_) => None,
        }
    }
}

/// `--pm-qos`: which cores to keep out of halt.
#[derive(Clone, Debug, PartialEq)]
pub enum PmQos {
    /// The cores the plant, supervisor and controller are pinned to (none when unpinned).
    Auto,
    Off,
    /// Every core: `/dev/cpu_dma_latency` 0, as cyclictest does by default.
    All,
    Cores(Vec<usize>),
}

impl PmQos {
    /// What the guard holds (its `--cpus`: "1", "0,1" or "all"), given the cores the loop
    /// processes are pinned to; None: nothing to hold.
    pub fn guard_cpus(&self, loop_cores: &[usize]) -> Option<String> {
        let list = |c: &[usize]| {
            let mut c = c.to_vec();
            c.sort_unstable();
            c.dedup();
            let s: Vec<String> = c.iter().map(|c| c.to_string()).collect();
            (!s.is_empty()).then(|| s.join(","))
        };
        match self {
            PmQos::Off => None,
            PmQos::All => Some("all".into()),
            PmQos::Cores(c) => list(c),
            PmQos::Auto => list(loop_cores),
        }
    }
}

pub fn parse_pm_qos(s: &str) -> Result<PmQos, ValueError> {
    match s {
        "auto" => Ok(PmQos::Auto),
        "off" | "none" => Ok(PmQos::Off),
        "all" => Ok(PmQos::All),
        list => list
            .split(',')
            .map(|c| c.trim().parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .map(PmQos::Cores)
            .map_err(|_| {
                ValueError(format!(
                    "`{list}`: expected auto, off, all or a list of cores such as 1 or 0,1"
                ))
            }),
    }
}

/// Hidden `dfav pm-qos-guard --cpus CPUS`: hold the cores awake until stdin closes. `cpus`:
/// cores (comma separated), or `all` for /dev/cpu_dma_latency 0.
pub fn guard(cpus: &str) -> Result<std::process::ExitCode, PmQosError> {
    // A Ctrl-C reaches the whole process group: outlive it, restore when the launcher is gone.
    let _stop = bus::process::StopFlag::install();
    let (awake, what) = if cpus == "all" {
        let r = bus::process::hold_cpu_dma_latency(0).map_err(PmQosError::Hold)?;
        (None, format!("/dev/cpu_dma_latency 0 ({r})"))
    } else {
        let cores = match parse_pm_qos(cpus) {
            Ok(PmQos::Cores(c)) => c,
            _ => return Err(PmQosError::Cpus(cpus.to_string())),
        };
        let g = bus::process::CoresAwake::hold(&cores).map_err(PmQosError::Hold)?;
        let d = g.describe();
        (Some(g), d)
    };
    println!("held {what}");
    let _ = std::io::stdout().flush();
    let mut sink = [0u8; 64];
    let mut stdin = std::io::stdin();
    while matches!(stdin.read(&mut sink), Ok(n) if n > 0) {}
    drop(awake);
    Ok(std::process::ExitCode::SUCCESS)
}

/// A running guard; dropping it closes the pipe and waits for the restore.
pub struct Guard {
    child: Child,
    pub held: String,
}

impl Guard {
    /// Start `dfav pm-qos-guard` for `cpus` ("all" or "1,2") and wait until it holds them.
    pub fn start(cpus: &str) -> Result<Guard, PmQosError> {
        let exe = std::env::current_exe().map_err(PmQosError::Executable)?;
        let mut child = Command::new(exe)
            .args(["pm-qos-guard", "--cpus", cpus])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(PmQosError::Start)?;
        let mut line = String::new();
        if let Some(out) = child.stdout.take() {
            let _ = std::io::BufReader::new(out).read_line(&mut line);
        }
        if let Some(held) = line.trim().strip_prefix("held ") {
            return Ok(Guard {
                child,
                held: held.to_string(),
            });
        }
        let _ = child.wait();
        let mut err = String::new();
        if let Some(mut e) = child.stderr.take() {
            let _ = e.read_to_string(&mut err);
        }
        Err(PmQosError::Refused(
            err.trim().trim_start_matches("dfav: error: ").to_string(),
        ))
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_cpus_of_each_setting() {
        let auto = parse_pm_qos("auto").unwrap();
        assert_eq!(auto.guard_cpus(&[1, 1, 1]), Some("1".into()));
        assert_eq!(auto.guard_cpus(&[1, 0, 1]), Some("0,1".into()));
        assert_eq!(auto.guard_cpus(&[]), None, "unpinned: nothing held");
        assert_eq!(parse_pm_qos("off").unwrap().guard_cpus(&[1]), None);
        assert_eq!(
            parse_pm_qos("all").unwrap().guard_cpus(&[]),
            Some("all".into())
        );
        assert_eq!(
            parse_pm_qos("1,0,1").unwrap().guard_cpus(&[]),
            Some("0,1".into())
        );
        assert!(parse_pm_qos("one")
            .unwrap_err()
            .contains("expected auto, off, all"));
    }
}
