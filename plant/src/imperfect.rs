//! The imperfect loop in the plant process (docs/imperfect-loop.md): the command link between
//! the Commands the plant accepts and the inputs it integrates, and the sensors between the
//! true State and the one the seats see. Both are off unless the scenario asks; then this is a
//! pass-through and the loop is exactly the one without them.

use bus::applied::LinkStep;
use bus::{ArrivalMsg, StateMsg, MAX_ARRIVALS_PER_STEP};
use model::params::Params;
use plant::link::{CommandLink, LinkModel};
use plant::sensors::{SensorModel, Sensors};
use plant::step_protocol::Inputs;

/// A Command that took effect inside a recorded step: when (s), which, and its inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedArrival {
    pub t: f64,
    pub seq: u64,
    pub inputs: Inputs,
}

pub struct ImperfectLoop {
    link: Option<CommandLink>,
    sensors: Option<Sensors>,
    /// For the guards F_X, F_Z of the State the seats see (from the measured φ).
    params: Params,
    rate: f64,
    /// The step in progress: k, t_k (ns and s).
    k: u64,
    t_k_ns: i64,
    t_k: f64,
    /// The arrival the step is paused for next (ns).
    pending_ns: Option<i64>,
    /// Commands that took effect inside the step in progress.
    arrivals: [ArrivalMsg; MAX_ARRIVALS_PER_STEP],
    n_arrivals: u32,
    /// The inputs the step in progress began with.
    start: Inputs,
    /// A replayed step's recorded arrivals (time, seq, inputs), and the next one's index.
    recorded: Vec<RecordedArrival>,
    next_recorded: usize,
    /// The step in progress is a recorded one ([`begin_recorded`](Self::begin_recorded)).
    replayed: bool,
}

impl ImperfectLoop {
    pub fn new(
        link: Option<LinkModel>,
        sensors: Option<SensorModel>,
        params: Params,
        rate: f64,
        initial: Inputs,
    ) -> ImperfectLoop {
        ImperfectLoop {
            link: link.map(|m| CommandLink::new(m, initial)),
            sensors: sensors.map(Sensors::new),
            params,
            rate,
            k: 0,
            t_k_ns: 0,
            t_k: 0.0,
            pending_ns: None,
            arrivals: [ArrivalMsg::default(); MAX_ARRIVALS_PER_STEP],
            n_arrivals: 0,
            start: initial,
            recorded: Vec::with_capacity(MAX_ARRIVALS_PER_STEP),
            next_recorded: 0,
            replayed: false,
        }
    }

    /// A replayed step k (`dfav replay` of a run with the link on, or a what-if before T): it
    /// begins with the recorded `start` inputs and switches at the recorded arrivals, whatever
    /// the link would do; the link holds the last recorded inputs for the steps after.
    pub fn begin_recorded(&mut self, k: u64, t_k: f64, step: &LinkStep) -> (Inputs, Option<f64>) {
        let start = Inputs::new(step.start.0, step.start.1);
        let arrivals = step
            .arrivals
            .iter()
            .map(|&(t, seq, u_c, u_f)| RecordedArrival {
                t,
                seq,
                inputs: Inputs::new(u_c, u_f),
            });
        self.k = k;
        self.t_k = t_k;
        self.t_k_ns = self.step_ns(k);
        self.n_arrivals = 0;
        self.pending_ns = None;
        self.start = start;
        self.recorded.clear();
        self.recorded.extend(arrivals);
        self.next_recorded = 0;
        self.replayed = true;
        let last = self.recorded.last().map_or(start, |a| a.inputs);
        if let Some(link) = self.link.as_mut() {
            link.override_with(last);
        }
        (start, self.recorded.first().map(|a| a.t))
    }

    /// t_k in integer ns (exact for any rate that divides 1 s into whole ns).
    fn step_ns(&self, k: u64) -> i64 {
        (k as f64 * 1e9 / self.rate).round() as i64
    }

    /// The State the seats see of `truth` (State k, or its `sub`-th resample at a contact):
    /// `truth.measured` is set to the measurement, and the returned copy carries it as its pose,
    /// with the guards F_X, F_Z computed from it as a vehicle would (thrust and flap are the
    /// plant's own, as a motor controller reports them).
    pub fn seen(&mut self, k: u64, sub: u64, truth: &mut StateMsg) -> StateMsg {
        let mut seen = *truth;
        if let Some(sensors) = self.sensors.as_mut() {
            truth.measured = sensors.measure(k, sub, truth.pose);
            seen.measured = truth.measured;
            seen.pose = truth.measured;
            (seen.f_x, seen.f_z) =
                model::dynamics::resultant_forces(&self.params, seen.pose[2], seen.u_m, seen.u_f);
        }
        seen
    }

