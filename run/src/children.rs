//! The launcher's child processes: spawn each dfav process binary, watch it, end it.

use std::fmt;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// One process of the run: its name in the report, its binary and its arguments.
#[derive(Clone, Debug)]
pub struct ProcessPlan {
    pub name: &'static str,
    pub binary: &'static str,
    pub args: Vec<String>,
}

/// Why a process could not be started.
#[derive(Debug)]
pub enum SpawnError {
    /// The running `dfav` executable cannot be located (its folder holds the other binaries).
    NoExecutable(std::io::Error),
    NoBinDir,
    /// The binary is not beside `dfav`.
    NotFound(PathBuf),
    /// The log file cannot be opened.
    Log(PathBuf, std::io::Error),
    /// The binary is there but did not start.
    Start(PathBuf, std::io::Error),
}

impl fmt::Display for SpawnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpawnError::NoExecutable(e) => write!(f, "cannot locate the dfav executable: {e}"),
            SpawnError::NoBinDir => write!(f, "cannot locate the dfav binaries"),
            SpawnError::NotFound(path) => write!(
                f,
                "{} not found (build it: {})",
                path.display(),
                build_command(path)
            ),
            SpawnError::Log(path, e) => write!(f, "{}: {e}", path.display()),
            SpawnError::Start(path, e) => write!(f, "cannot start {}: {e}", path.display()),
        }
    }
}

impl std::error::Error for SpawnError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SpawnError::NoExecutable(e) | SpawnError::Log(_, e) | SpawnError::Start(_, e) => {
                Some(e)
            }
            SpawnError::NoBinDir | SpawnError::NotFound(_) => None,
        }
    }
}

pub struct Process {
    pub name: &'static str,
    pub child: Child,
    pub log: PathBuf,
    /// How its part in the run ended, once it did.
    pub status: Option<Ended>,
    /// Binary and arguments, to start it again (`--restart-on-failure`).
    pub binary: String,
    pub args: Vec<String>,
    /// A resident process (`--resident`): its returns to the start gate.
    resident: Option<Resident>,
}

/// How a process's part in a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// It exited.
    Exited(ExitStatus),
    /// A resident process came back to its start gate: its run ended normally, and it holds
    /// for the next one.
    AtGate,
}

impl Ended {
    /// Exit status 0, or back at the gate.
    pub fn success(&self) -> bool {
        match self {
            Ended::Exited(s) => s.success(),
            Ended::AtGate => true,
        }
    }

    /// "exited with code 1", "killed by signal 9 (SIGKILL)", "back at its start gate".
    pub fn describe(&self) -> String {
        match self {
            Ended::Exited(s) => describe(s),
            Ended::AtGate => "back at its start gate".into(),
        }
    }
}

/// What a resident process says on its stdout, a line each, read by a thread of the launcher:
/// `held` (bus::process::HELD_REPLY) each time it holds at its gate, `released`
/// (bus::process::RELEASED_REPLY) each time the gate opened and it forgot the run before.
struct Resident {
    replies: mpsc::Receiver<GateReply>,
    /// Holds and releases it said so far.
    held: u64,
    acknowledged: u64,
    /// Runs it was released to.
    released: u64,
}

/// A line of a resident process on its stdout.
enum GateReply {
    Held,
    Released,
}

impl Resident {
    fn read(&mut self) {
        while let Ok(reply) = self.replies.try_recv() {
            self.count(reply);
        }
    }

    fn count(&mut self, reply: GateReply) {
        match reply {
            GateReply::Held => self.held += 1,
            GateReply::Released => self.acknowledged += 1,
        }
    }
}

/// The command that builds `binary` (scripts/build.sh: the gateway is built apart from the
/// mission's binaries; `./dfav` builds either when a command needs it).
pub fn build_command(binary: &Path) -> &'static str {
    if binary.file_name().is_some_and(|n| n == GATEWAY) {
        "scripts/build.sh gateway; ./dfav builds it on first use of --remote or attach"
    } else {
        "scripts/build.sh mission; ./dfav builds it on first use"
    }
}

/// The zenoh gateway's binary: the controller's seat of `--remote`, and `dfav attach`.
pub const GATEWAY: &str = "dfav-gateway";

/// `binary` beside the running `dfav`, or why it is not there.
pub fn built(binary: &str) -> Result<PathBuf, SpawnError> {
    let path = bin_dir()?.join(binary);
    if path.exists() {
        Ok(path)
    } else {
        Err(SpawnError::NotFound(path))
    }
}

/// Directory of the dfav binaries: beside the running `dfav` executable.
pub fn bin_dir() -> Result<PathBuf, SpawnError> {
    let exe = std::env::current_exe().map_err(SpawnError::NoExecutable)?;
    exe.parent()
        .map(Path::to_path_buf)
        .ok_or(SpawnError::NoBinDir)
}

