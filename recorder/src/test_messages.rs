//! Messages with distinct values in every field the recorder writes, for its unit tests.

use bus::{CommandMsg, ModeMsg, StateMsg};

pub fn state(seq: u64, t: f64) -> StateMsg {
    let mut s = StateMsg {
        t,
        pose: [1.0, 2.0, 0.5, -0.25, 0.125, 3.0],
        alpha: 0.1,
        alphad: 0.2,
        beta: 0.3,
        betad: 0.4,
        theta: 0.5,
        thetad: 0.6,
        u_m: 7.5,
        u_f: -0.05,
        f_x: 11.0,
        f_z: 12.0,
        n_wall: 13.0,
        n_ground: 14.0,
        ..Default::default()
    };
    s.header.seq = seq;
    s
}

pub fn mode(seq: u64) -> ModeMsg {
    let mut m = ModeMsg {
        est_mode: 1,
        law: 2,
        phase: 3,
        flags: 5,
        ..Default::default()
    };
    m.header.seq = seq;
    m.reference[0] = 0.75;
    m.reference[5] = 1.25;
    m.reference[10] = -0.5;
    m.reference[13] = 0.0625;
    m
}

pub fn command(seq: u64) -> CommandMsg {
    let mut c = CommandMsg {
        u_m_cmd: 8.0,
        u_f: 0.02,
        f1: -1.5,
        f2: 2.5,
        lambda_hat: 0.9,
        err: [0.01, 0.02, 0.03, 0.04],
        sat: 1,
        ..Default::default()
    };
    c.header.seq = seq;
    c
}
