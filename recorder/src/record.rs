//! The recorder: a bus subscriber in the launcher that writes trace.csv as steps complete and
//! collects what report.json needs (modes, events, final state, timing). It is the plant's
//! flow-control reader in lockstep, so a lockstep trace is complete and deterministic.

use crate::csv;
use crate::failsafe::FailsafeCause;
use crate::imperfect_record::{ImperfectColumns, NoiseStats};
use crate::row::{Contacts, Row};
use crate::stats::TimingStats;
use crate::timeline::{EventEntry, ModeEntry, PhaseEntry};
use bus::process::Heartbeat;
use bus::{clock, life, Bus, CommandMsg, ModeMsg, Receiver, Role, StateMsg};
use model::signals::{flags, EventKind, Law, PlantMode};
use protocol::pairing::StepPairing;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Everything the recorder learned.
pub struct Recording {
    pub steps: u64,
    pub modes: Vec<ModeEntry>,
    pub estimated_modes: Vec<ModeEntry>,
    pub laws: Vec<ModeEntry>,
    pub phases: Vec<PhaseEntry>,
    pub events: Vec<EventEntry>,
    pub final_state: Option<StateMsg>,
    pub final_command: Option<CommandMsg>,
    pub terminal_seen: bool,
    pub timing: TimingStats,
    pub gaps: u64,
    pub deadline_misses: u64,
    pub late_commands: u64,
    pub rejected_commands: u64,
    /// Busy-poll: the steps out of the core's round-robin order and the controller's draws
    /// (`bus::yield_order`), as the last State carried them.
    pub steps_out_of_order: u64,
    pub order_redraws: u64,
    /// The first Command sent after the order watch fell back, and the last one's order flags.
    pub order_fallback_at_step: Option<u64>,
    pub order_flags: u32,
    pub held_steps: u64,
    /// Steps whose inputs waited on a peer the plant already knew dead (as the last State
    /// carried it; 0 by design).
    pub dead_peer_waits: u64,
    /// Realtime: steps that started more than one period after their deadline (the plant was
    /// behind: a stall), and the separate stalls they make up (runs of consecutive late steps).
    pub late_steps: u64,
    pub stalls: u64,
    pub figures: crate::figures::Figures,
    pub flight_quality: crate::flight_quality::FlightQualityFeed,
    pub hygiene: Hygiene,
    /// The realised sensor noise (`[sensors]`).
    pub noise: NoiseStats,
}

pub use dfav_report::FailsafeSpan;

/// Input hygiene and losses, counted from what the chain reports in its messages, plus the
/// recorder's own validation of every message it receives.
#[derive(Clone, Debug, Default)]
pub struct Hygiene {
    /// Commands the plant rejected (non-finite, out of range, or flagged rejected upstream).
    pub plant_rejected_commands: u64,
    /// States the supervisor rejected (Mode flagged STATE_REJECTED).
    pub supervisor_rejected_states: u64,
    /// Modes or States the controller rejected (Command flagged MODE_REJECTED).
    pub controller_rejected_inputs: u64,
    /// Messages lost on the way and replaced by the last one (states: as the supervisor saw
    /// it; the recorder still gets it on the log services, and recorder_gaps counts only what the
    /// recorder itself lost).
    pub states_lost: u64,
    pub modes_lost: u64,
    pub commands_lost: u64,
    /// Messages that failed validation at the recorder (state, mode, command).
    pub recorder_invalid: [u64; 3],
    pub failsafe_steps: u64,
    pub failsafe_spans: Vec<FailsafeSpan>,
    /// Steps flown on the last command past watchdog.hold_ms (PEER_SILENT without FAILSAFE),
    /// and the silences that reached that far.
    pub silent_steps: u64,
    pub silences: u64,
    /// The longest run of consecutive steps without a fresh Command (held, lost, silent or
    /// flown by the failsafe for silence), and the current one.
    pub longest_silence_steps: u64,
    silence_steps: u64,
    previous_silent: bool,
    last_command_seq: Option<u64>,
    command_before_prev_row: Option<u64>,
    prev_t: f64,
}

