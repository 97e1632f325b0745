//! dfav-plant: the physics. Each step k: publish State k, wait for Command k (lockstep) or until
//! the deadline t0 + (k+1) h (realtime, holding the last command if Command k is late),
//! republish the step on the log services for the recorder and the bridge (`bus::StepLog`), integrate
//! the hybrid vehicle over [t_k, t_k + h] with the command held, repeat. A dead, silent or
//! garbled controller or supervisor switches the inputs to the failsafe law (see `commands`).

mod commands;
mod error;
mod imperfect;
mod pacing;

use bus::applied::{AppliedInputs, Replay};
use bus::process::{fail, Dropper, Heartbeat, PeersReady, ProcessArgs, StopFlag};
use bus::{life, state_flags, Bus, BusError, Role, Sender, StateMsg, StepLog};
use clap::Parser;
use commands::{CommandPorts, CommandSource};
use error::PlantError;
use imperfect::ImperfectLoop;
use pacing::{EndReason, FlowControl, RunState, StepClock};
use plant::step_protocol::{self, Inputs, Pause};
use plant::{setup, HybridPlant};
use scenario::Scenario;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "dfav-plant",
    about = "dfav plant process (hybrid vehicle physics)"
)]
struct Cli {
    #[command(flatten)]
    common: ProcessArgs,
    /// Roles that must be ready before step 0 (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "supervisor,controller")]
    expect: Vec<String>,
    /// Roles whose progress throttles a lockstep run so they lose nothing (comma separated).
    #[arg(long, value_delimiter = ',')]
    flow_control: Vec<String>,
    /// Horizon in seconds (default: the scenario's duration).
    #[arg(long)]
    duration: Option<f64>,
    /// A dead controller will be restarted (`dfav run --restart-on-failure controller`):
    /// lockstep waits for it to rejoin, and the failsafe does not end the run on landing.
    #[arg(long)]
    await_restart: bool,
    /// What-if (`dfav replay --from T`): integrate the inputs this trace.csv records as applied
    /// in place of the Commands received, over every step that starts before `--replay-until`.
    #[arg(long, value_name = "TRACE_CSV", requires = "replay_until")]
    replay_inputs: Option<std::path::PathBuf>,
    /// What-if: the first step not replayed is the first one at or after T (seconds).
    #[arg(long, value_name = "T", requires = "replay_inputs")]
    replay_until: Option<f64>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail("dfav-plant", e),
    }
}

/// The plant's ports: they need nothing of the scenario, so a pre-started plant opens them and
/// then holds at its gate until the scenario is written; a resident one keeps them for its
/// next run.
struct Ports {
    states: Sender<StateMsg>,
    commands: CommandPorts,
    log: StepLog,
    flow: FlowControl,
    heartbeat: Heartbeat,
    peers: PeersReady,
}

impl Ports {
    fn open(bus: &Bus, cli: &Cli) -> Result<Ports, PlantError> {
        let args = &cli.common;
        Ok(Ports {
            states: bus.state().and_then(|t| t.sender())?,
            commands: CommandPorts::open(bus)?,
            log: StepLog::new(bus)?,
            flow: FlowControl::new(bus, &roles(&cli.flow_control)?, args.mode, args.wait)?,
            heartbeat: Heartbeat::new(bus)?,
            peers: PeersReady::open(bus, &roles(&cli.expect)?)?,
        })
    }

    /// Forget what is left of the run before (nothing publishes while this one is held).
    fn reset(&mut self) -> Result<(), BusError> {
        self.commands.reset()?;
        self.flow.reset()?;
        self.peers.reset()
    }
}

