"""The zenoh transport of a seat: the controller's seat of a run served by `dfav run --remote
controller --zenoh-listen ENDPOINT` on another host (docs/remote.md).

It implements the interface seat.py uses (`join`, `claim`, `subscribe`, `publish`,
`process_alive`, `close`) over the run's zenoh keys:

- `dfav/<run-id>/run` (a queryable): the run's description (JSON: run id, protocol version,
  timing mode, scenario); the claim asks it and checks the protocol version;
- `dfav/<run-id>/claim` (a queryable): the claim itself, JSON `{"protocol": N, "name": "..."}`;
  the first claimant gets `{"granted": true, "token": T, "mode": ...}`, every later one
  `{"granted": false, "why": "run R: the controller seat is held by NAME"}` (SeatTaken here);
- `dfav/<run-id>/state`, `.../mode` (in) and `.../command/<T>` (out): the messages' bytes in the
  C header's layout, little-endian;
- `dfav/<run-id>/beat/<T>` (out, lockstep): this seat's heartbeat "step k handled" when it sent
  no Command k (a beat right after Command k says nothing new and is not put);
- `dfav/<run-id>/alive/gateway`: the sim side's liveliness token (its end is the run's end, as
  the plant's process is for a local seat);
- `dfav/<run-id>/alive/seat/<T>`: this seat's liveliness token, declared at its first READY
  beat (its subscribers exist then): the sim side's gateway starts the run when it appears, and
  its end after the start is the seat's failure (the run fails safe at once).

The seat token T is the grant's secret: the sim side ignores (and counts) Commands on any other
key.
"""

import collections
import ctypes
import json
import socket
import threading
import time

import zenoh

from . import wire
from .errors import ProtocolMismatch, RunNotFound, SeatTaken

# How often an unanswered query of the run's description is sent again, and how long each waits
# for its answer (seconds).
QUERY_REPEAT_S = 0.2
QUERY_TIMEOUT_S = 1.0
# After this long without any message, `process_alive` asks whether the sim side's liveliness
# token is still there (a client whose router vanished is not always told of the token's end).
QUIET_CHECK_S = 1.0
LIVELINESS_QUERY_TIMEOUT_S = 0.5
# How many such queries in a row must go unanswered before the sim side counts as gone (on a
# loaded host an answer can take longer than the query's timeout).
QUIET_CHECKS_TO_GIVE_UP = 3
# The pid the sim side's liveliness stands under in the seat's plant heartbeats (the plant's
# process is on the other host; `process_alive` answers for the sim side as a whole).
SIM_SIDE_PID = 1


def key(run_id, topic):
    """The zenoh key of `topic` in run `run_id`: dfav/<run-id>/<topic>."""
    return f"{wire.SERVICE_PREFIX}{run_id}/{topic}"


