//! The inputs a recorded run applied, read back from its trace.csv, for `dfav replay`: the
//! replay seat (`dfav-controller --replay`) answers each step with them in place of the control
//! law, and a what-if's plant (`dfav-plant --replay-inputs --replay-until T`) integrates them in
//! place of the Commands it receives before T. Either way the plant integrates exactly what it
//! integrated in that run (holds, failsafe, saturation included).
//!
//! Per step k the plant's inputs come in segments: from t_k to the first contact inside the
//! step, between contacts, and from the last contact to t_k+1. trace.csv row k holds the last
//! segment's inputs (`applied_u_M`, `applied_u_F`) and, in `resample_inputs`, the inputs in force
//! before each contact (`t:u_M:u_F` entries joined by `;`). A run with the command link on
//! (`[link]`) also records the inputs each step began with (`start_u_M`, `start_u_F`) and the
//! Commands that took effect inside it (`arrivals`, `t:seq:u_M:u_F`): a replay of such a run
//! has the plant integrate those ([`LinkStep`]), at the recorded instants. No I/O here: the
//! caller reads the file.

use std::collections::HashMap;
use std::fmt;

/// The plant columns of trace.csv: what the plant integrated and reported (its state, its
/// inputs, the forces, and what it applied), which a replay reproduces byte for byte. The other
/// columns come from the other processes (Mode, Command), from the clock, or say how the plant
/// chose its inputs (`applied_seq`, `flags`), which a replay does not repeat.
pub const PLANT_COLUMNS: [&str; 24] = [
    "t",
    "seq",
    "mode",
    "x",
    "z",
    "phi",
    "xd",
    "zd",
    "phid",
    "alpha",
    "alphad",
    "beta",
    "betad",
    "theta",
    "thetad",
    "u_M",
    "u_F",
    "F_X",
    "F_Z",
    "N",
    "N_g",
    "applied_u_M",
    "applied_u_F",
    "resample_inputs",
];

/// Why a trace cannot be replayed.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayError(pub String);

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ReplayError {}

/// The applied inputs of every step: segments (u_c, u_F) in order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AppliedInputs {
    steps: HashMap<u64, Vec<(f64, f64)>>,
    /// With the link on: each step's start inputs and arrivals.
    link: HashMap<u64, LinkStep>,
    last: u64,
}

/// One step of a run with the link on, as recorded: the inputs it began with, and each Command
/// that took effect inside it (t, seq, u_c, u_F), in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkStep {
    pub start: (f64, f64),
    pub arrivals: Vec<(f64, u64, f64, f64)>,
}

impl AppliedInputs {
    /// Read trace.csv text (`what` names the file in errors).
    pub fn from_trace(text: &str, what: &str) -> Result<AppliedInputs, ReplayError> {
        let bad = |line: usize, why: String| ReplayError(format!("{what}: line {line}: {why}"));
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| ReplayError(format!("{what}: empty")))?
            .split(',')
            .collect();
        let col = |name: &str| {
            header.iter().position(|h| *h == name).ok_or_else(|| {
                ReplayError(format!(
                    "{what}: no column `{name}` (a trace recorded before the applied inputs were)"
                ))
            })
        };
        let (seq, u, f, resample) = (
            col("seq")?,
            col("applied_u_M")?,
            col("applied_u_F")?,
            col("resample_inputs")?,
        );
        let link_cols = match (
            col("start_u_M").ok(),
            col("start_u_F").ok(),
            col("arrivals").ok(),
        ) {
            (Some(u), Some(f), Some(a)) => Some((u, f, a)),
            _ => None,
        };
        let mut steps = HashMap::new();
        let mut link = HashMap::new();
        let mut last = 0;
        for (i, line) in lines.enumerate() {
            let n = i + 2;
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(bad(
                    n,
                    format!("{} cells, the header has {}", cells.len(), header.len()),
                ));
            }
            let k: u64 = cells[seq]
                .parse()
                .map_err(|_| bad(n, format!("seq `{}` is not a step number", cells[seq])))?;
            last = last.max(k);
            if cells[u].is_empty() {
                continue; // the last row: no step after it
            }
            let number = |c: &str| {
                c.parse::<f64>()
                    .map_err(|_| bad(n, format!("`{c}` is not a number")))
            };
            let mut segments = vec![];
            for entry in cells[resample].split(';').filter(|e| !e.is_empty()) {
                let parts: Vec<&str> = entry.split(':').collect();
                if parts.len() != 3 {
                    return Err(bad(n, format!("resample entry `{entry}` is not t:u_M:u_F")));
                }
                segments.push((number(parts[1])?, number(parts[2])?));
            }
            segments.push((number(cells[u])?, number(cells[f])?));
            steps.insert(k, segments);
            if let Some((su, sf, a)) = link_cols {
                let mut arrivals = vec![];
                for entry in cells[a].split(';').filter(|e| !e.is_empty()) {
                    let parts: Vec<&str> = entry.split(':').collect();
                    if parts.len() != 4 {
                        return Err(bad(
                            n,
                            format!("arrival `{entry}` is not t:seq:u_M:u_F (a step with more arrivals than a State lists cannot be replayed)"),
                        ));
                    }
                    let seq = parts[1]
                        .parse()
                        .map_err(|_| bad(n, format!("arrival `{entry}`: seq is not a number")))?;
                    arrivals.push((number(parts[0])?, seq, number(parts[2])?, number(parts[3])?));
                }
                let start = (number(cells[su])?, number(cells[sf])?);
                link.insert(k, LinkStep { start, arrivals });
            }
        }
        if steps.is_empty() {
            return Err(ReplayError(format!("{what}: no step with applied inputs")));
        }
        Ok(AppliedInputs { steps, link, last })
    }

    /// Step k of a run with the link on (None: the run had it off, or no such step).
    pub fn link_step(&self, k: u64) -> Option<&LinkStep> {
        self.link.get(&k)
    }

    /// Was the run recorded with the link on?
    pub fn has_link(&self) -> bool {
        !self.link.is_empty()
    }

    /// The inputs of segment `segment` of step `k` (0: from t_k; i: after the i-th contact).
    /// A step or segment the record does not have (the run's last step, or a contact the
    /// original did not have) gets the nearest one recorded before it.
    pub fn inputs(&self, k: u64, segment: usize) -> (f64, f64) {
        if let Some(s) = self.steps.get(&k) {
            return s[segment.min(s.len() - 1)];
        }
        (0..k)
            .rev()
            .find_map(|j| self.steps.get(&j).and_then(|s| s.last().copied()))
            .unwrap_or((0.0, 0.0))
    }

    /// The last step of the recorded run.
    pub fn last_step(&self) -> u64 {
        self.last
    }

    /// How many contacts inside a step the record has (steps answered more than once).
    pub fn contacts(&self) -> usize {
        self.steps.values().map(|s| s.len() - 1).sum()
    }
}