/// The viewer-bridge runs with one glibc malloc arena (`MALLOC_ARENA_MAX=1`). Rerun's file sink
/// writes each recording segment from a thread of its own, started before the previous one ends;
/// with glibc's default of up to 8 arenas per core, what one segment's writer freed (its footer
/// manifest, its encoder's buffers) was not what the next one reused, and the bridge's RSS grew
/// by about 4 MiB per segment; with one arena it stays flat (docs/performance.md, "Long runs").
/// A `MALLOC_ARENA_MAX` already in the environment is left as it is.
pub const BRIDGE_MALLOC_ARENAS: (&str, &str) = ("MALLOC_ARENA_MAX", "1");

/// What `name`'s process gets in its environment besides the launcher's; `inherited` looks a
/// variable up in the launcher's.
fn process_env(
    name: &str,
    inherited: impl Fn(&str) -> Option<std::ffi::OsString>,
) -> Vec<(&'static str, &'static str)> {
    let (key, value) = BRIDGE_MALLOC_ARENAS;
    if name == "viewer-bridge" && inherited(key).is_none() {
        vec![(key, value)]
    } else {
        vec![]
    }
}

/// Start `binary` with `args`; its stdout and stderr go to `log`.
pub fn spawn(
    name: &'static str,
    binary: &str,
    args: &[String],
    log: &Path,
) -> Result<Process, SpawnError> {
    spawn_with(name, binary, args, log, Stdio::null(), false)
}

/// [`spawn`] with stdin a pipe from the launcher: for a process held at its start gate
/// (`--gate`), which [`Process::release`] opens.
pub fn spawn_held(
    name: &'static str,
    binary: &str,
    args: &[String],
    log: &Path,
) -> Result<Process, SpawnError> {
    spawn_with(name, binary, args, log, Stdio::piped(), false)
}

/// [`spawn_held`] for a resident process (`--resident`): its stdout is a pipe too, on which it
/// says each time it is back at its gate; [`Process::release_to`] gives it each run.
pub fn spawn_resident(
    name: &'static str,
    binary: &str,
    args: &[String],
    log: &Path,
) -> Result<Process, SpawnError> {
    let mut p = spawn_with(name, binary, args, log, Stdio::piped(), true)?;
    let (tx, replies) = mpsc::channel();
    if let Some(stdout) = p.child.stdout.take() {
        std::thread::spawn(move || {
            use std::io::BufRead;
            for line in std::io::BufReader::new(stdout).lines() {
                let Ok(line) = line else { return };
                let reply = match line.as_str() {
                    bus::process::HELD_REPLY => GateReply::Held,
                    bus::process::RELEASED_REPLY => GateReply::Released,
                    _ => continue,
                };
                if tx.send(reply).is_err() {
                    return;
                }
            }
        });
    }
    p.resident = Some(Resident {
        replies,
        held: 0,
        acknowledged: 0,
        released: 0,
    });
    Ok(p)
}

fn spawn_with(
    name: &'static str,
    binary: &str,
    args: &[String],
    log: &Path,
    stdin: Stdio,
    stdout_piped: bool,
) -> Result<Process, SpawnError> {
    let path = built(binary)?;
    let out = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .map_err(|e| SpawnError::Log(log.to_path_buf(), e))?;
    let err = out
        .try_clone()
        .map_err(|e| SpawnError::Log(log.to_path_buf(), e))?;
    let child = Command::new(&path)
        .args(args)
        .envs(process_env(name, |k| std::env::var_os(k)))
        .stdin(stdin)
        .stdout(if stdout_piped {
            Stdio::piped()
        } else {
            Stdio::from(out)
        })
        .stderr(Stdio::from(err))
        .spawn()
        .map_err(|e| SpawnError::Start(path.clone(), e))?;
    Ok(Process {
        name,
        child,
        log: log.to_path_buf(),
        status: None,
        binary: binary.to_string(),
        args: args.to_vec(),
        resident: None,
    })
}