def client_config(connect, config_file=None):
    """A zenoh client configuration that connects to `connect` (an endpoint or a list), listens
    nowhere and scouts neither by multicast nor by gossip (as `dfav attach`); `config_file` (a
    zenoh JSON5 file: user/password, TLS certificates) sets the rest."""
    endpoints = [connect] if isinstance(connect, str) else list(connect)
    if not endpoints:
        raise ValueError("connect: give the sim side's endpoint, e.g. tcp/127.0.0.1:7447")
    config = zenoh.Config.from_file(str(config_file)) if config_file is not None else zenoh.Config()
    config.insert_json5("mode", json.dumps("client"))
    config.insert_json5("connect/endpoints", json.dumps(endpoints))
    config.insert_json5("listen/endpoints", json.dumps([]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    return config


class _Inbox:
    """Messages of one key, copied by zenoh's callback; `wait` blocks until one may be there."""

    def __init__(self, msg_type):
        self._type = msg_type
        self._items = collections.deque()
        self._ready = threading.Condition()
        self.last_ns = time.monotonic_ns()

    def push(self, msg):
        with self._ready:
            self._items.append(msg)
            self.last_ns = time.monotonic_ns()
            self._ready.notify_all()

    def on_sample(self, sample):
        data = sample.payload.to_bytes()
        if len(data) != ctypes.sizeof(self._type):
            # The sim side puts exactly the struct's bytes; anything else is not a message of it.
            return
        self.push(self._type.from_buffer_copy(data))

    def try_recv(self):
        with self._ready:
            return self._items.popleft() if self._items else None

    def wait(self, timeout_s):
        with self._ready:
            if not self._items:
                self._ready.wait(max(timeout_s, 0.0))


class _CommandOut:
    """Puts each Command's bytes on `dfav/<run-id>/command/<token>`."""

    def __init__(self, publisher, transport):
        self._publisher = publisher
        self._transport = transport

    def update_connections(self):
        pass

    def send(self, msg):
        self._publisher.put(bytes(msg))
        self._transport._last_command = msg.header.seq


class _SeatBeats:
    """The seat's heartbeats: the first READY declares the seat's liveliness token (the sim side
    starts the run when it sees it); a RUNNING beat for a step this seat sent no Command for goes
    to `dfav/<run-id>/beat/<token>` (lockstep: the sim side then reports the step handled
    without a Command, as the local bus does); the others stay here."""

    def __init__(self, transport):
        self._transport = transport
        self._publisher = None

    def update_connections(self):
        pass

    def send(self, msg):
        t = self._transport
        if msg.life == wire.LIFE_READY:
            t._declare_seat()
        elif msg.life == wire.LIFE_RUNNING and msg.step != t._last_command:
            if self._publisher is None:
                self._publisher = t._loop_publisher(key(t.run_id, f"beat/{t._token}"))
            self._publisher.put(bytes(msg))


class ZenohTransport:
    """A seat's zenoh session with the sim side of run `run_id`, reached at `connect`."""

    def __init__(self, run_id, connect, timeout=30.0, config=None, name=None):
        self.run_id = run_id
        self._config = client_config(connect, config)
        self._name = name
        self._connect = connect
        self._timeout = timeout
        self._session = None
        self._keep = []
        self._seat_token = None
        self._token = None
        self._last_command = None
        self._sim = None
        self._sim_present = False
        self._unanswered = 0
        self._inboxes = []

    def join(self, role_name):
        """Open the zenoh session, retried until the sim side accepts or the timeout passes."""
        if role_name != "controller":
            raise ValueError(f"the {role_name} seat is not served over zenoh (only the controller's)")
        zenoh.init_log_from_env_or("error")
        deadline = time.monotonic() + self._timeout
        while True:
            try:
                self._session = zenoh.open(self._config)
                return
            except zenoh.ZError as e:
                if time.monotonic() >= deadline:
                    raise RunNotFound(f"{self._connect} did not accept a zenoh session within {self._timeout} s ({e})") from None
                time.sleep(QUERY_REPEAT_S)

    def _describe(self, timeout_s):
        """The run's description (a dict), asked again until the sim side answers."""
        k = key(self.run_id, "run")
        deadline = time.monotonic() + timeout_s
        while True:
            for reply in self._session.get(k, timeout=QUERY_TIMEOUT_S):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_bytes().decode("utf-8"))
            if time.monotonic() >= deadline:
                raise RunNotFound(
                    f"no run {self.run_id} answers on {k} at {self._connect} within {timeout_s} s "
                    f"(start it with: dfav run SCENARIO --run-id {self.run_id} --remote controller --zenoh-listen ENDPOINT)"
                )
            time.sleep(QUERY_REPEAT_S)

    def _alive_now(self, topic):
        """Does a liveliness token `dfav/<run-id>/alive/<topic>` answer?"""
        replies = self._session.liveliness().get(key(self.run_id, f"alive/{topic}"), timeout=LIVELINESS_QUERY_TIMEOUT_S)
        return any(r.ok is not None for r in replies)

    def claim(self, role_name, claim, timeout_s):
        """The sim side's answer to the claim: granted (with the seat token) when the run speaks
        this package's protocol version and no other remote seat holds the seat."""
        info = self._describe(timeout_s)
        if info.get("protocol") != claim.protocol:
            raise ProtocolMismatch(
                f"run {self.run_id} speaks dfav protocol v{info.get('protocol')}, this package v{claim.protocol}"
            )
        name = self._name or f"python seat (pid {claim.pid} on {socket.gethostname()})"
        request = json.dumps({"protocol": claim.protocol, "name": name})
        k = key(self.run_id, "claim")
        verdict = None
        for reply in self._session.get(k, payload=request, timeout=QUERY_TIMEOUT_S * 5):
            if reply.ok is not None:
                verdict = json.loads(reply.ok.payload.to_bytes().decode("utf-8"))
                break
        if verdict is None:
            raise RunNotFound(f"run {self.run_id}: no answer to the claim on {k}")
        if not verdict.get("granted"):
            raise SeatTaken(verdict.get("why", f"run {self.run_id}: the {role_name} seat was refused"))
        self._token = verdict["token"]
        reply = wire.Seat.from_buffer_copy(bytes(claim))
        reply.verdict = wire.SEAT_GRANTED
        reply.timing = wire.TIMING_REALTIME if info.get("mode") == "realtime" else wire.TIMING_LOCKSTEP
        return reply

    def _watch_sim_side(self, inbox):
        def on_token(sample):
            present = sample.kind == zenoh.SampleKind.PUT
            self._sim_present = present
            if present:
                hb = wire.Heartbeat(role=wire.ROLE_PLANT, pid=SIM_SIDE_PID, life=wire.LIFE_RUNNING, step=0)
                inbox.push(hb)

        self._sim = inbox
        sub = self._session.liveliness().declare_subscriber(key(self.run_id, "alive/gateway"), on_token, history=True)
        self._keep.append(sub)

    def subscribe(self, topic, msg_type, wake=False, versioned=True, buffer=16):
        """State or Mode from the sim side; the plant's heartbeats stand for the sim side's
        liveliness token."""
        inbox = _Inbox(msg_type)
        if topic == f"{wire.TOPIC_HEARTBEAT}/plant":
            self._watch_sim_side(inbox)
            return inbox
        if topic not in (wire.TOPIC_STATE, wire.TOPIC_MODE):
            raise ValueError(f"topic {topic} is not served over zenoh")
        self._keep.append(self._session.declare_subscriber(key(self.run_id, topic), inbox.on_sample))
        self._inboxes.append(inbox)
        return inbox

    def publish(self, topic, msg_type, notify=True, versioned=True):
        """Commands to the sim side (no batching, never dropped, the highest priority, as the
        gateway's own publishers); the seat's heartbeats (see `_SeatBeats`)."""
        if topic == f"{wire.TOPIC_HEARTBEAT}/controller":
            return _SeatBeats(self)
        if topic != wire.TOPIC_COMMAND:
            raise ValueError(f"topic {topic} is not served over zenoh")
        return _CommandOut(self._loop_publisher(key(self.run_id, f"{topic}/{self._token}")), self)

    def _loop_publisher(self, k):
        publisher = self._session.declare_publisher(
            k,
            congestion_control=zenoh.CongestionControl.BLOCK,
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )
        self._keep.append(publisher)
        return publisher

    def _declare_seat(self):
        if self._seat_token is None:
            self._seat_token = self._session.liveliness().declare_token(key(self.run_id, f"alive/seat/{self._token}"))

    def process_alive(self, pid):
        """Is the sim side still there? Its liveliness token, asked again after a quiet second."""
        if not self._sim_present:
            return False
        last = max([i.last_ns for i in self._inboxes], default=0)
        if time.monotonic_ns() - last > QUIET_CHECK_S * 1e9:
            self._unanswered = 0 if self._alive_now("gateway") else self._unanswered + 1
            if self._unanswered >= QUIET_CHECKS_TO_GIVE_UP:
                self._sim_present = False
            for i in self._inboxes:
                i.last_ns = time.monotonic_ns()
        return self._sim_present

    def close(self):
        if self._seat_token is not None:
            self._seat_token.undeclare()
            self._seat_token = None
        for item in reversed(self._keep):
            undeclare = getattr(item, "undeclare", None)
            if undeclare is not None:
                undeclare()
        self._keep.clear()
        if self._session is not None:
            self._session.close()
            self._session = None
