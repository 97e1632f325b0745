//! Scenario files: the TOML schema, its defaults (docs/model.md section 4), `--set` overrides by dotted
//! path, and validation with errors that name the file, the field and the reason: of the file
//! (parsing, [`ScenarioError`]) and of what it asks for ([`validate`], [`SettingError`]).

pub mod control;
pub mod imperfect;
pub mod validate;

pub use control::*;
pub use imperfect::{GuardFilter, Guards, Jitter, Link, Noise, Sensors, MEASURED_FIELDS};
pub use validate::*;

use model::params::{Guard, MotorModel, Params, Variant};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// A complete scenario. Every field has a default, so a file lists only what it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    /// Horizon in seconds of simulation time.
    pub duration: f64,
    pub sim: Sim,
    /// `[vehicle]`: every parameter of docs/model.md section 4.
    pub vehicle: Params,
    pub motor: Motor,
    pub model: ModelCfg,
    pub world: World,
    pub initial: Initial,
    pub watchdog: WatchdogCfg,
    pub report: ReportCfg,
    /// The command path's delay, jitter and loss (off by default).
    pub link: Link,
    /// What the seats see of the state: delay and noise (off by default).
    pub sensors: Sensors,
    /// How the stock supervisor's guards treat a measured pose (sized from `[sensors]`).
    pub guards: Guards,
    #[serde(rename = "phase")]
    pub phases: Vec<Phase>,
}

/// `[report]`: times at which report.json samples key figures (docs/model.md section 7 "marks").
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportCfg {
    /// Absolute times t_m: tracking errors and lambda_hat at t_m, max |errors| for t >= t_m.
    pub marks: Vec<f64>,
    /// Times after the wall contact t_c: max |errors| for t >= t_c + dt.
    pub contact_marks: Vec<f64>,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "unnamed".into(),
            description: String::new(),
            duration: 5.0,
            sim: Sim::default(),
            vehicle: Params::default(),
            motor: Motor::default(),
            model: ModelCfg::default(),
            world: World::default(),
            initial: Initial::default(),
            watchdog: WatchdogCfg::default(),
            report: ReportCfg::default(),
            link: Link::default(),
            sensors: Sensors::default(),
            guards: Guards::default(),
            phases: vec![],
        }
    }
}

/// Integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sim {
    /// Control rate in Hz (the step h = 1/rate).
    pub rate: f64,
    /// RK4 sub-steps per control period.
    pub substeps: u32,
    /// Plant modes that end the run when entered (for example "Fault", "SEP", "FF", "L").
    pub end_on: Vec<String>,
}

impl Default for Sim {
    fn default() -> Self {
        Sim {
            rate: 1000.0,
            substeps: 10,
            end_on: vec!["Fault".into(), "SING".into()],
        }
    }
}

/// `[motor]`: first-order motor of docs/model.md section 4 (`model = "first_order"`), or an
/// instantaneous thrust input (`model = "instant"`, the wall scenarios).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Motor {
    pub model: MotorKind,
    pub tau_up: f64,
    pub slew_up: f64,
    pub tau_down: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotorKind {
    Instant,
    FirstOrder,
}

impl Default for Motor {
    /// The nominal motor.
    fn default() -> Self {
        Motor {
            model: MotorKind::FirstOrder,
            tau_up: 0.06,
            slew_up: 80.0,
            tau_down: 0.06,
        }
    }
}

impl Motor {
    pub fn model(&self) -> MotorModel {
        match self.model {
            MotorKind::Instant => MotorModel::Instant,
            MotorKind::FirstOrder => MotorModel::FirstOrder {
                tau_up: self.tau_up,
                slew_up: self.slew_up,
                tau_down: self.tau_down,
            },
        }
    }
}

/// `[model]`: which variant the plant and the controller use, and which guard.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelCfg {
    pub plant: VariantName,
    pub controller: VariantName,
    pub guard: GuardName,
    /// Ground contact in ToL: "pinned" foot (8) or "sliding" foot (4).
    pub ground: GroundName,
}

