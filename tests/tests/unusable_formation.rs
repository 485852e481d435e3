//! An organizer whose formation can never be set up says so at once, as a set-up event naming
//! the cause, and a run that gets no further ends with that cause: the geometric baseline
//! spreads four robots over the arrow's edges facing the push, closer than `d_min` — before,
//! nothing was said and the run ended "time limit" after 900 s of nothing.

use cotransport_tests::{organizer, simulate_run};
use scenario::Scenario;
use std::path::Path;

#[test]
fn a_formation_that_cannot_be_set_up_is_said_at_once_and_ends_the_run_with_its_cause() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios/generalization/arrow-diagonal.toml");
    let mut s = Scenario::load(&file).unwrap();
    s.time_limit = 5.0;
    let log = simulate_run(&s, 1, organizer("geometric")).unwrap();
    let notes: Vec<(f64, &String)> = log
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            runlog::EventKind::Setup {
                note: runtime::nodes::organizer::SetupNote::Unusable { why, .. },
            } => Some((e.t, why)),
            _ => None,
        })
        .collect();
    assert!(!notes.is_empty(), "no set-up event: {:?}", log.events);
    assert!(notes[0].0 < 1.0, "said at {:.2} s", notes[0].0);
    assert!(notes[0].1.contains("closer than d_min"), "{}", notes[0].1);
    // Once per organizer while the cause stays: not a flood.
    assert!(notes.len() <= s.robots.count, "{} notes", notes.len());
    assert!(!log.outcome.success);
    assert!(
        log.outcome
            .reason
            .contains("do not fit on the edges it picks"),
        "{}",
        log.outcome.reason
    );
}
