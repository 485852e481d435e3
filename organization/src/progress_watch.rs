//! Watching a team execute its plan: when no robot that still has a way to go has advanced along
//! its trajectory for a while — although its trajectory asked it to move — the plan is stuck
//! (a deadlock the planner did not foresee, a robot held up by something unmodelled). The caller
//! then re-plans with a different priority order (`plan_team(.., plan.order_index + 1)`) and,
//! if that fails too, reports the planner's error.

use crate::team_plan::TeamPlan;
use crate::trajectory::Trajectory;
use geometry::Vec2;
use thiserror::Error;

/// What the watch concludes.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// At least one robot is making the progress its trajectory asks for (or nothing was asked).
    Moving,
    /// Every robot is at its goal.
    Arrived,
    /// No robot with a way to go has advanced for `window` seconds although asked to.
    Stuck {
        /// Since when no robot has advanced, s (plan time).
        since: f64,
        /// The robots still on their way.
        robots: Vec<usize>,
    },
}

/// A parameter of the watch is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("progress watch parameter `{field}` = {value} is invalid (finite; > 0 but for t0)")]
pub struct ProgressWatchError {
    /// Field.
    pub field: &'static str,
    /// Value.
    pub value: f64,
}

/// Watches one team plan being executed.
#[derive(Debug, Clone)]
pub struct ProgressWatch {
    window: f64,
    min_advance: f64,
    arrived_within: f64,
    /// Per robot: the farthest path length reached, and when it last grew by `min_advance`.
    reached: Vec<(f64, f64)>,
}

impl ProgressWatch {
    /// A watch for `plan`, started at plan time `t0`: stuck after `window` s without any robot
    /// advancing `min_advance` m along its trajectory; a robot within `arrived_within` m of its
    /// goal has arrived.
    pub fn new(
        plan: &TeamPlan,
        t0: f64,
        window: f64,
        min_advance: f64,
        arrived_within: f64,
    ) -> Result<Self, ProgressWatchError> {
        for (field, value) in [
            ("window", window),
            ("min_advance", min_advance),
            ("arrived_within", arrived_within),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ProgressWatchError { field, value });
            }
        }
        if !t0.is_finite() {
            return Err(ProgressWatchError {
                field: "t0",
                value: t0,
            });
        }
        Ok(Self {
            window,
            min_advance,
            arrived_within,
            reached: vec![(0.0, t0); plan.trajectories.len()],
        })
    }

    /// Feeds the robots' measured positions at plan time `t` (indexed like the plan; `None`:
    /// not tracked now, which counts as no progress).
    pub fn observe(&mut self, plan: &TeamPlan, t: f64, positions: &[Option<Vec2>]) -> Progress {
        let mut on_way = Vec::new();
        let mut any_moving = false;
        for (i, tr) in plan.trajectories.iter().enumerate() {
            let Some(entry) = self.reached.get_mut(i) else {
                continue;
            };
            let here = positions.get(i).copied().flatten();
            if here.is_some_and(|p| (p - tr.goal()).norm() <= self.arrived_within) {
                continue;
            }
            on_way.push(i);
            if let Some(p) = here {
                let s = progress_along(tr, p);
                if s >= entry.0 + self.min_advance {
                    *entry = (s, t);
                }
            }
            // What the plan asked of it over the window; past its trajectory's end a robot not
            // yet at its goal is late and asked to get on. (Counting that as "asked nothing" let
            // an organizer whose window closed after the trajectories ended watch a deadlocked
            // team for good while its teammates' organizers re-planned: l-circle seed 19.)
            let late = t >= tr.end_time();
            let asked = tr.length_at(t) - tr.length_at(t - self.window);
            if t - entry.1 < self.window || (asked < self.min_advance && !late) {
                any_moving = true;
            }
        }
        if on_way.is_empty() {
            return Progress::Arrived;
        }
        if any_moving {
            return Progress::Moving;
        }
        let since = on_way
            .iter()
            .map(|&i| self.reached[i].1)
            .fold(f64::NEG_INFINITY, f64::max);
        Progress::Stuck {
            since,
            robots: on_way,
        }
    }
}

