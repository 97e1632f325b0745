//! A sweep's output folder: sweep.toml (what the sweep is: its fingerprint, points and swept
//! paths), points/NNNNNN.toml (one finished point each, written atomically, so an interrupted
//! sweep keeps every point it finished), runs/ (the run folders, kept with --keep-runs),
//! results.csv, summary.json and outcome.png.

use super::results::PointRecord;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why an output folder cannot be used or written.
#[derive(Debug)]
pub enum StoreError {
    /// A file or folder could not be read or written.
    Io(PathBuf, std::io::Error),
    /// A file of the folder (sweep.toml, a point's record) does not parse: why.
    Parse(PathBuf, String),
    /// DIR holds a sweep already and --resume was not given.
    Exists(PathBuf),
    /// DIR (or a shard being merged) holds another sweep.
    Mismatch {
        dir: PathBuf,
        theirs: String,
        ours: String,
    },
    /// The same point with different results in two shards.
    Conflict(usize, PathBuf),
    /// Points no shard has.
    Missing(Vec<usize>, usize),
}

impl fmt::Display for StoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StoreError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            StoreError::Parse(p, why) => write!(f, "{}: {why}", p.display()),
            StoreError::Exists(p) => write!(
                f,
                "{} already holds a sweep: --resume continues it, or choose another --out",
                p.display()
            ),
            StoreError::Mismatch { dir, theirs, ours } => write!(
                f,
                "{} holds another sweep (fingerprint {theirs}, this one is {ours}): the scenario, the overrides or the points differ",
                dir.display()
            ),
            StoreError::Conflict(run, dir) => write!(
                f,
                "point {run} in {} differs from the same point in an earlier folder",
                dir.display()
            ),
            StoreError::Missing(runs, total) => write!(
                f,
                "{total} point(s) are in no folder (first: {}); run or resume their shards first",
                runs.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(", ")
            ),
        }
    }
}

impl std::error::Error for StoreError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StoreError::Io(_, e) => Some(e),
            _ => None,
        }
    }
}

/// sweep.toml: what the folder's points belong to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub fingerprint: String,
    pub points: usize,
    pub paths: Vec<String>,
    pub sweep: String,
    pub scenario: String,
}

fn io(p: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |e| StoreError::Io(p.to_path_buf(), e)
}

/// Write `text` to `path` through a temporary file and a rename: a reader never sees half.
fn write_atomic(path: &Path, text: &str) -> Result<(), StoreError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>, StoreError> {
    let path = dir.join("sweep.toml");
    match std::fs::read_to_string(&path) {
        Ok(text) => toml::from_str(&text)
            .map(Some)
            .map_err(|e| StoreError::Parse(path, e.message().to_string())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(StoreError::Io(path, e)),
    }
}

/// Prepare `dir` for the sweep `m`: a new folder, or (with `resume`) one of the same sweep.
/// Returns the points already finished in it.
pub fn open(dir: &Path, m: &Manifest, resume: bool) -> Result<Vec<PointRecord>, StoreError> {
    if let Some(theirs) = read_manifest(dir)? {
        if !resume {
            return Err(StoreError::Exists(dir.to_path_buf()));
        }
        if theirs.fingerprint != m.fingerprint {
            return Err(StoreError::Mismatch {
                dir: dir.to_path_buf(),
                theirs: theirs.fingerprint,
                ours: m.fingerprint.clone(),
            });
        }
    }
    let points = dir.join("points");
    std::fs::create_dir_all(&points).map_err(io(&points))?;
    let text = toml::to_string(m).map_err(|e| StoreError::Parse(dir.into(), e.to_string()))?;
    write_atomic(&dir.join("sweep.toml"), &text)?;
    read_records(dir)
}

/// Keep one finished point.
pub fn save(dir: &Path, r: &PointRecord) -> Result<(), StoreError> {
    let path = dir.join("points").join(format!("{:06}.toml", r.run));
    let text = toml::to_string(r).map_err(|e| StoreError::Parse(path.clone(), e.to_string()))?;
    write_atomic(&path, &text)
}

/// Every finished point in `dir`, by index.
pub fn read_records(dir: &Path) -> Result<Vec<PointRecord>, StoreError> {
    let points = dir.join("points");
    let mut out = vec![];
    let entries = match std::fs::read_dir(&points) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(StoreError::Io(points, e)),
    };
    for entry in entries {
        let path = entry.map_err(io(&points))?.path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).map_err(io(&path))?;
            let r: PointRecord = toml::from_str(&text)
                .map_err(|e| StoreError::Parse(path.clone(), e.message().to_string()))?;
            out.push(r);
        }
    }
    out.sort_by_key(|r| r.run);
    Ok(out)
}

/// A record without the columns that are not a function of the point.
fn without_wall(r: &PointRecord) -> PointRecord {
    PointRecord {
        wall_time_s: 0.0,
        wall_host: String::new(),
        wall_pid: 0,
        ..r.clone()
    }
}

/// Gather the points of `dirs` (shards of one sweep) into one list: every point once, the
/// same sweep everywhere, no point missing.
pub fn gather(dirs: &[PathBuf]) -> Result<(Manifest, Vec<PointRecord>), StoreError> {
    let mut manifest: Option<Manifest> = None;
    let mut all: BTreeMap<usize, PointRecord> = BTreeMap::new();
    for dir in dirs {
        let m = read_manifest(dir)?.ok_or_else(|| {
            StoreError::Parse(dir.join("sweep.toml"), "missing: not a sweep folder".into())
        })?;
        if let Some(first) = &manifest {
            if first.fingerprint != m.fingerprint {
                return Err(StoreError::Mismatch {
                    dir: dir.clone(),
                    theirs: m.fingerprint,
                    ours: first.fingerprint.clone(),
                });
            }
        }
        for r in read_records(dir)? {
            if let Some(old) = all.get(&r.run) {
                if without_wall(old) != without_wall(&r) {
                    return Err(StoreError::Conflict(r.run, dir.clone()));
                }
                continue;
            }
            all.insert(r.run, r);
        }
        manifest.get_or_insert(m);
    }
    let m = manifest
        .ok_or_else(|| StoreError::Parse(PathBuf::from("."), "no folder to merge".into()))?;
    let missing: Vec<usize> = (0..m.points).filter(|i| !all.contains_key(i)).collect();
    if !missing.is_empty() {
        let n = missing.len();
        return Err(StoreError::Missing(
            missing.into_iter().take(10).collect(),
            n,
        ));
    }
    Ok((m, all.into_values().collect()))
}

/// Write a text output of the folder.
pub fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), StoreError> {
    write_atomic(&dir.join(name), text)
}
