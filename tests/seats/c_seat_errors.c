/* What libdfav_seat says when a call cannot be carried out: each failing call returns NULL or a
 * negative number and leaves its reason in dfav_seat_last_error(). Prints one line per case,
 * "CASE RETURN REASON", for tests/e2e/c_seat.rs to check. */
#include <stdio.h>

#include "dfav_seat.h"

int main(int argc, char **argv) {
    const char *absent = argc > 1 ? argv[1] : "no-such-run";
    DfavSeatHandle *s = dfav_seat_open(absent, "controller", 0.3);
    printf("absent %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open(absent, "plant", 0.3);
    printf("role %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open(NULL, "controller", 0.3);
    printf("null-id %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    s = dfav_seat_open(absent, "controller", -1.0);
    printf("timeout %s %s\n", s ? "handle" : "NULL", dfav_seat_last_error());
    DfavState state;
    int got = dfav_seat_next(NULL, &state, NULL);
    printf("next %d %s\n", got, dfav_seat_last_error());
    got = dfav_seat_reply(NULL, 1.0, 0.0);
    printf("reply %d %s\n", got, dfav_seat_last_error());
    printf("realtime %d\n", dfav_seat_realtime(NULL));
    dfav_seat_close(NULL);
    return 0;
}
