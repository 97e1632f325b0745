//! The typed errors of `Supervisor::new` and `Controller::new`: which variant a bad scenario
//! gives, and the message it prints (the processes print it as is).

use controller::{Controller, ControllerError};
use model::params::ParamError;
use supervisor::{Supervisor, SupervisorError};

#[test]
fn an_unknown_trigger_mode_names_the_phase_and_the_mode() {
    let mut s = crate::common::load("hover-step", &[]);
    let phase = s.phases[0].name.clone();
    s.phases[0].until.mode = Some("XX".into());
    let e = Supervisor::new(&s).unwrap_err();
    assert_eq!(
        e,
        SupervisorError::UnknownMode {
            phase: phase.clone(),
            mode: "XX".into()
        }
    );
    assert_eq!(
        e.to_string(),
        format!("phase `{phase}`: until.mode `XX` is not a mode (L, ToL, FF, SS)")
    );
    assert!(std::error::Error::source(&e).is_none());
    // The controller does not read triggers.
    assert!(Controller::new(&s).is_ok());
}

#[test]
fn an_invalid_parameter_set_is_the_same_param_error_in_both() {
    let mut s = crate::common::load("hover-step", &[]);
    s.vehicle.m = -1.0;
    let expected = ParamError::new("vehicle.m", "-1 must be finite and > 0".into());
    let sup = Supervisor::new(&s).unwrap_err();
    let ctl = Controller::new(&s).unwrap_err();
    assert_eq!(sup, SupervisorError::Params(expected.clone()));
    assert_eq!(ctl, ControllerError::Params(expected));
    assert_eq!(sup.to_string(), "vehicle.m: -1 must be finite and > 0");
    assert_eq!(ctl.to_string(), sup.to_string());
    assert!(std::error::Error::source(&ctl).is_some());
}

#[test]
fn the_shipped_scenarios_build_both() {
    for name in ["hover-step", "mission", "w1", "to1-hybrid"] {
        let s = crate::common::load(name, &[]);
        Supervisor::new(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        Controller::new(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
