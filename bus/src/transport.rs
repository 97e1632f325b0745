//! The iceoryx2 transport of the dfav protocol: a run's node, its services, and the ports that
//! carry the protocol's messages with the wait strategies of docs/architecture.md section 3.

use crate::error::{bus_err, location_err};
use crate::{clock, location, BusError};
use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue, AttributeVerifier};
use iceoryx2_bb_posix::file_descriptor_set::{
    FileDescriptorSet, FileDescriptorSetWaitError, FileEvent,
};
use location::iceoryx2_config;
use protocol::services::{self, topic, EVENT_SUFFIX, PROTOCOL_ATTRIBUTE};
use protocol::{CommandMsg, HeartbeatMsg, ModeMsg, Role, SeatMsg, StateMsg, PROTOCOL_VERSION};

/// How a receiver waits for the next sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WaitStrategy {
    /// Block on the iceoryx2 event service (default).
    #[default]
    Event,
    /// Spin on the subscriber without sleeping (one busy-poller per core at most).
    BusyPoll,
    /// Spin for the given time, then block on the event.
    SpinThenWait(Duration),
}

impl WaitStrategy {
    /// Parse `event`, `busy-poll` or `spin-then-wait[:MICROS]` (default 50 us).
    pub fn parse(s: &str) -> Result<WaitStrategy, BusError> {
        match s {
            "event" => Ok(WaitStrategy::Event),
            "busy-poll" | "busy" | "poll" => Ok(WaitStrategy::BusyPoll),
            _ => {
                if let Some(rest) = s.strip_prefix("spin-then-wait") {
                    let us = match rest.strip_prefix(':') {
                        Some(n) => n.parse::<u64>().map_err(|_| BusError::WaitStrategy {
                            given: s.into(),
                            reason: format!("bad spin time `{n}`"),
                        })?,
                        None if rest.is_empty() => 50,
                        None => {
                            return Err(BusError::WaitStrategy {
                                given: s.into(),
                                reason: "unknown".into(),
                            })
                        }
                    };
                    Ok(WaitStrategy::SpinThenWait(Duration::from_micros(us)))
                } else {
                    Err(BusError::WaitStrategy {
                        given: s.into(),
                        reason: "unknown (expected event, busy-poll or spin-then-wait[:MICROS])"
                            .into(),
                    })
                }
            }
        }
    }
    pub fn name(&self) -> String {
        match self {
            WaitStrategy::Event => "event".into(),
            WaitStrategy::BusyPoll => "busy-poll".into(),
            WaitStrategy::SpinThenWait(d) => format!("spin-then-wait:{}", d.as_micros()),
        }
    }
}

/// Largest subscriber buffer of the log services: the recorder and the bridge may lag this many
/// steps before they lose samples (the oldest are overwritten; the publisher never blocks).
pub const SUBSCRIBER_BUFFER: usize = 1024;
/// Largest subscriber buffer of the loop's own services (State, Mode, Command): their readers
/// take each sample within the step. iceoryx2 sizes a publisher's shared memory for every
/// subscriber's full buffer: with the log services' 8 x 1024 the loop's three segments took
/// ~8 MB of each process's resident memory (mlockall), for samples nobody buffers.
pub const LOOP_BUFFER: usize = 16;
/// Subscribers per service: the loop's and the log services' own readers, and two external
/// tools (the heartbeats: every peer watch of every process).
const LOOP_SUBSCRIBERS: usize = 4;
const LOG_SUBSCRIBERS: usize = 4;
const HEARTBEAT_SUBSCRIBERS: usize = 8;
const HEARTBEAT_BUFFER: usize = 64;
const MAX_LISTENERS: usize = 8;

/// How a service is sized: its subscribers, the largest buffer one may ask for, its history.
#[derive(Clone, Copy)]
struct Sizing {
    subscribers: usize,
    buffer: usize,
    history: usize,
}
const LOOP: Sizing = Sizing {
    subscribers: LOOP_SUBSCRIBERS,
    buffer: LOOP_BUFFER,
    history: 0,
};
const LOG: Sizing = Sizing {
    subscribers: LOG_SUBSCRIBERS,
    buffer: SUBSCRIBER_BUFFER,
    history: 0,
};
const SEAT: Sizing = Sizing {
    subscribers: 2,
    buffer: 8,
    history: 4,
};
const HEARTBEAT: Sizing = Sizing {
    subscribers: HEARTBEAT_SUBSCRIBERS,
    buffer: HEARTBEAT_BUFFER,
    history: 1,
};

