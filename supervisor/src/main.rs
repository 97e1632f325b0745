//! dfav-supervisor: the discrete part. Each step: wait for State k, run the hybrid automaton,
//! publish Mode k (estimated mode, active law, reference sample, flags). A State that fails
//! validation is never fed to the automaton: Mode k holds the last decision and is flagged
//! STATE_REJECTED, which sends the plant to its failsafe for that step.

use bus::process::{
    announce_ready_until_first, fail, Dropper, Heartbeat, PeerWatch, ProcessArgs, StopFlag,
    TimingMode,
};
use bus::{chain_flags, clock, life, Bus, BusError, ModeMsg, Receiver, Role, Sender, StateMsg};
use clap::Parser;
use model::signals::{Decision, Law};
use scenario::Scenario;
use std::process::ExitCode;
use std::time::Duration;
use supervisor::{StatePoint, Supervisor};

mod process_error;
use process_error::ProcessError;

#[derive(Parser)]
#[command(
    name = "dfav-supervisor",
    about = "dfav hybrid-mode supervisor process"
)]
struct Cli {
    #[command(flatten)]
    common: ProcessArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli.common) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail("dfav-supervisor", e),
    }
}

/// Every run the gate opens to (one, unless `--resident`).
fn run(args: &ProcessArgs) -> Result<(), ProcessError> {
    bus::process::report_options("dfav-supervisor", &args.apply_process_options());
    let stop = StopFlag::install();
    let bus = Bus::join(&args.run_id, Role::Supervisor)?;
    // The ports need nothing of the scenario: a pre-started process opens them, then holds.
    let mut ports = Ports::open(&bus)?;
    let mut gate = args.gate();
    while let Some(opened) = gate.pass("dfav-supervisor", args, &stop, || ports.reset())? {
        ports = run_once(args, &opened.scenario, ports, &stop)?;
    }
    Ok(())
}

/// One run of `scenario` on `ports`, to its terminal state; the ports for the next.
fn run_once(
    args: &ProcessArgs,
    scenario: &std::path::Path,
    ports: Ports,
    stop: &StopFlag,
) -> Result<Ports, ProcessError> {
    let scenario = Scenario::load(scenario)?;
    let mut node = SupervisorNode::new(ports, args, Supervisor::new(&scenario)?);
    let silence = args.peer_wait_slice();
    let mut first = Some(announce_ready_until_first(
        &node.states,
        &mut node.heartbeat,
        args.wait,
        stop,
        STARTUP,
    )?);

    loop {
        let next = match first.take() {
            Some(s) => Some(s),
            None => node
                .heartbeat
                .recv_beating(&node.states, silence, args.wait)?,
        };
        let Some(state) = next else {
            if stop.stopped() {
                return Err(ProcessError::Stopped);
            }
            node.on_silence(args.mode)?;
            continue;
        };
        if node.on_state(&state)? {
            return Ok(node.into_ports());
        }
    }
}

/// The supervisor's ports.
struct Ports {
    states: Receiver<StateMsg>,
    modes: Sender<ModeMsg>,
    heartbeat: Heartbeat,
    plant: PeerWatch,
}

impl Ports {
    fn open(bus: &Bus) -> Result<Ports, BusError> {
        Ok(Ports {
            states: bus.state().and_then(|t| t.receiver(16))?,
            modes: bus.mode().and_then(|t| t.sender())?,
            heartbeat: Heartbeat::new(bus)?,
            plant: PeerWatch::new(bus, Role::Plant)?,
        })
    }
}

impl Ports {
    /// Forget what is left of the run before (nothing publishes while this one is held).
    fn reset(&mut self) -> Result<(), BusError> {
        self.states.discard_queued()?;
        self.plant.reset()
    }
}

