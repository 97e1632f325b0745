//! Opening the Rerun streams: the .rrd file (every step) and the live stream (decimated).

use crate::cli::Args;
use rerun::log::ChunkBatcherConfig;
use rerun::{RecordingStream, RecordingStreamBuilder, SpawnOptions};
use std::error::Error;
use std::fmt;
use std::net::IpAddr;
use std::path::{Path, PathBuf};

/// A Rerun stream that cannot be opened: which one (the flag that asked for it) and why, with
/// Rerun's own error as the source.
#[derive(Debug)]
pub enum SinkError {
    /// `--save FILE` into a directory that does not exist.
    NoDirectory { path: PathBuf, dir: PathBuf },
    /// `--save FILE`: Rerun cannot create the file.
    Save {
        path: PathBuf,
        source: rerun::RecordingStreamError,
    },
    /// The next segment of a recording cannot be created.
    Segment {
        path: PathBuf,
        source: rerun::sink::FileSinkError,
    },
    /// `--spawn` without a `rerun` executable on PATH.
    NoViewer,
    /// `--spawn`: the viewer cannot be started.
    Spawn(rerun::RecordingStreamError),
    /// `--connect URL`: the stream to the viewer cannot be opened.
    Connect {
        url: String,
        source: rerun::RecordingStreamError,
    },
}

impl fmt::Display for SinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SinkError::NoDirectory { path, dir } => write!(
                f,
                "--save {}: directory {} does not exist",
                path.display(),
                dir.display()
            ),
            SinkError::Save { path, .. } => write!(f, "--save {}", path.display()),
            SinkError::Segment { path, .. } => write!(f, "{}", path.display()),
            SinkError::NoViewer => f.write_str(
                "--spawn: no `rerun` executable on PATH (install the viewer: pip install rerun-sdk==0.36.3, \
                 or scripts/setup-venv.sh and put .venv/bin on PATH)",
            ),
            SinkError::Spawn(_) => f.write_str("--spawn"),
            SinkError::Connect { url, .. } => write!(f, "--connect {url}"),
        }
    }
}

impl Error for SinkError {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            SinkError::Save { source, .. }
            | SinkError::Spawn(source)
            | SinkError::Connect { source, .. } => Some(source),
            SinkError::Segment { source, .. } => Some(source),
            SinkError::NoDirectory { .. } | SinkError::NoViewer => None,
        }
    }
}

/// Rerun application id of every dfav recording (blueprints are per application).
pub const APP_ID: &str = "dfav";

/// Upper bound of what the SDK keeps in flight towards a live viewer before it applies backpressure
/// (to our logger thread, never to the bus: the bridge then drops, and counts, in its channel).
const LIVE_MAX_BYTES_IN_FLIGHT: u64 = 32 * 1024 * 1024;

fn builder(run_id: &str, name: &str, recording_id: String) -> RecordingStreamBuilder {
    RecordingStreamBuilder::new(APP_ID)
        .recording_id(recording_id)
        .recording_name(format!("{run_id}: {name}"))
        .send_properties(true)
        .default_enabled(true)
}

/// The .rrd file stream.
pub fn open_file(path: &Path, run_id: &str, name: &str) -> Result<RecordingStream, SinkError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(SinkError::NoDirectory {
                path: path.to_path_buf(),
                dir: dir.to_path_buf(),
            });
        }
    }
    builder(run_id, name, run_id.to_string())
        .batcher_config(ChunkBatcherConfig::DEFAULT)
        .save(path)
        .map_err(|source| SinkError::Save {
            path: path.to_path_buf(),
            source,
        })
}

/// Path of segment `k` of a recording saved to `base`: segment 0 is `base` itself, segment k >= 1
/// is `<stem>-<k, 3 digits>.<extension>` beside it (`recording.rrd`, `recording-001.rrd`, ...).
pub fn segment_path(base: &Path, k: u32) -> PathBuf {
    if k == 0 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let name = match base.extension() {
        Some(ext) => format!("{stem}-{k:03}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{k:03}"),
    };
    base.with_file_name(name)
}

