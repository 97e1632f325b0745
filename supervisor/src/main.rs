//! dfav-supervisor: the discrete part. Each step: wait for State k, run the hybrid automaton,
//! publish Mode k (estimated mode, active law, reference sample, flags).

use bus::process::{
    announce_ready_until_first, fail, Heartbeat, ProcessArgs, StopFlag, TimingMode,
};
use bus::{clock, life, Bus, BusError, ModeMsg, Role};
use clap::Parser;
use scenario::Scenario;
use std::process::ExitCode;
use std::time::Duration;
use supervisor::Supervisor;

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

fn run(args: &ProcessArgs) -> Result<(), String> {
    args.apply_process_options();
    let stop = StopFlag::install();
    let scenario = Scenario::load(&args.scenario).map_err(|e| e.to_string())?;
    let mut automaton = Supervisor::new(&scenario)?;
    let bus = Bus::join(&args.run_id, Role::Supervisor).map_err(|e| e.to_string())?;
    let states = bus
        .state()
        .and_then(|t| t.receiver(16))
        .map_err(|e| e.to_string())?;
    let modes = bus
        .mode()
        .and_then(|t| t.sender())
        .map_err(|e| e.to_string())?;
    let mut heartbeat = Heartbeat::new(&bus).map_err(|e| e.to_string())?;
    let silence = silence_limit(args, &scenario);
    let mut first = Some(announce_ready_until_first(
        &states,
        &mut heartbeat,
        args.wait,
        &stop,
        STARTUP,
    )?);

    loop {
        let next = match first.take() {
            Some(s) => Some(s),
            None => states
                .recv_timeout(silence, args.wait)
                .map_err(|e| e.to_string())?,
        };
        let Some(state) = next else {
            if stop.stopped() {
                return Err("stopped by a signal".into());
            }
            if !bus.peer_alive(Role::Plant) {
                return Err("the plant is gone (no State and its node is not alive)".into());
            }
            continue;
        };
        let received = clock::now_ns();
        if let Err(why) = state.validate() {
            eprintln!(
                "dfav-supervisor: rejected State {}: {why}",
                state.header.seq
            );
            continue;
        }
        let decision = automaton.step(&state.output());
        let mode = ModeMsg::from_decision(
            state.header.seq,
            state.header.stamp_ns,
            received,
            clock::now_ns(),
            &decision,
        );
        modes.send(&mode).map_err(|e: BusError| e.to_string())?;
        if state.is_terminal() {
            heartbeat.beat(life::DONE, state.header.seq);
            return Ok(());
        }
    }
}

/// How long the plant may take to publish State 0 after this process started.
const STARTUP: Duration = Duration::from_secs(60);

/// How long State may be silent before the plant's liveness is checked.
fn silence_limit(args: &ProcessArgs, scenario: &Scenario) -> Duration {
    match args.mode {
        TimingMode::Lockstep => Duration::from_millis(args.lockstep_timeout_ms),
        TimingMode::Realtime => {
            let rate = args.rate.unwrap_or(scenario.sim.rate);
            Duration::from_secs_f64(scenario.supervisor.watchdog_periods.max(1) as f64 / rate)
        }
    }
}
