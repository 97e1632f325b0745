//! A sweep's results: one [`PointRecord`] per point, results.csv and summary.json made from
//! them. Pure: the store reads and writes the files.
//!
//! results.csv has one row per point in point order. Its columns: `run`, one per swept path,
//! `final_mode`, `exit` (`ok` or the error), `end` (the report's exit reason), `t_end`,
//! `steps`, `t_<kind>` for the first event of every kind, the report's key figures, and last
//! the `wall_` columns, the only ones that are not a function of the point.

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// What one point's run gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRecord {
    pub run: usize,
    /// The swept paths' values, as results.csv cells.
    pub values: Vec<String>,
    pub final_mode: String,
    /// `ok`, or why the run failed.
    pub exit: String,
    pub end: String,
    pub t_end: Option<f64>,
    pub steps: Option<f64>,
    pub events: BTreeMap<String, f64>,
    pub figures: BTreeMap<String, f64>,
    pub wall_time_s: f64,
    pub wall_host: String,
    pub wall_pid: u32,
}

/// The event kinds every results.csv has a column for (more appear when a run reports them).
pub fn event_kinds() -> Vec<String> {
    model::signals::EventKind::ALL
        .iter()
        .map(|k| k.name().to_string())
        .collect()
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

/// results.csv of `records` (sorted by point) for the swept `paths`.
pub fn results_csv(paths: &[String], records: &[PointRecord]) -> String {
    let mut kinds = event_kinds();
    for r in records {
        for k in r.events.keys() {
            if !kinds.contains(k) {
                kinds.push(k.clone());
            }
        }
    }
    let event_cols: Vec<String> = kinds.iter().map(|k| format!("t_{k}")).collect();
    let mut figure_cols: Vec<String> = records
        .iter()
        .flat_map(|r| r.figures.keys().cloned())
        .filter(|k| k != "t_end" && k != "steps" && !event_cols.contains(k))
        .collect();
    figure_cols.sort();
    figure_cols.dedup();
    let mut header = vec!["run".to_string()];
    header.extend(paths.iter().cloned());
    header.extend(["final_mode", "exit", "end", "t_end", "steps"].map(String::from));
    header.extend(event_cols);
    header.extend(figure_cols.iter().cloned());
    header.extend(["wall_time_s", "wall_host", "wall_pid"].map(String::from));
    let mut out = header
        .iter()
        .map(|h| csv_cell(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for r in records {
        let mut row = vec![r.run.to_string()];
        row.extend(r.values.iter().cloned());
        row.extend([
            r.final_mode.clone(),
            r.exit.clone(),
            r.end.clone(),
            num(r.t_end),
            num(r.steps),
        ]);
        row.extend(kinds.iter().map(|k| num(r.events.get(k).copied())));
        row.extend(figure_cols.iter().map(|k| num(r.figures.get(k).copied())));
        row.extend([
            format!("{}", r.wall_time_s),
            r.wall_host.clone(),
            r.wall_pid.to_string(),
        ]);
        out.push_str(
            &row.iter()
                .map(|c| csv_cell(c))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}

/// What summary.json says about a sweep besides its records.
pub struct SummaryContext<'a> {
    pub sweep: &'a str,
    pub scenario: &'a str,
    pub fingerprint: &'a str,
    pub points: usize,
    /// The points this invocation was asked for (a shard's, or all).
    pub wanted: usize,
    pub shard: Option<(usize, usize)>,
    pub jobs: usize,
    pub wall_time_s: f64,
    /// Runs made by this invocation (resumed points are not counted).
    pub runs_made: usize,
    pub interrupted: bool,
}

/// summary.json: counts per final mode, failures, wall time and runs/s.
pub fn summary(ctx: &SummaryContext, records: &[PointRecord]) -> Value {
    let mut modes: BTreeMap<String, usize> = BTreeMap::new();
    for r in records {
        let m = if r.final_mode.is_empty() {
            "none"
        } else {
            &r.final_mode
        };
        *modes.entry(m.to_string()).or_default() += 1;
    }
    let failed: Vec<Value> = records
        .iter()
        .filter(|r| r.exit != "ok")
        .map(|r| json!({ "run": r.run, "exit": r.exit }))
        .collect();
    json!({
        "sweep": ctx.sweep,
        "scenario": ctx.scenario,
        "fingerprint": ctx.fingerprint,
        "points": ctx.points,
        "points_wanted": ctx.wanted,
        "points_done": records.len(),
        "complete": records.len() == ctx.wanted && !ctx.interrupted,
        "interrupted": ctx.interrupted,
        "shard": ctx.shard.map(|(i, n)| format!("{i}/{n}")),
        "final_modes": modes,
        "failures": failed.len(),
        "failed": failed,
        "wall_jobs": ctx.jobs,
        "wall_time_s": ctx.wall_time_s,
        "wall_runs_made": ctx.runs_made,
        "wall_runs_per_s": if ctx.wall_time_s > 0.0 { ctx.runs_made as f64 / ctx.wall_time_s } else { 0.0 },
        "wall_run_time_s_median": median(records.iter().map(|r| r.wall_time_s).collect()),
    })
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(run: usize, mode: &str) -> PointRecord {
        PointRecord {
            run,
            values: vec![format!("{}", 0.1 * run as f64)],
            final_mode: mode.into(),
            exit: "ok".into(),
            end: "terminal mode, L".into(),
            t_end: Some(1.5),
            steps: Some(1500.0),
            events: [("turn".to_string(), 0.25)].into(),
            figures: [("phi_max".to_string(), 0.3), ("t_turn".to_string(), 0.25)].into(),
            wall_time_s: 0.4,
            wall_host: "h".into(),
            wall_pid: 7,
        }
    }

    #[test]
    fn csv_has_the_columns_and_quotes_commas() {
        let csv = results_csv(&["vehicle.m".into()], &[rec(0, "L"), rec(1, "FF")]);
        let mut lines = csv.lines();
        let header = lines.next().unwrap();
        assert!(header.starts_with("run,vehicle.m,final_mode,exit,end,t_end,steps,t_turn,t_abort"));
        assert!(
            header.ends_with(",phi_max,wall_time_s,wall_host,wall_pid"),
            "{header}"
        );
        let row = lines.next().unwrap();
        assert!(
            row.starts_with("0,0,L,ok,\"terminal mode, L\",1.5,1500,0.25,,"),
            "{row}"
        );
    }

    #[test]
    fn summary_counts_modes() {
        let ctx = SummaryContext {
            sweep: "s",
            scenario: "x",
            fingerprint: "f",
            points: 2,
            wanted: 2,
            shard: None,
            jobs: 1,
            wall_time_s: 2.0,
            runs_made: 2,
            interrupted: false,
        };
        let s = summary(&ctx, &[rec(0, "L"), rec(1, "L")]);
        assert_eq!(s["final_modes"]["L"], 2);
        assert_eq!(s["complete"], true);
        assert_eq!(s["wall_runs_per_s"], 1.0);
    }
}