impl Default for ModelCfg {
    fn default() -> Self {
        ModelCfg {
            plant: VariantName::C,
            controller: VariantName::C,
            guard: GuardName::Paper,
            ground: GroundName::Pinned,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum VariantName {
    P,
    C,
}

impl VariantName {
    pub fn variant(self) -> Variant {
        match self {
            VariantName::P => Variant::P,
            VariantName::C => Variant::C,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GuardName {
    Paper,
    #[serde(alias = "N")]
    Reaction,
}

impl GuardName {
    pub fn guard(self) -> Guard {
        match self {
            GuardName::Paper => Guard::Paper,
            GuardName::Reaction => Guard::Reaction,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundName {
    Pinned,
    Sliding,
}

/// `[world]`: the ground is z = 0; the wall, if any, is the plane x = wall_x on the +x side.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct World {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_x: Option<f64>,
}

/// `[initial]`: the initial mode and the coordinates natural to it.
/// - L / ToL: `alpha` (x of foot P1 on the ground), `phi` (rest angle; P2 on a bump if phi > 0);
/// - FF: x, z, phi, xd, zd, phid; or `foot_height` (height of P1 above the ground) instead of z;
/// - SS: beta, theta, betad, thetad (x, z, phi follow from the wall geometry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    pub mode: String,
    pub x: f64,
    pub z: f64,
    pub phi: f64,
    pub xd: f64,
    pub zd: f64,
    pub phid: f64,
    pub alpha: f64,
    pub beta: f64,
    pub theta: f64,
    pub betad: f64,
    pub thetad: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foot_height: Option<f64>,
    /// Initial actual thrust u_M (N).
    pub u_m: f64,
}

impl Default for Initial {
    fn default() -> Self {
        Initial {
            mode: "FF".into(),
            x: 0.0,
            z: 1.0,
            phi: 0.0,
            xd: 0.0,
            zd: 0.0,
            phid: 0.0,
            alpha: 0.0,
            beta: 0.0,
            theta: 0.0,
            betad: 0.0,
            thetad: 0.0,
            foot_height: None,
            u_m: 0.0,
        }
    }
}

/// A scenario error: where (file, field) and why, on one line.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    pub origin: String,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.origin, self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// Why `set_path` cannot set a dotted path (`--set`, a sweep's axis, an `extends` override).
#[derive(Clone, Debug, PartialEq)]
enum PathError {
    /// More than 16 parts.
    TooDeep(String),
    /// A key the tree does not have (and no optional key of the schema).
    UnknownField(String),
    /// A part after a list that is not an index.
    NotAnIndex { list: String, part: String },
    /// An index past the end of a list.
    OutOfRange {
        list: String,
        len: usize,
        index: usize,
    },
    /// A part after a value that is not a table or a list.
    NotATable(String),
}

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PathError::TooDeep(path) => write!(f, "{path}: path too deep"),
            PathError::UnknownField(walked) => write!(f, "unknown field `{walked}`"),
            PathError::NotAnIndex { list, part } => {
                write!(f, "`{list}` is a list: expected an index, got `{part}`")
            }
            PathError::OutOfRange { list, len, index } => write!(
                f,
                "`{list}` has {len} entries, index {index} is out of range"
            ),
            PathError::NotATable(path) => write!(f, "`{path}` is a value, not a table"),
        }
    }
}

impl std::error::Error for PathError {}

fn err(origin: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        origin: origin.to_string(),
        message: message.into(),
    }
}

/// One line of a toml error: "line L, column C: message".
fn toml_error_line(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before
                .rsplit('\n')
                .next()
                .map(|l| l.chars().count())
                .unwrap_or(0)
                + 1;
            format!("line {line}, column {col}: {msg}")
        }
        None => msg,
    }
}

impl Scenario {
    /// Parse a scenario from TOML text; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        // Parsing straight into the schema keeps the span of syntax and schema errors alike.
        toml::from_str(text).map_err(|e| err(origin, toml_error_line(text, &e)))
    }