/// iceoryx2's thread-safe service variant: ports that are `Send` and `Sync`.
pub type ThreadSafe = ipc_threadsafe::Service;

/// A process's membership of one run: its iceoryx2 node. `S` is iceoryx2's service variant:
/// `ipc` (the default: ports for one thread), or `ipc_threadsafe` ([`Bus::join_threadsafe`]:
/// ports that may be used from any thread, such as a zenoh callback's). The two are the same
/// services in shared memory; only the ports' local locking differs.
pub struct Bus<S: Service = ipc::Service> {
    node: Node<S>,
    run_id: String,
    role: Role,
}

fn protocol_verifier() -> Result<AttributeVerifier, BusError> {
    let key = AttributeKey::try_from(PROTOCOL_ATTRIBUTE)
        .map_err(|e| bus_err(format!("attribute key: {e:?}")))?;
    let value = AttributeValue::try_from(PROTOCOL_VERSION.to_string().as_str())
        .map_err(|e| bus_err(format!("attribute value: {e:?}")))?;
    AttributeVerifier::new()
        .require(&key, &value)
        .map_err(|e| bus_err(format!("attribute: {e:?}")))
}

/// Silence iceoryx2's informational output (the "no config file" notice) unless IOX2_LOG_LEVEL is set.
pub fn quiet_iceoryx2_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

impl Bus {
    /// Join run `run_id` as `role`. Creating the node also removes what dead nodes (a `kill -9`)
    /// left behind, so a rerun needs no manual cleanup.
    pub fn join(run_id: &str, role: Role) -> Result<Bus, BusError> {
        Bus::join_as(run_id, role)
    }
}

impl Bus<ipc_threadsafe::Service> {
    /// [`Bus::join`] with ports that are `Send` and `Sync` (each port takes a lock per use).
    pub fn join_threadsafe(run_id: &str, role: Role) -> Result<Self, BusError> {
        Bus::join_as(run_id, role)
    }
}

