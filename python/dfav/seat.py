"""The seats: take the controller or the supervisor role of a dfav run.

The logic of a seat (the claim, the step order, the reply's header, sequence, law and flags, the
heartbeats) lives here; the transport (transport.py) only carries messages.
"""

import ctypes
import os
import time

from . import wire
from .errors import DfavError, ProtocolMismatch, RunEnded
from .transport import Iceoryx2Transport

# How often a seat waiting for its first message announces READY, and how often a seat waiting
# for its next message checks that the plant still exists (seconds).
READY_EVERY_S = 0.005
LIVENESS_EVERY_S = 0.1
# How long a controller seat waits for State k once Mode k is in (lockstep, realtime).
STATE_WAIT_LOCKSTEP_S = 0.5
STATE_WAIT_REALTIME_S = 0.001


def _now_ns():
    return time.monotonic_ns()


def _sizes():
    return (ctypes.sizeof(wire.State), ctypes.sizeof(wire.Mode), ctypes.sizeof(wire.Command), ctypes.sizeof(wire.Heartbeat))


class _Seat:
    """What both seats share: the claim, the heartbeat, the plant's liveness."""

    ROLE = None
    ROLE_NAME = None

    def __init__(self, run_id, timeout=30.0, transport=None, _claim_protocol=None):
        self.run_id = run_id
        self.timeout = timeout
        self.realtime = False
        self.pid = os.getpid()
        self._transport = transport if transport is not None else Iceoryx2Transport(run_id)
        self._claim_protocol = wire.PROTOCOL_VERSION if _claim_protocol is None else _claim_protocol
        self._beat_seq = 0
        self._current = None
        self._replied = False
        self._plant_pid = 0
        self._open = False
        # Realtime: steps passed over because a newer one had already arrived.
        self.skipped = 0

    # -- joining -----------------------------------------------------------------------------
    def __enter__(self):
        t = self._transport
        t.join(self.ROLE_NAME)
        state_size, mode_size, command_size, heartbeat_size = _sizes()
        claim = wire.Seat(
            magic=wire.SEAT_MAGIC, protocol=self._claim_protocol, role=self.ROLE, pid=self.pid,
            verdict=wire.SEAT_CLAIM, timing=0, state_size=state_size, mode_size=mode_size,
            command_size=command_size, heartbeat_size=heartbeat_size,
        )
        reply = t.claim(self.ROLE_NAME, claim, self.timeout)
        if reply.verdict != wire.SEAT_GRANTED:
            t.close()
            raise ProtocolMismatch(
                f"run {self.run_id} refused the {self.ROLE_NAME} seat: this package speaks dfav protocol "
                f"v{claim.protocol} (State/Mode/Command/Heartbeat {list(_sizes())} bytes), the run speaks "
                f"v{reply.protocol} ({[reply.state_size, reply.mode_size, reply.command_size, reply.heartbeat_size]} bytes)"
            )
        self.realtime = reply.timing == wire.TIMING_REALTIME
        self._heartbeat = t.publish(f"{wire.TOPIC_HEARTBEAT}/{self.ROLE_NAME}", wire.Heartbeat, notify=False)
        self._plant = t.subscribe(f"{wire.TOPIC_HEARTBEAT}/plant", wire.Heartbeat, buffer=64)
        self._open_loop(t)
        self._open = True
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False

    def close(self):
        """Leave the run (the node and its ports go)."""
        self._open = False
        for name in ("_heartbeat", "_plant", "_in", "_states", "_out"):
            if hasattr(self, name):
                delattr(self, name)
        self._transport.close()

    # -- liveness ----------------------------------------------------------------------------
    def _beat(self, life, step):
        self._beat_seq += 1
        hb = wire.Heartbeat(role=self.ROLE, pid=self.pid, life=life, step=step)
        hb.header.protocol = wire.PROTOCOL_VERSION
        hb.header.seq = self._beat_seq
        hb.header.stamp_ns = _now_ns()
        self._heartbeat.send(hb)

    def _check_plant(self):
        """Raise RunEnded when the plant's process is gone."""
        while True:
            hb = self._plant.try_recv()
            if hb is None:
                break
            self._plant_pid = hb.pid
        if self._plant_pid and not self._transport.process_alive(self._plant_pid):
            raise RunEnded(f"run {self.run_id}: the plant (pid {self._plant_pid}) is gone")

    def _take(self):
        """The next buffered input. Realtime: the newest (a step whose deadline passed is not
        answered any more: answering it would make every later step late too); the steps
        passed over are counted in `skipped`."""
        msg = self._in.try_recv()
        if msg is None or not self.realtime:
            return msg
        while True:
            newer = self._in.try_recv()
            if newer is None:
                return msg
            if newer.header.seq != msg.header.seq:
                self.skipped += 1
            msg = newer

    def _next(self, first):
        """The next message of the seat's input, waiting; READY beats before the first."""
        deadline = time.monotonic() + self.timeout
        last_check = last_ready = 0.0
        while True:
            msg = self._take()
            if msg is not None:
                return msg
            now = time.monotonic()
            if first and now - last_ready >= READY_EVERY_S:
                self._beat(wire.LIFE_READY, 0)
                last_ready = now
            if now - last_check >= LIVENESS_EVERY_S:
                self._check_plant()
                last_check = now
                if first and now > deadline:
                    raise RunEnded(f"run {self.run_id}: no step came within {self.timeout} s")
            self._in.wait(READY_EVERY_S if first else LIVENESS_EVERY_S)

    def _after_reply(self, k):
        self._replied = True
        if not self.realtime:
            # Lockstep: "step k handled" (the plant tells a lost message from a slow one by it).
            self._beat(wire.LIFE_RUNNING, k)

    def _take_current(self):
        if not self._open or self._current is None:
            raise DfavError("reply() belongs inside the iteration over the seat (one reply per step)")
        if self._replied:
            raise DfavError(f"step {self._current[-1]}: already replied")
        return self._current