impl Hygiene {
    /// A Mode as it arrives (counted even when its State was lost: it has no row).
    fn on_mode(&mut self, m: &ModeMsg) {
        use bus::chain_flags as cf;
        self.recorder_invalid[1] += u64::from(m.validate().is_err());
        self.supervisor_rejected_states += u64::from(m.flags & cf::STATE_REJECTED != 0);
        self.states_lost += u64::from(m.flags & cf::STATE_LOST != 0);
    }

    /// A Command as it arrives. Its flags include the Mode's (forwarded).
    fn on_command(&mut self, c: &CommandMsg) {
        use bus::chain_flags as cf;
        let invalid = c.validate(f64::INFINITY, f64::INFINITY).is_err();
        self.recorder_invalid[2] += u64::from(invalid);
        self.controller_rejected_inputs += u64::from(c.flags & cf::MODE_REJECTED != 0);
        self.modes_lost += u64::from(c.flags & cf::MODE_LOST != 0);
    }

    /// Absorb row k (State k, Mode k, Command k), in order.
    fn absorb(&mut self, s: &StateMsg, cmd: Option<&CommandMsg>) {
        use bus::state_flags as sf;
        let k = s.header.seq;
        self.plant_rejected_commands = s.rejected_commands;
        self.commands_lost += u64::from(s.flags & sf::COMMAND_LOST != 0);
        let silent = s.flags & sf::PEER_SILENT != 0 && s.flags & sf::FAILSAFE == 0;
        self.silent_steps += u64::from(silent);
        self.silences += u64::from(silent && !self.previous_silent);
        self.previous_silent = silent;
        let no_command =
            s.flags & (sf::COMMAND_HELD | sf::COMMAND_LOST) != 0 || s.flags & sf::PEER_SILENT != 0;
        self.silence_steps = if no_command {
            self.silence_steps + 1
        } else {
            0
        };
        self.longest_silence_steps = self.longest_silence_steps.max(self.silence_steps);
        if s.flags & sf::FAILSAFE != 0 && k > 0 {
            self.failsafe_step(s, k - 1);
        }
        self.command_before_prev_row = self.last_command_seq;
        self.prev_t = s.t;
        if cmd.is_some() {
            self.last_command_seq = Some(k);
        }
    }

    /// The failsafe flew over step `step` (flag in State step+1).
    fn failsafe_step(&mut self, s: &StateMsg, step: u64) {
        self.failsafe_steps += 1;
        let causes = failsafe_causes(s.flags);
        if let Some(span) = self
            .failsafe_spans
            .last_mut()
            .filter(|sp| sp.to_step + 1 == step)
        {
            span.to_step = step;
            for c in causes {
                if !span.causes.contains(&c) {
                    span.causes.push(c);
                }
            }
            return;
        }
        let before = self.command_before_prev_row;
        self.failsafe_spans.push(FailsafeSpan {
            from_step: step,
            to_step: step,
            t_from: self.prev_t,
            causes,
            last_command_before: before,
            detection_delay_steps: Some(step.saturating_sub(before.map_or(0, |b| b + 1))),
            flagged_stamp_ns: s.header.stamp_ns,
        });
    }
}

fn failsafe_causes(flags: u32) -> Vec<FailsafeCause> {
    crate::failsafe::causes_of(flags)
}

/// Shared progress of the recorder (read by the launcher's monitor loop).
#[derive(Default)]
pub struct Progress {
    /// The first State arrived: the plant found its peers ready and is stepping.
    pub started: AtomicBool,
    pub t_us: AtomicU64,
    pub terminal: AtomicBool,
    pub stop: AtomicBool,
    /// The thread watching the run ([`Progress::watch_from_here`]): woken when the terminal
    /// step is in, so that a short run's end is not found a whole watch period late.
    watcher: std::sync::OnceLock<std::thread::Thread>,
}