/// Send the rest of `rec` to a new .rrd file at `path`. The previous file gets its footer
/// (the manifest of its chunks) and is closed; the new one starts with the recording's store info.
pub fn switch_file(rec: &RecordingStream, path: &Path) -> Result<(), SinkError> {
    let sink = rerun::sink::FileSink::new(path).map_err(|source| SinkError::Segment {
        path: path.to_path_buf(),
        source,
    })?;
    rec.set_sink(Box::new(sink));
    Ok(())
}

/// Is there an executable `name` on PATH?
pub fn find_on_path(name: &str) -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| {
            p.metadata()
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
}

fn port_of(url: &str) -> Option<u16> {
    let rest = url.split("://").nth(1)?;
    let host_port = rest.split('/').next()?;
    host_port.rsplit(':').next()?.parse().ok()
}

/// Arguments that make a spawned `rerun` listen on `addr` (the CLI's own default is 0.0.0.0).
pub fn viewer_bind_args(addr: IpAddr) -> Vec<String> {
    vec![format!("--bind={addr}")]
}

/// The live stream: to `--connect URL`, or to a viewer started with `--spawn`.
pub fn open_live(args: &Args, url: &str, name: &str) -> Result<RecordingStream, SinkError> {
    let config = ChunkBatcherConfig {
        max_bytes_in_flight: LIVE_MAX_BYTES_IN_FLIGHT,
        ..ChunkBatcherConfig::LOW_LATENCY
    };
    let b = builder(&args.run_id, name, format!("{}-live", args.run_id)).batcher_config(config);
    if args.spawn {
        let Some(exe) = find_on_path("rerun") else {
            return Err(SinkError::NoViewer);
        };
        let opts = SpawnOptions {
            port: port_of(url).unwrap_or(rerun::DEFAULT_SERVER_PORT),
            memory_limit: args.memory_limit.clone(),
            executable_path: Some(exe.display().to_string()),
            hide_welcome_screen: true,
            extra_args: viewer_bind_args(args.viewer_bind),
            ..SpawnOptions::default()
        };
        b.spawn_opts(&opts).map_err(SinkError::Spawn)
    } else {
        b.connect_grpc_opts(url.to_string())
            .map_err(|source| SinkError::Connect {
                url: url.to_string(),
                source,
            })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn port_from_url() {
        assert_eq!(
            super::port_of("rerun+http://127.0.0.1:9876/proxy"),
            Some(9876)
        );
        assert_eq!(
            super::port_of("rerun+http://localhost:1234/proxy"),
            Some(1234)
        );
        assert_eq!(super::port_of("nonsense"), None);
    }

    #[test]
    fn a_save_into_a_missing_directory_names_the_file_and_the_directory() {
        let path = std::path::Path::new("/nonexistent-dfav/recording.rrd");
        let e = super::open_file(path, "run", "name").unwrap_err();
        assert_eq!(
            crate::chain(&e),
            "--save /nonexistent-dfav/recording.rrd: directory /nonexistent-dfav does not exist"
        );
        assert!(std::error::Error::source(&e).is_none());
    }

    #[test]
    fn a_start_error_keeps_its_source_in_the_message() {
        let io = std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        let e = crate::StartError::Signal(io);
        assert!(std::error::Error::source(&e).is_some());
        assert_eq!(crate::chain(&e), "signal handler: permission denied");
        let e = crate::StartError::from(super::SinkError::NoViewer);
        assert!(crate::chain(&e).starts_with("--spawn: no `rerun` executable on PATH"));
    }

    #[test]
    fn segment_paths() {
        use super::segment_path;
        use std::path::Path;
        let base = Path::new("/runs/a/recording.rrd");
        assert_eq!(segment_path(base, 0), base);
        assert_eq!(
            segment_path(base, 1),
            Path::new("/runs/a/recording-001.rrd")
        );
        assert_eq!(
            segment_path(base, 42),
            Path::new("/runs/a/recording-042.rrd")
        );
        assert_eq!(
            segment_path(base, 1234),
            Path::new("/runs/a/recording-1234.rrd")
        );
        assert_eq!(segment_path(Path::new("out"), 2), Path::new("out-002"));
    }
}
