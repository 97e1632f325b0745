"""dfav wire protocol v6: ctypes structures of the payloads, as include/dfav.h.

Generated from the Rust types (protocol/src/layout.rs) by `cargo run -p protocol --bin dfav-header -- --write`: do not edit.
docs/protocol.md says what each field means.
"""

import ctypes


PROTOCOL_VERSION = 6
MAX_EVENTS_PER_STEP = 4
MAX_ARRIVALS_PER_STEP = 8
SEAT_MAGIC = 1447118404

STATE_FLAG_TERMINAL = 1
STATE_FLAG_COMMAND_HELD = 2
STATE_FLAG_FAILSAFE = 4
STATE_FLAG_SUPERVISOR_LOST = 8
STATE_FLAG_CONTROLLER_LOST = 16
STATE_FLAG_PEER_SILENT = 32
STATE_FLAG_INPUT_REJECTED = 64
STATE_FLAG_COMMAND_LOST = 128
STATE_FLAG_RESAMPLE = 256

CHAIN_FLAG_STATE_REJECTED = 65536
CHAIN_FLAG_MODE_REJECTED = 131072
CHAIN_FLAG_STATE_LOST = 262144
CHAIN_FLAG_MODE_LOST = 524288
CHAIN_FLAG_RESAMPLE = 1048576
CHAIN_FLAG_REJECTED = 196608

MODE_FLAG_ABORT = 1
MODE_FLAG_FAILSAFE = 2
MODE_FLAG_FAULT_LATCHED = 4
MODE_FLAG_MISSION_DONE = 8
MODE_FLAG_CONTACT_STEP = 16
MODE_FLAG_SEPARATED = 32
MODE_FLAG_SINGULAR = 64

SAT_U_M_LOW = 1
SAT_U_M_HIGH = 2
SAT_U_F = 4
SAT_SINGULAR = 8

PLANT_MODE_L = 0
PLANT_MODE_TOL = 1
PLANT_MODE_FF = 2
PLANT_MODE_SS = 3
PLANT_MODE_FAULT = 4
PLANT_MODE_SEP = 5
PLANT_MODE_SING = 6

LAW_OFF = 0
LAW_NAIVE_RAMP = 1
LAW_THRUST_STEP = 2
LAW_HYBRID_TAKEOFF = 3
LAW_FREE_FLIGHT = 4
LAW_WALL = 5
LAW_ADAPTIVE = 6
LAW_LAND = 7
LAW_FAILSAFE = 8

EVENT_TURN = 0
EVENT_ABORT = 1
EVENT_LIFTOFF = 2
EVENT_TOUCHDOWN = 3
EVENT_IMPACT = 4
EVENT_SEPARATION = 5
EVENT_OVERTURN = 6
EVENT_LANDED = 7
EVENT_SINGULAR = 8

ROLE_PLANT = 0
ROLE_SUPERVISOR = 1
ROLE_CONTROLLER = 2
ROLE_VIEWER_BRIDGE = 3
ROLE_RECORDER = 4

LIFE_STARTING = 0
LIFE_READY = 1
LIFE_RUNNING = 2
LIFE_DONE = 3
LIFE_FAILED = 4

SEAT_CLAIM = 0
SEAT_GRANTED = 1
SEAT_REFUSED = 2

TIMING_LOCKSTEP = 0
TIMING_REALTIME = 1

SERVICE_PREFIX = "dfav/"
PROTOCOL_ATTRIBUTE = "dfav.protocol"
EVENT_SUFFIX = "/ev"
TOPIC_STATE = "state"
TOPIC_MODE = "mode"
TOPIC_COMMAND = "command"
TOPIC_LOG_STATE = "log/state"
TOPIC_LOG_MODE = "log/mode"
TOPIC_LOG_COMMAND = "log/command"
TOPIC_HEARTBEAT = "heartbeat"
TOPIC_SEAT = "seat"
TYPE_NAME_STATE = "dfav::State/v5"
TYPE_NAME_MODE = "dfav::Mode/v1"
TYPE_NAME_COMMAND = "dfav::Command/v3"
TYPE_NAME_HEARTBEAT = "dfav::Heartbeat/v1"
TYPE_NAME_SEAT = "dfav::Seat"


