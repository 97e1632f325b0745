//! How two runs' records compare, for `dfav replay`: the plant's columns of trace.csv cell by
//! cell and the plant's events; and the steps a trace holds (a replay needs every one). Pure.

use dfav_report::EventEntry;
use protocol::applied::PLANT_COLUMNS;
use serde::Serialize;
use std::fmt;

/// Why a trace's steps cannot be flown again.
#[derive(Debug, PartialEq)]
pub enum TraceStepsError {
    /// The header has no such column.
    NoColumn(&'static str),
    /// A row's `seq` is not a number (`line`: trace.csv's line, the header is 1).
    NotAStep { line: usize, cell: String },
    /// A row's `t` is not a number.
    NoTime { line: usize },
    /// Steps are missing before `line`'s: the recorder lost them, so what the plant applied
    /// there is unknown.
    Gap {
        line: usize,
        step: u64,
        expected: u64,
    },
    /// The trace has no row.
    Empty,
}

impl fmt::Display for TraceStepsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TraceStepsError::NoColumn(name) => write!(f, "no column `{name}`"),
            TraceStepsError::NotAStep { line, cell } => {
                write!(f, "line {line}: `{cell}` is not a step number")
            }
            TraceStepsError::NoTime { line } => write!(f, "line {line}: no time"),
            TraceStepsError::Gap {
                line,
                step,
                expected,
            } => write!(
                f,
                "line {line}: step {step} follows step {} (the recorder lost steps {expected}..{}): what the plant applied there is not recorded",
                expected.saturating_sub(1),
                step.saturating_sub(1)
            ),
            TraceStepsError::Empty => f.write_str("no steps"),
        }
    }
}

impl std::error::Error for TraceStepsError {}

/// The last step of a trace and its time; refused if a step is missing (the recorder lost it,
/// so what the plant applied there is unknown).
pub fn trace_steps(trace: &str) -> Result<(u64, f64), TraceStepsError> {
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &'static str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(TraceStepsError::NoColumn(name))
    };
    let (seq, t) = (col("seq")?, col("t")?);
    let mut last: Option<(u64, f64)> = None;
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let k: u64 = cells.get(seq).and_then(|c| c.parse().ok()).ok_or_else(|| {
            TraceStepsError::NotAStep {
                line: i + 2,
                cell: cells.get(seq).unwrap_or(&"").to_string(),
            }
        })?;
        let time: f64 = cells
            .get(t)
            .and_then(|c| c.parse().ok())
            .ok_or(TraceStepsError::NoTime { line: i + 2 })?;
        let expected = last.map_or(0, |(j, _)| j + 1);
        if k != expected {
            return Err(TraceStepsError::Gap {
                line: i + 2,
                step: k,
                expected,
            });
        }
        last = Some((k, time));
    }
    last.ok_or(TraceStepsError::Empty)
}

/// How two traces compare on the plant columns.
#[derive(Debug, PartialEq)]
pub struct Comparison {
    pub rows: usize,
    pub rows_original: usize,
    pub rows_replay: usize,
    /// The first cell that differs, or the row count.
    pub difference: Option<TraceDifference>,
}

/// Where two traces first differ (report.json `replay.first_difference`): a cell (its row, t,
/// column and both values), or the number of rows.
#[derive(Debug, PartialEq, Serialize)]
pub struct TraceDifference {
    /// trace.csv's line number (the header is line 1).
    pub row: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub t: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub column: Option<&'static str>,
    /// The cell in each trace (null: the row has no such cell); absent for a row count.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub original: Option<Option<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<Option<String>>,
    /// The difference in words.
    pub says: String,
}

impl TraceDifference {
    fn rows(row: usize, says: String) -> TraceDifference {
        TraceDifference {
            row,
            t: None,
            column: None,
            original: None,
            replay: None,
            says,
        }
    }
}

/// Compare the plant columns of two traces, every row (or, with `before`, the rows whose time
/// is before it; then the replay must have them all). Pure.
pub fn compare(original: &str, replay: &str, before: Option<f64>) -> Comparison {
    let table = |text: &str| -> (Vec<String>, Vec<Vec<String>>) {
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(String::from)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        (header, rows)
    };
    let (ho, ro) = table(original);
    let (hr, rr) = table(replay);
    let t_col = ho.iter().position(|h| h == "t");
    let in_scope = |row: &Vec<String>| match (before, t_col) {
        (Some(b), Some(i)) => row
            .get(i)
            .and_then(|t| t.parse::<f64>().ok())
            .is_some_and(|t| t < b),
        _ => true,
    };
    let scoped: Vec<&Vec<String>> = ro.iter().filter(|r| in_scope(r)).collect();
    let mut c = Comparison {
        rows: 0,
        rows_original: ro.len(),
        rows_replay: rr.len(),
        difference: None,
    };
    let cell = |h: &[String], row: &[String], name: &str| -> Option<String> {
        h.iter()
            .position(|x| x == name)
            .and_then(|i| row.get(i).cloned())
    };
    for (i, orow) in scoped.iter().enumerate() {
        let Some(rrow) = rr.get(i) else {
            c.difference = Some(TraceDifference::rows(
                i + 2,
                format!(
                    "the replay ended after {} rows, the original has {}",
                    rr.len(),
                    scoped.len()
                ),
            ));
            return c;
        };
        for name in PLANT_COLUMNS {
            let (a, b) = (cell(&ho, orow, name), cell(&hr, rrow, name));
            if a != b {
                let t = cell(&ho, orow, "t").unwrap_or_default();
                let says = format!(
                    "trace.csv line {}, t = {t}, column {name}: {} in the original, {} in the replay",
                    i + 2,
                    a.as_deref().unwrap_or("(none)"),
                    b.as_deref().unwrap_or("(none)")
                );
                c.difference = Some(TraceDifference {
                    row: i + 2,
                    t: Some(t),
                    column: Some(name),
                    original: Some(a),
                    replay: Some(b),
                    says,
                });
                return c;
            }
        }
        c.rows += 1;
    }
    if before.is_none() && rr.len() != ro.len() {
        c.difference = Some(TraceDifference::rows(
            ro.len().min(rr.len()) + 2,
            format!(
                "the original has {} rows, the replay {}",
                ro.len(),
                rr.len()
            ),
        ));
    }
    c
}

