//! dfav-viewer-bridge: reads one dfav run from the bus and logs it to Rerun.

use clap::Parser;
use protocol::life;
use std::process::ExitCode;
use viewer_bridge::cli::Args;
use viewer_bridge::reader::BusReader;
use viewer_bridge::{chain, context, cpu_seconds, stop_flag, Fanout, StartError, Summary};

fn start(args: &Args) -> Result<(BusReader, Fanout), StartError> {
    let scenario = scenario::Scenario::load(&args.scenario)?;
    let fanout = Fanout::open(args, context(&args.run_id, &scenario))?;
    let reader = BusReader::join(&args.run_id, args.plant_timeout)?;
    Ok((reader, fanout))
}

fn main() -> ExitCode {
    let args = Args::parse();
    let (stop, (mut reader, mut fanout)) =
        match stop_flag().and_then(|stop| Ok((stop, start(&args)?))) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("dfav-viewer-bridge: {}", chain(&e));
                return ExitCode::from(2);
            }
        };
    reader.heartbeat(life::READY);

    let mut records = Vec::with_capacity(bus::SUBSCRIBER_BUFFER);
    let mut summary = Summary::default();
    loop {
        records.clear();
        match reader.poll(&mut records, &stop) {
            Ok(end) => {
                fanout.offer(&records);
                reader.report_progress(fanout.file_progress());
                if let Some(end) = end {
                    summary.end = end.name().into();
                    break;
                }
            }
            Err(e) => {
                eprintln!("dfav-viewer-bridge: bus: {e}");
                summary.errors.push(format!("bus: {e}"));
                summary.end = "bus_error".into();
                break;
            }
        }
    }

    fanout.finish(&mut summary);
    summary.bus_gaps = reader.pairing.states().gaps;
    summary.mode_gaps = reader.pairing.modes().gaps;
    summary.command_gaps = reader.pairing.commands().gaps;
    summary.cpu_s = cpu_seconds();
    reader.heartbeat(life::DONE);
    println!("{}", summary.json());
    ExitCode::SUCCESS
}
