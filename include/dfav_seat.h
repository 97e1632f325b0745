/* dfav_seat.h: take a dfav run's controller or supervisor seat from C or C++.
 * Generated from seat/src/header.rs (the Rust library libdfav_seat implements it); do not edit.
 *
 *   DfavSeat *seat = dfav_seat_open("hover1", "controller", 30.0);
 *   DfavState state; DfavMode mode;
 *   while (dfav_seat_next(seat, &state, &mode) == 1)
 *       dfav_seat_reply(seat, u_c, u_f);
 *   dfav_seat_close(seat);
 *
 * The run is started with `dfav run SCENARIO --external controller --run-id hover1`. Link with
 * -ldfav_seat (target/release/libdfav_seat.so or .a; the static library also needs -lpthread
 * -ldl -lm). Every call that returns NULL or a negative number leaves its reason in
 * dfav_seat_last_error(). docs/protocol.md describes the messages and the step handshake.
 */
#ifndef DFAV_SEAT_H
#define DFAV_SEAT_H

#include "dfav.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A held seat (opaque). */
typedef struct DfavSeatHandle DfavSeatHandle;

/* Claim seat `role` ("controller" or "supervisor") of run `run_id` over iceoryx2 shared memory,
 * waiting up to `timeout_s` seconds for the run to answer. NULL on failure. */
DfavSeatHandle *dfav_seat_open(const char *run_id, const char *role, double timeout_s);

/* Wait for the next step: State k, and for the controller Mode k (`mode` may be NULL).
 * 1: a step to answer; 0: the run ended (its terminal step was answered); -1: an error;
 * -2: the run is gone (its plant died, or no step came within the timeout). A step left
 * unanswered is not answered later: the plant counts its Command lost. */
int dfav_seat_next(DfavSeatHandle *seat, DfavState *state, DfavMode *mode);

/* The controller's Command for this step: commanded thrust u_c and flap force u_f, N. The
 * header, sequence, stamps, law and flags are filled in. 0, or -1 (out of turn). */
int dfav_seat_reply(DfavSeatHandle *seat, double u_c, double u_f);

/* The supervisor's Mode for this step: estimated mode and law (DFAV_PLANT_MODE_*,
 * DFAV_LAW_*), the reference x_r[0..5], z_r[0..5], theta_r[0..3], beta_r[0..3] (NULL: zero),
 * the phase, its start time and the supervisor flags (DFAV_MODE_FLAG_*). 0, or -1. */
int dfav_seat_reply_mode(DfavSeatHandle *seat, uint32_t est_mode, uint32_t law,
                         const double reference[16], uint32_t phase, double phase_t0,
                         uint32_t flags);

/* 1 if the run steps in realtime, 0 in lockstep, -1 for NULL. */
int dfav_seat_realtime(DfavSeatHandle *seat);

/* Leave the run and free the seat (NULL: nothing). */
void dfav_seat_close(DfavSeatHandle *seat);

/* Why the last failing call of this thread failed ("" if none has). The pointer stays valid
 * for the thread's life; the text changes with the next failing call. */
const char *dfav_seat_last_error(void);

#ifdef __cplusplus
}
#endif

#endif /* DFAV_SEAT_H */
