//! The remote side's law: the stock control law ([`controller::step::SeatLaw`], the code
//! dfav-controller runs) in the zenoh callbacks themselves. State k is kept as it arrives;
//! Mode k's callback computes Command k on it and puts it on the holder's key before it
//! returns. Nothing else is on the loop's path: no thread hand-off, no iceoryx2 hop, no second
//! process. The sim side puts State k before Mode k on the same link at the same priority, and
//! zenoh delivers one link's messages to their callbacks in order, so the State the law needs
//! is there when Mode k is.
//!
//! The calling thread only watches: the run's end (the terminal step answered), the sim side's
//! liveliness, a signal.

use crate::info::RunInfo;
use crate::join::{self, SimWatch};
use crate::seat::loop_publisher;
use crate::wire::Payload;
use crate::{keys, GatewayError};
use bus::process::StopFlag;
use bus::{clock, CommandMsg, ModeMsg, StateMsg};
use controller::step::{rejected_command, SeatLaw};
use crossbeam_channel::{RecvTimeoutError, Sender as ChanTx};
use scenario::Scenario;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::pubsub::Publisher;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// What the callbacks tell the watching thread.
enum Event {
    /// The terminal step's Command is out: the run is over.
    Done,
    /// The sim side's liveliness token went away: the run is over or its gateway died.
    SimGone,
    /// A Command could not be put.
    Failed(GatewayError),
}

/// The law and what it holds between callbacks.
struct Law {
    law: SeatLaw,
    /// The newest State that came (State k when Mode k comes, or the last one if it was lost).
    held: Option<StateMsg>,
    publisher: Publisher<'static>,
    events: ChanTx<Event>,
}

impl Law {
    /// Mode k: Command k, put on the holder's key.
    fn on_mode(&mut self, mode: &ModeMsg) {
        let received = clock::now_ns();
        let k = mode.header.seq;
        let mut command: CommandMsg = match self.law.command(mode, self.held, received) {
            Ok(c) => c,
            Err(why) => {
                eprintln!(
                    "dfav-gateway: step {k}: {why}; zero inputs, flagged for the plant's failsafe"
                );
                rejected_command(k, mode, received)
            }
        };
        command.header.stamp_ns = clock::now_ns();
        if let Err(e) = self.publisher.put(command.bytes()).wait() {
            let _ = self
                .events
                .try_send(Event::Failed(GatewayError::zenoh("put command", e)));
            return;
        }
        if self
            .held
            .is_some_and(|s| s.header.seq == k && s.is_terminal())
        {
            let _ = self.events.try_send(Event::Done);
        }
    }
}

fn lock(law: &Mutex<Law>) -> std::sync::MutexGuard<'_, Law> {
    law.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Fly run `info` in the seat held under `token` until its terminal step is answered.
pub fn fly(
    session: &Session,
    info: &RunInfo,
    token: &str,
    stop: &StopFlag,
) -> Result<(), GatewayError> {
    let run = &info.run_id;
    let scenario = Scenario::from_toml(&info.scenario, &format!("the scenario of run {run}"))?;
    let h = 1.0 / scenario.sim.rate;
    let (events_tx, events) = crossbeam_channel::bounded::<Event>(16);
    let law = Arc::new(Mutex::new(Law {
        law: SeatLaw::new(&scenario, h).map_err(GatewayError::Law)?,
        held: None,
        publisher: loop_publisher(session, keys::command_of(run, token))?,
        events: events_tx.clone(),
    }));
    let last_heard = Arc::new(AtomicU64::new(clock::now_ns()));
    let _subscribers = subscribe(session, run, &law, &last_heard, &events_tx)?;
    // Once the law can answer: the sim side starts the run when the seat's token appears.
    let _token = session
        .liveliness()
        .declare_token(keys::seat_alive_of(run, token))
        .wait()
        .map_err(|e| GatewayError::zenoh("liveliness token", e))?;
    eprintln!("dfav-gateway: seat of run {run} taken (the law answers in the zenoh callback)");
    let mut watch = SimWatch::new();
    loop {
        match events.recv_timeout(Duration::from_millis(100)) {
            Ok(Event::Done) => return Ok(()),
            Ok(Event::Failed(e)) => return Err(e),
            Ok(Event::SimGone) => return Err(join::sim_side_left(run)),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(GatewayError::Gone("the zenoh session closed".into()))
            }
            Err(RecvTimeoutError::Timeout) => {
                if stop.stopped() {
                    return Err(GatewayError::Stopped);
                }
                watch.check(session, run, last_heard.load(Ordering::Acquire))?;
            }
        }
    }
}

fn subscribe(
    session: &Session,
    run: &str,
    law: &Arc<Mutex<Law>>,
    last_heard: &Arc<AtomicU64>,
    events: &ChanTx<Event>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, GatewayError> {
    let state = {
        let (law, heard) = (Arc::clone(law), Arc::clone(last_heard));
        session
            .declare_subscriber(keys::state(run))
            .callback(move |s| {
                heard.store(clock::now_ns(), Ordering::Release);
                match StateMsg::read(&s.payload().to_bytes()) {
                    Ok(v) => lock(&law).held = Some(v),
                    Err(e) => eprintln!("dfav-gateway: dropped {e}"),
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("state subscriber", e))?
    };
    let mode = {
        let (law, heard) = (Arc::clone(law), Arc::clone(last_heard));
        session
            .declare_subscriber(keys::mode(run))
            .callback(move |s| {
                heard.store(clock::now_ns(), Ordering::Release);
                match ModeMsg::read(&s.payload().to_bytes()) {
                    Ok(m) => lock(&law).on_mode(&m),
                    Err(e) => eprintln!("dfav-gateway: dropped {e}"),
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("mode subscriber", e))?
    };
    let gone = {
        let events = events.clone();
        session
            .liveliness()
            .declare_subscriber(keys::gateway_alive(run))
            .callback(move |s| {
                if s.kind() == SampleKind::Delete {
                    let _ = events.try_send(Event::SimGone);
                }
            })
            .wait()
            .map_err(|e| GatewayError::zenoh("liveliness subscriber", e))?
    };
    Ok(vec![state, mode, gone])
}