class Header(ctypes.Structure):
    """Common header of every message: protocol version, step seq, CLOCK_MONOTONIC publish stamp (ns)."""

    _fields_ = [
        ("protocol", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
    ]


class Event(ctypes.Structure):
    """An event located inside a plant step: kind (DFAV_EVENT_*), time (s), pose x, z, phi, xd, zd, phid at the event."""

    _fields_ = [
        ("kind", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("t", ctypes.c_double),
        ("pose", ctypes.c_double * 6),
    ]


class Arrival(ctypes.Structure):
    """A Command that took effect inside a plant step ([link]): time (s), its seq, its inputs u_m, u_f (saturated)."""

    _fields_ = [
        ("t", ctypes.c_double),
        ("seq", ctypes.c_uint64),
        ("u_m", ctypes.c_double),
        ("u_f", ctypes.c_double),
    ]


class LinkCounters(ctypes.Structure):
    """The command link's counters so far ([link]): sent, lost, overtaken, applied; the applied Commands' delays (ns; the squares of their jitter in ns^2)."""

    _fields_ = [
        ("sent", ctypes.c_uint64),
        ("lost", ctypes.c_uint64),
        ("overtaken", ctypes.c_uint64),
        ("applied", ctypes.c_uint64),
        ("delay_sum_ns", ctypes.c_uint64),
        ("delay_min_ns", ctypes.c_uint64),
        ("delay_max_ns", ctypes.c_uint64),
        ("jitter_sq_sum_ns2", ctypes.c_double),
    ]


class StepTiming(ctypes.Structure):
    """Timing of the step that produced a State, in ns; -1 when not measured."""

    _fields_ = [
        ("hop_state_ns", ctypes.c_int64),
        ("supervisor_compute_ns", ctypes.c_int64),
        ("hop_mode_ns", ctypes.c_int64),
        ("controller_compute_ns", ctypes.c_int64),
        ("hop_command_ns", ctypes.c_int64),
        ("loop_ns", ctypes.c_int64),
        ("wake_jitter_ns", ctypes.c_int64),
        ("plant_compute_ns", ctypes.c_int64),
    ]


class State(ctypes.Structure):
    """State k, published by the plant at t_k (docs/protocol.md, "State")."""

    _fields_ = [
        ("header", Header),
        ("t", ctypes.c_double),
        ("mode", ctypes.c_uint32),
        ("pivot", ctypes.c_uint32),
        ("pose", ctypes.c_double * 6),
        ("alpha", ctypes.c_double),
        ("alphad", ctypes.c_double),
        ("beta", ctypes.c_double),
        ("betad", ctypes.c_double),
        ("theta", ctypes.c_double),
        ("thetad", ctypes.c_double),
        ("u_m", ctypes.c_double),
        ("u_m_cmd", ctypes.c_double),
        ("u_f", ctypes.c_double),
        ("f_x", ctypes.c_double),
        ("f_z", ctypes.c_double),
        ("n_wall", ctypes.c_double),
        ("n_ground", ctypes.c_double),
        ("flags", ctypes.c_uint32),
        ("n_events", ctypes.c_uint32),
        ("events", Event * 4),
        ("applied_command_seq", ctypes.c_uint64),
        ("timing", StepTiming),
        ("deadline_misses", ctypes.c_uint64),
        ("late_commands", ctypes.c_uint64),
        ("rejected_commands", ctypes.c_uint64),
        ("steps_out_of_order", ctypes.c_uint64),
        ("order_redraws", ctypes.c_uint64),
        ("dead_peer_waits", ctypes.c_uint64),
        ("measured", ctypes.c_double * 6),
        ("applied_arrival_ns", ctypes.c_int64),
        ("link", LinkCounters),
        ("start_inputs", ctypes.c_double * 2),
        ("n_arrivals", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("arrivals", Arrival * 8),
        ("start_forces", ctypes.c_double * 2),
    ]

    @staticmethod
    def type_name() -> str:
        return "dfav::State/v5"


class Mode(ctypes.Structure):
    """Mode k, published by the supervisor after State k (docs/protocol.md, "Mode")."""

    _fields_ = [
        ("header", Header),
        ("state_stamp_ns", ctypes.c_uint64),
        ("state_recv_ns", ctypes.c_uint64),
        ("est_mode", ctypes.c_uint32),
        ("law", ctypes.c_uint32),
        ("phase", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("phase_t0", ctypes.c_double),
        ("reference", ctypes.c_double * 16),
    ]

    @staticmethod
    def type_name() -> str:
        return "dfav::Mode/v1"


class Command(ctypes.Structure):
    """Command k, published by the controller after Mode k (docs/protocol.md, "Command")."""

    _fields_ = [
        ("header", Header),
        ("state_stamp_ns", ctypes.c_uint64),
        ("state_recv_ns", ctypes.c_uint64),
        ("mode_stamp_ns", ctypes.c_uint64),
        ("mode_recv_ns", ctypes.c_uint64),
        ("u_m_cmd", ctypes.c_double),
        ("u_f", ctypes.c_double),
        ("law", ctypes.c_uint32),
        ("sat", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("order_flags", ctypes.c_uint32),
        ("f1", ctypes.c_double),
        ("f2", ctypes.c_double),
        ("lambda_hat", ctypes.c_double),
        ("err", ctypes.c_double * 4),
        ("steps_out_of_order", ctypes.c_uint64),
        ("order_redraws", ctypes.c_uint64),
        ("mode", Mode),
    ]

    @staticmethod
    def type_name() -> str:
        return "dfav::Command/v3"


class Heartbeat(ctypes.Structure):
    """Liveness and progress of one process, on heartbeat/<role> (docs/protocol.md, "Liveness")."""

    _fields_ = [
        ("header", Header),
        ("role", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("life", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("step", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "dfav::Heartbeat/v1"


class Seat(ctypes.Structure):
    """A claim of a seat or the launcher's answer (docs/protocol.md, "Joining a seat"); frozen across versions."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("protocol", ctypes.c_uint32),
        ("role", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("verdict", ctypes.c_uint32),
        ("timing", ctypes.c_uint32),
        ("state_size", ctypes.c_uint32),
        ("mode_size", ctypes.c_uint32),
        ("command_size", ctypes.c_uint32),
        ("heartbeat_size", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "dfav::Seat"


# Rust's layout of each struct: (size, alignment, [(field, offset, size), ...]).
RUST_LAYOUT = {
    "Header": (24, 8, [("protocol", 0, 4), ("_pad", 4, 4), ("seq", 8, 8), ("stamp_ns", 16, 8)]),
    "Event": (64, 8, [("kind", 0, 4), ("_pad", 4, 4), ("t", 8, 8), ("pose", 16, 48)]),
    "Arrival": (32, 8, [("t", 0, 8), ("seq", 8, 8), ("u_m", 16, 8), ("u_f", 24, 8)]),
    "LinkCounters": (64, 8, [("sent", 0, 8), ("lost", 8, 8), ("overtaken", 16, 8), ("applied", 24, 8), ("delay_sum_ns", 32, 8), ("delay_min_ns", 40, 8), ("delay_max_ns", 48, 8), ("jitter_sq_sum_ns2", 56, 8)]),
    "StepTiming": (64, 8, [("hop_state_ns", 0, 8), ("supervisor_compute_ns", 8, 8), ("hop_mode_ns", 16, 8), ("controller_compute_ns", 24, 8), ("hop_command_ns", 32, 8), ("loop_ns", 40, 8), ("wake_jitter_ns", 48, 8), ("plant_compute_ns", 56, 8)]),
    "State": (992, 8, [("header", 0, 24), ("t", 24, 8), ("mode", 32, 4), ("pivot", 36, 4), ("pose", 40, 48), ("alpha", 88, 8), ("alphad", 96, 8), ("beta", 104, 8), ("betad", 112, 8), ("theta", 120, 8), ("thetad", 128, 8), ("u_m", 136, 8), ("u_m_cmd", 144, 8), ("u_f", 152, 8), ("f_x", 160, 8), ("f_z", 168, 8), ("n_wall", 176, 8), ("n_ground", 184, 8), ("flags", 192, 4), ("n_events", 196, 4), ("events", 200, 256), ("applied_command_seq", 456, 8), ("timing", 464, 64), ("deadline_misses", 528, 8), ("late_commands", 536, 8), ("rejected_commands", 544, 8), ("steps_out_of_order", 552, 8), ("order_redraws", 560, 8), ("dead_peer_waits", 568, 8), ("measured", 576, 48), ("applied_arrival_ns", 624, 8), ("link", 632, 64), ("start_inputs", 696, 16), ("n_arrivals", 712, 4), ("_pad", 716, 4), ("arrivals", 720, 256), ("start_forces", 976, 16)]),
    "Mode": (192, 8, [("header", 0, 24), ("state_stamp_ns", 24, 8), ("state_recv_ns", 32, 8), ("est_mode", 40, 4), ("law", 44, 4), ("phase", 48, 4), ("flags", 52, 4), ("phase_t0", 56, 8), ("reference", 64, 128)]),
    "Command": (352, 8, [("header", 0, 24), ("state_stamp_ns", 24, 8), ("state_recv_ns", 32, 8), ("mode_stamp_ns", 40, 8), ("mode_recv_ns", 48, 8), ("u_m_cmd", 56, 8), ("u_f", 64, 8), ("law", 72, 4), ("sat", 76, 4), ("flags", 80, 4), ("order_flags", 84, 4), ("f1", 88, 8), ("f2", 96, 8), ("lambda_hat", 104, 8), ("err", 112, 32), ("steps_out_of_order", 144, 8), ("order_redraws", 152, 8), ("mode", 160, 192)]),
    "Heartbeat": (48, 8, [("header", 0, 24), ("role", 24, 4), ("pid", 28, 4), ("life", 32, 4), ("_pad", 36, 4), ("step", 40, 8)]),
    "Seat": (40, 4, [("magic", 0, 4), ("protocol", 4, 4), ("role", 8, 4), ("pid", 12, 4), ("verdict", 16, 4), ("timing", 20, 4), ("state_size", 24, 4), ("mode_size", 28, 4), ("command_size", 32, 4), ("heartbeat_size", 36, 4)]),
}
