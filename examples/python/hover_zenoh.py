#!/usr/bin/env python3
"""Fly scenarios/hover-step.toml from Python over zenoh: hover.py's free-flight law in the
controller's seat of a run served by another host (or this one), with nothing of dfav here but
the Python package.

    ./dfav run scenarios/hover-step.toml --remote controller \\
        --zenoh-listen tcp/127.0.0.1:7447 --run-id hover1 &
    .venv/bin/python examples/python/hover_zenoh.py hover1 tcp/127.0.0.1:7447
"""

import sys

import dfav
from hover import command_for


def main():
    if len(sys.argv) != 3:
        print("usage: hover_zenoh.py RUN_ID ENDPOINT", file=sys.stderr)
        return 2
    with dfav.ZenohControllerSeat(sys.argv[1], connect=sys.argv[2], timeout=30.0) as seat:
        for state, mode in seat:
            u_c, u_f, sat, err = command_for(state, mode)
            seat.reply(u_c=u_c, u_f=u_f, sat=sat, err=err)
    return 0


if __name__ == "__main__":
    sys.exit(main())
