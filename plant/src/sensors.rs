//! The state path's model (`[sensors]`, docs/imperfect-loop.md): what the seats see of the
//! pose (x, z, φ and their rates). Each field is the true value of a sample `delay` old
//! (a whole number of steps, rounded up) plus its bias and a Gaussian draw, quantised.
//! Pure; the draw of field f at step k depends only on the seed, k, the answer index within
//! the step and f ([`crate::draws`]).

use crate::draws::Draws;
use std::collections::VecDeque;

/// One field's error model: std, bias, quantisation step (0: none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FieldNoise {
    pub std: f64,
    pub bias: f64,
    pub quantum: f64,
}

/// `[sensors]` resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorModel {
    /// The sample's age in steps.
    pub delay_steps: u64,
    pub seed: u64,
    /// In the pose's order: x, z, phi, xd, zd, phid.
    pub fields: [FieldNoise; 6],
}

const NOISE_STREAM: u64 = 0x4e4f_4953; // "NOIS"

/// The true poses of the last `delay_steps + 1` steps, and the model.
#[derive(Clone, Debug)]
pub struct Sensors {
    model: SensorModel,
    history: VecDeque<[f64; 6]>,
}

impl Sensors {
    pub fn new(model: SensorModel) -> Sensors {
        let capacity = model.delay_steps as usize + 1;
        Sensors {
            model,
            history: VecDeque::with_capacity(capacity),
        }
    }

    /// The measured pose of State k (`sub` = 0) or of its `sub`-th resample at a contact inside
    /// step k (then `pose` is the contact's). The sample is step k − delay_steps's (the first
    /// step's before there is one), or the contact pose itself without delay.
    pub fn measure(&mut self, k: u64, sub: u64, pose: [f64; 6]) -> [f64; 6] {
        if sub == 0 {
            if self.history.len() > self.model.delay_steps as usize {
                self.history.pop_front();
            }
            self.history.push_back(pose);
        }
        let sample = if self.model.delay_steps == 0 {
            pose
        } else {
            self.history[0]
        };
        let draws = Draws::new(self.model.seed, NOISE_STREAM);
        let mut out = sample;
        for (f, noise) in self.model.fields.iter().enumerate() {
            let mut v = sample[f] + noise.bias;
            if noise.std > 0.0 {
                v += noise.std * draws.normal(k, sub * 8 + f as u64);
            }
            if noise.quantum > 0.0 {
                v = (v / noise.quantum).round() * noise.quantum;
            }
            out[f] = v;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(delay_steps: u64) -> SensorModel {
        SensorModel {
            delay_steps,
            seed: 1,
            fields: [FieldNoise::default(); 6],
        }
    }

    #[test]
    fn a_delay_shows_an_older_sample() {
        let mut s = Sensors::new(model(2));
        let seen: Vec<f64> = (0..6).map(|k| s.measure(k, 0, [k as f64; 6])[0]).collect();
        assert_eq!(seen, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn noise_has_its_std_bias_and_quantum() {
        let mut m = model(0);
        m.fields[1] = FieldNoise {
            std: 0.01,
            bias: 0.5,
            quantum: 0.0,
        };
        m.fields[2] = FieldNoise {
            std: 0.0,
            bias: 0.0,
            quantum: 0.25,
        };
        let mut s = Sensors::new(m);
        let n = 50_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for k in 0..n {
            let y = s.measure(k, 0, [0.0, 1.0, 0.3, 0.0, 0.0, 0.0]);
            assert_eq!(y[0], 0.0, "a field without a model is exact");
            assert_eq!(y[2], 0.25);
            let e = y[1] - 1.5;
            sum += e;
            sq += e * e;
        }
        let mean = sum / n as f64;
        let std = (sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 5.0 * 0.01 / (n as f64).sqrt());
        assert!((std / 0.01 - 1.0).abs() < 0.02, "std {std}");
    }
}
