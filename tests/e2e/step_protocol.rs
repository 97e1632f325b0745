//! One step protocol: every scenario file gives the same plant mode sequence and the same plant
//! events (kind, t to 1e-9 s) in the in-process chain (`chain`) and through `dfav run` in
//! lockstep (the real processes on iceoryx2; report.json). The take-off and wall scenarios that
//! come in a P and a C variant run in both.

use crate::common::*;
use scenario::Scenario;

/// Agreement of the times (s): both sides compute the same floating-point operations.
const T_TOL: f64 = 1e-9;

/// The variants of `file` to compare: the file as is, and for the scenarios defined for both
/// vehicle variants, the other one (plant and controller together).
fn variants(file: &str, s: &Scenario) -> Vec<Vec<String>> {
    if s.link.is_on() || s.sensors.is_on() {
        // The in-process chain has neither the command link nor the sensors: such a file is
        // compared with them off (tests/e2e/imperfect_loop.rs flies it with them on).
        return vec![[
            "link.delay=0",
            "link.loss=0",
            "link.jitter={ dist = \"none\" }",
            "sensors.delay=0",
            "sensors.noise_scale=0",
        ]
        .map(String::from)
        .to_vec()];
    }
    let mut v = vec![Vec::new()];
    let both = ["to1-", "to2-", "w1.", "w3."]
        .iter()
        .any(|p| file.starts_with(p));
    let (plant, ctl) = (s.model.plant.variant(), s.model.controller.variant());
    if both && plant == ctl {
        let other = match plant {
            model::params::Variant::P => "C",
            model::params::Variant::C => "P",
        };
        v.push(vec![
            format!("model.plant={other}"),
            format!("model.controller={other}"),
        ]);
    }
    v
}

fn compare(file: &str) {
    let path = scenario(file);
    let base = Scenario::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    for sets in variants(file, &base) {
        let s = base
            .with_overrides(&sets)
            .unwrap_or_else(|e| panic!("{file} {sets:?}: {e}"));
        let inproc = chain::run(&s).unwrap_or_else(|e| panic!("{file} {sets:?}: {e}"));
        let tag = format!(
            "step_protocol_{}_{}",
            file.replace('.', "_"),
            sets.join("_")
        );
        let out = out_dir(&tag.replace(['=', '.'], "_"));
        let mut args = vec![path.clone()];
        args.extend(["--mode", "lockstep", "--no-bridge"].map(String::from));
        args.extend(sets.iter().map(|s| format!("--set={s}")));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let report = run_ok(&out, &args);
        let what = format!("{file} {sets:?}");

        let modes: Vec<(String, f64)> =
            report.modes.iter().map(|m| (m.mode.clone(), m.t)).collect();
        let names: Vec<&str> = modes.iter().map(|m| m.0.as_str()).collect();
        assert_eq!(names, inproc.mode_names(), "{what}: mode sequence");
        for ((m, t), (_, t_in)) in modes.iter().zip(&inproc.modes) {
            assert!((t - t_in).abs() <= T_TOL, "{what}: {m} at {t} vs {t_in}");
        }

        let events: Vec<(String, f64)> = report
            .events
            .iter()
            .filter(|e| e.source == "plant")
            .map(|e| (e.kind.clone(), e.t))
            .collect();
        let kinds: Vec<&str> = events.iter().map(|e| e.0.as_str()).collect();
        let kinds_in: Vec<&str> = inproc.plant_events.iter().map(|e| e.kind.name()).collect();
        assert_eq!(kinds, kinds_in, "{what}: plant events");
        for ((k, t), e) in events.iter().zip(&inproc.plant_events) {
            assert!(
                (t - e.t).abs() <= T_TOL,
                "{what}: event {k} at {t} vs {}",
                e.t
            );
        }
    }
}

/// Every file in scenarios/ has its test below.
#[test]
fn every_scenario_file_is_compared() {
    let mut files: Vec<String> = std::fs::read_dir(repo().join("scenarios"))
        .expect("scenarios/")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    assert_eq!(files, FILES, "a scenario file without its comparison below");
}

macro_rules! scenario_tests {
    ($($name:ident => $file:literal),* $(,)?) => {
        const FILES: &[&str] = &[$($file),*];
        $(#[test] fn $name() { compare($file); })*
    };
}

scenario_tests! {
    bench_profile => "bench-profile.toml",
    d1 => "d1.toml",
    hover_step => "hover-step.toml",
    mission => "mission.toml",
    to1_hybrid => "to1-hybrid.toml",
    to1_naive => "to1-naive.toml",
    to1_step => "to1-step.toml",
    to2_hybrid => "to2-hybrid.toml",
    to2_naive => "to2-naive.toml",
    to2_step => "to2-step.toml",
    w1_mismatch => "w1-mismatch.toml",
    w1 => "w1.toml",
    w2_paper_gains => "w2-paper-gains.toml",
    w2 => "w2.toml",
    w3 => "w3.toml",
}