impl Progress {
    /// The calling thread watches the run: [`Progress::wait`] sleeps in it.
    pub fn watch_from_here(&self) {
        let _ = self.watcher.set(std::thread::current());
    }

    /// Sleep for at most `period`, less if the recorder gets the terminal step meanwhile.
    pub fn wait(&self, period: Duration) {
        std::thread::park_timeout(period);
    }

    fn terminal_reached(&self) {
        self.terminal.store(true, Ordering::Relaxed);
        if let Some(watcher) = self.watcher.get() {
            watcher.unpark();
        }
    }
}

pub struct Recorder {
    states: Receiver<StateMsg>,
    modes: Receiver<ModeMsg>,
    commands: Receiver<CommandMsg>,
    heartbeat: Heartbeat,
    trace: BufWriter<File>,
    /// timing.csv: the timing of every step, beside the trace (not deterministic, so not in it).
    timing: BufWriter<File>,
    /// The rows not yet written: State k, Mode k, Command k as they come, and the contacts
    /// inside step k (protocol::pairing, as the viewer-bridge pairs them).
    steps: StepPairing<Contacts>,
    rec: Recording,
    phase_names: Vec<String>,
    period_ns: i64,
    previous_late: bool,
    /// The imperfect loop's columns (none when it is off).
    columns: ImperfectColumns,
    bus: Bus,
}

/// How often the trace is flushed to disk (rows are written whole: the file never ends inside one).
const FLUSH_EVERY_NS: u64 = 200_000_000;

/// Why the recorder could not join the run or open its files.
#[derive(Debug)]
pub enum RecordError {
    /// Joining the bus or opening a log service's subscriber failed.
    Bus(Box<bus::BusError>),
    /// trace.csv or timing.csv cannot be created or its header not written.
    File(std::path::PathBuf, std::io::Error),
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordError::Bus(e) => write!(f, "{e}"),
            RecordError::File(path, e) => write!(f, "{}: {e}", path.display()),
        }
    }
}

impl std::error::Error for RecordError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RecordError::Bus(e) => Some(e.as_ref()),
            RecordError::File(_, e) => Some(e),
        }
    }
}

impl From<bus::BusError> for RecordError {
    fn from(e: bus::BusError) -> RecordError {
        RecordError::Bus(Box::new(e))
    }
}

/// The recorder's node and subscribers: they need nothing of the scenario (a pre-started run
/// opens them before its point is known).
pub struct RecorderPorts {
    bus: Bus,
    states: Receiver<StateMsg>,
    modes: Receiver<ModeMsg>,
    commands: Receiver<CommandMsg>,
    heartbeat: Heartbeat,
}

impl RecorderPorts {
    /// Join the run as the recorder. Call before the processes start.
    pub fn join(run_id: &str) -> Result<RecorderPorts, RecordError> {
        let bus = Bus::join(run_id, Role::Recorder)?;
        let buffer = bus::SUBSCRIBER_BUFFER;
        let e = RecordError::from;
        Ok(RecorderPorts {
            states: bus
                .log_state()
                .and_then(|t| t.receiver_polled(buffer))
                .map_err(e)?,
            modes: bus
                .log_mode()
                .and_then(|t| t.receiver_polled(buffer))
                .map_err(e)?,
            commands: bus
                .log_command()
                .and_then(|t| t.receiver_polled(buffer))
                .map_err(e)?,
            heartbeat: Heartbeat::new(&bus).map_err(e)?,
            bus,
        })
    }
}

impl RecorderPorts {
    fn discard_queued(&self) -> Result<(), RecordError> {
        let e = RecordError::from;
        self.states.discard_queued().map_err(e)?;
        self.modes.discard_queued().map_err(e)?;
        self.commands.discard_queued().map_err(e)?;
        Ok(())
    }
}

