//! How the runs of scenarios that lose a robot ended: completed, stopped with a standstill that
//! names why, or neither (a time limit, the runner's no-progress rule) — and how long after the
//! loss a run that did not complete stopped. `batch` prints it after its summary table when a
//! scenario loses a robot; the property it checks (docs/reliability.md) is that every run
//! completes or stops, named, within [`NAMED_WITHIN_S`] of the loss.

use crate::batch_summary::RunRow;
use runlog::{Event, RunEnd};
use std::collections::BTreeMap;

/// A run that loses a robot and does not complete must stop, named, within this long of the
/// loss, s.
pub const NAMED_WITHIN_S: f64 = 60.0;

/// How one run ended.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Ending {
    /// The path was completed.
    Completed,
    /// A standstill, by the kind of its reason (`PathObstructed`, `CannotPush`,
    /// `TooFewRobots`, …).
    Named(String),
    /// Anything else: the time limit, a process that ended (the reason's words before the first
    /// `:` or `(`).
    Other(String),
}

impl Ending {
    /// The ending of a run whose outcome is `end`, in words `reason`.
    pub fn of(success: bool, end: &RunEnd, reason: &str) -> Ending {
        if success {
            return Ending::Completed;
        }
        match end.standstill() {
            Some(r) => Ending::Named(r.name().to_string()),
            None => {
                let stop = reason.find([':', '(', '{', ';']).unwrap_or(reason.len());
                Ending::Other(reason[..stop].trim().to_string())
            }
        }
    }
}

/// When the first robot was lost in a run's events (the runner's `robot_lost` event), s.
pub fn first_loss(events: &[Event]) -> Option<f64> {
    events
        .iter()
        .find(|e| matches!(e.kind, runlog::EventKind::RobotLost { .. }))
        .map(|e| e.t)
}

/// Whether a run holds the property: completed, or stopped named within [`NAMED_WITHIN_S`] of
/// the loss (a named stop with no loss — the team never pushed, so a loss at push never came —
/// holds it too: it was named). `NoProgress` is a standstill but names no cause — the team's
/// last word on a run no other check explained — so it does not hold the property.
pub fn holds(row: &RunRow) -> bool {
    match Ending::of(row.success, &row.end, &row.reason) {
        Ending::Completed => true,
        Ending::Named(kind) if kind == "NoProgress" => false,
        Ending::Named(_) => row
            .robot_lost_at_s
            .is_none_or(|at| row.end_time_s - at <= NAMED_WITHIN_S),
        Ending::Other(_) => false,
    }
}

