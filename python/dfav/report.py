"""report.json of a dfav run, as Python types: the same structure as the Rust `dfav_report::Report`
(report/src/lib.rs), which the launcher writes it through.

    report = dfav.load_report("runs/.../report.json")
    report.final_state.x, report.reliability.failsafe.steps, report.bridge.steps_logged

`load_report` is strict both ways: a key the definition below does not name, or a key it names
that the file lacks, is a `ReportFormatError` naming its path in the file (`reliability.failures[0].pid`).
So this module is checked against real runs (python/tests/test_report.py reads the report.json
of real `dfav run`, `dfav replay` and zenoh-seat runs with it, and writes each back to the same
JSON). When the Rust type gains a field, add it here too: the test fails until you do.

Conventions, as the Rust type has them: a non-finite number is written `null`, and the fields
that can be NaN read `null` back as `nan` (`NanFloat`); `Optional[X]` is a key that is always
there and may be `null`; a field with `default=ABSENT` is a key that may be left out
(`#[serde(skip_serializing_if = "Option::is_none")]` in Rust). The parts that other crates
define and that no reader looks into (the resolved scenario, the vehicle's parameters, the
model's variants, a replay's first difference) stay plain JSON values (`Json`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

from .errors import DfavError

__all__ = [
    "ABSENT",
    "Report",
    "ReportFormatError",
    "load_report",
    "parse_report",
    "report_to_json",
]


class ReportFormatError(DfavError):
    """report.json does not have the structure of `Report`: the key path and what is wrong."""


class _Absent:
    """The value of a field whose key the file leaves out."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self):
        return "ABSENT"

    def __bool__(self):
        return False


ABSENT: Any = _Absent()

# A plain JSON value, not looked into.
Json = Any


class NanFloat(float):
    """Marker type: a float written `null` when not finite, read back as nan."""


def _maybe():
    """A key that may be left out of the file."""
    return field(default=ABSENT)


@dataclass
class ModeEntry:
    mode: str
    t: float


@dataclass
class PhaseEntry:
    phase: int
    name: str
    law: str
    t: float


@dataclass
class EventEntry:
    kind: str
    t: float
    source: str
    x: float
    z: float
    phi: float
    xd: float
    zd: float
    phid: float


@dataclass
class ScenarioInfo:
    name: str
    description: str
    source: str
    resolved: Json


@dataclass
class FinalState:
    t: NanFloat
    seq: int
    mode: str
    x: NanFloat
    z: NanFloat
    phi: NanFloat
    xd: NanFloat
    zd: NanFloat
    phid: NanFloat
    alpha: NanFloat
    beta: NanFloat
    theta: NanFloat
    alphad: NanFloat
    betad: NanFloat
    thetad: NanFloat
    u_M: NanFloat
    u_M_cmd: NanFloat
    u_F: NanFloat
    F_X: NanFloat
    F_Z: NanFloat
    N: NanFloat
    N_g: NanFloat


@dataclass
class PhaseQuality:
    phase: int
    name: Optional[str]
    law: Optional[str]
    t_start: NanFloat
    t_end: NanFloat
    max_position_error_m: Optional[float]
    max_abs_phi_rad: Optional[float]
    max_abs_u_f_n: Optional[float]
    saturation_s: Optional[float]
    touchdown_speed_m_s: Optional[float]


@dataclass
class MissionQuality:
    liftoff_t_s: Optional[float]
    liftoff_tilt_rad: Optional[float]
    max_abs_phi_ff_rad: Optional[float]
    max_abs_phi_ff_after_half_second_rad: Optional[float]
    lateral_excursion_2s_m: Optional[float]
    min_foot_clearance_m: Optional[float]
    final_touchdown_t_s: Optional[float]
    final_touchdown_speed_m_s: Optional[float]


@dataclass
class FlightQuality:
    phases: List[PhaseQuality]
    mission: MissionQuality


@dataclass
class Percentiles:
    count: int
    p50_us: float
    p90_us: float
    p99_us: float
    p99_9_us: float
    p99_99_us: float
    max_us: float
    mean_us: float


@dataclass
class BusyPollOrder:
    steps_out_of_order: int
    redraws: int
    fallbacks: int
    fallback_at_step: Optional[int]
    out_of_order_at_end: bool


@dataclass
class WaitChoice:
    requested: str
    chosen: str
    reason: str
    pin: Optional[str]


@dataclass
class Timing:
    latency_us: Dict[str, Percentiles]
    deadline_misses: int
    held_steps: int
    dead_peer_waits: int
    late_steps: int
    stalls: int
    late_commands: int
    rejected_commands: int
    busy_poll_order: BusyPollOrder
    wait: WaitChoice
    recorder_gaps: int
    pm_qos: Optional[str]