/// trace.csv and timing.csv, created with their headers.
fn open_outputs(
    trace_path: &std::path::Path,
    timing_path: &std::path::Path,
    columns: &ImperfectColumns,
) -> Result<(BufWriter<File>, BufWriter<File>), RecordError> {
    let file = File::create(trace_path).map_err(|e| RecordError::File(trace_path.into(), e))?;
    let mut trace = BufWriter::with_capacity(1 << 20, file);
    writeln!(trace, "{}", csv::trace_header(columns))
        .map_err(|e| RecordError::File(trace_path.into(), e))?;
    let file = File::create(timing_path).map_err(|e| RecordError::File(timing_path.into(), e))?;
    let mut timing = BufWriter::with_capacity(1 << 18, file);
    writeln!(timing, "{}", csv::timing_header())
        .map_err(|e| RecordError::File(timing_path.into(), e))?;
    Ok((trace, timing))
}

/// What the recorder computes from the rows besides writing them: the key figures, the flight
/// quality, and the imperfect loop's columns and realised noise.
pub struct Feeds {
    pub figures: crate::figures::Figures,
    pub flight_quality: crate::flight_quality::FlightQualityFeed,
    pub columns: ImperfectColumns,
}

impl Recorder {
    /// Open trace.csv and timing.csv, throw away what a run before left in the subscribers (a
    /// resident run's; the processes are held at their gates, nothing is published) and
    /// announce READY (the plant waits for it). The ports come back with the error.
    pub fn new(
        ports: RecorderPorts,
        trace_path: &std::path::Path,
        timing_path: &std::path::Path,
        period_ns: u64,
        phase_names: Vec<String>,
        feeds: Feeds,
    ) -> Result<Recorder, (RecordError, Box<RecorderPorts>)> {
        let Feeds {
            figures,
            flight_quality,
            columns,
        } = feeds;
        let (trace, timing) = match open_outputs(trace_path, timing_path, &columns) {
            Ok(files) => files,
            Err(e) => return Err((e, Box::new(ports))),
        };
        if let Err(e) = ports.discard_queued() {
            return Err((e, Box::new(ports)));
        }
        let RecorderPorts {
            bus,
            states,
            modes,
            commands,
            mut heartbeat,
        } = ports;
        heartbeat.beat(life::READY, 0);
        Ok(Recorder {
            timing,
            states,
            modes,
            commands,
            heartbeat,
            trace,
            steps: StepPairing::default(),
            rec: Recording {
                steps: 0,
                modes: vec![],
                estimated_modes: vec![],
                laws: vec![],
                phases: vec![],
                events: vec![],
                final_state: None,
                final_command: None,
                terminal_seen: false,
                timing: TimingStats::new(),
                gaps: 0,
                deadline_misses: 0,
                late_commands: 0,
                rejected_commands: 0,
                steps_out_of_order: 0,
                order_redraws: 0,
                order_fallback_at_step: None,
                order_flags: 0,
                held_steps: 0,
                dead_peer_waits: 0,
                late_steps: 0,
                stalls: 0,
                figures,
                flight_quality,
                hygiene: Hygiene::default(),
                noise: NoiseStats::new(&columns),
            },
            columns,
            phase_names,
            period_ns: period_ns as i64,
            previous_late: false,
            bus,
        })
    }

