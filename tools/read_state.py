#!/usr/bin/env python3
"""Read a running dfav run's State messages from iceoryx2 shared memory, from Python.

A third-party subscriber needs only the published layout: the ctypes structures below mirror
protocol/src/messages.rs (`#[repr(C)]`, protocol v4). iceoryx2 matches the payload by its type name
(`dfav::State/v3`), size and alignment, so a layout drift is refused at connect.

    pip install iceoryx2==0.10.0
    python3 tools/read_state.py RUN_ID [COUNT]

Reads the log service `dfav/RUN_ID/log/state` (the plant republishes each State there once the
step's Command is in), so the loop's own services keep only the loop's readers.
Prints one JSON line per State: seq, t, mode, x, z, phi.

It finds the run where dfav's processes put it (docs/multi-user.md): the iceoryx2 configuration
file named by DFAV_IOX2_CONFIG if set, else iceoryx2's defaults as uid 0, else root
/tmp/iceoryx2-uidN/ and prefix iox2uN_ as uid N. Run it as the user (or with the
DFAV_IOX2_CONFIG) of the run it reads.
"""

import ctypes
import json
import os
import sys
import time

import iceoryx2 as iox2

MAX_EVENTS_PER_STEP = 4
MODES = ["L", "ToL", "FF", "SS", "Fault", "SEP", "SING"]


class Header(ctypes.Structure):
    _fields_ = [("protocol", ctypes.c_uint32), ("_pad", ctypes.c_uint32), ("seq", ctypes.c_uint64), ("stamp_ns", ctypes.c_uint64)]


class EventMsg(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_uint32), ("_pad", ctypes.c_uint32), ("t", ctypes.c_double), ("pose", ctypes.c_double * 6)]


class StepTiming(ctypes.Structure):
    _fields_ = [(name, ctypes.c_int64) for name in (
        "hop_state_ns", "supervisor_compute_ns", "hop_mode_ns", "controller_compute_ns",
        "hop_command_ns", "loop_ns", "wake_jitter_ns", "plant_compute_ns")]


class State(ctypes.Structure):
    _fields_ = [
        ("header", Header), ("t", ctypes.c_double), ("mode", ctypes.c_uint32), ("pivot", ctypes.c_uint32),
        ("pose", ctypes.c_double * 6),
        ("alpha", ctypes.c_double), ("alphad", ctypes.c_double), ("beta", ctypes.c_double), ("betad", ctypes.c_double),
        ("theta", ctypes.c_double), ("thetad", ctypes.c_double),
        ("u_m", ctypes.c_double), ("u_m_cmd", ctypes.c_double), ("u_f", ctypes.c_double),
        ("f_x", ctypes.c_double), ("f_z", ctypes.c_double), ("n_wall", ctypes.c_double), ("n_ground", ctypes.c_double),
        ("flags", ctypes.c_uint32), ("n_events", ctypes.c_uint32), ("events", EventMsg * MAX_EVENTS_PER_STEP),
        ("applied_command_seq", ctypes.c_uint64), ("timing", StepTiming),
        ("deadline_misses", ctypes.c_uint64), ("late_commands", ctypes.c_uint64), ("rejected_commands", ctypes.c_uint64),
        ("steps_out_of_order", ctypes.c_uint64), ("order_redraws", ctypes.c_uint64),
        ("dead_peer_waits", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "dfav::State/v3"


def dfav_iceoryx2_config() -> "iox2.config.Config":
    """The iceoryx2 configuration of this user's dfav runs (bus/src/location.rs has the same rule)."""
    config_file = os.environ.get("DFAV_IOX2_CONFIG", "")
    if config_file:
        return iox2.config.from_file(iox2.FilePath.new(config_file))
    config = iox2.config.default()
    uid = os.geteuid()
    if uid != 0:
        config.global_cfg.root_path = iox2.Path.new(f"/tmp/iceoryx2-uid{uid}/")
        config.global_cfg.prefix = iox2.FileName.new(f"iox2u{uid}_")
    return config


def main() -> int:
    run_id = sys.argv[1]
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().config(dfav_iceoryx2_config()).create(iox2.ServiceType.Ipc)
    # The log service: State k as the plant republishes it once the step's Command is in. An
    # observer reads the log, never the loop's own `state` service (it would add a connection to
    # every send on the loop's path).
    service = node.service_builder(iox2.ServiceName.new(f"dfav/{run_id}/log/state")).publish_subscribe(State).open()
    subscriber = service.subscriber_builder().create()
    got = 0
    deadline = time.monotonic() + 30
    while got < count and time.monotonic() < deadline:
        sample = subscriber.receive()
        if sample is None:
            time.sleep(0.0005)
            continue
        s = sample.payload().contents
        print(json.dumps({"seq": s.header.seq, "t": s.t, "mode": MODES[s.mode] if s.mode < len(MODES) else s.mode,
                          "x": s.pose[0], "z": s.pose[1], "phi": s.pose[2], "protocol": s.header.protocol}), flush=True)
        got += 1
    return 0 if got == count else 1


if __name__ == "__main__":
    sys.exit(main())