@dataclass
class LauncherDetection:
    recorder_step: int
    sim_time_s: float
    monotonic_ns: int
    ms_after_kill: Optional[float]


@dataclass
class PlantDetection:
    failsafe_from_step: int
    last_command_before: Optional[int]
    delay_steps: Optional[int]
    ms_after_kill: Optional[float]
    causes: List[str]


@dataclass
class Failure:
    process: str
    pid: int
    status: str
    last_error: Optional[str]
    detected_by_launcher: LauncherDetection
    handling: str
    restarted_pid: Optional[int]
    died_t: float
    failsafe_t: Optional[float]
    landed_t: Optional[float]
    detected_by_plant: Optional[PlantDetection]


@dataclass
class FailsafeSpan:
    from_step: int
    to_step: int
    t_from: float
    causes: List[str]
    last_command_before: Optional[int]
    detection_delay_steps: Optional[int]
    flagged_stamp_ns: int


@dataclass
class FailsafeReport:
    law: str
    steps: int
    spans: List[FailsafeSpan]


@dataclass
class RecorderInvalid:
    state: int
    mode: int
    command: int


@dataclass
class InputHygiene:
    plant_rejected_commands: int
    supervisor_rejected_states: int
    controller_rejected_inputs: int
    states_lost: int
    modes_lost: int
    commands_lost: int
    recorder_invalid: RecorderInvalid


@dataclass
class WatchdogReport:
    hold_ms: float
    failsafe_ms: float
    silent_steps: int
    silences: int
    longest_silence_steps: int
    longest_silence_ms: float


@dataclass
class Injection:
    """One `--inject` fault as applied; `applied` is True/False, or who applied it instead."""

    spec: str
    applied: Union[bool, str]
    recorder_step: Optional[int] = _maybe()
    sim_time_s: Optional[float] = _maybe()
    monotonic_ns: Optional[int] = _maybe()
    pid: Optional[int] = _maybe()
    note: Optional[str] = _maybe()


@dataclass
class RemoteSeat:
    """The gateway's seat.json."""

    holder: Optional[str]
    refused_claims: int
    ignored_foreign_commands: int
    ignored_foreign_seat_tokens: int


@dataclass
class Reliability:
    failures: List[Failure]
    injections: List[Injection]
    restart_on_failure: List[str]
    failsafe: FailsafeReport
    input_hygiene: InputHygiene
    watchdog: WatchdogReport
    remote_seat: Optional[RemoteSeat] = _maybe()


@dataclass
class BridgeSummary:
    """The viewer-bridge's summary line, or, when it died, what became of it."""

    bridge_drops: int = _maybe()
    bus_gaps: int = _maybe()
    steps_logged: int = _maybe()
    cpu_s: float = _maybe()
    mode_gaps: int = _maybe()
    command_gaps: int = _maybe()
    live_drops: int = _maybe()
    live_steps_logged: int = _maybe()
    file_segments: int = _maybe()
    end: str = _maybe()
    errors: List[str] = _maybe()
    died: bool = _maybe()
    status: str = _maybe()
    at_step: int = _maybe()
    recording: str = _maybe()


@dataclass
class ProcessEntry:
    name: str
    pid: int
    status: str
    log: str
    options: List[str]


@dataclass
class ExternalSeat:
    role: str
    pid: int


@dataclass
class TraceChecksum:
    file: str
    bytes: int
    fnv1a64: str


@dataclass
class Seal:
    protocol_version: int
    physics_fingerprint: str
    trace: Optional[TraceChecksum]


@dataclass
class ReplayCompared:
    rows: int
    rows_original: int
    rows_replay: int
    up_to_t: Optional[float]
    columns: List[str]
    events: bool


@dataclass
class ReplayVerdict:
    of: str
    run_id: str
    timing_mode: str
    # `dfav replay --from T`, and who flew each seat before it (null without --from).
    # `from` is a Python keyword: the key "from" reads into `from_`.
    from_: Optional[float]
    controller: Optional[str]
    supervisor: Optional[str]
    exact: bool
    compared: ReplayCompared
    first_difference: Optional[Json]
    event_difference: Optional[Json]
    summary: str


@dataclass
class LinkReport:
    delay_s: float
    jitter: Json
    loss: float
    seed: int
    sent: int
    lost: int
    overtaken: int
    applied: int
    realised_loss: NanFloat
    realised_delay_mean_s: NanFloat
    realised_jitter_std_s: NanFloat
    realised_delay_min_s: NanFloat
    realised_delay_max_s: NanFloat


@dataclass
class NoiseReport:
    std: float
    bias: float
    quantum: float
    samples: int
    realised_std: NanFloat
    realised_bias: NanFloat


@dataclass
class SensorsReport:
    delay_s: float
    delay_steps: int
    seed: int
    fields: Dict[str, NoiseReport]