    /// Record until the terminal state's row is complete, or `progress.stop` is set; the ports
    /// come back for another run.
    pub fn run(mut self, progress: Arc<Progress>) -> (Recording, RecorderPorts) {
        let mut terminal_at: Option<u64> = None;
        let mut last_beat = 0;
        let mut last_flush = clock::now_ns();
        loop {
            // trace.csv on disk lags at most this much (a killed launcher loses no more).
            if clock::now_ns() - last_flush > FLUSH_EVERY_NS {
                let _ = self.trace.flush();
                let _ = self.timing.flush();
                last_flush = clock::now_ns();
            }
            // Poll (never wake on every State: a wake-up per step costs the chain a syscall and
            // the recorder a context switch); the subscriber buffer covers far more than a sleep.
            let got_state = match self.states.try_recv() {
                Ok(None) => {
                    // Once the terminal State is in, its Mode and Command are µs away, and the
                    // run's end waits for the recorder.
                    std::thread::sleep(if terminal_at.is_some() {
                        Duration::from_micros(100)
                    } else {
                        Duration::from_millis(1)
                    });
                    self.states.try_recv()
                }
                other => other,
            };
            if let Ok(Some(s)) = got_state {
                self.on_state(s);
            } else if self.steps.states.last().is_none() {
                self.heartbeat.beat(life::READY, 0);
            }
            self.drain();
            if let Some(last) = self.steps.states.last() {
                progress.started.store(true, Ordering::Relaxed);
                progress.t_us.store(
                    self.steps
                        .slot(last)
                        .and_then(|r| r.state)
                        .map(|s| (s.t * 1e6) as u64)
                        .unwrap_or(0),
                    Ordering::Relaxed,
                );
                if self.rec.terminal_seen && terminal_at.is_none() {
                    terminal_at = Some(clock::now_ns());
                    progress.terminal_reached();
                }
            }
            // Flow control: report progress (the plant stays within a window of it in lockstep).
            if let Some(last) = self.steps.states.last() {
                if last >= last_beat + 32 || self.rec.terminal_seen {
                    self.heartbeat.beat(life::RUNNING, last);
                    last_beat = last;
                }
            }
            let terminal_complete = self
                .steps
                .states
                .last()
                .and_then(|k| self.steps.slot(k))
                .is_some_and(|r| r.is_complete() && r.state.is_some_and(|s| s.is_terminal()));
            let terminal_waited_out =
                terminal_at.is_some_and(|t0| clock::now_ns() - t0 > 1_000_000_000);
            if terminal_complete || terminal_waited_out || progress.stop.load(Ordering::Relaxed) {
                break;
            }
        }
        self.drain();
        self.flush_rows(u64::MAX);
        let _ = self.trace.flush();
        let _ = self.timing.flush();
        self.heartbeat
            .beat(life::DONE, self.steps.states.last().unwrap_or(0));
        let ports = RecorderPorts {
            bus: self.bus,
            states: self.states,
            modes: self.modes,
            commands: self.commands,
            heartbeat: self.heartbeat,
        };
        (self.rec, ports)
    }

    fn drain(&mut self) {
        while let Ok(Some(s)) = self.states.try_recv() {
            self.on_state(s);
        }
        // Resampled Modes and Commands (a contact inside a step) belong to no row of their own:
        // row k holds the step's first ones, as its State k is the step's start.
        let resampled = |flags: u32| flags & bus::chain_flags::RESAMPLE != 0;
        while let Ok(Some(m)) = self.modes.try_recv() {
            if resampled(m.flags) {
                continue;
            }
            self.rec.hygiene.on_mode(&m);
            self.steps.push_mode(m);
        }
        while let Ok(Some(c)) = self.commands.try_recv() {
            if resampled(c.flags) {
                continue;
            }
            self.rec.hygiene.on_command(&c);
            self.rec.order_flags = c.order_flags;
            if c.order_flags & bus::order_flags::FELL_BACK != 0 {
                self.rec.order_fallback_at_step.get_or_insert(c.header.seq);
            }
            self.steps.push_command(c);
        }
        // Row k needs State k+1 (it carries Command k's chain timing) and Command k, which the
        // plant logs once it has it: at step k, or when it finally arrives after a stall (see
        // ROW_LAG).
        if let Some(last) = self.steps.states.last() {
            self.flush_rows(last.saturating_sub(ROW_LAG));
        }
    }

