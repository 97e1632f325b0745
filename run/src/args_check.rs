//! The launcher's command-line conventions, checked before anything starts: how `--connect`
//! takes its URL, which flags contradict each other, and the values clap's types let through but
//! a run cannot use (`--pin`, `--live-every 0`). Every refusal names the flags and says why;
//! `dfav` exits 2 with it.

use crate::pin::Pinning;
use crate::request::RunRequest;
use bus::process::TimingMode;
use std::ffi::OsString;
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

/// Does `s` look like a viewer address (so that `--connect s` takes it as the URL)?
/// `rerun+http://…`, `rerun+https://…`, `http://…`, `https://…`, or `host:port`.
pub fn looks_like_url(s: &str) -> bool {
    const SCHEMES: [&str; 4] = ["rerun+http://", "rerun+https://", "http://", "https://"];
    if SCHEMES.iter().any(|p| s.starts_with(p)) {
        return true;
    }
    match s.rsplit_once(':') {
        Some((host, port)) => {
            !host.is_empty()
                && !host.contains('/')
                && !port.is_empty()
                && port.chars().all(|c| c.is_ascii_digit())
        }
        None => false,
    }
}

/// `--connect URL` becomes `--connect=URL` when the next token looks like a URL; any other
/// token after a bare `--connect` (a scenario file, another flag) is left where it is, so
/// `dfav run --connect scenarios/w3.toml` runs w3 and streams to the default address. Tokens
/// after `--` are left alone.
pub fn join_connect_url(argv: Vec<OsString>) -> Vec<OsString> {
    let mut out = Vec::with_capacity(argv.len());
    let mut it = argv.into_iter().peekable();
    while let Some(a) = it.next() {
        if a == "--" {
            out.push(a);
            out.extend(it);
            break;
        }
        if a == "--connect" {
            if let Some(url) = it
                .peek()
                .and_then(|n| n.to_str())
                .filter(|n| looks_like_url(n))
            {
                let joined = format!("--connect={url}");
                it.next();
                out.push(joined.into());
                continue;
            }
        }
        out.push(a);
    }
    out
}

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

    fn joined(args: &[&str]) -> Vec<String> {
        join_connect_url(args.iter().map(OsString::from).collect())
            .into_iter()
            .map(|s| s.into_string().unwrap())
            .collect()
    }

    #[test]
    fn urls_are_told_from_paths() {
        for url in [
            "rerun+http://127.0.0.1:9876/proxy",
            "http://host/x",
            "https://h",
            "localhost:9876",
            "10.0.0.2:9876",
        ] {
            assert!(looks_like_url(url), "{url}");
        }
        for path in [
            "scenarios/w3.toml",
            "w3.toml",
            "./a:1",
            "--spawn",
            ":9876",
            "host:",
        ] {
            assert!(!looks_like_url(path), "{path}");
        }
    }

    #[test]
    fn connect_takes_only_a_url() {
        assert_eq!(
            joined(&["run", "--connect", "scenarios/w3.toml"]),
            ["run", "--connect", "scenarios/w3.toml"]
        );
        assert_eq!(
            joined(&["run", "--connect", "localhost:9876", "w3.toml"]),
            ["run", "--connect=localhost:9876", "w3.toml"]
        );
        assert_eq!(
            joined(&["run", "--", "--connect", "localhost:1"]),
            ["run", "--", "--connect", "localhost:1"]
        );
    }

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
