//! The imperfect loop: `[link]` (the command path from the controller to the plant's actuators)
//! and `[sensors]` (the state path from the plant to the seats), both off by default
//! (docs/imperfect-loop.md). This module holds their schema and their rules; the models that
//! draw from them are the plant's (`plant::link`, `plant::sensors`).

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// `[link]`: delay, jitter and loss of every Command on its way to the actuators, from `seed`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Link {
    /// Fixed delay (s) added to every Command.
    pub delay: f64,
    /// The random part of the delay, drawn per Command and added to `delay`.
    pub jitter: Jitter,
    /// Probability in [0, 1] that a Command never arrives.
    pub loss: f64,
    /// Seed of the draws (the draw of Command k depends only on the seed and k).
    pub seed: u64,
}

impl Default for Link {
    fn default() -> Self {
        Link {
            delay: 0.0,
            jitter: Jitter::None,
            loss: 0.0,
            seed: 1,
        }
    }
}

impl Link {
    /// Does the link change anything? (Off: every Command takes effect at t_k, as without it.)
    pub fn is_on(&self) -> bool {
        self.delay != 0.0 || self.loss != 0.0 || self.jitter != Jitter::None
    }
}

/// `link.jitter`: the distribution of the random part of a Command's delay (s, ≥ 0).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "lowercase", deny_unknown_fields)]
pub enum Jitter {
    /// No jitter.
    #[default]
    None,
    /// Uniform on [low, high].
    Uniform { low: f64, high: f64 },
    /// |N(0, std²)| truncated at 0: a draw below 0 is drawn again.
    Normal { std: f64 },
    /// The closed-loop latencies (timing.csv `loop_us`) that the realtime run in folder `run`
    /// recorded, drawn with equal weight.
    Measured { run: PathBuf },
}

/// `[sensors]`: what the seats see of the plant's state. Each measured field is
/// `quantise(true value of the sample `delay` old + bias + N(0, std²))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensors {
    /// Age (s) of the sample the seats see; a whole number of control steps is used, rounded
    /// up (docs/imperfect-loop.md).
    pub delay: f64,
    /// Seed of the noise draws (the draw of field f at step k depends only on the seed, k, f).
    pub seed: u64,
    /// Multiplies every field's std (one knob for a sweep over the noise level).
    pub noise_scale: f64,
    pub x: Noise,
    pub z: Noise,
    pub phi: Noise,
    pub xd: Noise,
    pub zd: Noise,
    pub phid: Noise,
}

impl Default for Sensors {
    fn default() -> Self {
        Sensors {
            delay: 0.0,
            seed: 1,
            noise_scale: 1.0,
            x: Noise::default(),
            z: Noise::default(),
            phi: Noise::default(),
            xd: Noise::default(),
            zd: Noise::default(),
            phid: Noise::default(),
        }
    }
}

/// The measurable fields, in the order of the State's pose (x, z, phi, xd, zd, phid): what a
/// vehicle's motion capture and IMU give. The seats read nothing else of the State but the
/// time and the thrust (docs/imperfect-loop.md says why the rest is not measured).
pub const MEASURED_FIELDS: [&str; 6] = ["x", "z", "phi", "xd", "zd", "phid"];

/// One measured field's error model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Noise {
    /// Standard deviation of the white Gaussian noise (SI unit of the field).
    pub std: f64,
    /// Constant offset.
    pub bias: f64,
    /// Quantisation step (0: none): the measurement is rounded to a multiple of it.
    pub quantum: f64,
}

impl Noise {
    pub fn is_on(&self) -> bool {
        self.std != 0.0 || self.bias != 0.0 || self.quantum != 0.0
    }
}

impl Sensors {
    /// The fields' models in the pose's order ([`MEASURED_FIELDS`]), stds scaled by
    /// `noise_scale`.
    pub fn fields(&self) -> [Noise; 6] {
        [self.x, self.z, self.phi, self.xd, self.zd, self.phid].map(|n| Noise {
            std: n.std * self.noise_scale,
            ..n
        })
    }

    /// `delay` in steps at `rate`: rounded up (a sample is taken at each step), with a
    /// microstep's slack so that a delay of a whole number of steps is that number.
    pub fn delay_steps(&self, rate: f64) -> u64 {
        ((self.delay * rate) - 1e-6).ceil().max(0.0) as u64
    }

    /// The fields whose measurement differs from the truth (all of them with a delay), by
    /// index into [`MEASURED_FIELDS`].
    pub fn measured(&self) -> Vec<usize> {
        (0..6)
            .filter(|&i| self.delay != 0.0 || self.fields()[i].is_on())
            .collect()
    }

    /// Does what the seats see differ from the truth?
    pub fn is_on(&self) -> bool {
        self.delay != 0.0 || self.fields().iter().any(Noise::is_on)
    }
}

