//! A sweep file (SWEEP.toml) read into a [`SweepSpec`] and expanded into its points. Every
//! point's overrides are applied to the scenario exactly as `dfav run --set` applies them
//! ([`scenario::Scenario::with_overrides`]) before any run starts, so a bad path or value is
//! refused up front, naming the key.
//!
//! ```toml
//! scenario = "../scenarios/to1-hybrid.toml"   # relative to this file, or absolute
//! set = ["motor.tau_up=0.2"]                  # base overrides, as --set takes them
//! [grid]                                      # the cartesian product, first path slowest
//! "vehicle.m" = [0.8, 0.9, 1.0]
//! [random]                                    # `samples` draws, the same for every grid cell
//! samples = 20
//! seed = 7
//! "initial.phi" = { dist = "uniform", min = 0.1, max = 0.3 }
//! "vehicle.J" = { dist = "normal", mean = 0.05, std = 0.005 }
//! "model.plant" = { dist = "choice", values = ["C", "P"] }
//! ```

use super::rng::SplitMix64;
use scenario::Scenario;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why a sweep file is refused: the file, the key and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    pub file: PathBuf,
    pub key: String,
    pub why: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.why)
        } else {
            write!(f, "{}: `{}`: {}", self.file.display(), self.key, self.why)
        }
    }
}

impl std::error::Error for SpecError {}

/// A distribution of the `[random]` table.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    Uniform { min: f64, max: f64 },
    Normal { mean: f64, std: f64 },
    Choice(Vec<toml::Value>),
}

/// One swept path and where its values come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    Grid(Vec<toml::Value>),
    Random(Dist),
}

/// A sweep file, read and checked.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// The sweep file itself (for messages).
    pub file: PathBuf,
    /// The scenario file, resolved against the sweep file's folder.
    pub scenario: PathBuf,
    /// Base overrides, `PATH=VALUE` as `--set` takes them, applied before the point's.
    pub base_sets: Vec<String>,
    /// Start the viewer-bridge in every run (default: no bridge).
    pub bridge: bool,
    /// Swept paths in file order: the grid's first, then the random table's.
    pub axes: Vec<(String, Axis)>,
    pub samples: usize,
    pub seed: u64,
}

/// One point: its index and the value of every swept path (in the order of `axes`).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub index: usize,
    pub values: Vec<toml::Value>,
}

const TOP_KEYS: [&str; 5] = ["scenario", "set", "bridge", "grid", "random"];

impl SweepSpec {
    /// Read and check a sweep file (the scenario itself is checked by [`SweepSpec::points`]).
    pub fn load(file: &Path) -> Result<SweepSpec, SpecError> {
        let text = std::fs::read_to_string(file).map_err(|e| SpecError {
            file: file.into(),
            key: String::new(),
            why: format!("cannot read the sweep file: {e}"),
        })?;
        SweepSpec::parse(&text, file)
    }

