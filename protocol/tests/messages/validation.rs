//! The input hygiene of each message: what a receiver refuses, and why.

use model::signals::{Actuation, Decision, Law, PlantMode, PlantOutput};
use protocol::{CommandMsg, Invalid, ModeMsg, StateMsg, PROTOCOL_VERSION};

fn state() -> StateMsg {
    StateMsg::from_output(
        7,
        1_000,
        &PlantOutput {
            t: 0.25,
            mode: PlantMode::SS,
            ..PlantOutput::default()
        },
    )
}

fn mode() -> ModeMsg {
    ModeMsg::from_decision(7, 1_000, 1_100, 1_200, &Decision::default())
}

fn command(u_m: f64, u_f: f64) -> CommandMsg {
    let a = Actuation {
        u_m_cmd: u_m,
        u_f,
        law: Law::FreeFlight,
        ..Actuation::default()
    };
    CommandMsg::from_actuation(7, &mode(), 1_300, 1_400, &a)
}

#[test]
fn a_state_round_trips_and_validates() {
    let s = state();
    assert_eq!(s.header.protocol, PROTOCOL_VERSION);
    assert_eq!(s.header.seq, 7);
    assert_eq!(s.output().mode, PlantMode::SS);
    assert_eq!(s.output().t, 0.25);
    assert_eq!(s.validate(), Ok(()));
}

#[test]
fn states_refused() {
    let mut s = state();
    s.header.protocol = PROTOCOL_VERSION + 1;
    assert_eq!(s.validate(), Err(Invalid::ProtocolVersion));
    let mut s = state();
    s.mode = 99;
    assert_eq!(s.validate(), Err(Invalid::UnknownMode));
    let mut s = state();
    s.pose[2] = f64::NAN;
    assert_eq!(s.validate(), Err(Invalid::NonFinite));
    let mut s = state();
    s.n_wall = f64::INFINITY;
    assert_eq!(
        s.validate().map_err(|e| e.to_string()),
        Err("non-finite value".into())
    );
}

#[test]
fn modes_refused() {
    assert_eq!(mode().validate(), Ok(()));
    let mut m = mode();
    m.law = 1000;
    assert_eq!(m.validate(), Err(Invalid::UnknownLaw));
    let mut m = mode();
    m.est_mode = 1000;
    assert_eq!(m.validate(), Err(Invalid::UnknownMode));
    let mut m = mode();
    m.reference[15] = f64::NAN;
    assert_eq!(m.validate(), Err(Invalid::NonFinite));
}

#[test]
fn commands_within_the_bounds_only() {
    let (u_m_max, u_f_max) = (20.0, 5.0);
    assert_eq!(command(20.0, -5.0).validate(u_m_max, u_f_max), Ok(()));
    assert_eq!(command(0.0, 0.0).validate(u_m_max, u_f_max), Ok(()));
    assert_eq!(
        command(20.1, 0.0).validate(u_m_max, u_f_max),
        Err(Invalid::OutOfRange)
    );
    assert_eq!(
        command(-0.1, 0.0).validate(u_m_max, u_f_max),
        Err(Invalid::OutOfRange)
    );
    assert_eq!(
        command(1.0, 5.1).validate(u_m_max, u_f_max),
        Err(Invalid::OutOfRange)
    );
    assert_eq!(
        command(f64::NAN, 0.0).validate(u_m_max, u_f_max),
        Err(Invalid::NonFiniteInput)
    );
    let mut c = command(1.0, 0.0);
    c.law = 1000;
    assert_eq!(c.validate(u_m_max, u_f_max), Err(Invalid::UnknownLaw));
    // The Command carries Mode k and the chain's stamps.
    let c = command(1.0, 0.0);
    assert_eq!(c.mode, mode());
    assert_eq!(
        (
            c.state_stamp_ns,
            c.state_recv_ns,
            c.mode_stamp_ns,
            c.mode_recv_ns
        ),
        (1_000, 1_100, 1_200, 1_300)
    );
    assert_eq!(c.actuation().law, Law::FreeFlight);
}
