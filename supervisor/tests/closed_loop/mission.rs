//! The full mission: L, ToL, FF, SS, FF, ToL, L in one run, ending landed by MISSION_DONE.

use crate::common::*;
use model::signals::{EventKind, PlantMode};

#[test]
fn mission_visits_every_mode_and_lands() {
    let r = run(&load("mission", &[]));
    assert_eq!(
        r.mode_names(),
        ["L", "ToL", "FF", "SS", "FF", "ToL", "L"],
        "{:?}",
        r.modes
    );
    assert!(r.mission_done, "ends by MISSION_DONE");
    assert_eq!(r.last.mode, PlantMode::L);
    assert!(r.abort().is_none());
    let kinds: Vec<_> = r.plant_events.iter().map(|e| e.kind).collect();
    use EventKind::*;
    assert_eq!(
        kinds,
        [Turn, Liftoff, Impact, Separation, Touchdown, Landed],
        "no chatter: {:?}",
        r.plant_events
    );
    let impact = r.plant_event(Impact).unwrap().t;
    let sep = r.plant_event(Separation).unwrap().t;
    let start = r.window(impact, impact + 0.01).next().unwrap().out.beta;
    let top = r.window(sep - 0.4, sep - 0.3).next().unwrap().out.beta;
    assert!(top - start > 0.29, "slid up 30 cm: {start} -> {top}");
    assert_eq!(r.sup_event("mission_done").map(|e| e.t), Some(r.last.t));
}
