//! The raw floor chain's processes (`dfav chain-node`): the source paced as the plant, the State
//! and Mode relays standing for the supervisor and the controller, and the observer with the
//! recorder's reads. Each prints one JSON line with its figures and real-time option outcomes.

use super::error::BenchError;
use super::exceedance::exceedance_curve;
use bus::process::{OptionOutcome, RtOptions, TimingMode};
use bus::{clock, Bus, CommandMsg, ModeMsg, Role, StateMsg, WaitStrategy};
use dfav_recorder::stats::TimingStats;
use serde_json::{json, Map, Value};
use std::process::ExitCode;
use std::time::Duration;

/// One process of the raw floor chain (`dfav chain-node`, which the bench starts; the binary's
/// hidden subcommand fills these from its command line).
#[derive(Clone, Debug)]
pub struct ChainOptions {
    pub run_id: String,
    /// source | relay-state | relay-mode | observer
    pub role: String,
    pub wait: WaitStrategy,
    /// Pacing rate (Hz) of the source; ignored with `lockstep`.
    pub rate: f64,
    pub steps: u64,
    /// Unpaced: the source sends State k+1 as soon as Command k arrives.
    pub lockstep: bool,
    /// Source: republish each step on the log services once Command k is in (as the plant).
    pub log: bool,
    pub rt: RtOptions,
}

fn outcome_json(o: &OptionOutcome) -> Value {
    json!({"option": o.option, "applied": o.applied, "detail": o.detail})
}

/// Apply the chain node's real-time options with the same code the dfav processes use.
fn apply_chain_options(a: &ChainOptions) -> Vec<Value> {
    a.rt.apply().iter().map(outcome_json).collect()
}

pub fn chain_node(a: ChainOptions) -> Result<ExitCode, BenchError> {
    let e = BenchError::Bus;
    let options = apply_chain_options(&a);
    let silence = Duration::from_secs(5);
    match a.role.as_str() {
        "relay-state" => {
            let bus = Bus::join(&a.run_id, Role::Supervisor).map_err(e)?;
            let rx = bus.state().and_then(|t| t.receiver(16)).map_err(e)?;
            let tx = bus.mode().and_then(|t| t.sender()).map_err(e)?;
            while let Some(s) =
                relay_recv(|t| rx.recv_timeout(t, a.wait), &a, silence).map_err(e)?
            {
                let recv = clock::now_ns();
                let m = ModeMsg {
                    header: bus::Header::new(s.header.seq, clock::now_ns()),
                    state_stamp_ns: s.header.stamp_ns,
                    state_recv_ns: recv,
                    ..Default::default()
                };
                tx.send(&m).map_err(e)?;
                if s.is_terminal() {
                    break;
                }
            }
            println!("{}", json!({"role": a.role, "options": options}));
            Ok(ExitCode::SUCCESS)
        }
        "relay-mode" => {
            let bus = Bus::join(&a.run_id, Role::Controller).map_err(e)?;
            let rx = bus.mode().and_then(|t| t.receiver(16)).map_err(e)?;
            let tx = bus.command().and_then(|t| t.sender()).map_err(e)?;
            // As the controller, it also subscribes to State and reads State k once Mode k is
            // in: the loop's State service delivers to two subscribers, and so does the chain's.
            let states = bus.state().and_then(|t| t.receiver_polled(16)).map_err(e)?;
            // As the controller: busy-poll keeps the core's round-robin in the chain's order.
            let mut order = bus::yield_order::YieldOrder::new(a.wait);
            let period_ns = (!a.lockstep).then_some((1e9 / a.rate) as u64);
            loop {
                // After a fallback the relay waits for Mode by event, as the controller does.
                let wait = order.wait(a.wait);
                let Some(m) = relay_recv(|t| rx.recv_timeout(t, wait), &a, silence).map_err(e)?
                else {
                    break;
                };
                let recv = clock::now_ns();
                while let Some(state) = states.try_recv().map_err(e)? {
                    if state.header.seq >= m.header.seq {
                        break;
                    }
                }
                let mut c = CommandMsg::from_actuation(
                    m.header.seq,
                    &m,
                    recv,
                    clock::now_ns(),
                    &Default::default(),
                );
                c.steps_out_of_order = order.steps_out_of_order;
                c.order_redraws = order.redraws;
                c.order_flags = order.flags();
                tx.send(&c).map_err(e)?;
                if m.header.seq + 1 >= a.steps {
                    break;
                }
                order.after_command(m.state_stamp_ns, rx.last_empty_poll_ns(), period_ns);
            }
            println!("{}", json!({"role": a.role, "options": options}));
            Ok(ExitCode::SUCCESS)
        }
        "source" => chain_source(&a, options),
        "observer" => chain_observer(&a, options),
        other => Err(BenchError::ChainRole(other.to_string())),
    }
}