    /// Parse the text of a sweep file; `file` names it in errors and anchors `scenario`.
    pub fn parse(text: &str, file: &Path) -> Result<SweepSpec, SpecError> {
        let e = |key: &str, why: String| SpecError {
            file: file.into(),
            key: key.into(),
            why,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|err: toml::de::Error| e("", err.message().trim().replace('\n', " ")))?;
        if let Some(k) = table.keys().find(|k| !TOP_KEYS.contains(&k.as_str())) {
            return Err(e(
                k,
                format!("unknown key (expected one of {})", TOP_KEYS.join(", ")),
            ));
        }
        let scenario = match table.get("scenario") {
            Some(toml::Value::String(s)) => {
                let p = PathBuf::from(s);
                if p.is_absolute() {
                    p
                } else {
                    file.parent().unwrap_or(Path::new(".")).join(p)
                }
            }
            Some(_) => return Err(e("scenario", "expected a path (a string)".into())),
            None => return Err(e("scenario", "missing: name the scenario file".into())),
        };
        let base_sets = match table.get("set") {
            None => vec![],
            Some(toml::Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    toml::Value::String(s) if s.contains('=') => Ok(s.clone()),
                    _ => Err(e("set", "expected a list of \"PATH=VALUE\" strings".into())),
                })
                .collect::<Result<_, _>>()?,
            Some(_) => return Err(e("set", "expected a list of \"PATH=VALUE\" strings".into())),
        };
        let bridge = match table.get("bridge") {
            None => false,
            Some(toml::Value::Boolean(b)) => *b,
            Some(_) => return Err(e("bridge", "expected true or false".into())),
        };
        let order = key_order(text);
        let mut axes = vec![];
        if let Some(grid) = table.get("grid") {
            let grid = grid
                .as_table()
                .ok_or_else(|| e("grid", "expected a table of PATH = [values]".into()))?;
            for (path, v) in leaves(grid, "", &|_| false) {
                let key = format!("grid.{path}");
                let list = v
                    .as_array()
                    .ok_or_else(|| e(&key, "expected a list of values".into()))?;
                if list.is_empty() {
                    return Err(e(&key, "empty list: give at least one value".into()));
                }
                axes.push((path, Axis::Grid(list.clone())));
            }
        }
        let (mut samples, mut seed) = (1, 0);
        if let Some(random) = table.get("random") {
            let random = random
                .as_table()
                .ok_or_else(|| e("random", "expected a table".into()))?;
            samples = match random.get("samples") {
                Some(toml::Value::Integer(n)) if *n >= 1 => *n as usize,
                Some(_) => return Err(e("random.samples", "expected an integer >= 1".into())),
                None => return Err(e("random.samples", "missing: how many draws".into())),
            };
            seed = match random.get("seed") {
                Some(toml::Value::Integer(n)) if *n >= 0 => *n as u64,
                Some(_) => return Err(e("random.seed", "expected an integer >= 0".into())),
                None => 0,
            };
            let is_dist = |t: &toml::Table| t.contains_key("dist");
            for (path, v) in leaves(random, "", &is_dist) {
                if path == "samples" || path == "seed" {
                    continue;
                }
                let key = format!("random.{path}");
                let dist = v
                    .as_table()
                    .ok_or_else(|| {
                        e(
                            &key,
                            "expected { dist = \"uniform\" | \"normal\" | \"choice\", ... }".into(),
                        )
                    })
                    .and_then(|t| parse_dist(t, |why| e(&key, why)))?;
                axes.push((path, Axis::Random(dist)));
            }
        }
        let rank = |section: &str, path: &str| {
            order
                .iter()
                .position(|k| k == &format!("{section}.{path}"))
                .unwrap_or(usize::MAX)
        };
        axes.sort_by_key(|(path, axis)| match axis {
            Axis::Grid(_) => (0, rank("grid", path)),
            Axis::Random(_) => (1, rank("random", path)),
        });
        for (i, (path, _)) in axes.iter().enumerate() {
            if axes[..i].iter().any(|(p, _)| p == path) {
                return Err(e(path, "swept twice (in [grid] and [random])".into()));
            }
        }
        if axes.is_empty() {
            return Err(e(
                "",
                "nothing to sweep: add a [grid] or a [random] table with at least one path".into(),
            ));
        }
        Ok(SweepSpec {
            file: file.into(),
            scenario,
            base_sets,
            bridge,
            axes,
            samples,
            seed,
        })
    }

    /// The swept paths, in column order.
    pub fn paths(&self) -> Vec<&str> {
        self.axes.iter().map(|(p, _)| p.as_str()).collect()
    }

    /// Number of points: the grid's product times the random samples.
    pub fn len(&self) -> usize {
        let cells: usize = self
            .axes
            .iter()
            .map(|(_, a)| match a {
                Axis::Grid(v) => v.len(),
                Axis::Random(_) => 1,
            })
            .product();
        cells * self.samples
    }

    /// Every point, in point order: grid cell by grid cell (the first path varying slowest),
    /// and inside a cell the random samples 0..samples. Sample j's draws depend on the seed and
    /// j only, so every grid cell sees the same draws.
    pub fn points(&self) -> Vec<Point> {
        let grid: Vec<&Vec<toml::Value>> = self
            .axes
            .iter()
            .filter_map(|(_, a)| match a {
                Axis::Grid(v) => Some(v),
                Axis::Random(_) => None,
            })
            .collect();
        let draws: Vec<Vec<toml::Value>> = (0..self.samples).map(|j| self.draw(j as u64)).collect();
        (0..self.len())
            .map(|index| {
                let (mut cell, sample) = (index / self.samples, index % self.samples);
                let mut grid_values = vec![toml::Value::Boolean(false); grid.len()];
                for (g, list) in grid.iter().enumerate().rev() {
                    grid_values[g] = list[cell % list.len()].clone();
                    cell /= list.len();
                }
                let mut values = grid_values;
                values.extend(draws[sample].iter().cloned());
                Point { index, values }
            })
            .collect()
    }

    /// The random paths' values of sample `j`.
    fn draw(&self, j: u64) -> Vec<toml::Value> {
        let mut rng = SplitMix64::for_sample(self.seed, j);
        self.axes
            .iter()
            .filter_map(|(_, a)| match a {
                Axis::Random(d) => Some(d),
                Axis::Grid(_) => None,
            })
            .map(|d| match d {
                Dist::Uniform { min, max } => toml::Value::Float(min + (max - min) * rng.unit()),
                Dist::Normal { mean, std } => toml::Value::Float(mean + std * rng.normal()),
                Dist::Choice(values) => values[rng.below(values.len() as u64) as usize].clone(),
            })
            .collect()
    }

    /// A point's `--set` arguments: the base overrides, then one per swept path.
    pub fn sets(&self, point: &Point) -> Vec<String> {
        let mut v = self.base_sets.clone();
        for ((path, _), value) in self.axes.iter().zip(&point.values) {
            v.push(format!("{path}={}", set_value(value)));
        }
        v
    }

    /// Load the scenario and apply every point's overrides as `--set` does, before any run:
    /// the first refusal names the point's key.
    pub fn check_points(&self, points: &[Point]) -> Result<(), SpecError> {
        let base = Scenario::load(&self.scenario).map_err(|err| SpecError {
            file: self.file.clone(),
            key: "scenario".into(),
            why: err.to_string(),
        })?;
        let base = base
            .with_overrides(&self.base_sets)
            .map_err(|err| SpecError {
                file: self.file.clone(),
                key: "set".into(),
                why: err.to_string(),
            })?;
        for p in points {
            let mut s = base.clone();
            for ((path, axis), value) in self.axes.iter().zip(&p.values) {
                let set = format!("{path}={}", set_value(value));
                s = s
                    .with_overrides(std::slice::from_ref(&set))
                    .map_err(|err| SpecError {
                        file: self.file.clone(),
                        key: match axis {
                            Axis::Grid(_) => format!("grid.{path}"),
                            Axis::Random(_) => format!("random.{path}"),
                        },
                        why: format!("point {}: {err}", p.index),
                    })?;
            }
        }
        Ok(())
    }

    /// A fingerprint of what the sweep computes (scenario text, overrides, points): shards and
    /// resumed runs must agree on it.
    pub fn fingerprint(&self, scenario_text: &str, points: &[Point]) -> String {
        let mut text = String::from(scenario_text);
        text.push('\0');
        text.push_str(&self.base_sets.join("\n"));
        text.push_str(&format!("\0bridge={}\0", self.bridge));
        for p in points {
            text.push_str(&self.sets(p).join("\n"));
            text.push('\0');
        }
        format!("{:016x}", fnv1a(text.as_bytes()))
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The distribution of a `[random]` entry; `refuse` makes the error of a reason.
fn parse_dist(t: &toml::Table, refuse: impl Fn(String) -> SpecError) -> Result<Dist, SpecError> {
    let num = |k: &str| match t.get(k) {
        Some(toml::Value::Float(f)) if f.is_finite() => Ok(*f),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(_) => Err(refuse(format!("`{k}` must be a finite number"))),
        None => Err(refuse(format!("missing `{k}`"))),
    };
    let only = |keys: &[&str]| match t.keys().find(|k| !keys.contains(&k.as_str())) {
        Some(k) => Err(refuse(format!(
            "unknown key `{k}` (expected {})",
            keys.join(", ")
        ))),
        None => Ok(()),
    };
    match t.get("dist").and_then(|d| d.as_str()) {
        Some("uniform") => {
            only(&["dist", "min", "max"])?;
            let (min, max) = (num("min")?, num("max")?);
            if min > max {
                return Err(refuse(format!("uniform: min {min} > max {max}")));
            }
            Ok(Dist::Uniform { min, max })
        }
        Some("normal") => {
            only(&["dist", "mean", "std"])?;
            let (mean, std) = (num("mean")?, num("std")?);
            if std < 0.0 {
                return Err(refuse(format!("normal: std {std} < 0")));
            }
            Ok(Dist::Normal { mean, std })
        }
        Some("choice") => {
            only(&["dist", "values"])?;
            match t.get("values") {
                Some(toml::Value::Array(a)) if !a.is_empty() => Ok(Dist::Choice(a.clone())),
                Some(toml::Value::Array(_)) => Err(refuse("choice: empty `values`".into())),
                _ => Err(refuse("choice: missing `values` (a list)".into())),
            }
        }
        Some(other) => Err(refuse(format!(
            "unknown distribution `{other}` (expected uniform, normal or choice)"
        ))),
        None => Err(refuse("missing `dist` (uniform, normal or choice)".into())),
    }
}

/// Flatten nested tables into dotted paths (`vehicle.m = [..]` and `"vehicle.m" = [..]` alike);
/// a table for which `is_leaf` holds is a value, not a level.
fn leaves<'a>(
    t: &'a toml::Table,
    prefix: &str,
    is_leaf: &dyn Fn(&toml::Table) -> bool,
) -> Vec<(String, &'a toml::Value)> {
    let mut out = vec![];
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) if !is_leaf(sub) => out.extend(leaves(sub, &path, is_leaf)),
            _ => out.push((path, v)),
        }
    }
    out
}