impl<S: Service> Bus<S> {
    fn join_as(run_id: &str, role: Role) -> Result<Bus<S>, BusError> {
        services::validate_run_id(run_id)?;
        quiet_iceoryx2_logs();
        clock::precise_timers();
        let name = NodeName::new(&services::node_name(run_id, role))
            .map_err(|e| bus_err(format!("node name: {e:?}")))?;
        let context = || format!("cannot create the iceoryx2 node for {}", role.name());
        let loc = location::location()?;
        if let Some(u) = loc.check_owner() {
            return Err(BusError::Location {
                context: context(),
                path: u.path,
                reason: u.reason,
                iceoryx2: "not tried".into(),
                location: loc.describe(),
            });
        }
        let node = NodeBuilder::new()
            .config(loc.config())
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| location_err(context(), format!("{e:?}")))?;
        Ok(Bus {
            node,
            run_id: run_id.to_string(),
            role,
        })
    }

    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    pub fn role(&self) -> Role {
        self.role
    }

    /// Remove the resources of dead nodes (processes killed without cleanup).
    pub fn cleanup_dead_nodes(&self) {
        let _ = self.node.try_cleanup_dead_nodes();
    }

    fn topic<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic_name: &str,
        sizing: Sizing,
    ) -> Result<Topic<T, S>, BusError> {
        self.topic_with(topic_name, sizing, Some(protocol_verifier()?))
    }

    /// A service with `verifier`'s attributes (None: none, for the version-independent seat
    /// services).
    fn topic_with<T: Copy + core::fmt::Debug + ZeroCopySend + 'static>(
        &self,
        topic_name: &str,
        sizing: Sizing,
        verifier: Option<AttributeVerifier>,
    ) -> Result<Topic<T, S>, BusError> {
        let name = services::service_name(&self.run_id, topic_name);
        let sname: ServiceName = name
            .as_str()
            .try_into()
            .map_err(|e| bus_err(format!("service name {name}: {e:?}")))?;
        let verifier = verifier.unwrap_or_default();
        let pubsub = self
            .node
            .service_builder(&sname)
            .publish_subscribe::<T>()
            .max_publishers(1)
            .max_subscribers(sizing.subscribers)
            .subscriber_max_buffer_size(sizing.buffer)
            .history_size(sizing.history)
            .enable_safe_overflow(true)
            .open_or_create_with_attributes(&verifier)
            .map_err(|e| explain_open_error(&name, &format!("{e:?}"), core::mem::size_of::<T>()))?;
        let ev_name = format!("{name}{EVENT_SUFFIX}");
        let ev_sname: ServiceName = ev_name
            .as_str()
            .try_into()
            .map_err(|e| bus_err(format!("service name {ev_name}: {e:?}")))?;
        let event = self
            .node
            .service_builder(&ev_sname)
            .event()
            .max_notifiers(2)
            .max_listeners(MAX_LISTENERS)
            .open_or_create_with_attributes(&verifier)
            .map_err(|e| explain_open_error(&ev_name, &format!("{e:?}"), 0))?;
        Ok(Topic {
            name,
            pubsub,
            event,
            max_buffer: sizing.buffer,
        })
    }

    pub fn state(&self) -> Result<Topic<StateMsg, S>, BusError> {
        self.topic(topic::STATE, LOOP)
    }
    pub fn mode(&self) -> Result<Topic<ModeMsg, S>, BusError> {
        self.topic(topic::MODE, LOOP)
    }
    pub fn command(&self) -> Result<Topic<CommandMsg, S>, BusError> {
        self.topic(topic::COMMAND, LOOP)
    }
    /// The log services: State k, Mode k and Command k as the plant saw them, republished by the
    /// plant once it has Command k (off the loop's critical path). The recorder and the bridge
    /// read these, never the loop's own services: a reader of `state`, `mode` or `command` adds
    /// a connection to every send on the loop's path (~400 instructions each in iceoryx2 0.10)
    /// and, on another core, cache lines that the loop's core must take back at every step.
    pub fn log_state(&self) -> Result<Topic<StateMsg, S>, BusError> {
        self.topic(topic::LOG_STATE, LOG)
    }
    pub fn log_mode(&self) -> Result<Topic<ModeMsg, S>, BusError> {
        self.topic(topic::LOG_MODE, LOG)
    }
    pub fn log_command(&self) -> Result<Topic<CommandMsg, S>, BusError> {
        self.topic(topic::LOG_COMMAND, LOG)
    }
    /// Heartbeat of `role` (one service per role, so each has a single publisher).
    pub fn heartbeat(&self, role: Role) -> Result<Topic<HeartbeatMsg, S>, BusError> {
        self.topic(&services::heartbeat_topic(role), HEARTBEAT)
    }

    /// The claims of seat `role` (`seat/<role>`, a joiner publishes, the launcher reads) and the
    /// launcher's answers (`seat/<role>/reply`): without the protocol attribute, so that a joiner
    /// of another version can open them and be told why it is refused ([`protocol::seat`]).
    pub fn seat_claims(&self, role: Role) -> Result<Topic<SeatMsg, S>, BusError> {
        self.topic_with(&protocol::seat_topic(role), SEAT, None)
    }
    pub fn seat_replies(&self, role: Role) -> Result<Topic<SeatMsg, S>, BusError> {
        self.topic_with(&protocol::seat_reply_topic(role), SEAT, None)
    }

    /// Is a node of `role` in this run alive? (iceoryx2's own liveness: a killed process is Dead.)
    pub fn peer_alive(&self, role: Role) -> bool {
        peer_alive(&self.run_id, role)
    }
}

/// Is a node of `role` in run `run_id` alive? (false when this process's location is unusable)
pub fn peer_alive(run_id: &str, role: Role) -> bool {
    let wanted = services::node_name(run_id, role);
    let mut alive = false;
    let Ok(config) = iceoryx2_config() else {
        return false;
    };
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(d) = view.details() {
                if d.name().as_str() == wanted {
                    alive = true;
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    alive
}

/// Remove every dead node's resources on this machine (all runs). Returns how many were cleaned.
pub fn cleanup_all_dead_nodes() -> usize {
    quiet_iceoryx2_logs();
    let mut dead = vec![];
    let Ok(config) = iceoryx2_config() else {
        return 0;
    };
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    });
    let mut n = 0;
    for view in dead {
        if view
            .blocking_remove_stale_resources(Duration::from_millis(200))
            .is_ok()
        {
            n += 1;
        }
    }
    n
}

