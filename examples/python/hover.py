#!/usr/bin/env python3
"""Fly scenarios/hover-step.toml from Python: the free-flight law of controller/src/free_flight.rs
(flatness feed-forward plus PD feedback, W3's gains) in float64, in dfav's controller seat.

    ./dfav run scenarios/hover-step.toml --external controller --run-id hover1 &
    .venv/bin/python examples/python/hover.py hover1

The vehicle parameters are the defaults of the model crate (hover-step.toml changes none); the
reference (x_r, z_r and their derivatives) comes with each Mode from the supervisor.
"""

import math
import sys

import dfav
from dfav import wire

# Vehicle (model/src/params.rs defaults): mass (kg), inertia (kg m^2), gravity (m/s^2), flap arm
# d (m) and flap gain k_F, input bounds u_M in [0, U_M_MAX] N, u_F in [-U_F_MAX, U_F_MAX].
M, J, G, D, K_F = 0.80, 6.0e-3, 9.81, 0.10, 0.35
U_M_MAX, U_F_MAX = 13.0, 0.35
K_TAU = D * K_F
# Gains of hover-step.toml's free_flight phase.
KP, KD, K_PHI, K_PHID = 4.0, 4.0, 100.0, 20.0


def attitude_feedforward(x, z):
    """(phi_r', phi_r'') from flatness (model/src/flatness.rs), or zero when g + z_r'' <= 0."""
    g_plus_zdd = G + z[2]
    if g_plus_zdd <= 0.0:
        return 0.0, 0.0
    a = (x[2], x[3], x[4])
    b = (g_plus_zdd, z[3], z[4])
    den = a[0] * a[0] + b[0] * b[0]
    num = a[1] * b[0] - a[0] * b[1]
    phid = num / den
    num_d = a[2] * b[0] - a[0] * b[2]
    den_d = 2.0 * (a[0] * a[1] + b[0] * b[1])
    phidd = (num_d * den - num * den_d) / (den * den)
    return phid, phidd


def free_flight(state, mode):
    """W3: a = r'' + kp (r - p) + kd (r' - p'); T = m (a + g z); phi_des = atan2(T_x, T_z);
    u_M = T . b(phi); u_F = -J [phi_r'' + k_phi (phi_des - phi) + k_phid (phi_r' - phi')] / (k_tau u_M).
    Returns (u_M, u_F, err_x, err_z) before saturation."""
    x = mode.reference[0:5]
    z = mode.reference[5:10]
    px, pz, phi, xd, zd, phid = state.pose
    err_x = px - x[0]
    err_z = pz - z[0]
    a_x = x[2] - KP * err_x + KD * (x[1] - xd)
    a_z = z[2] - KP * err_z + KD * (z[1] - zd)
    t_x, t_z = M * a_x, M * (a_z + G)
    phi_des = math.atan2(t_x, t_z)
    u_m = t_x * math.sin(phi) + t_z * math.cos(phi)
    flap_u_m = min(max(u_m, 0.0), U_M_MAX)
    ff_phid, ff_phidd = attitude_feedforward(x, z)
    if flap_u_m <= 1e-6:
        u_f = 0.0
    else:
        phi_dd = ff_phidd + K_PHI * (phi_des - phi) + K_PHID * (ff_phid - phid)
        u_f = -J * phi_dd / (K_TAU * flap_u_m)
    return u_m, u_f, err_x, err_z


def saturate(u_m, u_f):
    """Inputs within the vehicle's bounds (the plant rejects anything outside), with the
    saturation flags (wire.SAT_*)."""
    u_m = u_m if math.isfinite(u_m) else 0.0
    u_f = u_f if math.isfinite(u_f) else 0.0
    sat = 0
    if u_m < 0.0:
        sat |= wire.SAT_U_M_LOW
    if u_m > U_M_MAX:
        sat |= wire.SAT_U_M_HIGH
    if abs(u_f) > U_F_MAX:
        sat |= wire.SAT_U_F
    return min(max(u_m, 0.0), U_M_MAX), min(max(u_f, -U_F_MAX), U_F_MAX), sat


def command_for(state, mode):
    """(u_c, u_f, sat, err) for one step: the free-flight law, off for any other law."""
    if mode.law != wire.LAW_FREE_FLIGHT:
        return 0.0, 0.0, 0, (0.0, 0.0, 0.0, 0.0)
    u_m, u_f, err_x, err_z = free_flight(state, mode)
    u_c, u_f, sat = saturate(u_m, u_f)
    return u_c, u_f, sat, (err_x, err_z, 0.0, 0.0)


def main():
    if len(sys.argv) != 2:
        print("usage: hover.py RUN_ID", file=sys.stderr)
        return 2
    with dfav.ControllerSeat(sys.argv[1]) as seat:
        for state, mode in seat:
            u_c, u_f, sat, err = command_for(state, mode)
            seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
    return 0


if __name__ == "__main__":
    sys.exit(main())
