//! `Scenario::validate` (what `dfav run` and `dfav check` apply, building no process) accepts a
//! scenario exactly when the plant, the supervisor and the controller can be built from it: for
//! every scenario file, as it is and with each override below.

use scenario::Scenario;
use std::path::Path;

/// Overrides that break (or keep) what the constructors check. The launcher-only limits
/// (duration, rate, substeps ranges) are left alone: the constructors do not check them.
const OVERRIDES: &[&str] = &[
    "initial.mode=SEP",
    "initial.mode=Fault",
    "initial.mode=XX",
    "initial.mode=SS",
    "initial.mode=L",
    "initial.mode=ToL",
    "initial.mode=FF",
    "initial.z=0.0",
    "initial.z=0.12",
    "initial.z=0.2",
    "initial.phi=0.6",
    "initial.foot_height=-0.01",
    "initial.foot_height=0.0",
    "initial.x=10.0",
    "initial.u_m=nan",
    "initial.u_m=inf",
    "world.wall_x=0.05",
    "world.wall_x=0.5",
    "sim.end_on=[\"Q\"]",
    "sim.end_on=[\"SEP\", \"sep\"]",
    "vehicle.m=-1",
    "vehicle.J=0",
    "vehicle.u_M_max=nan",
    "motor.model=\"first_order\"",
    "motor.tau_up=-1",
    "motor.slew_up=0",
    "watchdog.hold_ms=-1",
    "watchdog.failsafe_ms=10",
    "watchdog.failsafe_ms=0",
    "phase.0.until.mode=\"XX\"",
    "phase.0.until.mode=\"SS\"",
];

/// Can the three processes' libraries be built from `s`? The error of the first that cannot.
fn constructors(s: &Scenario) -> Result<(), Box<dyn std::error::Error>> {
    let config = plant::setup::plant_config(s)?;
    let initial = plant::setup::initial_state(s)?;
    plant::HybridPlant::new(config, initial)?;
    plant::watchdog::Watchdog::new(s.watchdog_limits(), s.sim.rate)?;
    supervisor::Supervisor::new(s)?;
    controller::Controller::new(s)?;
    Ok(())
}

fn scenario_files() -> Vec<(String, Scenario)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "scenario files missing: {files:?}");
    files
        .into_iter()
        .map(|p| {
            let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
            (p.display().to_string(), s)
        })
        .collect()
}

#[test]
fn validate_accepts_exactly_what_the_constructors_accept() {
    let (mut accepted, mut refused) = (0, 0);
    for (file, base) in scenario_files() {
        let mut cases = vec![("as is".to_string(), base.clone())];
        for set in OVERRIDES {
            // An override the schema refuses (a phase that does not exist) is no case.
            if let Ok(s) = base.with_overrides(&[set.to_string()]) {
                cases.push((set.to_string(), s));
            }
        }
        for (what, s) in cases {
            let by_rule = s.validate();
            let by_build = constructors(&s);
            assert_eq!(
                by_rule.is_ok(),
                by_build.is_ok(),
                "{file} with {what}: validate says {by_rule:?}, the constructors {by_build:?}"
            );
            if by_rule.is_ok() {
                accepted += 1;
            } else {
                refused += 1;
            }
        }
    }
    // Both verdicts occur, many times: the comparison is not vacuous.
    assert!(
        accepted >= 100 && refused >= 150,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn every_scenario_file_is_valid() {
    for (file, s) in scenario_files() {
        if let Err(e) = s.validate() {
            panic!("{file}: {e}");
        }
    }
}

#[test]
fn errors_name_the_field() {
    let s = Scenario::default();
    let bad = |set: &str| {
        s.with_overrides(&[set.to_string()])
            .expect("override applies")
            .validate()
            .expect_err("refused")
            .to_string()
    };
    assert_eq!(
        bad("initial.mode=SEP"),
        "initial.mode: a run cannot start in SEP"
    );
    assert_eq!(bad("duration=0"), "duration: 0 s is not in ]0, 86400]");
    assert_eq!(
        bad("sim.substeps=0"),
        "sim.substeps: 0 is not in [1, 10000]"
    );
    assert!(bad("initial.z=0.0").starts_with("initial: FF pose violates Touchdown(P1)"));
    assert!(bad("world.wall_x=0.05").starts_with("initial: FF pose violates Impact"));
    assert_eq!(
        bad("initial.mode=SS"),
        "initial: initial mode SS needs world.wall_x"
    );
    assert_eq!(
        bad("watchdog.failsafe_ms=10"),
        "watchdog.failsafe_ms (10) is shorter than watchdog.hold_ms (50): the failsafe would fly before the hold ends"
    );
}
