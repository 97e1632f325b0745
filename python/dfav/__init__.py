"""dfav: take the controller or supervisor seat of a dfav run, or read a run's log.

    with dfav.ControllerSeat(run_id) as seat:
        for state, mode in seat:
            seat.reply(u_c=..., u_f=...)

The run is started with `dfav run SCENARIO --external controller` (or `--external supervisor`).
A run started with `--remote controller --zenoh-listen ENDPOINT` is flown from any host with
`dfav.ZenohControllerSeat(run_id, connect=ENDPOINT)` (docs/remote.md), the same iteration.
docs/protocol.md describes the messages and the step handshake; the structures are generated
from the Rust types (`wire.py`, like include/dfav.h). A run's report.json reads as typed
`dfav.Report` with `dfav.load_report(run_folder)`, strictly (`report.py`).
"""

from . import wire
from .errors import DfavError, ProtocolMismatch, RunEnded, RunNotFound, SeatTaken
from .log import LogReader
from .report import Report, ReportFormatError, load_report, parse_report
from .seat import ControllerSeat, SupervisorSeat, ZenohControllerSeat
from .transport import Iceoryx2Transport, iceoryx2_config
from .wire import PROTOCOL_VERSION, Command, Heartbeat, Mode, Seat, State

__all__ = [
    "wire",
    "PROTOCOL_VERSION",
    "State",
    "Mode",
    "Command",
    "Heartbeat",
    "Seat",
    "ControllerSeat",
    "SupervisorSeat",
    "ZenohControllerSeat",
    "LogReader",
    "Report",
    "ReportFormatError",
    "load_report",
    "parse_report",
    "Iceoryx2Transport",
    "iceoryx2_config",
    "DfavError",
    "RunNotFound",
    "SeatTaken",
    "ProtocolMismatch",
    "RunEnded",
]
