//! One plant control step: `HybridPlant::step` over h = 1 ms with the scenario's 10 RK4 sub-steps
//! (guards checked after each sub-step, events located by bisection), in free flight, on the
//! ground pivot and in wall contact; and with 1 sub-step (one RK4 step plus its guard checks).
//! `cargo bench -p plant` (release, many samples, p50/p99).

#[path = "../../model/benches/common/mod.rs"]
mod common;

use plant::{setup, HybridPlant};
use scenario::Scenario;
use std::path::PathBuf;

fn plant_of(file: &str, substeps: Option<u32>) -> (HybridPlant, f64, f64) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(file);
    let mut s = Scenario::load(&path).expect("scenario loads");
    if let Some(n) = substeps {
        s.sim.substeps = n;
    }
    let cfg = setup::plant_config(&s).expect("plant config");
    let init = setup::initial_state(&s).expect("initial state");
    let p = HybridPlant::new(cfg, init).expect("plant");
    (p, 1.0 / s.sim.rate, s.vehicle.m * 9.81)
}

fn main() {
    common::header();
    for (label, file, substeps, u_scale, u_f) in [
        (
            "plant step h=1ms, 10 sub-steps, FF (hover-step)",
            "hover-step.toml",
            None,
            1.0,
            0.0,
        ),
        (
            "plant step h=1ms, 1 sub-step, FF (one RK4 + guards)",
            "hover-step.toml",
            Some(1),
            1.0,
            0.0,
        ),
        (
            "plant step h=1ms, 10 sub-steps, SS wall (w1)",
            "w1.toml",
            None,
            1.3,
            0.0,
        ),
        (
            "plant step h=1ms, 10 sub-steps, L/ToL ground (to1)",
            "to1-hybrid.toml",
            None,
            0.6,
            0.05,
        ),
    ] {
        let (start, h, weight) = plant_of(file, substeps);
        let mut plant = start.clone();
        let mut k = 0u32;
        let u_c = u_scale * weight;
        common::bench(
            label,
            10,
            &mut plant,
            // Restart from the initial state every 100 steps so the mode stays the same.
            |p| {
                k += 1;
                if k.is_multiple_of(10) {
                    *p = start.clone();
                }
            },
            |p| {
                p.step(std::hint::black_box(u_c), std::hint::black_box(u_f), h);
            },
        );
        let mut p = start.clone();
        for _ in 0..100 {
            p.step(u_c, u_f, h);
        }
        println!("    (mode after 100 steps: {:?})", p.mode());
    }
}