    /// Load a scenario file. A file may start from another: `base = "FILE"` (relative to its
    /// own folder) loads that one, and this file's tables and keys then override it, table by
    /// table (a list, such as `[[phase]]`, replaces the base's whole).
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::load_from(path, 0)
    }

    fn load_from(path: &Path, depth: usize) -> Result<Scenario, ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(&origin, format!("cannot read scenario file: {e}")))?;
        let mut table: toml::Table =
            toml::from_str(&text).map_err(|e| err(&origin, toml_error_line(&text, &e)))?;
        let Some(base) = table.remove("base") else {
            return Scenario::from_toml(&text, &origin);
        };
        let base = base
            .as_str()
            .ok_or_else(|| err(&origin, "base: expected a file name (a string)"))?;
        if depth >= MAX_BASE_DEPTH {
            return Err(err(
                &origin,
                format!("base: more than {MAX_BASE_DEPTH} scenarios deep (a file that is its own base?)"),
            ));
        }
        let base_path = path.parent().unwrap_or(Path::new(".")).join(base);
        let below = Scenario::load_from(&base_path, depth + 1)?;
        let mut tree = toml::Value::try_from(&below).map_err(|e| err(&origin, e.to_string()))?;
        merge(&mut tree, toml::Value::Table(table));
        tree.try_into().map_err(|e: toml::de::Error| {
            err(
                &origin,
                format!(
                    "on top of base {}: {}",
                    base_path.display(),
                    e.message().trim().replace('\n', " ")
                ),
            )
        })
    }

    /// Serialize to TOML (the resolved scenario written into a run folder).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }

    /// Apply `--set a.b.c=value` overrides. The path must name a field of the schema; the value is
    /// parsed as TOML (number, bool, string, array, inline table) or taken as a bare string.
    pub fn with_overrides(&self, sets: &[String]) -> Result<Scenario, ScenarioError> {
        let mut current = self.clone();
        for set in sets {
            let origin = format!("--set {set}");
            let (path, raw) = set
                .split_once('=')
                .ok_or_else(|| err(&origin, "expected PATH=VALUE, for example vehicle.m=0.9"))?;
            let path = path.trim();
            if path.is_empty() {
                return Err(err(&origin, "empty path"));
            }
            let value = parse_value(raw.trim());
            let mut tree =
                toml::Value::try_from(&current).map_err(|e| err(&origin, e.to_string()))?;
            set_path(&mut tree, path, value).map_err(|m| err(&origin, m.to_string()))?;
            current = tree.try_into().map_err(|e: toml::de::Error| {
                err(
                    &origin,
                    format!("{path}: {}", e.message().trim().replace('\n', " ")),
                )
            })?;
        }
        Ok(current)
    }

    /// Model parameters of `[vehicle]`.
    pub fn params(&self) -> Params {
        self.vehicle
    }

    /// The stock supervisor's guard filter for this scenario's sensors and rate (`[guards]`,
    /// sized through the longer lever arm of the feet and the bumper).
    pub fn guard_filter(&self) -> GuardFilter {
        let p = self.params();
        let lever = p.foot_geom().l.max(p.bumper_geom().l);
        self.guards.resolve(&self.sensors, self.sim.rate, lever)
    }

    /// The control period h = 1 / rate.
    pub fn step(&self) -> f64 {
        1.0 / self.sim.rate
    }

    /// Number of control steps in the horizon.
    pub fn steps(&self) -> u64 {
        (self.duration * self.sim.rate).round() as u64
    }
}

/// How many `base` files a scenario may stand on.
const MAX_BASE_DEPTH: usize = 8;

/// `over` on top of `under`: tables merge key by key, anything else replaces.
fn merge(under: &mut toml::Value, over: toml::Value) {
    match (under, over) {
        (toml::Value::Table(u), toml::Value::Table(o)) => {
            for (key, value) in o {
                match u.get_mut(&key) {
                    Some(slot) => merge(slot, value),
                    None => {
                        u.insert(key, value);
                    }
                }
            }
        }
        (slot, value) => *slot = value,
    }
}

