//! What a sweep keeps of a run's report.json ([`dfav_report::Report`], whose floats read back
//! to the bits the run wrote).

use dfav_report::{ParseError, Report};
use std::collections::BTreeMap;

/// What a sweep keeps of a run's report.json.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunSummary {
    pub final_mode: String,
    pub completed: bool,
    pub failure: Option<String>,
    pub exit_reason: String,
    pub t_end: Option<f64>,
    pub steps: Option<f64>,
    /// The first event of each kind: kind -> time.
    pub events: BTreeMap<String, f64>,
    /// The report's finite key figures.
    pub figures: BTreeMap<String, f64>,
}

/// Read the parts of report.json text a sweep keeps.
pub fn summarize(report: &str) -> Result<RunSummary, ParseError> {
    Report::parse(report).map(|r| summary(&r))
}

/// The parts of `r` a sweep keeps.
pub fn summary(r: &Report) -> RunSummary {
    let mut events = BTreeMap::new();
    for e in &r.events {
        events.entry(e.kind.clone()).or_insert(e.t);
    }
    RunSummary {
        final_mode: r
            .final_state
            .as_ref()
            .map(|f| f.mode.clone())
            .unwrap_or_default(),
        completed: r.completed,
        failure: r.failure.clone(),
        exit_reason: r.exit_reason.clone(),
        t_end: Some(r.sim_time_s),
        steps: Some(r.steps as f64),
        events,
        figures: r
            .figures
            .iter()
            .filter_map(|(k, v)| v.map(|v| (k.clone(), v)))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dfav_report::{EventEntry, FinalState};

    #[test]
    fn summary_of_a_report() {
        let event = |kind: &str, t: f64| EventEntry {
            kind: kind.into(),
            t,
            source: "plant".into(),
            ..Default::default()
        };
        let mut r = Report {
            completed: true,
            exit_reason: "terminal mode L".into(),
            sim_time_s: 1.343,
            steps: 1344,
            final_state: Some(FinalState {
                mode: "L".into(),
                t: 1.343,
                ..Default::default()
            }),
            events: vec![
                event("turn", 0.71),
                event("landed", 1.3),
                event("turn", 2.0),
            ],
            ..Default::default()
        };
        r.figures.insert("phi_max".into(), Some(0.45));
        r.figures.insert("lambda".into(), None);
        let text = serde_json::to_string(&r).unwrap();
        let s = summarize(&text).unwrap();
        assert_eq!(s.final_mode, "L");
        assert!(s.completed);
        assert_eq!(s.events["turn"], 0.71);
        assert_eq!(s.events.len(), 2);
        assert_eq!(s.figures.len(), 1, "a null figure is not kept");
        assert_eq!((s.steps, s.t_end), (Some(1344.0), Some(1.343)));
        assert!(summarize("{}")
            .unwrap_err()
            .to_string()
            .contains("not a dfav report"));
    }
}