    /// The inputs to begin step k with, and the first instant inside it at which they change.
    /// `received` is the Command the plant accepted for the step (seq and inputs; None: held,
    /// lost, or the failsafe), `inputs` what the plant would apply without the link, and
    /// `failsafe` whether the plant's failsafe flies (its inputs bypass the link).
    pub fn begin_step(
        &mut self,
        k: u64,
        t_k: f64,
        received: Option<u64>,
        inputs: Inputs,
        failsafe: bool,
    ) -> (Inputs, Option<f64>) {
        self.k = k;
        self.t_k = t_k;
        self.t_k_ns = self.step_ns(k);
        self.n_arrivals = 0;
        self.pending_ns = None;
        self.recorded.clear();
        self.replayed = false;
        self.start = inputs;
        let Some(link) = self.link.as_mut() else {
            return (inputs, None);
        };
        if failsafe {
            link.override_with(inputs);
            return (inputs, None);
        }
        if let Some(seq) = received {
            link.send(seq, 0, self.t_k_ns, inputs);
        }
        let applied = link.take_effect_through(self.t_k_ns);
        self.start = applied.inputs;
        (applied.inputs, self.next_switch(self.t_k_ns))
    }

    /// The next arrival inside the step after `after_ns`, as a time in s.
    fn next_switch(&mut self, after_ns: i64) -> Option<f64> {
        let end_ns = self.step_ns(self.k + 1);
        let link = self.link.as_ref()?;
        self.pending_ns = link.next_arrival(after_ns, end_ns);
        self.pending_ns
            .map(|a| self.t_k + (a - self.t_k_ns) as f64 * 1e-9)
    }

    /// The step paused at the arrival it asked for: the inputs from there on, the next switch.
    pub fn at_switch(&mut self) -> (Inputs, Option<f64>) {
        if let Some(&a) = self.recorded.get(self.next_recorded) {
            self.next_recorded += 1;
            self.note_arrival(a.t, a.seq, a.inputs);
            return (a.inputs, self.recorded.get(self.next_recorded).map(|n| n.t));
        }
        let (Some(link), Some(at_ns)) = (self.link.as_mut(), self.pending_ns) else {
            unreachable!("a switch the link did not ask for");
        };
        let applied = link.take_effect_through(at_ns);
        let t = self.t_k + (at_ns - self.t_k_ns) as f64 * 1e-9;
        self.note_arrival(t, applied.seq, applied.inputs);
        (applied.inputs, self.next_switch(at_ns))
    }

    fn note_arrival(&mut self, t: f64, seq: u64, inputs: Inputs) {
        if (self.n_arrivals as usize) < MAX_ARRIVALS_PER_STEP {
            self.arrivals[self.n_arrivals as usize] = ArrivalMsg {
                t,
                seq,
                u_m: inputs.u_c,
                u_f: inputs.u_f,
            };
        }
        self.n_arrivals += 1;
    }

    /// At a contact at `t` inside the step, the Command resampled there (`received`, its
    /// `sub`-th answer in the step) enters the link: the inputs in force there, the next switch.
    /// Without the link, `inputs` (what the plant would apply) and no switch.
    pub fn at_contact(
        &mut self,
        t: f64,
        sub: u64,
        received: Option<u64>,
        inputs: Inputs,
        failsafe: bool,
    ) -> (Inputs, Option<f64>) {
        if self.replayed {
            // A replayed step keeps its inputs at a contact, unless the record has a Command
            // taking effect right there.
            while let Some(&a) = self.recorded.get(self.next_recorded).filter(|a| a.t <= t) {
                self.next_recorded += 1;
                self.note_arrival(a.t, a.seq, a.inputs);
            }
            let current = self.recorded[..self.next_recorded]
                .last()
                .map_or(self.start, |a| a.inputs);
            return (current, self.recorded.get(self.next_recorded).map(|a| a.t));
        }
        let Some(link) = self.link.as_mut() else {
            return (inputs, None);
        };
        if failsafe {
            link.override_with(inputs);
            self.pending_ns = None;
            return (inputs, None);
        }
        let t_ns = self.t_k_ns + ((t - self.t_k) * 1e9).round() as i64;
        if let Some(seq) = received {
            link.send(seq, sub, t_ns, inputs);
        }
        let before = link.in_force();
        let applied = link.take_effect_through(t_ns);
        if applied != before {
            // Took effect at the contact itself (a delay of 0): listed as an arrival there.
            self.note_arrival(t, applied.seq, applied.inputs);
        }
        (applied.inputs, self.next_switch(t_ns))
    }

    /// Fill what State k+1 reports of the link over step k (the Command in force at its end).
    pub fn annotate(&self, msg: &mut StateMsg) {
        let Some(link) = self.link.as_ref() else {
            return;
        };
        let applied = link.in_force();
        msg.applied_command_seq = applied.seq;
        msg.applied_arrival_ns = applied.arrival_ns;
        msg.link = link.stats();
        msg.start_inputs = [self.start.u_c, self.start.u_f];
        msg.n_arrivals = self.n_arrivals;
        msg.arrivals = self.arrivals;
    }
}