fn parse_value(raw: &str) -> toml::Value {
    let doc = format!("v = {raw}");
    match toml::from_str::<toml::Table>(&doc) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

/// Set `path` (dotted; array elements by index, `phase.1.law.kp`) in `tree`. Missing leaf keys are
/// inserted (the schema then accepts or rejects them); missing intermediate tables are errors.
fn set_path(tree: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), PathError> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.len() > 16 {
        return Err(PathError::TooDeep(path.to_string()));
    }
    let mut node = tree;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let walked = parts[..=i].join(".");
        // `phase` is written `[[phase]]` in files; accept both names.
        node = match node {
            toml::Value::Table(t) => {
                if last {
                    if !t.contains_key(*part) && !known_optional_key(&walked) {
                        return Err(PathError::UnknownField(walked));
                    }
                    t.insert(part.to_string(), value);
                    return Ok(());
                }
                t.get_mut(*part).ok_or(PathError::UnknownField(walked))?
            }
            toml::Value::Array(a) => {
                let idx: usize = part.parse().map_err(|_| PathError::NotAnIndex {
                    list: parts[..i].join("."),
                    part: part.to_string(),
                })?;
                let len = a.len();
                let slot = a.get_mut(idx).ok_or_else(|| PathError::OutOfRange {
                    list: parts[..i].join("."),
                    len,
                    index: idx,
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return Err(PathError::NotATable(parts[..i].join("."))),
        };
    }
    Ok(())
}

/// Optional keys that are absent from a serialized scenario when unset.
fn known_optional_key(path: &str) -> bool {
    let leaf = path.rsplit('.').next().unwrap_or(path);
    matches!(
        leaf,
        "wall_x"
            | "foot_height"
            | "time"
            | "mode"
            | "hold"
            | "x_ge"
            | "z_ge"
            | "z_le"
            | "rise"
            | "x0"
            | "z0"
            | "x_accel"
            | "z_accel"
            | "u_c"
            | "beta0"
            | "handover"
            | "contact_in"
            | "contact_out"
            | "confirm"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_roundtrip() {
        let s = Scenario::default();
        let back = Scenario::from_toml(&s.to_toml(), "t").unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn unknown_key_names_line() {
        let e = Scenario::from_toml("[vehicle]\nmass = 1.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().starts_with("f.toml: line 2"), "{e}");
        assert!(e.to_string().contains("mass"), "{e}");
    }

    #[test]
    fn set_overrides_nested_and_rejects_unknown() {
        let s = Scenario::default();
        let s2 = s
            .with_overrides(&["vehicle.foot.lateral=0.2".into(), "model.plant=P".into()])
            .unwrap();
        assert_eq!(s2.vehicle.foot.lateral, 0.2);
        assert_eq!(s2.model.plant, VariantName::P);
        let e = s.with_overrides(&["vehicle.mass=1".into()]).unwrap_err();
        assert!(e.to_string().contains("vehicle.mass"), "{e}");
        let e = s.with_overrides(&["vehicle.m=abc".into()]).unwrap_err();
        assert!(e.to_string().contains("vehicle.m"), "{e}");
    }

    #[test]
    fn fall_back_keys_are_validated_by_name() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/mission.toml"
        ))
        .unwrap();
        let s = Scenario::from_toml(&text, "mission.toml").unwrap();
        s.validate().unwrap();
        for (set, key) in [
            ("phase.0.law.fall_back.pivot_thrust=1.0", "pivot_thrust = 1"),
            ("phase.0.law.fall_back.pivot_thrust=0", "pivot_thrust = 0"),
            ("phase.0.law.fall_back.pivot=0.6", "pivot = 0.6"),
            ("phase.0.law.fall_back.pivot=-0.01", "pivot = -0.01"),
            ("phase.0.law.fall_back.rise_phid=0.2", "rise_phid = 0.2"),
        ] {
            let bad = s.with_overrides(&[set.into()]).unwrap();
            let e = bad.validate().unwrap_err().to_string();
            assert!(
                e.starts_with("phase `take-off`: law.fall_back.") && e.contains(key),
                "{set}: {e}"
            );
        }
        let e = s
            .with_overrides(&["phase.0.law.fall_back.pivot_thrust=abc".into()])
            .unwrap_err();
        assert!(e.to_string().contains("fall_back.pivot_thrust"), "{e}");
    }
}