/// `[guards]`: how the stock supervisor's guards treat a measured (noisy) pose. The paper's
/// guards assume the exact state: a point touches a surface when it is within 1e-9 m of it, and
/// a mode holds from the first State that shows it. On measurements that chatter. Each key left
/// out is sized from `[sensors]` (docs/imperfect-loop.md, "The supervisor's guards"); with exact
/// sensors every one is the paper's.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Guards {
    /// A point not touching a surface touches it once within this distance (m) for `confirm`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_in: Option<f64>,
    /// A point touching a surface leaves it once farther than this (m; ≥ contact_in) for
    /// `confirm`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_out: Option<f64>,
    /// A contact, and a new estimated mode, is taken once it held this long (s; 0: at once).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub confirm: Option<f64>,
}

/// The paper's contact tolerance (m): a point this close to a surface touches it.
pub const PAPER_CONTACT_TOL: f64 = 1e-9;

/// `[guards]` resolved: distances in m, confirmation in steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardFilter {
    pub contact_in: f64,
    pub contact_out: f64,
    pub confirm_steps: u32,
}

impl Guards {
    /// The filter for `sensors` at `rate`, with a contact point `lever` m from the centre of
    /// mass at most. Sized from the sensors: σ, the std of a contact point's measured position
    /// (the larger of x's and z's with φ's through the lever), and the offset its bias and
    /// quantisation give: contact_in = offset + 0.5 σ, contact_out = offset + 2 σ, confirm =
    /// 5 ms when σ > 0 (docs/imperfect-loop.md works out the false-contact odds).
    pub fn resolve(&self, sensors: &Sensors, rate: f64, lever: f64) -> GuardFilter {
        let [x, z, phi, ..] = sensors.fields();
        let sigma = (x.std.max(z.std).powi(2) + (lever * phi.std).powi(2)).sqrt();
        let offset = x.bias.abs().max(z.bias.abs())
            + lever * phi.bias.abs()
            + 0.5 * x.quantum.max(z.quantum)
            + 0.5 * lever * phi.quantum;
        let measured = sigma > 0.0 || offset > 0.0;
        let auto_in = if measured {
            offset + 0.5 * sigma
        } else {
            PAPER_CONTACT_TOL
        };
        let contact_in = self.contact_in.unwrap_or(auto_in.max(PAPER_CONTACT_TOL));
        let auto_out = if measured {
            offset + 2.0 * sigma
        } else {
            contact_in
        };
        let contact_out = self.contact_out.unwrap_or(auto_out.max(contact_in));
        let confirm = self.confirm.unwrap_or(if measured { 0.005 } else { 0.0 });
        GuardFilter {
            contact_in,
            contact_out,
            confirm_steps: (confirm * rate - 1e-6).ceil().max(0.0) as u32,
        }
    }

    pub fn validate(&self) -> Result<(), ImperfectError> {
        if let Some(v) = self.contact_in {
            check(
                "guards.contact_in",
                v,
                v > 0.0 && v <= 1.0,
                "a distance in ]0, 1] m",
            )?;
        }
        if let Some(v) = self.contact_out {
            check(
                "guards.contact_out",
                v,
                v > 0.0 && v <= 1.0,
                "a distance in ]0, 1] m",
            )?;
            if let Some(i) = self.contact_in {
                check(
                    "guards.contact_out",
                    v,
                    v >= i,
                    "at least guards.contact_in",
                )?;
            }
        }
        if let Some(v) = self.confirm {
            check_duration("guards.confirm", v)?;
        }
        Ok(())
    }
}

/// Why `[link]` or `[sensors]` cannot be used: the key and the reason.
#[derive(Clone, Debug, PartialEq)]
pub enum ImperfectError {
    /// A duration, probability or std out of its range: key, value, range.
    Range {
        key: String,
        value: f64,
        range: &'static str,
    },
    /// `link.jitter.dist = "measured"`: the folder has no usable timing data.
    Measured { key: String, why: String },
}

impl fmt::Display for ImperfectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImperfectError::Range { key, value, range } => {
                write!(f, "{key}: {value} is not {range}")
            }
            ImperfectError::Measured { key, why } => write!(f, "{key}: {why}"),
        }
    }
}

impl std::error::Error for ImperfectError {}

/// The longest delay (s) a link or a sensor may have: a minute.
const MAX_DELAY: f64 = 60.0;

fn check(key: &str, value: f64, ok: bool, range: &'static str) -> Result<(), ImperfectError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ImperfectError::Range {
            key: key.to_string(),
            value,
            range,
        })
    }
}

fn check_duration(key: &str, value: f64) -> Result<(), ImperfectError> {
    check(
        key,
        value,
        (0.0..=MAX_DELAY).contains(&value),
        "a duration in [0, 60] s",
    )
}

impl Link {
    /// The actuation delay a controller may lead by: the fixed delay and the jitter's upper
    /// end (`high`; 2 std for a normal; the 95th percentile of a measured run, 0 if unreadable).
    pub fn actuation_lead(&self) -> f64 {
        let jitter = match &self.jitter {
            Jitter::None => 0.0,
            Jitter::Uniform { high, .. } => *high,
            Jitter::Normal { std } => 2.0 * std,
            Jitter::Measured { run } => measured_latencies(run)
                .map(|mut v| {
                    v.sort_unstable();
                    v[(v.len() * 95 / 100).min(v.len() - 1)] as f64 * 1e-9
                })
                .unwrap_or(0.0),
        };
        self.delay + jitter
    }