/// The supervisor's ports and what it holds between steps.
struct SupervisorNode {
    automaton: Supervisor,
    states: Receiver<StateMsg>,
    modes: Sender<ModeMsg>,
    heartbeat: Heartbeat,
    plant: PeerWatch,
    drop: Dropper,
    /// Last State k handled and the decision taken (held when a State is rejected or lost).
    last_seq: Option<u64>,
    held: Decision,
    rejected_states: u64,
    timing: TimingMode,
}

impl SupervisorNode {
    fn new(ports: Ports, args: &ProcessArgs, automaton: Supervisor) -> Self {
        SupervisorNode {
            automaton,
            states: ports.states,
            modes: ports.modes,
            heartbeat: ports.heartbeat,
            plant: ports.plant,
            drop: Dropper::new(args.drop_every),
            last_seq: None,
            held: Decision {
                law: Law::Failsafe,
                ..Decision::default()
            },
            rejected_states: 0,
            timing: args.mode,
        }
    }

    fn into_ports(self) -> Ports {
        Ports {
            states: self.states,
            modes: self.modes,
            heartbeat: self.heartbeat,
            plant: self.plant,
        }
    }

    /// State k: decide and publish Mode k. Returns true once the terminal state is handled.
    fn on_state(&mut self, state: &StateMsg) -> Result<bool, BusError> {
        let received = clock::now_ns();
        let k = state.header.seq;
        let resample = state.flags & bus::state_flags::RESAMPLE != 0;
        let at = if resample {
            StatePoint::Contact
        } else {
            StatePoint::StepStart
        };
        let decision = match state.validate() {
            Ok(()) => {
                self.held = self.automaton.answer(&state.output(), at);
                self.held
            }
            Err(why) => {
                self.rejected_states += 1;
                eprintln!(
                    "dfav-supervisor: rejected State {k}: {why}; decision held, plant to failsafe"
                );
                flagged(&self.held, chain_flags::STATE_REJECTED)
            }
        };
        let mut mode = ModeMsg::from_decision(
            k,
            state.header.stamp_ns,
            received,
            clock::now_ns(),
            &decision,
        );
        if resample {
            // State k again, at a contact inside step k: Mode k again, decided there.
            mode.flags |= chain_flags::RESAMPLE;
        }
        self.publish(&mode, state.is_terminal())?;
        if state.is_terminal() {
            self.heartbeat.beat(life::DONE, k);
            return Ok(true);
        }
        Ok(false)
    }

    /// No State for a while: a dead plant ends this process; in lockstep, a State the plant
    /// reports published but that never arrived was lost: Mode k is the held decision.
    fn on_silence(&mut self, mode: TimingMode) -> Result<(), ProcessError> {
        self.plant.poll();
        let expected = self.last_seq.map_or(0, |k| k + 1);
        if mode == TimingMode::Lockstep && self.plant.handled(expected) {
            if let Some(state) = self.states.try_recv()? {
                self.on_state(&state)?;
                return Ok(());
            }
            eprintln!("dfav-supervisor: State {expected} lost; decision held");
            let decision = flagged(&self.held, chain_flags::STATE_LOST);
            let mode = ModeMsg::from_decision(expected, 0, 0, clock::now_ns(), &decision);
            return Ok(self.publish(&mode, false)?);
        }
        if !self.plant.alive() {
            return Err(ProcessError::PlantGone);
        }
        Ok(())
    }

    /// Publish Mode k (unless the drop injection takes it; never the terminal one), then beat.
    fn publish(&mut self, mode: &ModeMsg, terminal: bool) -> Result<(), BusError> {
        let k = mode.header.seq;
        if terminal || !self.drop.drop_this() {
            self.modes.send(mode)?;
        }
        self.last_seq = Some(k);
        self.heartbeat.handled_deferred(k, self.timing);
        Ok(())
    }
}

fn flagged(d: &Decision, flag: u32) -> Decision {
    Decision {
        flags: d.flags | flag,
        ..*d
    }
}

/// How long the plant may take to publish State 0 after this process started.
const STARTUP: Duration = Duration::from_secs(60);
