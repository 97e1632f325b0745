/* What libdfav_seat says when a call cannot be carried out: each failing call returns NULL or a
 * negative number and leaves its reason in dfav_seat_last_error(). Prints one line per case,
 * "CASE RETURN REASON", for tests/e2e/gateway/c_seat.rs to check.
 *
 *   c_seat_errors ABSENT_RUN_ID ENDPOINT   (ENDPOINT: a zenoh endpoint nothing listens on) */
#include <stdio.h>

#include "dfav_seat.h"

int main(int argc, char **argv) {
    const char *absent = argc > 1 ? argv[1] : "no-such-run";
    const char *nowhere = argc > 2 ? argv[2] : "tcp/127.0.0.1:1";
    DfavSeatHandle *s = dfav_seat_open(absent, "controller", 0.3);
    printf("absent %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open(absent, "plant", 0.3);
    printf("role %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open(NULL, "controller", 0.3);
    printf("null-id %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open(absent, "controller", -1.0);
    printf("timeout %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    /* Over zenoh. */
    s = dfav_seat_open_zenoh(absent, nowhere, 0.3);
    printf("zenoh-absent %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open_zenoh(absent, "127.0.0.1:7447", 0.3);
    printf("zenoh-endpoint %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open_zenoh(NULL, nowhere, 0.3);
    printf("zenoh-null-id %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open_zenoh(absent, NULL, 0.3);
    printf("zenoh-null-endpoint %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open_zenoh("a/b", nowhere, 0.3);
    printf("zenoh-bad-id %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open_zenoh(absent, nowhere, -1.0);
    printf("zenoh-timeout %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open_zenoh_config(absent, nowhere, "/nonexistent/dfav.json5", 0.3);
    printf("zenoh-config %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    DfavState state;
    int got = dfav_seat_next(NULL, &state, NULL);
    printf("next %d %s\n", got, dfav_seat_last_error());
    got = dfav_seat_reply(NULL, 1.0, 0.0);
    printf("reply %d %s\n", got, dfav_seat_last_error());
    printf("realtime %d\n", dfav_seat_realtime(NULL));
    dfav_seat_close(NULL);
    return 0;
}
