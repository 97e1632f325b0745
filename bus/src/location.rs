//! Where iceoryx2 keeps the files of a user's runs: the one configuration every dfav node uses.
//!
//! iceoryx2 puts its node and service directories under a root path (its default `/tmp/iceoryx2/`,
//! created with mode 0750) and names the shared memory it creates (in `/dev/shm`) and the files
//! under the root with a prefix (default `iox2_`). Both are machine-wide by default, so the first
//! user's directories lock every other user out. The rule (docs/multi-user.md):
//!
//! - `DFAV_IOX2_CONFIG=FILE` set: iceoryx2's configuration file FILE (iceoryx2's own TOML format,
//!   the one its `iox2` CLI reads), taken as it is. This is how several users share one bus (a
//!   group-writable root) or how a bench points it elsewhere.
//! - otherwise uid 0: iceoryx2's defaults (root `/tmp/iceoryx2/`, prefix `iox2_`), which is also what
//!   iceoryx2's tools use without a configuration file;
//! - otherwise uid N: root `/tmp/iceoryx2-uidN/`, prefix `iox2uN_`.
//!
//! iceoryx2's own configuration files (`config/iceoryx2.toml`, `~/.config/iceoryx2/iceoryx2.toml`,
//! `/etc/iceoryx2/iceoryx2.toml`) are not read: a process's location never depends on its working
//! directory or on a file that only some of a run's processes see.
//!
//! The location is resolved once per process ([`location`]); child processes inherit
//! `DFAV_IOX2_CONFIG` and their uid, so every process of a run resolves the same one.

use crate::BusError;
use iceoryx2::prelude::*;
use nix::unistd::{access, AccessFlags};
use std::ffi::OsString;
use std::os::unix::fs::MetadataExt;
use std::path::{Path as StdPath, PathBuf};
use std::sync::OnceLock;

/// The environment variable naming an iceoryx2 configuration file to use instead of dfav's rule.
pub const CONFIG_ENV: &str = "DFAV_IOX2_CONFIG";

/// Where POSIX shared memory lives on Linux.
const SHM_DIR: &str = "/dev/shm";

/// Where the configuration of a [`Location`] came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    /// iceoryx2's defaults (uid 0).
    Defaults,
    /// dfav's per-user root and prefix (any uid but 0).
    PerUser,
    /// The file named by `DFAV_IOX2_CONFIG`.
    File(PathBuf),
}

/// How long a node waits for a service or port that another process is creating (iceoryx2's
/// `global.creation-timeout`, 1 s by default; a longer one in a configuration file is kept). On a
/// loaded machine creating a service, fsyncs included, has taken over a second, and iceoryx2
/// then fails the open with the first error it saw (`DoesNotExist`); the wait costs nothing
/// otherwise (an open of a service that does not exist fails at once).
pub const CREATION_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// The iceoryx2 configuration of this process and where it came from.
#[derive(Clone, Debug)]
pub struct Location {
    config: Config,
    origin: Origin,
    uid: u32,
}

/// A directory or file iceoryx2 needs and cannot use: the path and why, for an error message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unusable {
    pub path: PathBuf,
    /// What is wrong, worded to follow the path ("exists and is not writable by uid 1000 ...").
    pub reason: String,
}

impl Location {
    /// The location dfav's rule gives: `config_file` (the value of `DFAV_IOX2_CONFIG`) if set and
    /// not empty, else iceoryx2's defaults for uid 0 and a root and prefix of its own for any
    /// other uid.
    pub fn resolve(config_file: Option<OsString>, uid: u32) -> Result<Location, BusError> {
        let (config, origin) = match config_file.filter(|f| !f.is_empty()) {
            Some(file) => {
                let file = PathBuf::from(file);
                (config_from_file(&file)?, Origin::File(file))
            }
            None if uid == 0 => (Config::default(), Origin::Defaults),
            None => (per_user_config(uid)?, Origin::PerUser),
        };
        let mut config = config;
        config.global.creation_timeout = config.global.creation_timeout.max(CREATION_TIMEOUT);
        Ok(Location {
            config,
            origin,
            uid,
        })
    }