/// The table for the runs of scenarios that lose a robot, `None` when there are none: per
/// scenario the runs, how many completed, the named standstills by kind, the longest time from
/// the loss to the stop of a run that did not complete, the other endings — then whether every
/// run held the property, and which did not.
pub fn loss_table(rows: &[RunRow]) -> Option<String> {
    let rows: Vec<&RunRow> = rows.iter().filter(|r| r.loses_robot).collect();
    if rows.is_empty() {
        return None;
    }
    let mut by_scenario: BTreeMap<(&str, &str), Vec<&RunRow>> = BTreeMap::new();
    for r in &rows {
        by_scenario
            .entry((&r.scenario, &r.organizer))
            .or_default()
            .push(r);
    }
    let mut t = format!(
        "\nrobot loss: how the runs ended (a run that does not complete must stop, named, within {NAMED_WITHIN_S:.0} s of the loss)\n{:<26} {:<10} {:>4} {:>9}  {:<34} {:>12}  {}\n",
        "scenario", "organizer", "runs", "completed", "named standstill", "loss→stop s", "other"
    );
    for ((scenario, organizer), g) in &by_scenario {
        let mut named: BTreeMap<String, usize> = BTreeMap::new();
        let mut other: BTreeMap<String, usize> = BTreeMap::new();
        let mut completed = 0;
        let mut worst: Option<f64> = None;
        for r in g {
            let ending = Ending::of(r.success, &r.end, &r.reason);
            if ending != Ending::Completed
                && let Some(at) = r.robot_lost_at_s
            {
                let d = r.end_time_s - at;
                worst = Some(worst.map_or(d, |w| w.max(d)));
            }
            match ending {
                Ending::Completed => completed += 1,
                Ending::Named(k) => *named.entry(k).or_default() += 1,
                Ending::Other(k) => *other.entry(k).or_default() += 1,
            }
        }
        let list = |m: &BTreeMap<String, usize>| {
            if m.is_empty() {
                "-".to_string()
            } else {
                m.iter()
                    .map(|(k, n)| format!("{k} {n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        t.push_str(&format!(
            "{:<26} {:<10} {:>4} {:>9}  {:<34} {:>12}  {}\n",
            scenario,
            organizer,
            g.len(),
            completed,
            list(&named),
            worst.map_or_else(|| "-".to_string(), |w| format!("{w:.1}")),
            list(&other),
        ));
    }
    let failing: Vec<String> = rows
        .iter()
        .filter(|r| !holds(r))
        .map(|r| format!("{} seed {} ({})", r.scenario, r.seed, r.reason))
        .collect();
    t.push_str(&format!(
        "property: {} of {} runs completed or stopped named within {NAMED_WITHIN_S:.0} s of the loss\n",
        rows.len() - failing.len(),
        rows.len()
    ));
    for f in failing {
        t.push_str(&format!("  not: {f}\n"));
    }
    Some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use safety::StandstillReason;

    fn row(
        scenario: &str,
        seed: u64,
        end: RunEnd,
        reason: &str,
        lost: Option<f64>,
        end_s: f64,
    ) -> RunRow {
        let success = end == RunEnd::Completed;
        RunRow {
            scenario: scenario.into(),
            seed,
            organizer: "force".into(),
            success,
            reason: reason.into(),
            end,
            end_time_s: end_s,
            loses_robot: true,
            robot_lost_at_s: lost,
            path_error_max_m: 0.01,
            path_error_median_m: 0.001,
            completion_time_s: success.then_some(end_s),
            reorganizations: 1,
            formation_changes: 1,
            contact_losses: 0,
            all_push_start_s: Some(12.0),
            outside_push_share: Some(0.2),
            safety_events: 0,
            max_desired_force_n: 1.0,
            orientation_error_p95_deg: 0.5,
        }
    }

    fn standstill(reason: StandstillReason) -> RunEnd {
        RunEnd::Standstill { source: 0, reason }
    }

    fn cannot_push() -> RunEnd {
        standstill(StandstillReason::CannotPush {
            have: 3,
            place_taken_by: None,
            searched_s: 10.0,
        })
    }

    fn no_progress() -> RunEnd {
        standstill(StandstillReason::NoProgress {
            pushed_s: 60.0,
            advanced_m: 0.0,
            min_advance_m: 0.01,
        })
    }

    #[test]
    fn endings_are_read_from_the_typed_end() {
        assert_eq!(
            Ending::of(true, &RunEnd::Completed, "path completed"),
            Ending::Completed
        );
        let obstructed = standstill(StandstillReason::PathObstructed {
            robot: 3,
            progress: 0.28,
        });
        // The words do not matter to a standstill: its kind does.
        assert_eq!(
            Ending::of(false, &obstructed, "anything"),
            Ending::Named("PathObstructed".into())
        );
        assert_eq!(
            Ending::of(false, &no_progress(), "robot 1 standstill: …"),
            Ending::Named("NoProgress".into())
        );
        assert_eq!(
            Ending::of(
                false,
                &RunEnd::TimeLimit,
                "time limit of 500 s reached; set-up: no formation that can be set up: …"
            ),
            Ending::Other("time limit of 500 s reached".into())
        );
        assert_eq!(
            Ending::of(false, &RunEnd::Other, "process robot-2 exited (signal 9)"),
            Ending::Other("process robot-2 exited".into())
        );
    }

    #[test]
    fn the_property_holds_for_completions_and_prompt_named_stops_only() {
        let named = "robot 0 standstill: safety: cannot push: no formation …";
        let rows = vec![
            row(
                "a",
                1,
                RunEnd::Completed,
                "path completed",
                Some(12.0),
                150.0,
            ),
            row("a", 2, cannot_push(), named, Some(12.0), 30.0),
            // Named, but 70 s after the loss.
            row("a", 3, cannot_push(), named, Some(12.0), 82.0),
            row(
                "b",
                1,
                RunEnd::TimeLimit,
                "time limit of 500 s reached",
                Some(12.0),
                500.0,
            ),
            // Named with no loss (the team stopped before it ever pushed).
            row("b", 2, cannot_push(), named, None, 40.0),
        ];
        let held: Vec<bool> = rows.iter().map(holds).collect();
        assert_eq!(held, [true, true, false, false, true]);
        // A standstill that names no cause does not hold it, however soon.
        assert!(!holds(&row(
            "c",
            1,
            no_progress(),
            "stuck",
            Some(12.0),
            40.0
        )));
        let t = loss_table(&rows).unwrap();
        assert!(t.contains("property: 3 of 5 runs"), "{t}");
        assert!(
            t.contains("not: a seed 3") && t.contains("not: b seed 1"),
            "{t}"
        );
        let a = t.lines().find(|l| l.starts_with("a ")).unwrap();
        assert!(a.contains("CannotPush 2") && a.contains("70.0"), "{a}");
        let b = t.lines().find(|l| l.starts_with("b ")).unwrap();
        assert!(b.contains("time limit of 500 s reached 1"), "{b}");
        // No scenario loses a robot: no table.
        let mut plain = rows[0].clone();
        plain.loses_robot = false;
        assert_eq!(loss_table(&[plain]), None);
    }
}