    /// The link's rules (a `measured` jitter is also read: see [`measured_latencies`]).
    pub fn validate(&self) -> Result<(), ImperfectError> {
        check_duration("link.delay", self.delay)?;
        check(
            "link.loss",
            self.loss,
            (0.0..=1.0).contains(&self.loss),
            "a probability in [0, 1]",
        )?;
        match &self.jitter {
            Jitter::None => {}
            Jitter::Uniform { low, high } => {
                check_duration("link.jitter.low", *low)?;
                check_duration("link.jitter.high", *high)?;
                check(
                    "link.jitter.high",
                    *high,
                    high >= low,
                    "at least link.jitter.low",
                )?;
            }
            Jitter::Normal { std } => check_duration("link.jitter.std", *std)?,
            Jitter::Measured { run } => {
                measured_latencies(run)?;
            }
        }
        Ok(())
    }
}

impl Sensors {
    pub fn validate(&self) -> Result<(), ImperfectError> {
        check_duration("sensors.delay", self.delay)?;
        check(
            "sensors.noise_scale",
            self.noise_scale,
            self.noise_scale >= 0.0,
            "a factor >= 0",
        )?;
        for (name, noise) in MEASURED_FIELDS.iter().zip(self.fields()) {
            let key = |k: &str| format!("sensors.{name}.{k}");
            check(&key("std"), noise.std, noise.std >= 0.0, "a std >= 0")?;
            check(&key("bias"), noise.bias, true, "finite")?;
            check(
                &key("quantum"),
                noise.quantum,
                noise.quantum >= 0.0,
                "a step >= 0 (0: none)",
            )?;
        }
        Ok(())
    }
}

/// The closed-loop latencies (ns) that the realtime run in `dir` recorded (timing.csv
/// `loop_us`, the steps that measured one), for `link.jitter = { dist = "measured" }`.
pub fn measured_latencies(dir: &Path) -> Result<Vec<u64>, ImperfectError> {
    let key = "link.jitter.run";
    let fail = |why: String| ImperfectError::Measured {
        key: key.to_string(),
        why,
    };
    let path = dir.join("timing.csv");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| fail(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    let column = header
        .split(',')
        .position(|c| c == "loop_us")
        .ok_or_else(|| fail(format!("{}: no column `loop_us`", path.display())))?;
    let mut samples = Vec::new();
    for (i, line) in lines.enumerate() {
        let cell = line.split(',').nth(column).unwrap_or("");
        if cell.is_empty() {
            continue;
        }
        let us: f64 = cell.parse().map_err(|_| {
            fail(format!(
                "{} line {}: loop_us `{cell}` is not a number",
                path.display(),
                i + 2
            ))
        })?;
        if !(us.is_finite() && us >= 0.0) {
            return Err(fail(format!(
                "{} line {}: loop_us {us} is not a latency",
                path.display(),
                i + 2
            )));
        }
        samples.push((us * 1e3).round() as u64);
    }
    if samples.is_empty() {
        return Err(fail(format!(
            "{} has no measured closed-loop latency (a lockstep run measures none: record one with --mode realtime)",
            path.display()
        )));
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_by_default() {
        assert!(!Link::default().is_on());
        assert!(!Sensors::default().is_on());
    }

    #[test]
    fn bad_values_name_their_key() {
        let link = Link {
            loss: 1.5,
            ..Link::default()
        };
        assert_eq!(
            link.validate().unwrap_err().to_string(),
            "link.loss: 1.5 is not a probability in [0, 1]"
        );
        let link = Link {
            delay: -0.001,
            ..Link::default()
        };
        assert!(link
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("link.delay: -0.001"));
        let mut sensors = Sensors::default();
        sensors.phid.std = -1.0;
        assert_eq!(
            sensors.validate().unwrap_err().to_string(),
            "sensors.phid.std: -1 is not a std >= 0"
        );
    }

    #[test]
    fn a_measured_folder_without_timing_is_refused() {
        let dir = std::env::temp_dir().join(format!("dfav-measured-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let link = Link {
            jitter: Jitter::Measured { run: dir.clone() },
            ..Link::default()
        };
        assert!(link
            .validate()
            .unwrap_err()
            .to_string()
            .contains("cannot read"));
        std::fs::write(dir.join("timing.csv"), "seq,t,loop_us\n0,0,\n1,0.001,\n").unwrap();
        assert!(link
            .validate()
            .unwrap_err()
            .to_string()
            .contains("no measured closed-loop latency"));
        std::fs::write(
            dir.join("timing.csv"),
            "seq,t,loop_us\n0,0,120.5\n1,0.001,\n",
        )
        .unwrap();
        assert_eq!(measured_latencies(&dir).unwrap(), vec![120_500]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