class ControllerSeat(_Seat):
    """The controller's seat: iterating yields (State k, Mode k) once per step, in order, and
    stops after the terminal step; `reply(u_c, u_f)` sends Command k."""

    ROLE = wire.ROLE_CONTROLLER
    ROLE_NAME = "controller"

    def _open_loop(self, t):
        # State k arrives before Mode k: polled, never woken on (no listener on the plant's send).
        self._states = t.subscribe(wire.TOPIC_STATE, wire.State)
        self._in = t.subscribe(wire.TOPIC_MODE, wire.Mode, wake=True)
        self._out = t.publish(wire.TOPIC_COMMAND, wire.Command)
        self._state = None

    def _state_for(self, mode):
        """State k for Mode k (the resample State k for a resampled Mode k); a State k still
        missing after the wait is replaced by the last one, flagged STATE_LOST."""
        k = mode.header.seq
        resample = mode.flags & wire.CHAIN_FLAG_RESAMPLE != 0
        upstream_lost = mode.flags & wire.CHAIN_FLAG_STATE_LOST != 0

        def behind(s):
            return s.header.seq < k or (resample and s.header.seq == k and not s.flags & wire.STATE_FLAG_RESAMPLE)

        wait = 0.0 if upstream_lost else (STATE_WAIT_REALTIME_S if self.realtime else STATE_WAIT_LOCKSTEP_S)
        give_up = time.monotonic() + wait
        while self._state is None or behind(self._state):
            s = self._states.try_recv()
            if s is not None:
                self._state = s
                continue
            if time.monotonic() >= give_up:
                break
            self._states.wait(give_up - time.monotonic())
        if self._state is None:
            raise RunEnded(f"run {self.run_id}: Mode {k} came without any State")
        lost = 0 if self._state.header.seq == k else wire.CHAIN_FLAG_STATE_LOST
        return self._state, lost

    def __iter__(self):
        first = True
        while True:
            mode = self._next(first)
            first = False
            received = _now_ns()
            state, lost = self._state_for(mode)
            k = mode.header.seq
            self._current = (state, mode, received, lost, k)
            self._replied = False
            yield state, mode
            terminal = state.header.seq == k and state.flags & wire.STATE_FLAG_TERMINAL
            if terminal:
                if not self._replied:
                    self.reply(0.0, 0.0)
                self._beat(wire.LIFE_DONE, k)
                self._current = None
                return

    def reply(self, u_c, u_f, *, law=None, sat=0, f1=0.0, f2=0.0, lambda_hat=0.0, err=(0.0, 0.0, 0.0, 0.0)):
        """Send Command k: commanded thrust u_c = u_M^c (N, along the body axis, in [0, u_M_max])
        and flap force u_f = u_F (N, in [-u_F_max, u_F_max]). The package fills the header, the
        sequence, the chain's stamps, the law (Mode k's unless given) and the flags (Mode k's,
        forwarded). A non-finite or out-of-range input is sent as given: the plant rejects it."""
        state, mode, received, lost, k = self._take_current()
        c = wire.Command()
        c.header.protocol = wire.PROTOCOL_VERSION
        c.header.seq = k
        c.state_stamp_ns = mode.state_stamp_ns
        c.state_recv_ns = mode.state_recv_ns
        c.mode_stamp_ns = mode.header.stamp_ns
        c.mode_recv_ns = received
        c.u_m_cmd = u_c
        c.u_f = u_f
        c.law = mode.law if law is None else law
        c.sat = sat
        c.flags = mode.flags | lost
        c.f1, c.f2, c.lambda_hat = f1, f2, lambda_hat
        for i, e in enumerate(err):
            c.err[i] = e
        c.mode = mode
        c.header.stamp_ns = _now_ns()
        self._out.send(c)
        self._after_reply(k)