fn explain_open_error(service: &str, err: &str, size: usize) -> BusError {
    let why = if err.contains("IncompatibleTypes") {
        format!(
            "payload layout mismatch: this binary speaks dfav bus protocol v{PROTOCOL_VERSION} ({size}-byte payload), \
             the service was created with another type or layout; rebuild all dfav processes from one tree"
        )
    } else if err.contains("IncompatibleAttributes") {
        format!(
            "protocol version mismatch: this binary speaks dfav bus protocol v{PROTOCOL_VERSION}"
        )
    } else if err.contains("DoesNotSupport") || err.contains("Incompatible") {
        format!("created with other settings than this binary uses ({err})")
    } else {
        return location_err(format!("service {service}"), err.to_string());
    };
    bus_err(format!("service {service}: {why}"))
}

/// A publish-subscribe service with its wake-up event service.
pub struct Topic<T: Copy + core::fmt::Debug + ZeroCopySend + 'static, S: Service = ipc::Service> {
    name: String,
    pubsub: iceoryx2::service::port_factory::publish_subscribe::PortFactory<S, T, ()>,
    event: iceoryx2::service::port_factory::event::PortFactory<S>,
    /// The largest buffer a subscriber may ask for (the service's sizing).
    max_buffer: usize,
}

impl<T: Copy + core::fmt::Debug + ZeroCopySend + 'static, S: Service> Topic<T, S> {
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The single publisher of this service. A second one is refused.
    pub fn sender(&self) -> Result<Sender<T, S>, BusError> {
        let publisher = self.pubsub.publisher_builder().create().map_err(|e| {
            let e = format!("{e:?}");
            if e.contains("ExceedsMaxSupportedPublishers") {
                bus_err(format!(
                    "service {}: refused a second publisher (it already has one: another process, or another run with the same id, is publishing)",
                    self.name
                ))
            } else {
                bus_err(format!("service {}: cannot create the publisher: {e}", self.name))
            }
        })?;
        let notifier = self.event.notifier_builder().create().map_err(|e| {
            bus_err(format!(
                "service {}/ev: cannot create the notifier: {e:?}",
                self.name
            ))
        })?;
        Ok(Sender {
            publisher,
            notifier,
            name: self.name.clone(),
        })
    }

    pub fn number_of_subscribers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory;
        self.pubsub.dynamic_config().number_of_subscribers()
    }

    pub fn number_of_publishers(&self) -> usize {
        use iceoryx2::service::port_factory::PortFactory;
        self.pubsub.dynamic_config().number_of_publishers()
    }
}

/// Receivers wait on a listener's file descriptor, which only the single-threaded variant's
/// ports are used for here.
impl<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> Topic<T> {
    /// A subscriber with a buffer of `buffer` samples (clamped to 1..=the service's largest:
    /// [`LOOP_BUFFER`] for the loop's services, [`SUBSCRIBER_BUFFER`] for the log), with a listener
    /// for event wake-ups.
    pub fn receiver(&self, buffer: usize) -> Result<Receiver<T>, BusError> {
        self.make_receiver(buffer, true)
    }

    /// A subscriber without a listener, for readers that poll (the recorder, the bridge, the
    /// controller's State, which arrives before the Mode it waits on). Every listener of a
    /// service costs each `send` a datagram (`sendto`, a few µs) and its owner a
    /// wake-up per sample: a loop step paid four of them for readers that never sleep on them.
    /// Its waits poll (spin, then yield the core), whatever the strategy.
    pub fn receiver_polled(&self, buffer: usize) -> Result<Receiver<T>, BusError> {
        self.make_receiver(buffer, false)
    }

    fn make_receiver(&self, buffer: usize, listen: bool) -> Result<Receiver<T>, BusError> {
        let subscriber = self
            .pubsub
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, self.max_buffer))
            .create()
            .map_err(|e| {
                bus_err(format!(
                    "service {}: cannot create the subscriber: {e:?}",
                    self.name
                ))
            })?;
        let wake = if listen {
            let listener = self.event.listener_builder().create().map_err(|e| {
                bus_err(format!(
                    "service {}/ev: cannot create the listener: {e:?}",
                    self.name
                ))
            })?;
            let fd_set = FileDescriptorSet::new();
            let guard = fd_set.add(&listener).map_err(|e| {
                bus_err(format!(
                    "service {}/ev: cannot watch the listener: {e:?}",
                    self.name
                ))
            })?;
            // The set keeps the descriptor attached for the receiver's lifetime.
            core::mem::forget(guard);
            Some(Wake { listener, fd_set })
        } else {
            None
        };
        Ok(Receiver {
            subscriber,
            wake,
            name: self.name.clone(),
            last_empty_poll_ns: std::cell::Cell::new(0),
        })
    }
}