    fn on_state(&mut self, s: StateMsg) {
        let k = s.header.seq;
        if s.flags & bus::state_flags::RESAMPLE != 0 {
            // State k again, at a contact inside step k: no row of its own; the inputs in force
            // up to it go into row k; its contact figures are taken here.
            if let Some(contacts) = self.steps.extra_mut(k) {
                contacts.push((s.t, s.u_m_cmd, s.u_f));
            }
            self.rec.figures.absorb_logged(&s);
            return;
        }
        self.rec.hygiene.recorder_invalid[0] += u64::from(s.validate().is_err());
        if !self.steps.push_state(s) {
            return;
        }
        self.rec.figures.absorb_logged(&s);
        self.rec.gaps = self.steps.states.gaps;
        if s.is_terminal() {
            self.rec.terminal_seen = true;
        }
    }

    /// Write every pending row with seq < `before`, in order.
    fn flush_rows(&mut self, before: u64) {
        while let Some(row) = self.steps.pop_first_if(|k, _| k < before) {
            let row = Row::from(row);
            let k = row.state.header.seq;
            self.absorb(&row);
            // One write per row: the buffer only ever holds whole rows when it spills to disk.
            let mut line = Vec::with_capacity(512);
            let next = self.steps.slot(k + 1).and_then(|r| r.state.as_ref());
            let _ = csv::write_trace_row(&mut line, &row, next, &self.columns);
            let _ = self.trace.write_all(&line);
            line.clear();
            let _ = csv::write_timing_row(&mut line, &row.state, next);
            let _ = self.timing.write_all(&line);
        }
    }

    /// Update the report's collections with one complete row.
    fn absorb(&mut self, row: &Row) {
        let s = &row.state;
        let rec = &mut self.rec;
        rec.steps = s.header.seq + 1;
        rec.noise.absorb(s);
        let mode = PlantMode::from_u32(s.mode).map(|m| m.name()).unwrap_or("?");
        if rec.modes.last().is_none_or(|m| m.mode != mode) {
            rec.modes.push(ModeEntry {
                mode: mode.into(),
                t: s.t,
            });
        }
        for e in s.events.iter().take(s.n_events as usize) {
            if let Some(kind) = EventKind::from_u32(e.kind) {
                rec.events
                    .push(event_entry(kind.name(), e.t, "plant", &e.pose));
            }
        }
        if s.header.seq > 0 {
            rec.timing.record(&s.timing);
        }
        let late = s.timing.wake_jitter_ns > self.period_ns;
        rec.late_steps += u64::from(late);
        rec.stalls += u64::from(late && !self.previous_late);
        self.previous_late = late;
        if s.flags & bus::state_flags::COMMAND_HELD != 0 {
            rec.held_steps += 1;
        }
        rec.deadline_misses = s.deadline_misses;
        rec.dead_peer_waits = s.dead_peer_waits;
        rec.late_commands = s.late_commands;
        rec.rejected_commands = s.rejected_commands;
        rec.steps_out_of_order = s.steps_out_of_order;
        rec.order_redraws = s.order_redraws;
        if let Some(m) = &row.mode {
            let est = PlantMode::from_u32(m.est_mode)
                .map(|m| m.name())
                .unwrap_or("?");
            if rec.estimated_modes.last().is_none_or(|e| e.mode != est) {
                rec.estimated_modes.push(ModeEntry {
                    mode: est.into(),
                    t: s.t,
                });
            }
            let law = Law::from_u32(m.law).map(|l| l.name()).unwrap_or("?");
            if rec.laws.last().is_none_or(|e| e.mode != law) {
                rec.laws.push(ModeEntry {
                    mode: law.into(),
                    t: s.t,
                });
            }
            if rec.phases.last().is_none_or(|p| p.phase != m.phase) {
                let name = self
                    .phase_names
                    .get(m.phase as usize)
                    .cloned()
                    .unwrap_or_default();
                rec.phases.push(PhaseEntry {
                    phase: m.phase,
                    name,
                    law: law.into(),
                    t: s.t,
                });
            }
            let prev_flags = rec.figures.last_sup_flags;
            if m.flags & flags::ABORT != 0 && prev_flags & flags::ABORT == 0 {
                rec.events
                    .push(event_entry("abort", s.t, "supervisor", &s.pose));
            }
            rec.figures.last_sup_flags = m.flags;
        }
        rec.figures
            .absorb(s, row.mode.as_ref(), row.command.as_ref());
        rec.flight_quality
            .absorb(s, row.mode.as_ref(), row.command.as_ref());
        rec.hygiene.absorb(s, row.command.as_ref());
        rec.final_state = Some(*s);
        if row.command.is_some() {
            rec.final_command = row.command;
        }
    }
}