class ZenohControllerSeat(ControllerSeat):
    """The controller's seat of a run served over zenoh (`dfav run SCENARIO --remote controller
    --zenoh-listen ENDPOINT`), taken from any host that reaches ENDPOINT (`connect`, an endpoint
    such as "tcp/192.0.2.1:7447" or a list of them). The same iteration and `reply` as
    `ControllerSeat`; `timeout` bounds the wait for the sim side to accept and answer; `config`
    is a zenoh JSON5 file (user/password, TLS certificates); `name` is how the seat is shown to
    the sim side and to later claimants (default: "python seat (pid P on HOST)"). A seat held
    by another claimant raises SeatTaken with the sim side's reason."""

    def __init__(self, run_id, connect, timeout=30.0, config=None, name=None):
        from .zenoh_transport import ZenohTransport

        transport = ZenohTransport(run_id, connect, timeout, config=config, name=name)
        super().__init__(run_id, timeout, transport=transport)


class SupervisorSeat(_Seat):
    """The supervisor's seat: iterating yields State k once per step (and the resample State
    of a contact inside a step), in order, and stops after the terminal step; `reply(...)`
    sends Mode k, the decision the controller computes on."""

    ROLE = wire.ROLE_SUPERVISOR
    ROLE_NAME = "supervisor"

    def _open_loop(self, t):
        self._in = t.subscribe(wire.TOPIC_STATE, wire.State, wake=True)
        self._out = t.publish(wire.TOPIC_MODE, wire.Mode)

    def __iter__(self):
        first = True
        while True:
            state = self._next(first)
            first = False
            received = _now_ns()
            k = state.header.seq
            self._current = (state, received, k)
            self._replied = False
            yield state
            if state.flags & wire.STATE_FLAG_TERMINAL:
                if not self._replied:
                    self.reply(est_mode=state.mode, law=wire.LAW_OFF)
                self._beat(wire.LIFE_DONE, k)
                self._current = None
                return

    def reply(self, est_mode, law, reference=None, *, phase=0, phase_t0=0.0, flags=0):
        """Send Mode k: the estimated mode (wire.PLANT_MODE_*), the law (wire.LAW_*), the
        reference (16 floats x_r[0..5], z_r[0..5], theta_r[0..3], beta_r[0..3], or a dict with
        those four keys: value and derivatives, m and rad), the phase and its start time, and the
        supervisor flags (wire.MODE_FLAG_*). The package fills the header, the sequence, the
        stamps and the resample flag."""
        state, received, k = self._take_current()
        m = wire.Mode()
        m.header.protocol = wire.PROTOCOL_VERSION
        m.header.seq = k
        m.state_stamp_ns = state.header.stamp_ns
        m.state_recv_ns = received
        m.est_mode = est_mode
        m.law = law
        m.phase = phase
        m.phase_t0 = phase_t0
        m.flags = flags | (wire.CHAIN_FLAG_RESAMPLE if state.flags & wire.STATE_FLAG_RESAMPLE else 0)
        values = _reference_values(reference)
        for i, v in enumerate(values):
            m.reference[i] = v
        m.header.stamp_ns = _now_ns()
        self._out.send(m)
        self._after_reply(k)


def _reference_values(reference):
    if reference is None:
        return [0.0] * 16
    if isinstance(reference, dict):
        parts = [(reference.get(key, ()), n) for key, n in (("x", 5), ("z", 5), ("theta", 3), ("beta", 3))]
        values = []
        for part, n in parts:
            part = list(part) + [0.0] * (n - len(part))
            values.extend(part[:n])
        return values
    values = list(reference)
    if len(values) != 16:
        raise ValueError(f"reference: 16 values expected (x_r[5], z_r[5], theta_r[3], beta_r[3]), got {len(values)}")
    return values
