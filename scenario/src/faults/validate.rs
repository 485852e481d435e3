//! The one rule for faults, whichever door they come in by: a scenario's `[[faults]]` and
//! `launch --kill-robot` are both checked here, against the team and the run's end.

use super::*;

/// The time a run stops at, and how it is named in errors (`time_limit` in a file,
/// `--time-limit` on a command line).
#[derive(Debug, Clone, Copy)]
pub struct RunLimit<'a> {
    /// Seconds of simulated (or world) time.
    pub seconds: f64,
    /// Its name in messages.
    pub name: &'a str,
}

/// The one rule for faults, whichever door they come in by (`[[faults]]`, `launch
/// --kill-robot`): robots that exist, times that are finite, ≥ 0 and before the run's end (a
/// fault after it would never happen), durations > 0. `field(i, name)` names field `name` of
/// entry `i` in errors.
pub fn validate_named(
    specs: &[FaultSpec],
    robots: usize,
    limit: RunLimit<'_>,
    field: &dyn Fn(usize, &str) -> String,
) -> Result<(), ScenarioError> {
    let time_limit = limit.seconds;
    let limit_name = limit.name;
    for (i, spec) in specs.iter().enumerate() {
        let field = |name: &str| field(i, name);
        let robot = |name: &str, r: usize| {
            if r < robots {
                Ok(())
            } else {
                let which = match robots.checked_sub(1) {
                    Some(last) => format!(" (0 to {last})"),
                    None => String::new(),
                };
                Err(ScenarioError::invalid(
                    field(name),
                    format!("robot {r} does not exist: the scenario has {robots} robots{which}"),
                ))
            }
        };
        let start = |name: &str, t: f64| {
            if !(t.is_finite() && t >= 0.0) {
                Err(ScenarioError::invalid(
                    field(name),
                    format!("must be a finite number of seconds ≥ 0, got {t}"),
                ))
            } else if t >= time_limit {
                Err(ScenarioError::invalid(
                    field(name),
                    format!(
                        "{t} s is not before {limit_name} = {time_limit} s: the fault would never happen"
                    ),
                ))
            } else {
                Ok(())
            }
        };
        let duration = |d: f64| {
            if d.is_finite() && d > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::invalid(
                    field("duration"),
                    format!("must be a finite number of seconds > 0, got {d}"),
                ))
            }
        };
        let robot_list = |name: &str, list: &[usize]| {
            if list.is_empty() {
                return Err(ScenarioError::invalid(field(name), "names no robot"));
            }
            for (k, &r) in list.iter().enumerate() {
                robot(name, r)?;
                if list[..k].contains(&r) {
                    return Err(ScenarioError::invalid(
                        field(name),
                        format!("robot {r} is listed twice"),
                    ));
                }
            }
            Ok(())
        };
        match spec {
            FaultSpec::RobotLoss { robot: r, at } => {
                robot("robot", *r)?;
                match *at {
                    LossAt::Push => {}
                    LossAt::Seconds(t) => start("at", t)?,
                    LossAt::Between { from, to } => {
                        start("at", from)?;
                        start("at", to)?;
                        if from > to {
                            return Err(ScenarioError::invalid(
                                field("at"),
                                format!(
                                    "between = [{from}, {to}]: the first time is after the second"
                                ),
                            ));
                        }
                    }
                }
            }
            FaultSpec::TrackingDropout {
                from,
                duration: d,
                bodies,
            } => {
                start("from", *from)?;
                duration(*d)?;
                if let DropoutBodies::Robots(list) = bodies {
                    robot_list("bodies", list)?;
                }
            }
            FaultSpec::LoadCellFault {
                robot: r,
                from,
                mode,
                offset,
            } => {
                robot("robot", *r)?;
                start("from", *from)?;
                load_cell_mode(i, *mode, *offset)?;
                if let Some(k) = specs[..i].iter().position(
                    |s| matches!(s, FaultSpec::LoadCellFault { robot: other, .. } if other == r),
                ) {
                    return Err(ScenarioError::invalid(
                        field("robot"),
                        format!("robot {r}'s load cell already fails in faults[{k}]"),
                    ));
                }
            }
            FaultSpec::NetworkPartition {
                robots: side,
                from,
                duration: d,
            } => {
                robot_list("robots", side)?;
                if side.len() == robots {
                    return Err(ScenarioError::invalid(
                        field("robots"),
                        "lists every robot: a partition needs robots on both sides",
                    ));
                }
                start("from", *from)?;
                duration(*d)?;
            }
            FaultSpec::LossBurst {
                from,
                duration: d,
                loss,
            } => {
                start("from", *from)?;
                duration(*d)?;
                if !(0.0..=1.0).contains(loss) {
                    return Err(ScenarioError::invalid(
                        field("loss"),
                        format!("must be a probability in [0, 1], got {loss}"),
                    ));
                }
            }
        }
    }
    Ok(())
}
