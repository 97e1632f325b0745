#!/usr/bin/env python3
"""A controller seat for the end-to-end tests (tests/e2e/hil_seat.rs, remote_seat.rs):
examples/python/hover.py's law, with misbehaviours chosen on the command line. Prints one line at
the end: "flew N steps", or the name of the dfav exception it got and its message.

    controller_under_test.py RUN_ID [--connect ENDPOINT [--config FILE] [--name NAME]]
        [--misbehave KIND@STEP ...] [--nan-at T] [--kill-at T] [--exit-at-step K]
        [--protocol N] [--timeout S] [--pause-at-step K --resume-on FILE]

--connect takes the seat over zenoh (dfav run --remote controller), else on the local bus.
Misbehaviours, each at lockstep step STEP (the step's own Command is replaced):
    skip       send no Command, only the heartbeat "step handled" (a Command simply lost)
    ahead      send it with header.seq = STEP + 1000 (a wrong sequence number)
    past       send it with header.seq = STEP - 1 (a Command for a step already past)
    duplicate  send it twice (the correct one, then the same bytes again)
    nan        send it with u_c = NaN
    version    send it with header.protocol = 99
--pause-at-step K --resume-on FILE: on receiving step K, wait (up to 60 s) until FILE exists
before replying; a lockstep run waits with it, so a test can act while the seat is surely taken.
"""

import argparse
import os
import signal
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python"))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "python"))

import dfav  # noqa: E402
import hover  # noqa: E402
from dfav import wire  # noqa: E402

KINDS = ("skip", "ahead", "past", "duplicate", "nan", "version")


def misbehaviour(text):
    kind, _, step = text.partition("@")
    if kind not in KINDS or not step.isdigit():
        raise argparse.ArgumentTypeError(f"{text}: KIND@STEP with KIND one of {', '.join(KINDS)}")
    return kind, int(step)


def send_as(seat, kind, u_c, u_f, sat, err):
    """Command k as `kind` says, through the seat's own port (what a buggy binding would send)."""
    state, mode, received, lost, k = seat._take_current()
    if kind == "nan":
        seat.reply(u_c=float("nan"), u_f=u_f, sat=sat, err=err)
        return
    if kind == "duplicate":
        seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
        seat._out.send(seat._last_sent)
        return
    if kind == "skip":
        seat._after_reply(k)
        return
    real_send = seat._out.send

    def forged(c):
        if kind == "ahead":
            c.header.seq = k + 1000
        elif kind == "past":
            c.header.seq = k - 1
        elif kind == "version":
            c.header.protocol = 99
        real_send(c)

    seat._out.send = forged
    try:
        seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
    finally:
        seat._out.send = real_send


def wait_for_file(path, limit_s):
    deadline = time.monotonic() + limit_s
    while not os.path.exists(path):
        if time.monotonic() > deadline:
            raise SystemExit(f"--resume-on {path}: not there after {limit_s} s")
        time.sleep(0.01)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_id")
    ap.add_argument("--connect", help="take the seat over zenoh at this endpoint")
    ap.add_argument("--config", help="zenoh JSON5 configuration (user/password, TLS)")
    ap.add_argument("--name", help="the seat's name, shown to the sim side")
    ap.add_argument("--misbehave", type=misbehaviour, action="append", default=[])
    ap.add_argument("--nan-at", type=float, help="reply u_c = NaN once, at the first step with t >= T")
    ap.add_argument("--kill-at", type=float, help="SIGKILL itself at the first step with t >= T")
    ap.add_argument("--exit-at-step", type=int, help="leave the seat (close it) on receiving step K")
    ap.add_argument("--protocol", type=int, help="claim the seat with this protocol version")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--pause-at-step", type=int, help="on receiving step K, wait for --resume-on")
    ap.add_argument("--resume-on", help="the file whose existence ends the pause")
    a = ap.parse_args()
    plan = dict((step, kind) for kind, step in a.misbehave)
    steps = 0
    try:
        if a.connect:
            seat = dfav.ZenohControllerSeat(a.run_id, a.connect, timeout=a.timeout, config=a.config, name=a.name)
        else:
            seat = dfav.ControllerSeat(a.run_id, timeout=a.timeout, _claim_protocol=a.protocol)
        with seat:
            print(f"seated pid {os.getpid()} realtime {seat.realtime}", flush=True)
            real_send = seat._out.send

            def keep_last(c):
                seat._last_sent = c
                real_send(c)

            seat._out.send = keep_last
            for state, mode in seat:
                k = mode.header.seq
                if a.kill_at is not None and state.t >= a.kill_at - 5e-4:
                    os.kill(os.getpid(), signal.SIGKILL)
                if a.exit_at_step is not None and k >= a.exit_at_step:
                    print(f"left at step {k}", flush=True)
                    return 0
                if a.pause_at_step is not None and k == a.pause_at_step:
                    wait_for_file(a.resume_on, 60.0)
                u_c, u_f, sat, err = hover.command_for(state, mode)
                if a.nan_at is not None and state.t >= a.nan_at - 5e-4:
                    u_c, a.nan_at = float("nan"), None
                if k in plan:
                    send_as(seat, plan[k], u_c, u_f, sat, err)
                else:
                    seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
                steps += 1
    except dfav.DfavError as e:
        print(f"{type(e).__name__}: {e}", flush=True)
        return 3
    print(f"flew {steps} steps", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
