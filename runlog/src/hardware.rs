//! Reports of runs no launcher started — a team on hardware recorded with `lcm-logger` — whose
//! recordings hold neither a run header nor the simulator's truth: the run's description comes
//! from the scenario the team ran, the samples from the tracking stream (the motion-capture
//! bridge's `TRACKING`, docs/tracking.md) with the robots' statuses and wrenches, and the log
//! says what it lacks ([`crate::Provenance`]; docs/report.md).

use crate::RunHeader;
use crate::recording::RecordedHeader;

/// Sample period of a hardware run's log, s: the tracking stream's 50 Hz.
pub const HARDWARE_SAMPLE_PERIOD_S: f64 = 0.02;

/// The run's description from the scenario the team ran (`name` as given, for the report's
/// title): its object, path, team, limits and logic's tolerances. What only a simulator or a
/// launcher knows — the true friction, the seed, the organizer — is left out.
pub fn header_from_scenario(
    s: &scenario::Scenario,
) -> Result<RecordedHeader, scenario::ScenarioError> {
    let object = s.object()?;
    let path = s.path_poses()?;
    let mut header = RunHeader::for_run(
        s,
        &object.shape,
        &path,
        s.seed,
        "not recorded",
        HARDWARE_SAMPLE_PERIOD_S,
    );
    header.object_friction_force = None;
    Ok(RecordedHeader {
        header,
        characteristic_radius: s.logic.characteristic_radius,
        time_limit: s.time_limit,
        finish_tolerance: Some(s.logic.finish_tolerance),
        run_id: None,
        run: None,
        auth: None,
        world_started_utime: None,
    })
}