/// Every run the gate opens to (one, unless `--resident`), each logged with how it ended.
fn run(cli: &Cli) -> Result<(), PlantError> {
    let args = &cli.common;
    bus::process::report_options("dfav-plant", &args.apply_process_options());
    let stop = StopFlag::install();
    let bus = Bus::join(&args.run_id, Role::Plant)?;
    let mut ports = Ports::open(&bus, cli)?;
    let mut gate = args.gate();
    let mut runs = 0;
    while let Some(opened) = gate.pass("dfav-plant", args, &stop, || ports.reset())? {
        let (reason, back) = run_once(cli, &opened.scenario, ports, &stop)?;
        eprintln!("dfav-plant: run ended: {}", reason.describe());
        ports = back;
        runs += 1;
    }
    if runs == 0 {
        eprintln!(
            "dfav-plant: run ended: {}",
            EndReason::NotReleased.describe()
        );
    }
    Ok(())
}

/// One run of `scenario` on `ports`: how it ended, and the ports for the next.
fn run_once(
    cli: &Cli,
    scenario: &Path,
    ports: Ports,
    stop: &StopFlag,
) -> Result<(EndReason, Ports), PlantError> {
    let args = &cli.common;
    let Ports {
        states,
        commands: command_ports,
        log,
        mut flow,
        heartbeat,
        peers,
    } = ports;
    let scenario = Scenario::load(scenario)?;
    let rate = args.rate.unwrap_or(scenario.sim.rate);
    let h = 1.0 / rate;
    let steps = (cli.duration.unwrap_or(scenario.duration) * rate).round() as u64;
    let config = setup::plant_config(&scenario)?;
    let mut vehicle = HybridPlant::new(config, setup::initial_state(&scenario)?)?;
    let mut commands = CommandSource::new(command_ports, args, &scenario, cli.await_restart)?;
    let mut imperfect = ImperfectLoop::new(
        setup::link_model(&scenario)?,
        setup::sensor_model(&scenario, rate)?,
        config.params,
        rate,
        Inputs::new(scenario.initial.u_m, 0.0),
    );
    let mut what_if = what_if(cli)?;
    let mut drop = Dropper::new(args.drop_every);
    let mut heartbeat = heartbeat.paced(rate);
    heartbeat.beat(life::READY, 0);
    peers.wait(Duration::from_secs(30), stop)?;
    states.update_connections();
    log.update_connections();

    let mut clock = StepClock::start(args.mode, args.wait, rate);
    let mut k: u64 = 0;
    let initial_mode = vehicle.output().mode;
    let mut left_initial_mode = false;
    let mut violation_reported = false;
    loop {
        let output = vehicle.output();
        left_initial_mode |= output.mode != initial_mode;
        let run = RunState {
            steps,
            left_initial_mode,
            mission_done: commands.mission_done(),
            failsafe_for_good: commands.failsafe_for_good(),
            stopped: stop.stopped(),
        };
        let end = EndReason::check(&config, &output, k, &run);
        let mut msg = StateMsg::from_output(k, clock.publish_stamp(), &output);
        commands.annotate(&mut msg, &clock);
        imperfect.annotate(&mut msg);
        if end.is_some() {
            msg.flags |= state_flags::TERMINAL;
        }
        let seen = imperfect.seen(k, 0, &mut msg);
        flow.wait_for_readers(k, stop)?;
        // The terminal state is never dropped: every reader must learn that the run ended.
        let sent = end.is_some() || !drop.drop_this();
        if sent {
            states.send(&seen)?;
        }
        // Lockstep: "State k published" at once (the peers tell a lost State from a slow one by
        // it); realtime: the State is the signal (a beat every 32 ms goes out after the step).
        heartbeat.handled(k, args.mode);
        let mut inputs = commands.next(k, &clock, &output.pose, output.t, stop)?;
        // A what-if's recorded inputs are those that took effect: they bypass the link.
        let replaying = what_if.as_ref().is_some_and(|r| r.replays_at(output.t, h));
        if let Some(replay) = what_if.as_mut().filter(|r| r.replays_at(output.t, h)) {
            inputs = replay.answer(k, false);
            commands.replayed(inputs);
        }
        let (u_c, u_f) = inputs;
        let recorded = what_if
            .as_ref()
            .filter(|_| replaying)
            .and_then(|r| r.link_step(k));
        let (start_inputs, first_switch) = match recorded {
            Some(step) => imperfect.begin_recorded(k, output.t, step),
            None => imperfect.begin_step(
                k,
                output.t,
                commands.fresh(),
                Inputs::new(u_c, u_f),
                commands.failsafe_flying() || replaying,
            ),
        };
        if end.is_some() {
            commands.await_terminal(k, TERMINAL_COMMAND_WAIT, stop)?;
        }
        // The loop's path ends here (Command k received): the step goes to the log services,
        // after any Command of an earlier step that came too late to apply. State k goes there
        // even when the loop lost it (`--inject drop:state`): the record is the plant's, and
        // State k carries what the plant applied over step k-1.
        log.late(commands.late())?;
        log.step(Some(&msg), commands.received())?;
        if let Some(reason) = end {
            heartbeat.beat(life::DONE, k);
            let ports = Ports {
                states,
                commands: commands.into_ports(),
                log,
                flow,
                heartbeat,
                peers,
            };
            return Ok((reason, ports));
        }
        // A wall contact inside the step: the control is resampled there (State k again, at
        // the contact, flagged RESAMPLE), and the step goes on with the inputs that come back.
        // The plant's compute time is the step's less the time spent waiting for those.
        let compute_start = bus::clock::now_ns();
        let mut resampling_ns = 0;
        let mut sub = 0;
        step_protocol::advance_switching(&mut vehicle, start_inputs, h, first_switch, |pause| {
            let at = match pause {
                Pause::Switch(_) => return Ok(imperfect.at_switch()),
                Pause::Contact(at) => at,
            };
            sub += 1;
            let asked = bus::clock::now_ns();
            let mut msg = StateMsg::from_output(k, clock.publish_stamp(), at);
            msg.flags |= state_flags::RESAMPLE;
            let seen = imperfect.seen(k, sub, &mut msg);
            states.send(&seen)?;
            let mut inputs = commands.resample(k, &clock, &at.pose, at.t, stop)?;
            if let Some(replay) = what_if.as_mut().filter(|r| r.replays_at(output.t, h)) {
                inputs = replay.answer(k, true);
                commands.replayed(inputs);
            }
            let (u_c, u_f) = inputs;
            log.late(commands.late())?;
            log.step(Some(&msg), commands.received())?;
            resampling_ns += bus::clock::now_ns() - asked;
            Ok::<_, PlantError>(imperfect.at_contact(
                at.t,
                sub,
                commands.fresh(),
                Inputs::new(u_c, u_f),
                commands.failsafe_flying() || replaying,
            ))
        })?;
        let compute_ns = (bus::clock::now_ns() - compute_start).saturating_sub(resampling_ns);
        commands.record_compute(compute_ns);
        if let Some(v) = vehicle.violation().filter(|_| !violation_reported) {
            eprintln!("dfav-plant: SING at t = {:.6} s: {v}", v.t);
            violation_reported = true;
        }
        // Housekeeping after the step, off the loop's critical path (State k -> Command k):
        // the realtime heartbeat, and reading the peers' beats.
        heartbeat.after_step(k, args.mode);
        commands.watch_peers();
        k += 1;
        clock.wait_for_step(k);
    }
}

/// `--replay-inputs`/`--replay-until`: the recorded inputs a what-if integrates before T.
fn what_if(cli: &Cli) -> Result<Option<Replay>, PlantError> {
    let (Some(trace), Some(until)) = (&cli.replay_inputs, cli.replay_until) else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(trace).map_err(|source| PlantError::ReplayRead {
        path: trace.clone(),
        source,
    })?;
    let inputs = AppliedInputs::from_trace(&text, &trace.display().to_string())?;
    Ok(Some(Replay::new(inputs, Some(until))))
}

/// How long the plant waits for the terminal step's Command after its deadline (for the log).
const TERMINAL_COMMAND_WAIT: Duration = Duration::from_millis(500);

fn roles(names: &[String]) -> Result<Vec<Role>, PlantError> {
    names
        .iter()
        .filter(|n| !n.is_empty())
        .map(|n| Role::parse(n).ok_or_else(|| PlantError::UnknownRole(n.clone())))
        .collect()
}
