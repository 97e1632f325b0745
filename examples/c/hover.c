/* Fly scenarios/hover-step.toml from C: the free-flight law of controller/src/free_flight.rs
 * (flatness feed-forward plus PD feedback, W3's gains) in double precision, in dfav's
 * controller seat, through libdfav_seat (include/dfav_seat.h).
 *
 *   scripts/build.sh gateway     # builds target/release/libdfav_seat.so
 *   cc -std=c11 -O2 -Iinclude examples/c/hover.c -Ltarget/release -ldfav_seat \
 *      -Wl,-rpath,$PWD/target/release -lm -o hover
 *
 * On this host (iceoryx2):
 *   ./dfav run scenarios/hover-step.toml --external controller --run-id hover1 &
 *   ./hover hover1
 *
 * Over zenoh (from this host or another; the endpoint is the sim side's --zenoh-listen):
 *   ./dfav run scenarios/hover-step.toml --remote controller \
 *        --zenoh-listen tcp/0.0.0.0:7447 --run-id hover1 &
 *   ./hover hover1 tcp/SIM-HOST:7447
 *
 * The same law as examples/python/hover.py, operation for operation: the plant flies the same
 * trajectory, bit for bit. The vehicle parameters are the model crate's defaults (hover-step.toml
 * changes none); the reference comes with each Mode from the supervisor.
 */
#include <math.h>
#include <stdio.h>

#include "dfav_seat.h"

static const double M = 0.80, J = 6.0e-3, G = 9.81, D = 0.10, K_F = 0.35;
static const double U_M_MAX = 13.0, U_F_MAX = 0.35;
static const double KP = 4.0, KD = 4.0, K_PHI = 100.0, K_PHID = 20.0;

/* (phi_r', phi_r'') from flatness (model/src/flatness.rs), or zero when g + z_r'' <= 0. */
static void attitude_feedforward(const double *x, const double *z, double *phid, double *phidd) {
    double g_plus_zdd = G + z[2];
    if (g_plus_zdd <= 0.0) {
        *phid = 0.0;
        *phidd = 0.0;
        return;
    }
    double a0 = x[2], a1 = x[3], a2 = x[4];
    double b0 = g_plus_zdd, b1 = z[3], b2 = z[4];
    double den = a0 * a0 + b0 * b0;
    double num = a1 * b0 - a0 * b1;
    *phid = num / den;
    double num_d = a2 * b0 - a0 * b2;
    double den_d = 2.0 * (a0 * a1 + b0 * b1);
    *phidd = (num_d * den - num * den_d) / (den * den);
}

/* The free-flight law, saturated: (u_c, u_f); off for any other law. */
static void command_for(const DfavState *s, const DfavMode *m, double *u_c, double *u_f) {
    *u_c = 0.0;
    *u_f = 0.0;
    if (m->law != DFAV_LAW_FREE_FLIGHT)
        return;
    const double *x = &m->reference[0];
    const double *z = &m->reference[5];
    double px = s->pose[0], pz = s->pose[1], phi = s->pose[2];
    double xd = s->pose[3], zd = s->pose[4], phid = s->pose[5];
    double err_x = px - x[0];
    double err_z = pz - z[0];
    double a_x = x[2] - KP * err_x + KD * (x[1] - xd);
    double a_z = z[2] - KP * err_z + KD * (z[1] - zd);
    double t_x = M * a_x, t_z = M * (a_z + G);
    double phi_des = atan2(t_x, t_z);
    double u_m = t_x * sin(phi) + t_z * cos(phi);
    double flap_u_m = fmin(fmax(u_m, 0.0), U_M_MAX);
    double ff_phid, ff_phidd;
    attitude_feedforward(x, z, &ff_phid, &ff_phidd);
    double flap = 0.0;
    if (flap_u_m > 1e-6) {
        double phi_dd = ff_phidd + K_PHI * (phi_des - phi) + K_PHID * (ff_phid - phid);
        flap = -J * phi_dd / (D * K_F * flap_u_m);
    }
    if (!isfinite(u_m))
        u_m = 0.0;
    if (!isfinite(flap))
        flap = 0.0;
    *u_c = fmin(fmax(u_m, 0.0), U_M_MAX);
    *u_f = fmin(fmax(flap, -U_F_MAX), U_F_MAX);
}

int main(int argc, char **argv) {
    if (argc != 2 && argc != 3) {
        fprintf(stderr, "usage: hover RUN_ID [ZENOH_ENDPOINT]\n");
        return 2;
    }
    DfavSeatHandle *seat = argc == 3 ? dfav_seat_open_zenoh(argv[1], argv[2], 30.0)
                                     : dfav_seat_open(argv[1], "controller", 30.0);
    if (!seat) {
        fprintf(stderr, "hover: %s\n", dfav_seat_last_error());
        return 1;
    }
    DfavState state;
    DfavMode mode;
    int got, steps = 0;
    while ((got = dfav_seat_next(seat, &state, &mode)) == 1) {
        double u_c, u_f;
        command_for(&state, &mode, &u_c, &u_f);
        if (dfav_seat_reply(seat, u_c, u_f) < 0) {
            fprintf(stderr, "hover: %s\n", dfav_seat_last_error());
            break;
        }
        steps++;
    }
    if (got < 0)
        fprintf(stderr, "hover: %s\n", dfav_seat_last_error());
    printf("hover: %d steps\n", steps);
    dfav_seat_close(seat);
    return got < 0 ? 1 : 0;
}
