//! include/dfav_seat.h, the C declarations of [`crate::ffi`]. The file in include/ is this text;
//! a test keeps the two equal (`DFAV_WRITE_SEAT_HEADER=1 cargo test -p dfav-seat` rewrites the
//! file after a change here).

/// The text of include/dfav_seat.h.
pub const SEAT_HEADER: &str = r#"/* dfav_seat.h: take a dfav run's controller or supervisor seat from C or C++.
 * Generated from seat/src/header.rs (the Rust library libdfav_seat implements it); do not edit.
 *
 *   DfavSeatHandle *seat = dfav_seat_open("hover1", "controller", 30.0);
 *   DfavState state; DfavMode mode;
 *   while (dfav_seat_next(seat, &state, &mode) == 1)
 *       dfav_seat_reply(seat, u_c, u_f);
 *   dfav_seat_close(seat);
 *
 * On this host the run is started with `dfav run SCENARIO --external controller --run-id
 * hover1` (iceoryx2 shared memory: dfav_seat_open). From another host, the controller's seat of
 * `dfav run SCENARIO --remote controller --zenoh-listen tcp/192.168.10.1:7447 --run-id hover1`
 * is taken over zenoh with dfav_seat_open_zenoh("hover1", "tcp/192.168.10.1:7447", 30.0); the
 * rest of the loop is the same (docs/remote.md).
 *
 * Build with scripts/build.sh gateway (the library is built with the zenoh gateway). Link with
 * -ldfav_seat (target/release/libdfav_seat.so or .a; the static library also needs -lpthread
 * -ldl -lm):
 *
 *   cc -Iinclude my_seat.c -Ltarget/release -ldfav_seat -Wl,-rpath,$PWD/target/release -lm
 *
 * Every call that returns NULL or a negative number leaves its reason in
 * dfav_seat_last_error(). docs/protocol.md describes the messages, the step handshake and this
 * library (a CMake snippet too).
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

/* Claim the controller's seat of run `run_id` over zenoh, from the sim side at `endpoint`
 * (a zenoh endpoint such as "tcp/192.168.10.1:7447" or "tls/sim-host:7447"), as a zenoh client
 * that listens nowhere. Waits up to `timeout_s` seconds for the sim side to accept the session
 * and the run to answer (and as long again for the first step). `run_id` is required. If the
 * environment variable DFAV_ZENOH_CONFIG names a file (not empty), it is the session's zenoh
 * JSON5 configuration: user/password (transport/auth/usrpwd), TLS certificates
 * (transport/link/tls); the endpoint, client mode and scouting are set on top of it. NULL on
 * failure: nothing accepted the session or no such run answered in time, the seat is held by
 * another claimant (the message gives the sim side's reason), the run speaks another protocol
 * version, or an argument is bad (NULL, not an endpoint, an unreadable configuration). */
DfavSeatHandle *dfav_seat_open_zenoh(const char *run_id, const char *endpoint, double timeout_s);

/* As dfav_seat_open_zenoh, with the zenoh configuration file `config_path` (NULL: none);
 * DFAV_ZENOH_CONFIG is not read. */
DfavSeatHandle *dfav_seat_open_zenoh_config(const char *run_id, const char *endpoint,
                                            const char *config_path, double timeout_s);

/* Wait for the next step: State k, and for the controller Mode k (`mode` may be NULL).
 * 1: a step to answer; 0: the run ended (its terminal step was answered); -1: an error;
 * -2: the run is gone (its plant died, over zenoh the sim side went away, or no step came
 * within the timeout). A step left unanswered is not answered later: the plant counts its
 * Command lost (in lockstep the seat reports the step handled, so the run goes on). */
int dfav_seat_next(DfavSeatHandle *seat, DfavState *state, DfavMode *mode);

/* The controller's Command for this step: commanded thrust u_c and flap force u_f, N. The
 * header, sequence, stamps, law and flags are filled in. 0, or -1 (out of turn). */
int dfav_seat_reply(DfavSeatHandle *seat, double u_c, double u_f);

/* The supervisor's Mode for this step: estimated mode and law (DFAV_PLANT_MODE_*,
 * DFAV_LAW_*), the reference x_r[0..5], z_r[0..5], theta_r[0..3], beta_r[0..3] (NULL: zero),
 * the phase, its start time and the supervisor flags (DFAV_MODE_FLAG_*). 0, or -1 (out of
 * turn, or a controller seat). */
int dfav_seat_reply_mode(DfavSeatHandle *seat, uint32_t est_mode, uint32_t law,
                         const double reference[16], uint32_t phase, double phase_t0,
                         uint32_t flags);

/* 1 if the run steps in realtime, 0 in lockstep, -1 for NULL. */
int dfav_seat_realtime(DfavSeatHandle *seat);

/* Leave the run and free the seat (NULL: nothing). Over zenoh: withdraws the seat's
 * liveliness token and closes the session (at most 2 s). */
void dfav_seat_close(DfavSeatHandle *seat);

/* Why the last failing call of this thread failed ("" if none has). The pointer stays valid
 * for the thread's life; the text changes with the next failing call. */
const char *dfav_seat_last_error(void);

#ifdef __cplusplus
}
#endif

#endif /* DFAV_SEAT_H */
"#;

#[cfg(test)]
mod tests {
    #[test]
    fn include_dfav_seat_h_is_this_text() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../include/dfav_seat.h");
        if std::env::var_os("DFAV_WRITE_SEAT_HEADER").is_some() {
            std::fs::write(&path, super::SEAT_HEADER).unwrap();
        }
        let file = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            file == super::SEAT_HEADER,
            "{} differs from seat/src/header.rs: DFAV_WRITE_SEAT_HEADER=1 cargo test -p dfav-seat rewrites it",
            path.display()
        );
    }
}