/// The first plant event (report.json `events` with `source` "plant": contacts, impacts,
/// lift-offs) that differs, before `before` if given. The supervisor's events (an abort) are
/// not the plant's: a replay's supervisor follows along and may decide otherwise.
pub fn first_event_difference(
    original: &[EventEntry],
    replay: &[EventEntry],
    before: Option<f64>,
) -> Option<String> {
    let scope = |v: &[EventEntry]| -> Vec<EventEntry> {
        v.iter()
            .filter(|e| e.source == "plant")
            .filter(|e| before.is_none_or(|b| e.t < b))
            .cloned()
            .collect()
    };
    let (a, b) = (scope(original), scope(replay));
    let show = |e: &EventEntry| serde_json::to_string(e).unwrap_or_default();
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        if x != y {
            return Some(format!(
                "event {i}: {} in the original, {} in the replay",
                show(x),
                show(y)
            ));
        }
    }
    (a.len() != b.len()).then(|| {
        format!(
            "the original has {} events, the replay {}",
            a.len(),
            b.len()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "t,seq,mode,x,z,phi,xd,zd,phid,alpha,alphad,beta,betad,theta,thetad,u_M,u_M_cmd,u_F,F_X,F_Z,N,N_g,applied_u_M,applied_u_F,flags,resample_inputs";

    fn trace(rows: &[&str]) -> String {
        let mut s = HEADER.to_string() + "\n";
        for r in rows {
            s += r;
            s += "\n";
        }
        s
    }

    const ROW0: &str = "0,0,FF,0,1,0,0,0,0,0,0,0,0,0,0,7.5,7.5,0,0,7.5,0,0,7.5,0,,";
    const ROW1: &str = "0.001,1,FF,0,1.0000001,0,0,0,0,0,0,0,0,0,0,7.5,7.5,0,0,7.5,0,0,,,,";

    #[test]
    fn identical_plant_columns_are_exact_whatever_the_other_columns_say() {
        let a = trace(&[ROW0, ROW1]);
        let b = trace(&[&ROW0.replace(",7.5,7.5,0,0", ",7.5,9.9,0,0"), ROW1]);
        let c = compare(&a, &b, None);
        assert_eq!(
            (c.rows, c.difference),
            (2, None),
            "u_M_cmd is not a plant column"
        );
    }

    #[test]
    fn the_first_differing_cell_is_named() {
        let a = trace(&[ROW0, ROW1]);
        let b = trace(&[ROW0, &ROW1.replace("1.0000001", "1.0000002")]);
        let d = compare(&a, &b, None).difference.unwrap();
        assert_eq!((d.row, d.column), (3, Some("z")));
        let short = compare(&a, &trace(&[ROW0]), None).difference.unwrap();
        assert!(short.says.contains("the replay ended after 1 rows"));
    }

    #[test]
    fn a_what_if_is_compared_before_its_from_only() {
        let a = trace(&[ROW0, ROW1]);
        let b = trace(&[ROW0, &ROW1.replace("1.0000001", "5"), ROW1]);
        let c = compare(&a, &b, Some(0.0005));
        assert_eq!((c.rows, c.difference), (1, None));
    }

    #[test]
    fn a_trace_with_a_lost_step_is_refused() {
        assert_eq!(trace_steps(&trace(&[ROW0, ROW1])), Ok((1, 0.001)));
        let gap = trace(&[ROW0, &ROW1.replace("0.001,1,", "0.002,2,")]);
        let e = trace_steps(&gap).unwrap_err().to_string();
        assert!(e.contains("step 2 follows step 0"), "{e}");
    }

    #[test]
    fn events_are_compared_in_order() {
        let event = |kind: &str, t: f64, source: &str| EventEntry {
            kind: kind.into(),
            t,
            source: source.into(),
            x: 0.0,
            z: 1.0,
            phi: 0.0,
            xd: 0.0,
            zd: 0.0,
            phid: 0.0,
        };
        let a = [event("impact", 0.5, "plant"), event("lift", 1.5, "plant")];
        let b = [
            event("impact", 0.5, "plant"),
            event("abort", 0.7, "supervisor"),
        ];
        assert_eq!(first_event_difference(&a, &a, None), None);
        assert!(first_event_difference(&a, &b, None).is_some());
        assert_eq!(first_event_difference(&a, &b, Some(1.0)), None);
    }
}
