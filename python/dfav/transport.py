"""The iceoryx2 transport of a seat: a run's node, its services and ports.

The seat logic (seat.py) uses only `Transport`'s small interface: `join`, `claim`,
`subscribe`, `publish`, `process_alive`, `close`. The zenoh transport (zenoh_transport.py, the
controller's seat served over the network) implements the same methods and slots in the same
way (`ZenohControllerSeat`).
"""

import ctypes
import os
import time

import iceoryx2 as iox2

from . import wire
from .errors import ProtocolMismatch, RunNotFound, SeatTaken


# How often an unanswered seat claim is sent again (seconds).
CLAIM_REPEAT_S = 0.05


def iceoryx2_config():
    """The iceoryx2 configuration of this user's dfav runs (bus/src/location.rs has the same
    rule): the file named by DFAV_IOX2_CONFIG if set, else iceoryx2's defaults as uid 0, else
    root /tmp/iceoryx2-uidN/ and prefix iox2uN_ as uid N."""
    config_file = os.environ.get("DFAV_IOX2_CONFIG", "")
    if config_file:
        return iox2.config.from_file(iox2.FilePath.new(config_file))
    config = iox2.config.default()
    uid = os.geteuid()
    if uid != 0:
        config.global_cfg.root_path = iox2.Path.new(f"/tmp/iceoryx2-uid{uid}/")
        config.global_cfg.prefix = iox2.FileName.new(f"iox2u{uid}_")
    return config


def service_name(run_id, topic):
    return f"{wire.SERVICE_PREFIX}{run_id}/{topic}"


def process_alive(pid):
    """Does process `pid` exist and is it no zombie?"""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return False
    state = stat.rsplit(")", 1)[-1].split()
    return bool(state) and state[0] not in ("Z", "X", "x")


def _copy(sample, msg_type):
    """A copy of a received sample's payload (the sample goes back to the publisher)."""
    view = sample.payload().contents
    return msg_type.from_buffer_copy(view)


class Subscription:
    """Receives one service's messages; `wait` blocks on its event service when it has one."""

    def __init__(self, subscriber, msg_type, listener=None):
        self._subscriber = subscriber
        self._type = msg_type
        self._listener = listener

    def try_recv(self):
        """The next buffered message (a copy), or None."""
        sample = self._subscriber.receive()
        if sample is None:
            return None
        return _copy(sample, self._type)

    def wait(self, timeout_s):
        """Block until a message may have arrived or `timeout_s` passed."""
        if self._listener is None:
            time.sleep(min(timeout_s, 0.0002))
        else:
            self._listener.timed_wait(iox2.Duration.from_secs_f64(max(timeout_s, 0.0)))


class Publication:
    """Publishes one service's messages; `send` wakes the readers when it has an event service."""

    def __init__(self, publisher, notifier=None):
        self._publisher = publisher
        self._notifier = notifier

    def update_connections(self):
        """Connect to the readers that appeared since the last send."""
        self._publisher.update_connections()

    def send(self, msg):
        self._publisher.send_copy(msg)
        if self._notifier is not None:
            self._notifier.notify()


