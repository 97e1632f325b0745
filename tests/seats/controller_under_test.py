#!/usr/bin/env python3
"""A controller seat for the end-to-end tests (tests/e2e/hil_seat.rs): examples/python/hover.py's law,
with one misbehaviour chosen on the command line. Prints one line at the end: "flew N steps", or
the name of the dfav exception it got and its message.

    controller_under_test.py RUN_ID [--nan-at T] [--kill-at T] [--protocol N] [--timeout S]
"""

import argparse
import os
import signal
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python"))

import dfav  # noqa: E402
import hover  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_id")
    ap.add_argument("--nan-at", type=float, help="reply u_c = NaN once, at the first step with t >= T")
    ap.add_argument("--kill-at", type=float, help="SIGKILL itself at the first step with t >= T")
    ap.add_argument("--protocol", type=int, help="claim the seat with this protocol version")
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    steps = 0
    try:
        with dfav.ControllerSeat(a.run_id, timeout=a.timeout, _claim_protocol=a.protocol) as seat:
            print(f"seated pid {os.getpid()} realtime {seat.realtime}", flush=True)
            for state, mode in seat:
                if a.kill_at is not None and state.t >= a.kill_at - 5e-4:
                    os.kill(os.getpid(), signal.SIGKILL)
                u_c, u_f, sat, err = hover.command_for(state, mode)
                if a.nan_at is not None and state.t >= a.nan_at - 5e-4:
                    u_c, a.nan_at = float("nan"), None
                seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
                steps += 1
    except dfav.DfavError as e:
        print(f"{type(e).__name__}: {e}", flush=True)
        return 3
    print(f"flew {steps} steps", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