/// A cursor over the recorded inputs: which answer each part of each step, and until when they
/// do (a what-if hands the seat over at `until`).
#[derive(Clone, Debug)]
pub struct Replay {
    inputs: AppliedInputs,
    /// What-if: the steps that start at or after this time are not replayed.
    until: Option<f64>,
    step: u64,
    segment: usize,
}

impl Replay {
    pub fn new(inputs: AppliedInputs, until: Option<f64>) -> Replay {
        Replay {
            inputs,
            until,
            step: u64::MAX,
            segment: 0,
        }
    }

    /// Step k (`resample`: again, at a contact inside step k): the recorded inputs of that part
    /// of it. The first call for step k is segment 0; each resample the next segment.
    pub fn answer(&mut self, k: u64, resample: bool) -> (f64, f64) {
        self.segment = if resample && self.step == k {
            self.segment + 1
        } else {
            0
        };
        self.step = k;
        self.inputs.inputs(k, self.segment)
    }

    /// Step k as a run with the link on recorded it (see [`AppliedInputs::link_step`]).
    pub fn link_step(&self, k: u64) -> Option<&LinkStep> {
        self.inputs.link_step(k)
    }

    /// Whether the step that starts at `t` (period `h`) is replayed: always, unless a what-if
    /// hands over at `until` (the steps with t < until − h/2 are replayed).
    pub fn replays_at(&self, t: f64, h: f64) -> bool {
        self.until.is_none_or(|until| t < until - 0.5 * h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str = "t,seq,applied_seq,applied_u_M,applied_u_F,flags,resample_inputs\n\
        0,0,0,7.5,0.25,,\n\
        0.001,1,0,7.5,0.25,COMMAND_LOST,\n\
        0.002,2,,6.0,-0.5,FAILSAFE|CONTROLLER_LOST,0.0025:7.25:0.125\n\
        0.003,3,,,,,\n";

    #[test]
    fn each_step_reads_back_its_segments_in_order() {
        let a = AppliedInputs::from_trace(TRACE, "trace.csv").unwrap();
        assert_eq!(a.inputs(0, 0), (7.5, 0.25));
        assert_eq!(a.inputs(1, 0), (7.5, 0.25));
        assert_eq!(a.inputs(2, 0), (7.25, 0.125), "before the contact");
        assert_eq!(a.inputs(2, 1), (6.0, -0.5), "after it");
        assert_eq!(
            a.inputs(3, 0),
            (6.0, -0.5),
            "the last row holds the step before"
        );
        assert_eq!((a.last_step(), a.contacts()), (3, 1));
    }

    #[test]
    fn the_cursor_walks_the_segments_of_a_resampled_step() {
        let a = AppliedInputs::from_trace(TRACE, "trace.csv").unwrap();
        let mut r = Replay::new(a, Some(0.002));
        assert_eq!(r.answer(1, false), (7.5, 0.25));
        assert_eq!(r.answer(2, false), (7.25, 0.125));
        assert_eq!(r.answer(2, true), (6.0, -0.5));
        assert_eq!(r.answer(2, true), (6.0, -0.5), "a contact the record lacks");
        assert_eq!(r.answer(3, false), (6.0, -0.5));
        assert!(r.replays_at(0.001, 0.001) && !r.replays_at(0.002, 0.001));
        assert!(Replay::new(AppliedInputs::default(), None).replays_at(1e9, 0.001));
    }

    #[test]
    fn a_trace_without_the_applied_columns_is_refused_by_name() {
        let e = AppliedInputs::from_trace("t,seq\n0,0\n", "runs/x/trace.csv").unwrap_err();
        assert!(
            e.0.contains("runs/x/trace.csv: no column `applied_u_M`"),
            "{e}"
        );
        let e = AppliedInputs::from_trace(&TRACE.replace("7.25", "x"), "t.csv").unwrap_err();
        assert!(e.0.contains("line 4: `x` is not a number"), "{e}");
    }
}