/// Publishing side: copies the payload into a loaned shared-memory sample and notifies listeners.
pub struct Sender<T: Copy + core::fmt::Debug + ZeroCopySend + 'static, S: Service = ipc::Service> {
    publisher: Publisher<S, T, ()>,
    notifier: Notifier<S>,
    name: String,
}

impl<T: Copy + core::fmt::Debug + ZeroCopySend + 'static, S: Service> Sender<T, S> {
    /// Publish `value` and wake the listeners.
    pub fn send(&self, value: &T) -> Result<(), BusError> {
        self.send_silent(value)?;
        self.notifier
            .notify()
            .map_err(|e| bus_err(format!("service {}/ev: notify failed: {e:?}", self.name)))?;
        Ok(())
    }

    /// Publish without a wake-up (receivers that poll).
    pub fn send_silent(&self, value: &T) -> Result<(), BusError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| bus_err(format!("service {}: loan failed: {e:?}", self.name)))?;
        sample
            .write_payload(*value)
            .send()
            .map_err(|e| bus_err(format!("service {}: send failed: {e:?}", self.name)))?;
        Ok(())
    }

    /// Connect to subscribers that appeared since the last send.
    pub fn update_connections(&self) {
        use iceoryx2::port::update_connections::UpdateConnections;
        let _ = self.publisher.update_connections();
    }
}

/// Receiving side.
///
/// How each wait strategy waits (see also docs/performance.md, "Wait strategies and placement"):
/// - `Event`: `select(2)` on the listener's socket with the exact remaining time (hrtimer
///   precision; iceoryx2's own `Listener::timed_wait` uses `SO_RCVTIMEO`, which the kernel counts
///   in jiffies: on a 250 Hz kernel a 50 us timeout returned 8 ms late). After a wake-up the
///   listener is drained once; a sample taken without waiting leaves its notification pending,
///   which costs one spurious wake-up later instead of a drain per sample.
/// - `BusyPoll`: polls the subscriber and never touches the listener, so its notification stays
///   pending and the publisher's `notify` is an atomic compare-exchange, not a syscall. Every
///   poll that finds nothing yields the core (`sched_yield`), so pollers that share a core with
///   the processes they wait for hand it over at once instead of each burning a whole time slice
///   (the 8 ms round trips of docs/architecture.md section 8); alone on its core a yield returns at once.
///   Spinning 5 µs before the first yield measured worse: on the shared loop core each hop
///   waited for those 5 µs (10 s at 10 kHz busy-poll: raw chain p50/p99 22/44 → 10/18 µs without them, the
///   loop 24/40 → 12/22). Still: at most one busy-poller per core.
/// - `SpinThenWait(d)`: busy-poll for `d`, then as `Event`.
pub struct Receiver<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    /// None: a polled receiver (`Topic::receiver_polled`).
    wake: Option<Wake>,
    name: String,
    /// The clock (ns) of its polling waits' last empty poll, 0 before any (see [`crate::yield_order`]).
    last_empty_poll_ns: std::cell::Cell<u64>,
}

/// The listener of a receiver and its socket, attached once (the guard is forgotten, so the set
/// keeps it; the set and the listener live and die together).
struct Wake {
    listener: Listener<ipc::Service>,
    fd_set: FileDescriptorSet,
}