class Iceoryx2Transport:
    """A seat's iceoryx2 node in run `run_id` and the services it opens."""

    def __init__(self, run_id):
        self.run_id = run_id
        self._node = None
        self._keep = []

    def join(self, role_name):
        """Create the node (named like the built-in process of that role)."""
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self._node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(f"dfav/{self.run_id}/{role_name}"))
            .config(iceoryx2_config())
            .create(iox2.ServiceType.Ipc)
        )

    def _verifier(self):
        return iox2.AttributeVerifier.new().require(
            iox2.AttributeKey.new(wire.PROTOCOL_ATTRIBUTE),
            iox2.AttributeValue.new(str(wire.PROTOCOL_VERSION)),
        )

    def _open_pubsub(self, topic, msg_type, versioned=True):
        name = iox2.ServiceName.new(service_name(self.run_id, topic))
        builder = self._node.service_builder(name).publish_subscribe(msg_type)
        try:
            service = builder.open_with_attributes(self._verifier()) if versioned else builder.open()
        except Exception as e:  # the binding raises PublishSubscribeOpenError.<Variant>
            text = f"{type(e).__name__}: {e}"
            if "DoesNotExist" in text:
                raise RunNotFound(f"service {service_name(self.run_id, topic)} does not exist") from e
            if "Incompatible" in text:
                raise ProtocolMismatch(
                    f"service {service_name(self.run_id, topic)}: this package speaks dfav protocol "
                    f"v{wire.PROTOCOL_VERSION} ({msg_type.__name__}: {ctypes.sizeof(msg_type)} bytes, "
                    f"{msg_type.type_name()}); the run's service was made with another version or layout ({text})"
                ) from e
            raise
        self._keep.append(service)
        return service

    def _open_event(self, topic, versioned=True):
        name = iox2.ServiceName.new(service_name(self.run_id, topic) + wire.EVENT_SUFFIX)
        builder = self._node.service_builder(name).event()
        service = builder.open_with_attributes(self._verifier()) if versioned else builder.open()
        self._keep.append(service)
        return service

    def subscribe(self, topic, msg_type, wake=False, versioned=True, buffer=16):
        """A subscription to `topic`; with `wake`, `wait` blocks on the topic's event service."""
        service = self._open_pubsub(topic, msg_type, versioned)
        subscriber = service.subscriber_builder().buffer_size(buffer).create()
        listener = self._open_event(topic, versioned).listener_builder().create() if wake else None
        return Subscription(subscriber, msg_type, listener)

    def publish(self, topic, msg_type, notify=True, versioned=True):
        """The publisher of `topic` (each service has one at most: SeatTaken when it has one)."""
        service = self._open_pubsub(topic, msg_type, versioned)
        try:
            publisher = service.publisher_builder().create()
        except Exception as e:
            text = f"{type(e).__name__}: {e}"
            if "ExceedsMaxSupportedPublishers" in text:
                raise SeatTaken(
                    f"service {service_name(self.run_id, topic)} already has its publisher: another process holds this seat"
                ) from e
            raise
        notifier = self._open_event(topic, versioned).notifier_builder().create() if notify else None
        return Publication(publisher, notifier)

    def claim(self, role_name, claim, timeout_s):
        """Claim seat `role_name` with the Seat message `claim`; the launcher's reply.

        Waits up to `timeout_s` for the run to offer the seat (RunNotFound), refuses when another
        process holds it (SeatTaken)."""
        topic = f"{wire.TOPIC_SEAT}/{role_name}"
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                replies = self.subscribe(topic + "/reply", wire.Seat, versioned=False, buffer=8)
                claims = self.publish(topic, wire.Seat, versioned=False)
                break
            except RunNotFound:
                if time.monotonic() >= deadline:
                    raise RunNotFound(
                        f"no run {self.run_id} offers a free {role_name} seat within {timeout_s} s "
                        f"(start it with: dfav run SCENARIO --run-id {self.run_id} --external {role_name})"
                    ) from None
                time.sleep(0.01)
        # The claim is repeated until answered: a claim sent while the launcher's reader was still
        # being created would otherwise be lost.
        answer_deadline = time.monotonic() + max(5.0, deadline - time.monotonic())
        next_claim = 0.0
        while time.monotonic() < answer_deadline:
            if time.monotonic() >= next_claim:
                claims.update_connections()
                claims.send(claim)
                next_claim = time.monotonic() + CLAIM_REPEAT_S
            reply = replies.try_recv()
            if reply is not None and reply.pid == claim.pid:
                return reply
            if reply is None:
                time.sleep(0.002)
        raise SeatTaken(f"run {self.run_id}: the launcher did not answer the claim of the {role_name} seat (it was taken before)")

    def process_alive(self, pid):
        return process_alive(pid)

    def close(self):
        self._keep.clear()
        self._node = None
