"""The seat's logic (claim, step order, replies, liveness) over a transport made of queues: the
same interface the iceoryx2 and zenoh transports implement, without a run."""

from collections import deque

import pytest

from dfav import wire
from dfav.errors import DfavError, ProtocolMismatch, RunEnded
from dfav.seat import ControllerSeat, SupervisorSeat


class Queue:
    def __init__(self):
        self.items = deque()
        self.sent = []

    def try_recv(self):
        return self.items.popleft() if self.items else None

    def wait(self, timeout_s):
        pass

    def send(self, msg):
        self.sent.append(msg)

    def update_connections(self):
        pass


class QueueTransport:
    """Topics are queues; `claim` answers with `verdict` and `timing`."""

    def __init__(self, verdict=wire.SEAT_GRANTED, timing=0, protocol=wire.PROTOCOL_VERSION):
        self.topics = {}
        self.verdict, self.timing, self.protocol = verdict, timing, protocol
        self.alive = True
        self.closed = False

    def topic(self, name):
        return self.topics.setdefault(name, Queue())

    def join(self, role_name):
        pass

    def claim(self, role_name, claim, timeout_s):
        return wire.Seat(magic=wire.SEAT_MAGIC, protocol=self.protocol, role=claim.role, pid=claim.pid,
                         verdict=self.verdict, timing=self.timing)

    def subscribe(self, topic, msg_type, wake=False, versioned=True, buffer=16):
        return self.topic(topic)

    def publish(self, topic, msg_type, notify=True, versioned=True):
        return self.topic(topic)

    def process_alive(self, pid):
        return self.alive

    def close(self):
        self.closed = True


def state(k, flags=0):
    s = wire.State()
    s.header.protocol = wire.PROTOCOL_VERSION
    s.header.seq = k
    s.t = k * 1e-3
    s.flags = flags
    return s


def mode(k, flags=0, law=wire.LAW_FREE_FLIGHT):
    m = wire.Mode()
    m.header.protocol = wire.PROTOCOL_VERSION
    m.header.seq = k
    m.law = law
    m.flags = flags
    return m


def feed(t, steps, terminal_at):
    for k in steps:
        t.topic(wire.TOPIC_STATE).items.append(state(k, wire.STATE_FLAG_TERMINAL if k == terminal_at else 0))
        t.topic(wire.TOPIC_MODE).items.append(mode(k, flags=wire.MODE_FLAG_ABORT if k == 1 else 0))


def test_a_refused_claim_names_both_protocols_and_leaves():
    t = QueueTransport(verdict=wire.SEAT_REFUSED, protocol=wire.PROTOCOL_VERSION + 1)
    with pytest.raises(ProtocolMismatch, match=f"v{wire.PROTOCOL_VERSION}.*v{wire.PROTOCOL_VERSION + 1}"):
        ControllerSeat("r", transport=t).__enter__()
    assert t.closed


def test_each_step_is_answered_in_order_with_its_sequence_and_the_modes_flags():
    t = QueueTransport()
    feed(t, range(3), terminal_at=2)
    seen = []
    with ControllerSeat("r", transport=t) as seat:
        for s, m in seat:
            seen.append((s.header.seq, m.header.seq))
            if s.header.seq < 2:
                seat.reply(1.5, -0.25, sat=wire.SAT_U_F)
    assert seen == [(0, 0), (1, 1), (2, 2)]
    commands = t.topic(wire.TOPIC_COMMAND).sent
    assert [c.header.seq for c in commands] == [0, 1, 2]
    assert [(c.u_m_cmd, c.u_f) for c in commands] == [(1.5, -0.25), (1.5, -0.25), (0.0, 0.0)]
    assert commands[1].flags & wire.MODE_FLAG_ABORT, "Mode k's flags are forwarded"
    assert all(c.law == wire.LAW_FREE_FLIGHT and c.header.protocol == wire.PROTOCOL_VERSION for c in commands)
    assert commands[0].sat == wire.SAT_U_F
    beats = t.topic(f"{wire.TOPIC_HEARTBEAT}/controller").sent
    assert beats[-1].life == wire.LIFE_DONE and beats[-1].step == 2


def test_a_reply_outside_the_iteration_or_twice_is_refused():
    t = QueueTransport()
    feed(t, range(2), terminal_at=1)
    with ControllerSeat("r", transport=t) as seat:
        with pytest.raises(DfavError, match="inside the iteration"):
            seat.reply(1.0, 0.0)
        for s, _ in seat:
            seat.reply(1.0, 0.0)
            with pytest.raises(DfavError, match=f"step {s.header.seq}: already replied"):
                seat.reply(1.0, 0.0)


def test_a_mode_whose_state_was_lost_is_answered_on_the_last_state_flagged():
    t = QueueTransport()
    t.topic(wire.TOPIC_STATE).items.append(state(0))
    t.topic(wire.TOPIC_MODE).items.extend([mode(0), mode(1, flags=wire.CHAIN_FLAG_STATE_LOST)])
    with ControllerSeat("r", transport=t) as seat:
        it = iter(seat)
        next(it)
        seat.reply(1.0, 0.0)
        s, m = next(it)
        assert (s.header.seq, m.header.seq) == (0, 1)
        seat.reply(1.0, 0.0)
    lost = t.topic(wire.TOPIC_COMMAND).sent[1]
    assert lost.flags & wire.CHAIN_FLAG_STATE_LOST


def test_realtime_answers_the_newest_step_and_counts_the_ones_passed_over():
    t = QueueTransport(timing=wire.TIMING_REALTIME)
    feed(t, range(4), terminal_at=3)
    with ControllerSeat("r", transport=t) as seat:
        steps = [s.header.seq for s, _ in seat]
    assert steps == [3] and seat.skipped == 3


def test_a_plant_that_is_gone_ends_the_iteration_with_run_ended():
    t = QueueTransport()
    hb = wire.Heartbeat(role=wire.ROLE_PLANT, pid=4242, life=wire.LIFE_RUNNING)
    t.topic(f"{wire.TOPIC_HEARTBEAT}/plant").items.append(hb)
    t.alive = False
    with ControllerSeat("r", transport=t, timeout=0.05) as seat:
        with pytest.raises(RunEnded, match="pid 4242"):
            for _ in seat:
                pass


def test_the_supervisor_reply_checks_its_reference():
    t = QueueTransport()
    t.topic(wire.TOPIC_STATE).items.append(state(0, wire.STATE_FLAG_TERMINAL | wire.STATE_FLAG_RESAMPLE))
    with SupervisorSeat("r", transport=t) as seat:
        for _ in seat:
            with pytest.raises(ValueError, match="16 values expected"):
                seat.reply(wire.PLANT_MODE_FF, wire.LAW_FREE_FLIGHT, reference=[0.0] * 3)
            seat.reply(wire.PLANT_MODE_FF, wire.LAW_FREE_FLIGHT, reference={"x": [0.5, 0.1]}, phase=2)
    m = t.topic(wire.TOPIC_MODE).sent[0]
    assert (m.reference[0], m.reference[1], m.reference[2], m.phase) == (0.5, 0.1, 0.0, 2)
    assert m.flags & wire.CHAIN_FLAG_RESAMPLE, "a resample State is answered by a resampled Mode"