impl<T: Copy + core::fmt::Debug + ZeroCopySend + 'static> Receiver<T> {
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The next buffered sample, oldest first, without waiting.
    pub fn try_recv(&self) -> Result<Option<T>, BusError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample)),
            Ok(None) => Ok(None),
            Err(e) => Err(bus_err(format!(
                "service {}: receive failed: {e:?}",
                self.name
            ))),
        }
    }

    /// The newest buffered sample (older ones are discarded), without waiting.
    pub fn latest(&self) -> Result<Option<T>, BusError> {
        let mut last = None;
        self.drain(|v| last = Some(*v))?;
        Ok(last)
    }

    /// Every buffered sample, oldest first, through `each`, without waiting; how many there were.
    pub fn drain(&self, mut each: impl FnMut(&T)) -> Result<u64, BusError> {
        let mut n = 0;
        while let Some(v) = self.try_recv()? {
            each(&v);
            n += 1;
        }
        Ok(n)
    }

    /// Throw away every buffered sample and pending wake-up: what is left of a run before (a
    /// resident process, `--resident`, does it at its gate, when no peer publishes).
    pub fn discard_queued(&self) -> Result<u64, BusError> {
        let n = self.drain(|_| {})?;
        if let Some(wake) = &self.wake {
            wake.listener
                .try_wait(|_| {})
                .map_err(|e| bus_err(format!("service {}/ev: drain failed: {e:?}", self.name)))?;
        }
        Ok(n)
    }

    /// Wait for the next sample until `deadline_ns` (CLOCK_MONOTONIC). `None`: the deadline passed.
    pub fn recv_until(&self, deadline_ns: u64, wait: WaitStrategy) -> Result<Option<T>, BusError> {
        // A polled receiver (no listener) polls whatever the strategy: `block_until` falls back.
        match wait {
            WaitStrategy::BusyPoll => self.poll_until(deadline_ns),
            WaitStrategy::SpinThenWait(spin) => {
                let spin_end = clock::now_ns()
                    .saturating_add(spin.as_nanos() as u64)
                    .min(deadline_ns);
                match self.poll_until(spin_end)? {
                    Some(v) => Ok(Some(v)),
                    None => self.block_until(deadline_ns),
                }
            }
            WaitStrategy::Event => self.block_until(deadline_ns),
        }
    }

    /// Wait for the next sample for at most `timeout`.
    pub fn recv_timeout(
        &self,
        timeout: Duration,
        wait: WaitStrategy,
    ) -> Result<Option<T>, BusError> {
        self.recv_until(
            clock::now_ns().saturating_add(timeout.as_nanos() as u64),
            wait,
        )
    }

    /// When its polling waits (busy-poll and the spin of spin-then-wait) last found nothing
    /// (CLOCK_MONOTONIC ns; 0 before any): a poll for Mode k after State k went out tells that
    /// the processes sharing a core ran out of the loop's order ([`crate::yield_order`]).
    pub fn last_empty_poll_ns(&self) -> u64 {
        self.last_empty_poll_ns.get()
    }

    fn poll_until(&self, end_ns: u64) -> Result<Option<T>, BusError> {
        loop {
            if let Some(v) = self.try_recv()? {
                return Ok(Some(v));
            }
            let now = clock::now_ns();
            self.last_empty_poll_ns.set(now);
            if now >= end_ns {
                return Ok(None);
            }
            std::thread::yield_now();
        }
    }

    fn block_until(&self, deadline_ns: u64) -> Result<Option<T>, BusError> {
        let Some(wake) = &self.wake else {
            return self.poll_until(deadline_ns);
        };
        loop {
            if let Some(v) = self.try_recv()? {
                return Ok(Some(v));
            }
            let now = clock::now_ns();
            if now >= deadline_ns {
                return Ok(None);
            }
            let mut woke = false;
            match wake.fd_set.timed_wait(
                Duration::from_nanos(deadline_ns - now),
                FileEvent::Read,
                |_| woke = true,
            ) {
                Ok(_) | Err(FileDescriptorSetWaitError::Interrupt) => {}
                Err(e) => {
                    return Err(bus_err(format!(
                        "service {}/ev: wait failed: {e:?}",
                        self.name
                    )))
                }
            }
            if woke {
                wake.listener.try_wait(|_| {}).map_err(|e| {
                    bus_err(format!("service {}/ev: drain failed: {e:?}", self.name))
                })?;
            }
        }
    }
}

/// Nodes of run `run_id` known to iceoryx2: (alive, dead). Both are 0 after a clean run.
pub fn nodes_of_run(run_id: &str) -> (usize, usize) {
    let prefix = services::run_prefix(run_id);
    let (mut alive, mut dead) = (0, 0);
    let Ok(config) = iceoryx2_config() else {
        return (0, 0);
    };
    let _ = Node::<ipc::Service>::list(config, |state| {
        match &state {
            NodeState::Alive(v)
                if v.details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str().starts_with(&prefix)) =>
            {
                alive += 1
            }
            NodeState::Dead(v)
                if v.details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str().starts_with(&prefix)) =>
            {
                dead += 1
            }
            _ => {}
        }
        CallbackProgression::Continue
    });
    (alive, dead)
}