/// A relay's wait for its next message, in the slices of the process it stands for
/// (`bus::process::peer_wait_slice` with the default `--lockstep-timeout-ms`), so that its timers
/// are the loop's; None after `silence` without a message.
fn relay_recv<T>(
    recv_timeout: impl Fn(Duration) -> Result<Option<T>, bus::BusError>,
    a: &ChainOptions,
    silence: Duration,
) -> Result<Option<T>, bus::BusError> {
    let mode = if a.lockstep {
        TimingMode::Lockstep
    } else {
        TimingMode::Realtime
    };
    let slice = bus::process::peer_wait_slice(mode, bus::process::DEFAULT_LOCKSTEP_TIMEOUT_MS);
    let give_up = clock::now_ns() + silence.as_nanos() as u64;
    loop {
        if let Some(v) = recv_timeout(slice)? {
            return Ok(Some(v));
        }
        if clock::now_ns() >= give_up {
            return Ok(None);
        }
    }
}

/// The recorder's reads without the recorder: polls the log services (State, Mode and Command,
/// republished by the source with `--log`) as `dfav run`'s recorder does (every 1 ms when idle,
/// never listening). Ends with the terminal State, or after 5 s of silence.
fn chain_observer(a: &ChainOptions, options: Vec<Value>) -> Result<ExitCode, BenchError> {
    let e = BenchError::Bus;
    let bus = Bus::join(&a.run_id, Role::Recorder).map_err(e)?;
    let buffer = bus::SUBSCRIBER_BUFFER;
    let states = bus
        .log_state()
        .and_then(|t| t.receiver_polled(buffer))
        .map_err(e)?;
    let modes = bus
        .log_mode()
        .and_then(|t| t.receiver_polled(buffer))
        .map_err(e)?;
    let commands = bus
        .log_command()
        .and_then(|t| t.receiver_polled(buffer))
        .map_err(e)?;
    let (mut read, mut last_seen) = (0u64, clock::now_ns());
    // After the terminal State: until its Command (the chain's last message), or 1 s.
    let mut terminal: Option<(u64, u64)> = None;
    loop {
        let mut last_command = None;
        let got = states
            .drain(|s| {
                if s.is_terminal() {
                    terminal = Some((s.header.seq, clock::now_ns()));
                }
            })
            .map_err(e)?
            + modes.drain(|_| {}).map_err(e)?
            + commands
                .drain(|c| last_command = Some(c.header.seq))
                .map_err(e)?;
        read += got;
        let now = clock::now_ns();
        match terminal {
            Some((k, _)) if last_command == Some(k) => break,
            Some((_, at)) if now - at > 1_000_000_000 => break,
            _ => {}
        }
        if got > 0 {
            last_seen = now;
        } else if now - last_seen > 5_000_000_000 {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    println!(
        "{}",
        json!({"role": a.role, "options": options, "read": read})
    );
    Ok(ExitCode::SUCCESS)
}

fn chain_source(a: &ChainOptions, options: Vec<Value>) -> Result<ExitCode, BenchError> {
    let e = BenchError::Bus;
    let bus = Bus::join(&a.run_id, Role::Plant).map_err(e)?;
    let tx = bus.state().and_then(|t| t.sender()).map_err(e)?;
    let rx = bus.command().and_then(|t| t.receiver(16)).map_err(e)?;
    let states = bus.state().map_err(e)?;
    let commands = bus.command().map_err(e)?;
    let log = if a.log {
        Some(bus::StepLog::new(&bus).map_err(e)?)
    } else {
        None
    };
    // With the observer, its three log subscriptions too: a message logged before it has
    // subscribed is one it never reads, and the bench counts its reads.
    let log_topics = if a.log {
        Some((
            bus.log_state().map_err(e)?,
            bus.log_mode().map_err(e)?,
            bus.log_command().map_err(e)?,
        ))
    } else {
        None
    };
    let observer_ready = || {
        log_topics.as_ref().is_none_or(|(s, m, c)| {
            s.number_of_subscribers() >= 1
                && m.number_of_subscribers() >= 1
                && c.number_of_subscribers() >= 1
        })
    };
    let t_wait = clock::now_ns() + 10_000_000_000;
    while (states.number_of_subscribers() < 2
        || commands.number_of_publishers() < 1
        || !observer_ready())
        && clock::now_ns() < t_wait
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(50));
    tx.update_connections();
    if let Some(log) = &log {
        log.update_connections();
    }
    let h_ns = (1e9 / a.rate) as u64;
    // Paced as the plant (pacing::StepClock): the kernel's tick where the chain is idle.
    let t0 = clock::first_realtime_deadline(h_ns);
    let mut stats = TimingStats::new();
    let mut misses = 0u64;
    let mut received = 0u64;
    // The Mode relay's busy-poll order watch (bus::yield_order), as of the last Command.
    let mut order = (0u64, 0u64, 0u32);
    let mut fallback_at: Option<u64> = None;
    let started = clock::now_ns();
    for k in 0..a.steps {
        let deadline = t0 + k * h_ns;
        let mut timing = bus::StepTiming::default();
        if !a.lockstep {
            clock::wait_until(deadline, a.wait);
            timing.wake_jitter_ns = clock::now_ns() as i64 - deadline as i64;
        }
        let mut s = StateMsg {
            header: bus::Header::new(k, clock::now_ns()),
            ..Default::default()
        };
        if k + 1 == a.steps {
            s.flags |= bus::state_flags::TERMINAL;
        }
        tx.send(&s).map_err(e)?;
        let mut command = None;
        loop {
            let got = if a.lockstep {
                rx.recv_timeout(Duration::from_secs(1), a.wait)
            } else {
                // As the plant: until the next deadline, or one period after State k went
                // out if that is later (catching up after a stall).
                rx.recv_until((deadline + h_ns).max(s.header.stamp_ns + h_ns), a.wait)
            }
            .map_err(e)?;
            match got {
                Some(c) if c.header.seq == k => {
                    let now = clock::now_ns();
                    received += 1;
                    timing.loop_ns = (now - s.header.stamp_ns) as i64;
                    timing.hop_state_ns = c.state_recv_ns as i64 - c.state_stamp_ns as i64;
                    timing.hop_mode_ns = c.mode_recv_ns as i64 - c.mode_stamp_ns as i64;
                    timing.hop_command_ns = (now - c.header.stamp_ns) as i64;
                    order = (c.steps_out_of_order, c.order_redraws, c.order_flags);
                    if c.order_flags & bus::order_flags::FELL_BACK != 0 {
                        fallback_at.get_or_insert(k);
                    }
                    command = Some(c);
                    break;
                }
                Some(_) => continue,
                None => {
                    misses += 1;
                    break;
                }
            }
        }
        // As the plant (bus::StepLog): State k, and the Mode and Command that came for it.
        if let Some(log) = &log {
            log.step(Some(&s), command.as_ref()).map_err(e)?;
        }
        stats.record(&timing);
    }
    let elapsed_s = (clock::now_ns() - started) as f64 / 1e9;
    let p: Map<String, Value> = stats
        .percentiles()
        .into_iter()
        .map(|(k, v)| {
            (
                k.to_string(),
                serde_json::to_value(v).unwrap_or(Value::Null),
            )
        })
        .collect();
    println!(
        "{}",
        json!({
            "role": "source", "options": options, "latency_us": p, "deadline_misses": misses,
            "received": received, "steps": a.steps,
            "steps_per_second": if elapsed_s > 0.0 { a.steps as f64 / elapsed_s } else { 0.0 },
            "busy_poll_order": {"steps_out_of_order": order.0, "redraws": order.1,
                "fallback_at_step": fallback_at,
                "out_of_order_at_end": order.2 & bus::order_flags::OUT_OF_ORDER != 0},
            "exceedance": {"closed_loop": stats.histogram("closed_loop").map(exceedance_curve)},
        })
    );
    Ok(ExitCode::SUCCESS)
}
