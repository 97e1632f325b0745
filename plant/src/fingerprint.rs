//! The physics fingerprint: a 64-bit hash of what the plant integrates on fixed inputs, over
//! runs that go through every mode and contact (a drop landing FF → ToL → L, a thrust-step
//! take-off L → ToL → FF, a set-stand slide in SS and a flight into the wall FF → SS). Two
//! builds with the same fingerprint integrate those runs to the same bits; a change to the
//! model, the integrator, the contact rules or a default that reaches them changes it.
//! `dfav run` writes it into report.json and `dfav replay` refuses a run recorded by a
//! physics with another one. Pure: no I/O, no time source.

use crate::step_protocol::{advance, Inputs};
use crate::{setup, HybridPlant};
use model::signals::{PlantMode, PlantOutput};
use scenario::Scenario;

/// FNV-1a, 64 bits: a checksum for change detection (not a cryptographic digest).
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    pub fn bytes(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    pub fn f64(&mut self, v: f64) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
    pub fn finish(self) -> u64 {
        self.0
    }
}

/// The runs the fingerprint integrates: a scenario, what overrides it, the inputs over time.
struct Exercise {
    scenario: &'static str,
    sets: &'static [&'static str],
    steps: u32,
    /// (u_c as a multiple of m g, u_F) at step k of `steps`.
    inputs: fn(u32) -> (f64, f64),
}

const EXERCISES: [Exercise; 4] = [
    Exercise {
        scenario: include_str!("../../scenarios/d1.toml"),
        sets: &[],
        steps: 1500,
        inputs: |_| (0.0, 0.0),
    },
    Exercise {
        scenario: include_str!("../../scenarios/to1-step.toml"),
        sets: &[],
        steps: 1500,
        inputs: |_| (1.3, 0.0),
    },
    Exercise {
        scenario: include_str!("../../scenarios/w1.toml"),
        sets: &[],
        steps: 1500,
        inputs: |k| (1.05, 0.05 * (f64::from(k) * 0.004).sin()),
    },
    Exercise {
        scenario: include_str!("../../scenarios/d1.toml"),
        sets: &[
            "sim.end_on=[\"Fault\",\"SING\"]",
            "initial.phi=0.0",
            "initial.xd=0.8",
            "initial.foot_height=0.5",
        ],
        steps: 1500,
        inputs: |k| (if k < 700 { 1.0 } else { 0.9 }, -0.1),
    },
];

fn hash_output(h: &mut Fnv1a, o: &PlantOutput) {
    h.bytes(&[o.mode as u8, o.pivot as u8]);
    for v in [
        o.t,
        o.pose.x,
        o.pose.z,
        o.pose.phi,
        o.pose.xd,
        o.pose.zd,
        o.pose.phid,
        o.alpha,
        o.alphad,
        o.beta,
        o.betad,
        o.theta,
        o.thetad,
        o.u_m,
        o.u_m_cmd,
        o.u_f,
        o.f_x,
        o.f_z,
        o.n_wall,
        o.n_ground,
    ] {
        h.f64(v);
    }
    h.bytes(&o.n_events.to_le_bytes());
}

/// The fingerprint of this build's physics (a few milliseconds).
pub fn physics_fingerprint() -> u64 {
    let mut h = Fnv1a::default();
    for (i, e) in EXERCISES.iter().enumerate() {
        h.bytes(&(i as u64).to_le_bytes());
        let outcome = exercise(e, &mut h);
        // A setup the build refuses is part of its behaviour too.
        if let Err(why) = outcome {
            h.bytes(why.to_string().as_bytes());
        }
    }
    h.finish()
}

/// Why an exercise could not be set up (its message is hashed: a refusal is behaviour too).
#[derive(Debug)]
enum Refused {
    Scenario(scenario::ScenarioError),
    Setting(scenario::SettingError),
    Plant(crate::InitError),
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refused::Scenario(e) => write!(f, "{e}"),
            Refused::Setting(e) => write!(f, "{e}"),
            Refused::Plant(e) => write!(f, "{e}"),
        }
    }
}

fn exercise(e: &Exercise, h: &mut Fnv1a) -> Result<(), Refused> {
    let s = Scenario::from_toml(e.scenario, "fingerprint")
        .and_then(|s| {
            let sets: Vec<String> = e.sets.iter().map(|s| s.to_string()).collect();
            s.with_overrides(&sets)
        })
        .map_err(Refused::Scenario)?;
    let config = setup::plant_config(&s).map_err(Refused::Setting)?;
    let mg = s.params().m * s.params().g;
    let initial = setup::initial_state(&s).map_err(Refused::Setting)?;
    let mut plant = HybridPlant::new(config, initial).map_err(Refused::Plant)?;
    let h_step = 1.0 / s.sim.rate;
    for k in 0..e.steps {
        let (kappa, u_f) = (e.inputs)(k);
        let inputs = Inputs::new(kappa * mg, u_f);
        let Ok(()) = advance(&mut plant, inputs, h_step, |at| {
            hash_output(h, at);
            Ok::<_, std::convert::Infallible>(inputs)
        });
        let out = plant.output();
        hash_output(h, &out);
        if plant.violation().is_some() || matches!(out.mode, PlantMode::Fault | PlantMode::SING) {
            break;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fingerprint_is_a_function_of_the_build() {
        assert_eq!(physics_fingerprint(), physics_fingerprint());
    }

    #[test]
    fn the_exercises_reach_every_contact_mode() {
        let mut seen = vec![];
        for e in &EXERCISES {
            let s = Scenario::from_toml(e.scenario, "t")
                .unwrap()
                .with_overrides(&e.sets.iter().map(|s| s.to_string()).collect::<Vec<_>>())
                .unwrap();
            let mg = s.params().m * s.params().g;
            let mut plant = HybridPlant::new(
                setup::plant_config(&s).unwrap(),
                setup::initial_state(&s).unwrap(),
            )
            .unwrap();
            for k in 0..e.steps {
                let (kappa, u_f) = (e.inputs)(k);
                plant.step(kappa * mg, u_f, 1.0 / s.sim.rate);
                let m = plant.output().mode;
                if !seen.contains(&m) {
                    seen.push(m);
                }
            }
        }
        for m in [PlantMode::L, PlantMode::ToL, PlantMode::FF, PlantMode::SS] {
            assert!(seen.contains(&m), "{m:?} never reached: {seen:?}");
        }
    }

    #[test]
    fn fnv1a_matches_its_reference_values() {
        let mut h = Fnv1a::default();
        h.bytes(b"a");
        assert_eq!(h.finish(), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(Fnv1a::default().finish(), 0xcbf2_9ce4_8422_2325);
    }
}
