//! A CI-sized subset of the generalization set (`scenarios/generalization/`, the reliability
//! sweep of docs/reliability.md): an object with a cavity along a figure-eight, a heavy object
//! that needs most of the team's force, and a rotation in place — each on seed 1, completed with
//! the path error below 4 cm and no contact lost outside a reorganization.

use cotransport_tests::{organizer, simulate_run};
use runlog::metrics::Metrics;
use scenario::Scenario;
use std::path::Path;

/// The target of the generalization set: every scenario's path error max below this, m.
const MAX_PATH_ERROR: f64 = 0.04;

fn generalization(name: &str) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios/generalization")
        .join(format!("{name}.toml"));
    let s = Scenario::load(&file).unwrap_or_else(|e| panic!("{name}: {e}"));
    let log = simulate_run(&s, 1, organizer("force")).unwrap();
    let m = Metrics::from_log(&log).unwrap();
    let line = format!(
        "{name} seed 1: {} ({}) at {:.1} s; path error max {:.2} cm; {} contact losses, {} formation changes",
        if m.success { "success" } else { "FAILURE" },
        log.outcome.reason,
        log.outcome.end_time,
        100.0 * m.path_error_max_m,
        m.contact_losses,
        m.formation_changes,
    );
    eprintln!("{line}");
    assert!(m.success, "{line}");
    assert!(m.path_error_max_m < MAX_PATH_ERROR, "{line}");
    assert!(m.contact_losses <= m.formation_changes, "{line}");
}

#[test]
fn heavy_block_moves() {
    generalization("heavy-block");
}

#[test]
fn u_eight_with_its_cavity() {
    generalization("u-eight");
}

#[test]
fn t_rotates_in_place() {
    generalization("t-rotate");
}
