#![warn(missing_docs)]
//! End-to-end tests of the cotransport framework live in `tests/tests/`; this library holds what
//! they share: the built-in scenarios, shortened where a test cannot afford a whole transport,
//! and one simulated run through the same code path as `cotransport run`.

use cotransport::cli::run::SAMPLE_PERIOD;
use cotransport::sim_run::{RunOptions, simulate};
use organization::Registration;
use runlog::RunLog;
use scenario::Scenario;

/// The four built-in scenarios' names (docs/architecture.md §7).
pub fn builtin_names() -> Vec<&'static str> {
    scenario::builtin::BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// A built-in scenario, exactly as `scenarios/NAME.toml` states it.
pub fn full(name: &str) -> Scenario {
    scenario::builtin::builtin(name).unwrap_or_else(|e| panic!("built-in {name}: {e}"))
}

/// A built-in scenario stopped after `time_limit` simulated seconds; everything else as in the
/// file, so the start of the run is the start of the full run.
pub fn short(name: &str, time_limit: f64) -> Scenario {
    let mut s = full(name);
    s.time_limit = time_limit;
    s.validate()
        .unwrap_or_else(|e| panic!("short variant of {name}: {e}"));
    s
}

/// The registered organizer called `name` (`force`, `geometric`, …).
pub fn organizer(name: &str) -> &'static Registration {
    organization::registry::find(name).unwrap_or_else(|e| panic!("{e}"))
}

/// One simulated run of `organizer` with the sampling of `cotransport run`.
pub fn simulate_run(
    s: &Scenario,
    seed: u64,
    organizer: &'static Registration,
) -> anyhow::Result<RunLog> {
    let opts = RunOptions {
        seed,
        organizer,
        sample_period: SAMPLE_PERIOD,
    };
    simulate(s, &opts, &mut |_, _| {})
}

/// The log with its one non-deterministic figure, the wall-clock time the run took, set to 0.
pub fn without_wall_time(mut log: RunLog) -> RunLog {
    log.outcome.wall_time = 0.0;
    log
}
