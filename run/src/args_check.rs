//! The launcher's command-line conventions, checked on the request before anything starts:
//! which flags contradict each other, and the values the request's types let through but a
//! run cannot use (`--pin`, `--live-every 0`). Every refusal names the flags and says why;
//! `dfav` exits 2 with it. (How `--connect` takes its URL is the binary's, src/args.rs.)

use crate::pin::Pinning;
use crate::request::RunRequest;
use bus::process::TimingMode;
use std::fmt;

/// Why the command line of `dfav run` is refused.
#[derive(Debug, PartialEq)]
pub enum ArgsError {
    /// Two flags that cannot be used together (`first` given with `second`: `why`).
    Conflict {
        first: &'static str,
        second: &'static str,
        why: &'static str,
    },
    /// A flag that needs another one (`flag` without `needs`: `why`).
    Needs {
        flag: &'static str,
        needs: &'static str,
        why: &'static str,
    },
    /// A flag's value that cannot be used (`flag value`: `why`).
    Value {
        flag: &'static str,
        value: String,
        why: String,
    },
}

impl fmt::Display for ArgsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ArgsError::Conflict { first, second, why } => {
                write!(f, "{first} cannot be used with {second}: {why}")
            }
            ArgsError::Needs { flag, needs, why } => write!(f, "{flag} needs {needs}: {why}"),
            ArgsError::Value { flag, value, why } => write!(f, "{flag} {value}: {why}"),
        }
    }
}

impl std::error::Error for ArgsError {}

/// Every rule of a `dfav run` command line that clap's types do not express.
pub fn check_run_args(args: &RunRequest, cores: &[usize]) -> Result<(), ArgsError> {
    if args.no_bridge {
        let bridge_flags: [(&'static str, bool); 5] = [
            ("--save", args.save.is_some()),
            ("--connect", args.connect.is_some()),
            ("--spawn", args.spawn),
            ("--live-every", args.live_every.is_some()),
            ("--viewer-bind", args.viewer_bind.is_some()),
        ];
        if let Some((flag, _)) = bridge_flags.iter().find(|(_, given)| *given) {
            return Err(ArgsError::Conflict {
                first: "--no-bridge",
                second: flag,
                why: "that option belongs to the viewer-bridge, which --no-bridge does not start",
            });
        }
    }
    if args.rt && args.mode == Some(TimingMode::Lockstep) {
        return Err(ArgsError::Conflict {
            first: "--rt",
            second: "--mode lockstep",
            why: "--rt runs in realtime",
        });
    }
    if let Some(n) = args.live_every {
        if n == 0 {
            return Err(ArgsError::Value {
                flag: "--live-every",
                value: "0".into(),
                why: "the live stream gets every N-th step, N must be at least 1".into(),
            });
        }
        if args.connect.is_none() && !args.spawn {
            return Err(ArgsError::Needs {
                flag: "--live-every",
                needs: "--connect or --spawn",
                why: "it decimates the live stream, and without them there is none",
            });
        }
    }
    if args.viewer_bind.is_some() && !args.spawn {
        return Err(ArgsError::Needs {
            flag: "--viewer-bind",
            needs: "--spawn",
            why: "it is the address the viewer --spawn starts listens on",
        });
    }
    if let Some(pin) = &args.pin {
        parse_pin(pin, cores)?;
    }
    Ok(())
}

/// `--pin role=core,...`: each role one of [`crate::pin::PIN_ROLES`], at most once, each core
/// one of `cores` (the CPUs this run may use, [`usable_cores`]).
pub fn parse_pin(pin: &str, cores: &[usize]) -> Result<Pinning, ArgsError> {
    let pinning = Pinning::parse(pin).and_then(|p| p.check_cores(cores).map(|()| p));
    pinning.map_err(|e| ArgsError::Value {
        flag: "--pin",
        value: pin.to_string(),
        why: e.0,
    })
}

/// The CPUs this run may use: the affinity mask the launcher was started with (all online
/// CPUs, or the set a cpuset, `taskset`, Slurm or Kubernetes gave it), read once, before the
/// launcher pins itself (`--pin launcher=N` narrows its own mask, not the run's). A process
/// pinned outside it could not be.
pub fn usable_cores() -> Vec<usize> {
    static CPUS: std::sync::OnceLock<Vec<usize>> = std::sync::OnceLock::new();
    CPUS.get_or_init(bus::process::allowed_cpus).clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pin_is_checked_role_by_role() {
        let cores = [0, 1];
        assert_eq!(
            parse_pin("plant=0,controller=1", &cores).unwrap(),
            Pinning::of(&[("plant", 0), ("controller", 1)])
        );
        for bad in [
            "plnt=1",
            "plant=x",
            "plant=2",
            "plant",
            "plant=0,plant=1",
            "",
        ] {
            assert!(parse_pin(bad, &cores).is_err(), "{bad}");
        }
    }
}
