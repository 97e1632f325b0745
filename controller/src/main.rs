//! dfav-controller: the continuous control laws. Each step: wait for Mode k, read State k,
//! compute (u_M, u_F) for the law the supervisor selected, publish Command k.

use bus::process::{announce_ready_until_first, fail, Heartbeat, ProcessArgs, StopFlag};
use bus::{clock, life, Bus, CommandMsg, Role, StateMsg};
use clap::Parser;
use controller::Controller;
use scenario::Scenario;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "dfav-controller",
    about = "dfav controller process (continuous control laws)"
)]
struct Cli {
    #[command(flatten)]
    common: ProcessArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli.common) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail("dfav-controller", e),
    }
}

fn run(args: &ProcessArgs) -> Result<(), String> {
    args.apply_process_options();
    let stop = StopFlag::install();
    let scenario = Scenario::load(&args.scenario).map_err(|e| e.to_string())?;
    let h = 1.0 / args.rate.unwrap_or(scenario.sim.rate);
    let mut laws = Controller::new(&scenario)?;
    let bus = Bus::join(&args.run_id, Role::Controller).map_err(|e| e.to_string())?;
    let states = bus
        .state()
        .and_then(|t| t.receiver(16))
        .map_err(|e| e.to_string())?;
    let modes = bus
        .mode()
        .and_then(|t| t.receiver(16))
        .map_err(|e| e.to_string())?;
    let commands = bus
        .command()
        .and_then(|t| t.sender())
        .map_err(|e| e.to_string())?;
    let mut heartbeat = Heartbeat::new(&bus).map_err(|e| e.to_string())?;
    let mut state: Option<StateMsg> = None;
    let mut first = Some(announce_ready_until_first(
        &modes,
        &mut heartbeat,
        args.wait,
        &stop,
        STARTUP,
    )?);

    loop {
        let next = match first.take() {
            Some(m) => Some(m),
            None => modes
                .recv_timeout(Duration::from_millis(args.lockstep_timeout_ms), args.wait)
                .map_err(|e| e.to_string())?,
        };
        let Some(mode) = next else {
            if stop.stopped() {
                return Err("stopped by a signal".into());
            }
            if !bus.peer_alive(Role::Supervisor) && !bus.peer_alive(Role::Plant) {
                return Err("the supervisor and the plant are gone".into());
            }
            heartbeat.beat(life::RUNNING, state.map(|s| s.header.seq).unwrap_or(0));
            continue;
        };
        let received = clock::now_ns();
        if let Err(why) = mode.validate() {
            eprintln!("dfav-controller: rejected Mode {}: {why}", mode.header.seq);
            continue;
        }
        // State k was published before Mode k: it is already in our buffer.
        while state.is_none_or(|s| s.header.seq < mode.header.seq) {
            match states.try_recv().map_err(|e| e.to_string())? {
                Some(s) => state = Some(s),
                None => break,
            }
        }
        let Some(current) = state.filter(|s| s.header.seq == mode.header.seq) else {
            eprintln!(
                "dfav-controller: State {} missing for Mode {}",
                mode.header.seq, mode.header.seq
            );
            continue;
        };
        let actuation = laws.compute(&current.output(), &mode.decision(), h);
        let command = CommandMsg::from_actuation(
            mode.header.seq,
            &mode,
            received,
            clock::now_ns(),
            &actuation,
        );
        commands.send(&command).map_err(|e| e.to_string())?;
        if current.is_terminal() {
            heartbeat.beat(life::DONE, current.header.seq);
            return Ok(());
        }
    }
}

/// How long the chain may take to deliver Mode 0 after this process started.
const STARTUP: Duration = Duration::from_secs(60);
