#!/usr/bin/env python3
"""A supervisor seat for tests/e2e/hil_seat.rs: holds free flight at (x, z) = (0, 1) with the
free-flight law (phase 0 from t = 0), the decision the built-in supervisor takes for
hover-step before its x step starts at 1 s. Prints "decided N steps" at the end.

    supervisor_hold.py RUN_ID
"""

import sys

import dfav
from dfav import wire


def main():
    steps = 0
    with dfav.SupervisorSeat(sys.argv[1]) as seat:
        for state in seat:
            seat.reply(
                est_mode=wire.PLANT_MODE_FF,
                law=wire.LAW_FREE_FLIGHT,
                reference={"x": [0.0] * 5, "z": [1.0, 0.0, 0.0, 0.0, 0.0]},
            )
            steps += 1
    print(f"decided {steps} steps", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