/// The dotted keys of the document in the order they are written (toml's tables are sorted).
fn key_order(text: &str) -> Vec<String> {
    let Ok(doc) = toml::de::DeTable::parse(text) else {
        return vec![];
    };
    let mut keys = vec![];
    walk_spans(doc.get_ref(), "", &mut keys);
    keys.sort_by_key(|(start, _)| *start);
    keys.into_iter().map(|(_, k)| k).collect()
}

fn walk_spans(t: &toml::de::DeTable<'_>, prefix: &str, out: &mut Vec<(usize, String)>) {
    for (k, v) in t.iter() {
        let path = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        out.push((k.span().start, path.clone()));
        if let toml::de::DeValue::Table(sub) = v.get_ref() {
            walk_spans(sub, &path, out);
        }
    }
}

/// A value as `--set` reads it back to the same value: floats keep a decimal point (`1.0`, not
/// the integer `1`), strings are quoted TOML strings.
pub fn set_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => float_toml(*f),
        other => other.to_string(),
    }
}

/// A value as a results.csv cell: floats in shortest round-trip form.
pub fn cell_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn float_toml(f: f64) -> String {
    let s = format!("{f}");
    if s.contains(['.', 'e', 'E']) || !f.is_finite() {
        s
    } else {
        format!("{s}.0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SweepSpec, SpecError> {
        SweepSpec::parse(text, Path::new("/d/s.toml"))
    }

    #[test]
    fn grid_is_the_cartesian_product_in_file_order() {
        let s = parse(
            "scenario = \"x.toml\"\n[grid]\n\"vehicle.m\" = [1.0, 2.0]\ninitial.phi = [0.1, 0.2, 0.3]\n",
        )
        .unwrap();
        assert_eq!(s.scenario, PathBuf::from("/d/x.toml"));
        assert_eq!(s.paths(), ["vehicle.m", "initial.phi"]);
        let pts = s.points();
        assert_eq!(pts.len(), 6);
        assert_eq!(
            s.sets(&pts[4]),
            ["vehicle.m=2.0".to_string(), "initial.phi=0.2".to_string()]
        );
    }

    #[test]
    fn random_draws_are_the_same_for_every_cell_and_in_range() {
        let s = parse(
            "scenario = \"/x.toml\"\n[grid]\na.b = [1, 2]\n[random]\nsamples = 3\nseed = 5\nc.d = { dist = \"uniform\", min = 0.5, max = 0.6 }\n",
        )
        .unwrap();
        let pts = s.points();
        assert_eq!(pts.len(), 6);
        for j in 0..3 {
            assert_eq!(pts[j].values[1], pts[3 + j].values[1]);
            let v = pts[j].values[1].as_float().unwrap();
            assert!((0.5..=0.6).contains(&v), "{v}");
        }
        assert_ne!(pts[0].values[1], pts[1].values[1]);
    }

    #[test]
    fn refusals_name_the_key() {
        let e = parse("scenario = \"x\"\n[grid]\n\"vehicle.m\" = []\n").unwrap_err();
        assert_eq!(e.key, "grid.vehicle.m");
        let e = parse("scenario = \"x\"\n[random]\nsamples = 2\n\"a.b\" = { dist = \"gamma\" }\n")
            .unwrap_err();
        assert_eq!(e.key, "random.a.b");
        assert!(e.why.contains("gamma"), "{e}");
        let e = parse("scenario = \"x\"\n[random]\nsamples = 2\n\"a.b\" = { dist = \"normal\", mean = 1, std = -1 }\n")
            .unwrap_err();
        assert!(e.why.contains("std"), "{e}");
        let e = parse("scenario = \"x\"\ngird = 1\n").unwrap_err();
        assert_eq!(e.key, "gird");
    }

    #[test]
    fn values_round_trip_through_set_and_cell() {
        assert_eq!(set_value(&toml::Value::Float(1.0)), "1.0");
        assert_eq!(
            set_value(&toml::Value::Float(0.1 + 0.2)),
            "0.30000000000000004"
        );
        assert_eq!(set_value(&toml::Value::String("P".into())), "\"P\"");
        assert_eq!(cell_value(&toml::Value::Float(1.0)), "1");
        let f = 0.123_456_789_012_345_67_f64;
        assert_eq!(
            cell_value(&toml::Value::Float(f)).parse::<f64>().unwrap(),
            f
        );
    }
}