impl Process {
    /// Has its part in the run ended: has it exited, or (a resident process) is it back at its
    /// start gate after the run it was released to? (records the status once)
    pub fn poll(&mut self) -> Option<Ended> {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(Ended::Exited(s));
            } else if let Some(r) = self.resident.as_mut() {
                r.read();
                if r.released > 0 && r.held > r.released {
                    self.status = Some(Ended::AtGate);
                }
            }
        }
        self.status
    }

    /// The lines of the process's log that contain `needle` (e.g. its real-time option outcomes).
    pub fn log_lines(&self, needle: &str) -> Vec<String> {
        std::fs::read_to_string(&self.log)
            .map(|t| {
                t.lines()
                    .filter(|l| l.contains(needle))
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default()
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The last line the process wrote that starts with `prefix`, e.g. an error.
    pub fn last_log_line(&self, contains: &str) -> Option<String> {
        let text = std::fs::read_to_string(&self.log).ok()?;
        text.lines()
            .rev()
            .find(|l| l.contains(contains))
            .map(str::to_string)
    }

    /// Start the same binary again with `args` (its log is appended to).
    pub fn respawn(&self, args: &[String]) -> Result<Process, SpawnError> {
        spawn(self.name, &self.binary, args, &self.log)
    }

    /// A process held at its start gate: write `go` to it (and close its stdin).
    pub fn release(&mut self) -> std::io::Result<()> {
        use std::io::Write;
        match self.child.stdin.take() {
            Some(mut stdin) => stdin.write_all(b"go\n"),
            None => Ok(()),
        }
    }

    /// A resident process held at its start gate: give it its next run, the scenario file to
    /// run and the log its stderr goes to from now on (its stdin stays open for the run after).
    pub fn release_to(&mut self, scenario: &Path, log: &Path) -> std::io::Result<()> {
        use std::io::Write;
        let Some(resident) = self.resident.as_mut() else {
            return self.release();
        };
        let stdin = self.child.stdin.as_mut().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::BrokenPipe, "its start gate is closed")
        })?;
        let text = format!(
            "scenario {}\nlog {}\ngo\n",
            scenario.display(),
            log.display()
        );
        resident.released += 1;
        self.log = log.to_path_buf();
        self.status = None;
        stdin.write_all(text.as_bytes())?;
        stdin.flush()
    }

    /// A resident process just released ([`Process::release_to`]): wait up to `limit` for it to
    /// say that it has forgotten the run before. False: it did not (it died, or is stuck; the
    /// watch finds out which).
    pub fn await_release(&mut self, limit: Duration) -> bool {
        let Some(r) = self.resident.as_mut() else {
            return true;
        };
        let until = Instant::now() + limit;
        while r.acknowledged < r.released {
            match r
                .replies
                .recv_timeout(until.saturating_duration_since(Instant::now()))
            {
                Ok(reply) => r.count(reply),
                Err(_) => return false,
            }
        }
        true
    }

    /// Has it exited (a resident process that did not come back to its gate)?
    pub fn exited(&mut self) -> bool {
        matches!(self.poll(), Some(Ended::Exited(_)))
    }

    fn at_gate(&self) -> bool {
        self.status == Some(Ended::AtGate)
    }

    /// A process held at its start gate: close its stdin without `go` (it ends, nothing more
    /// run). From here on only its exit ends it.
    pub fn close_gate(&mut self) {
        drop(self.child.stdin.take());
        self.resident = None;
        if self.at_gate() {
            self.status = None;
        }
    }

    pub fn signal(&self, sig: nix::sys::signal::Signal) {
        let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(self.child.id() as i32), sig);
    }
}

/// "exited with code 1", "killed by signal 9 (SIGKILL)".
fn describe(status: &ExitStatus) -> String {
    if let Some(code) = status.code() {
        format!("exited with code {code}")
    } else if let Some(sig) = status.signal() {
        let name = nix::sys::signal::Signal::try_from(sig)
            .map(|s| s.as_str().to_string())
            .unwrap_or_default();
        format!("killed by signal {sig} ({name})")
    } else {
        "ended".into()
    }
}

/// Wait up to `grace` for every process to exit, then SIGTERM, then SIGKILL: no orphans.
pub fn end_all(procs: &mut [&mut Process], grace: Duration) {
    let wait_all = |procs: &mut [&mut Process], limit: Duration| {
        let t0 = Instant::now();
        while procs.iter_mut().any(|p| p.poll().is_none()) && t0.elapsed() < limit {
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    wait_all(procs, grace);
    for p in procs.iter_mut().filter(|p| p.status.is_none()) {
        p.signal(nix::sys::signal::Signal::SIGTERM);
    }
    wait_all(procs, Duration::from_millis(1500));
    for p in procs.iter_mut().filter(|p| p.status.is_none()) {
        p.signal(nix::sys::signal::Signal::SIGKILL);
        let _ = p.child.wait().map(|s| p.status = Some(Ended::Exited(s)));
    }
}

#[cfg(test)]
mod tests {
    use super::{process_env, BRIDGE_MALLOC_ARENAS};

    #[test]
    fn the_bridge_alone_gets_one_malloc_arena_unless_the_user_chose() {
        let unset = |_: &str| None;
        assert_eq!(
            process_env("viewer-bridge", unset),
            vec![BRIDGE_MALLOC_ARENAS]
        );
        assert_eq!(BRIDGE_MALLOC_ARENAS, ("MALLOC_ARENA_MAX", "1"));
        for other in ["plant", "supervisor", "controller"] {
            assert!(process_env(other, unset).is_empty(), "{other}");
        }
        let chosen = |k: &str| (k == "MALLOC_ARENA_MAX").then(|| "4".into());
        assert!(process_env("viewer-bridge", chosen).is_empty());
    }
}