/// Path length at the point of `tr`'s polyline nearest to `p` (the later one on ties), m.
fn progress_along(tr: &Trajectory, p: Vec2) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    let mut run = 0.0;
    let pts = tr.points();
    if pts.len() == 1 {
        return 0.0;
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0].0, w[1].0);
        let q = geometry::polygon::closest_point_on_segment(p, a, b);
        let d = (p - q).norm();
        if d <= best.0 {
            best = (d, run + (q - a).norm());
        }
        run += (b - a).norm();
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(trajectories: Vec<Trajectory>) -> TeamPlan {
        TeamPlan {
            order: (0..trajectories.len()).collect(),
            trajectories,
            order_index: 0,
            rejected: Vec::new(),
            expansions: 0,
        }
    }

    fn line(y: f64) -> Trajectory {
        Trajectory::new(vec![(Vec2::new(0.0, y), 0.0), (Vec2::new(1.0, y), 10.0)]).unwrap()
    }

    #[test]
    fn stuck_only_when_nobody_advances_for_the_window() {
        let p = plan(vec![line(0.0), line(1.0)]);
        let mut w = ProgressWatch::new(&p, 0.0, 3.0, 0.02, 0.01).unwrap();
        let at = |x0: f64, x1: f64| [Some(Vec2::new(x0, 0.0)), Some(Vec2::new(x1, 1.0))];
        // Robot 1 keeps moving while robot 0 stands: moving.
        for k in 0..8 {
            let t = k as f64;
            assert_eq!(
                w.observe(&p, t, &at(0.0, 0.1 * t)),
                Progress::Moving,
                "t = {t}"
            );
        }
        // Both stand from t = 7 on: stuck once the window has passed.
        assert_eq!(w.observe(&p, 9.0, &at(0.0, 0.7)), Progress::Moving);
        match w.observe(&p, 10.5, &at(0.0, 0.7)) {
            Progress::Stuck { since, robots } => {
                assert_eq!(robots, vec![0, 1]);
                assert_eq!(since, 7.0);
            }
            other => panic!("{other:?}"),
        }
        // Both at their goals: arrived.
        assert_eq!(w.observe(&p, 12.0, &at(1.0, 1.0)), Progress::Arrived);
    }

    /// A robot whose trajectory makes it wait is not stuck while it waits.
    #[test]
    fn a_planned_wait_is_not_a_deadlock() {
        let waits = Trajectory::new(vec![
            (Vec2::new(0.0, 0.0), 0.0),
            (Vec2::new(0.0, 0.0), 20.0),
            (Vec2::new(1.0, 0.0), 30.0),
        ])
        .unwrap();
        let p = plan(vec![waits]);
        let mut w = ProgressWatch::new(&p, 0.0, 3.0, 0.02, 0.01).unwrap();
        let here = [Some(Vec2::new(0.0, 0.0))];
        assert_eq!(w.observe(&p, 10.0, &here), Progress::Moving);
        assert!(matches!(w.observe(&p, 25.0, &here), Progress::Stuck { .. }));
        assert!(ProgressWatch::new(&p, 0.0, f64::NAN, 0.02, 0.01).is_err());
    }

    /// A robot past its trajectory's end, short of its goal and standing, is stuck: the plan
    /// asked it to be there.
    #[test]
    fn a_robot_late_and_standing_is_stuck() {
        let p = plan(vec![line(0.0)]);
        let mut w = ProgressWatch::new(&p, 0.0, 3.0, 0.02, 0.01).unwrap();
        // It got halfway by the end (10 s) and stands there.
        for k in 0..=10 {
            let t = k as f64;
            let x = (0.05 * t).min(0.5);
            assert_eq!(
                w.observe(&p, t, &[Some(Vec2::new(x, 0.0))]),
                Progress::Moving
            );
        }
        assert_eq!(
            w.observe(&p, 12.0, &[Some(Vec2::new(0.5, 0.0))]),
            Progress::Moving
        );
        match w.observe(&p, 13.5, &[Some(Vec2::new(0.5, 0.0))]) {
            Progress::Stuck { robots, since } => {
                assert_eq!(robots, vec![0]);
                assert_eq!(since, 10.0);
            }
            other => panic!("{other:?}"),
        }
    }
}