/// How many steps a trace row waits after its State for its Mode and Command: the plant logs a
/// Command that missed its deadline when it arrives, which after a stall of the chain can be a
/// few steps later (rows flushed one step behind lost ~0.3 % of their Commands in realtime runs
/// on a loaded machine). trace.csv on disk lags this many steps more; nothing else changes.
const ROW_LAG: u64 = 64;

fn event_entry(kind: &str, t: f64, source: &'static str, p: &[f64; 6]) -> EventEntry {
    EventEntry {
        kind: kind.into(),
        t,
        source: source.into(),
        x: p[0],
        z: p[1],
        phi: p[2],
        xd: p[3],
        zd: p[4],
        phid: p[5],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_messages::{command, state};

    #[test]
    fn a_failsafe_span_runs_over_the_flagged_steps_with_its_causes_and_delay() {
        use bus::state_flags as sf;
        let mut h = Hygiene::default();
        // Commands for rows 0 and 1; the controller dies; States 3..=5 report the failsafe
        // over steps 2..=4, the supervisor silent too from State 5; State 6 is clean again.
        for k in 0..8u64 {
            let mut s = state(k, k as f64 * 0.01);
            s.header.stamp_ns = 1000 + k;
            s.flags = match k {
                3 | 4 => sf::FAILSAFE | sf::CONTROLLER_LOST,
                5 => sf::FAILSAFE | sf::CONTROLLER_LOST | sf::PEER_SILENT,
                6 => sf::COMMAND_HELD,
                _ => 0,
            };
            let c = command(k);
            h.absorb(&s, (k < 2 || k == 7).then_some(&c));
        }
        assert_eq!(h.failsafe_steps, 3);
        assert_eq!(h.failsafe_spans.len(), 1);
        let sp = &h.failsafe_spans[0];
        assert_eq!((sp.from_step, sp.to_step), (2, 4));
        assert_eq!(sp.t_from, 0.02);
        assert_eq!(
            sp.causes,
            [FailsafeCause::ControllerDead, FailsafeCause::ChainSilent]
        );
        assert_eq!(sp.last_command_before, Some(1));
        assert_eq!(sp.detection_delay_steps, Some(0));
        assert_eq!(sp.flagged_stamp_ns, 1003);
        // The silence counts the steps flagged silent, held or lost: State 5 (silent) and 6
        // (held); a failsafe for a dead peer alone is not one.
        assert_eq!(h.longest_silence_steps, 2);
        assert_eq!(
            h.silent_steps, 0,
            "PEER_SILENT under FAILSAFE is the failsafe's"
        );
    }

    #[test]
    fn silences_and_losses_are_counted() {
        use bus::state_flags as sf;
        let mut h = Hygiene::default();
        let flags = [
            0,
            sf::PEER_SILENT,
            sf::PEER_SILENT,
            0,
            sf::PEER_SILENT,
            sf::COMMAND_LOST,
        ];
        for (k, f) in flags.into_iter().enumerate() {
            let mut s = state(k as u64, 0.0);
            s.flags = f;
            s.rejected_commands = k as u64;
            h.absorb(&s, None);
        }
        assert_eq!(h.silent_steps, 3);
        assert_eq!(h.silences, 2);
        assert_eq!(h.commands_lost, 1);
        assert_eq!(h.longest_silence_steps, 2);
        assert_eq!(h.plant_rejected_commands, 5);
        assert_eq!(h.failsafe_steps, 0);
    }
}
