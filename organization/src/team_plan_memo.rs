//! Team plans already made, for organizers that solve the same problem in one process.
//!
//! Every robot's organizer plans the whole team from the same adopted formation, the same
//! (rounded) object pose and the same starts, so that each gets the same plan without one more
//! message. In one process that is the same pure computation done once per robot; a memo shared
//! by the organizers makes it once per team. A plan is looked up by its exact inputs (floats
//! written in Rust's round-trip `Debug` form, so two keys are equal only for bit-equal inputs):
//! an organizer whose inputs differ in any bit plans for itself, and a run's outcome is the same
//! with the memo as without it. An organizer running alone (its own process) has no memo.

use crate::navigation::{NavConfig, Obstacles};
use crate::team_plan::{TeamMember, TeamPlan, TeamPlanConfig, TeamPlanError, plan_team};
use std::collections::VecDeque;
use std::sync::Mutex;

/// Plans kept: the organizers of one team ask within one instant, a few re-plans at most apart.
const CAPACITY: usize = 8;

/// A memo of [`plan_team`]'s results by their exact inputs. Share it (`Arc`) among the
/// organizers of one process.
#[derive(Debug, Default)]
pub struct TeamPlanMemo {
    entries: Mutex<VecDeque<(String, Result<TeamPlan, TeamPlanError>)>>,
    hits: Mutex<u64>,
}

impl TeamPlanMemo {
    /// An empty memo.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`plan_team`] for these inputs: the memo's copy when the same inputs were planned before,
    /// else planned now and kept.
    pub fn plan_team(
        &self,
        nav: &NavConfig,
        config: &TeamPlanConfig,
        obstacles: &Obstacles,
        members: &[TeamMember],
        first_order: usize,
    ) -> Result<TeamPlan, TeamPlanError> {
        let key = format!("{nav:?}|{config:?}|{obstacles:?}|{members:?}|{first_order}");
        if let Some((_, result)) = lock(&self.entries).iter().find(|(k, _)| *k == key) {
            *lock(&self.hits) += 1;
            return result.clone();
        }
        // Planned outside the lock: another organizer may plan the same inputs meanwhile, which
        // costs time, never a different result.
        let result = plan_team(nav, config, obstacles, members, first_order);
        let mut entries = lock(&self.entries);
        if entries.len() == CAPACITY {
            entries.pop_front();
        }
        entries.push_back((key, result.clone()));
        result
    }

    /// How many requests the memo answered without planning.
    pub fn hits(&self) -> u64 {
        *lock(&self.hits)
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic while holding the lock leaves plain data behind; keep using it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::{Polygon, Pose2, Vec2};

    fn square() -> Polygon {
        Polygon::new(vec![
            Vec2::new(-0.2, -0.2),
            Vec2::new(0.2, -0.2),
            Vec2::new(0.2, 0.2),
            Vec2::new(-0.2, 0.2),
        ])
        .unwrap()
    }

    fn members() -> Vec<TeamMember> {
        vec![
            TeamMember {
                start: Vec2::new(-1.0, -0.8),
                goal: Vec2::new(-0.45, 0.0),
            },
            TeamMember {
                start: Vec2::new(1.0, -0.8),
                goal: Vec2::new(0.0, -0.45),
            },
        ]
    }

    #[test]
    fn the_memo_returns_what_planning_returns_and_plans_equal_inputs_once() {
        let nav = NavConfig::default();
        let config = TeamPlanConfig::default();
        let obstacles = Obstacles::new(Some(&square()), Pose2::new(0.0, 0.0, 0.0), &[]).unwrap();
        let memo = TeamPlanMemo::new();
        let direct = plan_team(&nav, &config, &obstacles, &members(), 0);
        for _ in 0..3 {
            assert_eq!(
                memo.plan_team(&nav, &config, &obstacles, &members(), 0),
                direct
            );
        }
        assert_eq!(memo.hits(), 2);
        // One bit of difference is another problem, planned afresh.
        let mut moved = members();
        moved[0].start.x = f64::from_bits(moved[0].start.x.to_bits() + 1);
        assert_eq!(
            memo.plan_team(&nav, &config, &obstacles, &moved, 0),
            plan_team(&nav, &config, &obstacles, &moved, 0)
        );
        assert_eq!(memo.hits(), 2);
    }
}