@dataclass
class Report:
    dfav_version: str
    scenario: ScenarioInfo
    parameters: Json
    model: Json
    timing_mode: str
    rate_hz: float
    wait_strategy: str
    run_id: str
    steps: int
    sim_time_s: float
    wall_time_s: float
    steps_per_second: float
    exit_reason: str
    completed: bool
    failure: Optional[str]
    modes: List[ModeEntry]
    estimated_modes: List[ModeEntry]
    laws: List[ModeEntry]
    phases: List[PhaseEntry]
    events: List[EventEntry]
    final_state: Optional[FinalState]
    figures: Dict[str, Optional[float]]
    flight_quality: FlightQuality
    timing: Timing
    bridge: Optional[BridgeSummary]
    reliability: Reliability
    bridge_drops: Optional[int]
    processes: List[ProcessEntry]
    external_seats: List[ExternalSeat]
    record: Seal = _maybe()
    replay: ReplayVerdict = _maybe()
    link: LinkReport = _maybe()
    sensors: SensorsReport = _maybe()


def _key(name: str) -> str:
    """The JSON key of a field (a trailing underscore escapes a Python keyword)."""
    return name[:-1] if name.endswith("_") else name


_HINTS: Dict[type, Dict[str, Any]] = {}


def _hints(cls):
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _fail(path, why):
    raise ReportFormatError(f"report.json {path or '(top)'}: {why}")


def _read(tp, v, path):
    """`v` (parsed JSON) as type `tp`; ReportFormatError naming `path` if it is not one."""
    if tp is Any:
        return v
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is Union:
        if type(None) in args and v is None:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            # Optional[X]: X's own error says what is wrong, and where.
            return _read(inner[0], v, path)
        for a in inner:
            try:
                return _read(a, v, path)
            except ReportFormatError:
                pass
        _fail(path, f"{v!r} is none of {[getattr(a, '__name__', a) for a in inner]}")
    if origin is list:
        if not isinstance(v, list):
            _fail(path, f"expected a list, found {v!r}")
        return [_read(args[0], x, f"{path}[{i}]") for i, x in enumerate(v)]
    if origin is dict:
        if not isinstance(v, dict):
            _fail(path, f"expected an object, found {v!r}")
        return {k: _read(args[1], x, f"{path}.{k}") for k, x in v.items()}
    if dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            _fail(path, f"expected an object ({tp.__name__}), found {v!r}")
        fields = {_key(f.name): f for f in dataclasses.fields(tp)}
        unknown = sorted(set(v) - set(fields))
        if unknown:
            _fail(path, f"key(s) {unknown} not in {tp.__name__} (python/dfav/report.py)")
        hints = _hints(tp)
        kwargs = {}
        for key, f in fields.items():
            sub = f"{path}.{key}" if path else key
            if key not in v:
                if f.default is ABSENT:
                    kwargs[f.name] = ABSENT
                    continue
                _fail(sub, f"missing (required by {tp.__name__})")
            kwargs[f.name] = _read(hints[f.name], v[key], sub)
        return tp(**kwargs)
    if tp is NanFloat:
        if v is None:
            return math.nan
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
        _fail(path, f"expected a number or null, found {v!r}")
    if tp is float:
        # JSON has one number type: serde writes a float with a fraction (1.0), but accept 1.
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
        _fail(path, f"expected a number, found {v!r}")
    if tp is int:
        if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
            return v
        _fail(path, f"expected an unsigned integer, found {v!r}")
    if tp is bool:
        if isinstance(v, bool):
            return v
        _fail(path, f"expected true or false, found {v!r}")
    if tp is str:
        if isinstance(v, str):
            return v
        _fail(path, f"expected a string, found {v!r}")
    raise TypeError(f"report.py: no reader for {tp!r} at {path}")


def parse_report(data: Union[str, bytes, dict]) -> Report:
    """A report from report.json's text (or its parsed JSON); ReportFormatError if it is not one."""
    if not isinstance(data, dict):
        try:
            data = json.loads(data)
        except json.JSONDecodeError as e:
            raise ReportFormatError(f"report.json is not JSON: {e}") from e
    return _read(Report, data, "")


def load_report(path) -> Report:
    """Read a run folder's report.json (or the report.json at `path`)."""
    p = Path(path)
    if p.is_dir():
        p = p / "report.json"
    return parse_report(p.read_text())


def _write(v):
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        out = {}
        for f in dataclasses.fields(v):
            x = getattr(v, f.name)
            if x is ABSENT:
                continue
            out[_key(f.name)] = _write(x)
        return out
    if isinstance(v, list):
        return [_write(x) for x in v]
    if isinstance(v, dict):
        return {k: _write(x) for k, x in v.items()}
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def report_to_json(report: Report) -> dict:
    """The report as parsed JSON again (what `json.loads` gives for the file it was read from)."""
    return _write(report)