    /// The configuration to build every node with.
    pub fn config(&self) -> &Config {
        &self.config
    }

    pub fn origin(&self) -> &Origin {
        &self.origin
    }

    /// iceoryx2's root directory.
    pub fn root(&self) -> PathBuf {
        let root = self.config.global.root_path().to_string();
        match root.trim_end_matches('/') {
            "" => PathBuf::from("/"),
            r => PathBuf::from(r),
        }
    }

    /// The prefix of iceoryx2's files and shared-memory segments.
    pub fn prefix(&self) -> String {
        self.config.global.prefix.to_string()
    }

    /// One line for messages: the root, the prefix and where they came from.
    pub fn describe(&self) -> String {
        let from = match &self.origin {
            Origin::Defaults => "iceoryx2's defaults, for uid 0".to_string(),
            Origin::PerUser => format!("dfav's per-user location for uid {}", self.uid),
            Origin::File(f) => format!("{CONFIG_ENV}={}", f.display()),
        };
        format!(
            "iceoryx2 root {}, prefix {} ({from})",
            self.root().display(),
            self.prefix()
        )
    }

    /// Checks made before iceoryx2 touches the root: a per-user root must be this user's (a
    /// directory another user created under that name could be read or written by them).
    pub fn check_owner(&self) -> Option<Unusable> {
        if self.origin != Origin::PerUser {
            return None;
        }
        let root = self.root();
        let meta = std::fs::symlink_metadata(&root).ok()?;
        if meta.file_type().is_symlink() {
            return Some(Unusable {
                path: root,
                reason: format!(
                    "is a symbolic link; the per-user location of uid {} must be its own directory",
                    self.uid
                ),
            });
        }
        if meta.uid() != self.uid {
            return Some(Unusable {
                path: root,
                reason: format!(
                    "is owned by uid {} (mode {:04o}), not by uid {}; remove it or set {CONFIG_ENV}",
                    meta.uid(),
                    meta.mode() & 0o7777,
                    self.uid
                ),
            });
        }
        None
    }

    /// Why iceoryx2 cannot create or open its directories or shared memory here, if a check of
    /// the file system finds it: the root (or the nearest existing directory above it), the node
    /// and service directories, `/dev/shm`, and the files with this prefix in the root and in
    /// `/dev/shm`.
    pub fn diagnose(&self) -> Option<Unusable> {
        if let Some(u) = self.check_owner() {
            return Some(u);
        }
        let root = self.root();
        match std::fs::metadata(&root) {
            Ok(_) => {
                if let Some(u) = check_dir(&root, self.uid, "exists and") {
                    return Some(u);
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let mut up = root.parent();
                while let Some(dir) = up {
                    if dir.exists() {
                        let lead = format!("cannot hold {}: it", root.display());
                        return check_dir(dir, self.uid, &lead);
                    }
                    up = dir.parent();
                }
                return None;
            }
            Err(e) => {
                return Some(Unusable {
                    path: root,
                    reason: format!("cannot be examined: {e}"),
                })
            }
        }
        for dir in [
            self.config.global.node_dir().to_string(),
            self.config.global.service_dir().to_string(),
        ] {
            let dir = PathBuf::from(dir);
            if dir.exists() {
                if let Some(u) = check_dir(&dir, self.uid, "exists and") {
                    return Some(u);
                }
            }
        }
        let prefix = self.prefix();
        if let Some(u) = check_prefixed_files(&root, &prefix, self.uid) {
            return Some(u);
        }
        let shm = StdPath::new(SHM_DIR);
        if shm.exists() {
            if let Some(u) = check_dir(shm, self.uid, "exists and") {
                return Some(u);
            }
            if let Some(u) = check_prefixed_files(shm, &prefix, self.uid) {
                return Some(u);
            }
        }
        None
    }
}

/// The location of this process, resolved once from `DFAV_IOX2_CONFIG` and the effective uid.
pub fn location() -> Result<&'static Location, BusError> {
    static LOCATION: OnceLock<Result<Location, BusError>> = OnceLock::new();
    LOCATION
        .get_or_init(|| {
            Location::resolve(
                std::env::var_os(CONFIG_ENV),
                nix::unistd::geteuid().as_raw(),
            )
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// The iceoryx2 configuration every dfav node and node listing of this process uses.
pub fn iceoryx2_config() -> Result<&'static Config, BusError> {
    location().map(Location::config)
}

fn config_from_file(file: &StdPath) -> Result<Config, BusError> {
    let err = |reason: String| BusError::Config {
        file: file.to_path_buf(),
        reason,
    };
    // Read it first: the reason of an unreadable file is the system's, with the path.
    std::fs::read(file).map_err(|e| err(format!("cannot be read: {e}")))?;
    let name = file
        .to_str()
        .ok_or_else(|| err("is not a UTF-8 path".into()))?;
    let path = FilePath::new(name.as_bytes())
        .map_err(|e| err(format!("is not a path iceoryx2 accepts ({e:?})")))?;
    let config = Config::from_file(&path)
        .map_err(|e| err(format!("is not an iceoryx2 configuration ({e:?})")))?;
    let root = config.global.root_path().to_string();
    if !root.starts_with('/') || root.len() > 200 {
        return Err(err(format!(
            "sets root-path `{root}`: use an absolute path of at most 200 characters"
        )));
    }
    Ok(config)
}

fn per_user_config(uid: u32) -> Result<Config, BusError> {
    let mut config = Config::default();
    let root = format!("/tmp/iceoryx2-uid{uid}/");
    let root = Path::new(root.as_bytes())
        .map_err(|e| BusError::Other(format!("iceoryx2 root {root}: {e:?}")))?;
    config.global.set_root_path(&root);
    let prefix = format!("iox2u{uid}_");
    config.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| BusError::Other(format!("iceoryx2 prefix {prefix}: {e:?}")))?;
    Ok(config)
}

/// `dir` must be a directory this process can create entries in and search.
fn check_dir(dir: &StdPath, uid: u32, lead: &str) -> Option<Unusable> {
    let meta = match std::fs::metadata(dir) {
        Ok(m) => m,
        Err(e) => {
            return Some(Unusable {
                path: dir.to_path_buf(),
                reason: format!("cannot be examined: {e}"),
            })
        }
    };
    let who = format!(
        "uid {uid} (owner {}, mode {:04o})",
        meta.uid(),
        meta.mode() & 0o7777
    );
    if !meta.is_dir() {
        return Some(Unusable {
            path: dir.to_path_buf(),
            reason: format!("{lead} is not a directory"),
        });
    }
    if access(dir, AccessFlags::W_OK | AccessFlags::X_OK).is_err() {
        return Some(Unusable {
            path: dir.to_path_buf(),
            reason: format!("{lead} is not writable by {who}"),
        });
    }
    None
}

/// The first entry of `dir` named with `prefix` that this process cannot read and write.
fn check_prefixed_files(dir: &StdPath, prefix: &str, uid: u32) -> Option<Unusable> {
    let entries = std::fs::read_dir(dir).ok()?;
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        let path = entry.path();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if meta.is_dir() {
            continue;
        }
        if access(&path, AccessFlags::R_OK | AccessFlags::W_OK).is_err() {
            return Some(Unusable {
                reason: format!(
                    "exists and is not readable and writable by uid {uid} (owner {}, mode {:04o})",
                    meta.uid(),
                    meta.mode() & 0o7777
                ),
                path,
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "dfav-location-{tag}-{}-{}",
            std::process::id(),
            crate::clock::now_ns()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn root_keeps_the_iceoryx2_defaults() {
        let l = Location::resolve(None, 0).unwrap();
        assert_eq!(l.origin(), &Origin::Defaults);
        assert_eq!(l.root(), PathBuf::from("/tmp/iceoryx2/"));
        assert_eq!(l.prefix(), "iox2_");
    }

    #[test]
    fn every_origin_waits_at_least_the_creation_timeout() {
        assert_eq!(
            Location::resolve(None, 0)
                .unwrap()
                .config()
                .global
                .creation_timeout,
            CREATION_TIMEOUT
        );
        assert_eq!(
            Location::resolve(None, 1000)
                .unwrap()
                .config()
                .global
                .creation_timeout,
            CREATION_TIMEOUT
        );
        let dir = temp_dir("timeout");
        let file = dir.join("iceoryx2.toml");
        let root = dir.join("root");
        std::fs::write(
            &file,
            format!(
                "[global]\nroot-path = \"{}/\"\ncreation-timeout = {{ secs = 30, nanos = 0 }}\n",
                root.display()
            ),
        )
        .unwrap();
        let l = Location::resolve(Some(file.into_os_string()), 0).unwrap();
        assert_eq!(
            l.config().global.creation_timeout,
            std::time::Duration::from_secs(30)
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn another_uid_gets_its_own_root_and_prefix() {
        let l = Location::resolve(Some(OsString::new()), 1000).unwrap();
        assert_eq!(l.origin(), &Origin::PerUser);
        assert_eq!(l.root(), PathBuf::from("/tmp/iceoryx2-uid1000/"));
        assert_eq!(l.prefix(), "iox2u1000_");
        assert_eq!(
            PathBuf::from(l.config().global.node_dir().to_string()),
            PathBuf::from("/tmp/iceoryx2-uid1000/nodes")
        );
        assert!(l.describe().contains("uid 1000"), "{}", l.describe());
    }

    #[test]
    fn a_config_file_is_taken_as_it_is() {
        let dir = temp_dir("file");
        let file = dir.join("iceoryx2.toml");
        std::fs::write(
            &file,
            "[global]\nroot-path = \"/tmp/dfav-shared-bus/\"\nprefix = \"bench_\"\n",
        )
        .unwrap();
        let l = Location::resolve(Some(file.clone().into_os_string()), 1000).unwrap();
        assert_eq!(l.origin(), &Origin::File(file));
        assert_eq!(l.root(), PathBuf::from("/tmp/dfav-shared-bus/"));
        assert_eq!(l.prefix(), "bench_");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_missing_or_bad_config_file_is_named() {
        let dir = temp_dir("bad");
        let missing = dir.join("nope.toml");
        let e = Location::resolve(Some(missing.clone().into_os_string()), 0).unwrap_err();
        assert!(matches!(&e, BusError::Config { file, .. } if *file == missing));
        let text = e.to_string();
        assert!(text.contains(&missing.display().to_string()), "{text}");
        assert!(text.contains("No such file"), "{text}");

        let relative = dir.join("relative.toml");
        std::fs::write(&relative, "[global]\nroot-path = \"here/\"\n").unwrap();
        let e = Location::resolve(Some(relative.into_os_string()), 0).unwrap_err();
        assert!(e.to_string().contains("absolute path"), "{e}");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_file_in_place_of_the_root_is_diagnosed() {
        let dir = temp_dir("notdir");
        let file = dir.join("root");
        std::fs::write(&file, "").unwrap();
        let toml = dir.join("iceoryx2.toml");
        std::fs::write(
            &toml,
            format!("[global]\nroot-path = \"{}/\"\n", file.display()),
        )
        .unwrap();
        let l = Location::resolve(Some(toml.into_os_string()), 0).unwrap();
        let u = l.diagnose().expect("a file is no root directory");
        assert_eq!(u.path.display().to_string(), file.display().to_string());
        assert_eq!(u.reason, "exists and is not a directory");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_usable_location_has_nothing_to_report() {
        let dir = temp_dir("fine");
        let toml = dir.join("iceoryx2.toml");
        std::fs::write(
            &toml,
            format!("[global]\nroot-path = \"{}/bus/\"\n", dir.display()),
        )
        .unwrap();
        let l = Location::resolve(Some(toml.into_os_string()), 0).unwrap();
        assert_eq!(l.diagnose(), None);
        let _ = std::fs::remove_dir_all(dir);
    }
}
