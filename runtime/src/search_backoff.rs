//! When an organizer searches again for a formation after a search found none.
//!
//! A search that finds no feasible formation is repeated at every planning period: the object
//! moves while the team pushes, the wrench and the look-ahead change, and the next search solves
//! another problem. Standing still (nobody pushes, because there is no formation), the next
//! search solves the *same* problem with another seed, and repeating it every period only burns
//! the CPU every robot's organizer needs (16 robots searching every 0.5 s made a simulated run
//! crawl below real time). So a failed search of the same problem is retried at the next
//! planning tick once, as before, and then after a doubling interval from [`FIRST_WAIT_S`] up to
//! [`MAX_INTERVAL_S`]; a problem that changed is searched at once. "The same problem" is the
//! object within the team plan's rounding of where it stood (`POSE_QUANTUM`, 5 mm / 0.005 rad:
//! tracking noise is a tenth of it; a rounded pose would flip between neighbours on noise), the
//! same team and the same formation in force. The wrench is not part of it: standing still, the
//! control logic's wrench grows as its carrot runs ahead, and a formation infeasible for one
//! wrench along a direction stays infeasible for a larger one.

use geometry::Pose2;

/// The wait after the second failed search of the same problem, s; it doubles with every
/// further failure.
pub const FIRST_WAIT_S: f64 = 1.0;

/// The longest wait between two searches of the same problem, s: a robot that joins or a
/// changed goal is searched at once anyway; this bounds how stale a retry of the same problem
/// gets.
pub const MAX_INTERVAL_S: f64 = 8.0;

/// The back-off's whole ramp for one problem: how many searches it makes up to and including the
/// first after its longest wait, and how long that takes, s (the retry at the next planning
/// tick not counted in the time): 6 searches in 15 s — at 0, the next tick, then after 1, 2, 4
/// and 8 s. A search that has failed along all of it has been given every chance a changed seed
/// and a grown wrench give.
pub const fn whole_ramp() -> (u32, f64) {
    let (mut searches, mut time, mut wait) = (2, 0.0, FIRST_WAIT_S);
    loop {
        searches += 1;
        time += wait;
        if wait >= MAX_INTERVAL_S {
            return (searches, time);
        }
        wait = if 2.0 * wait > MAX_INTERVAL_S {
            MAX_INTERVAL_S
        } else {
            2.0 * wait
        };
    }
}

/// What a search was for: the rounded object pose, the team and the formation in force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchProblem {
    pose: Pose2,
    quantum: f64,
    members: u64,
    formation: Option<u64>,
}

impl SearchProblem {
    /// The problem of a search from `object` for the team `members` (a bit per robot index;
    /// robots beyond 63 share the top bit) with formation `formation` in force; poses closer
    /// than `quantum` (m, rad) are the same. A pose that is not finite is no problem's.
    pub fn new(object: Pose2, quantum: f64, members: &[usize], formation: Option<u64>) -> Self {
        let members = members
            .iter()
            .fold(0u64, |bits, &m| bits | 1u64 << m.min(63));
        Self {
            pose: object,
            quantum,
            members,
            formation,
        }
    }

    fn same_as(&self, other: &SearchProblem) -> bool {
        let (a, b) = (self.pose, other.pose);
        let near = |d: f64| d.abs() < self.quantum;
        self.members == other.members
            && self.formation == other.formation
            && near(a.x - b.x)
            && near(a.y - b.y)
            && near(geometry::wrap_angle(a.theta - b.theta))
    }
}

/// The back-off state of one organizer.
#[derive(Debug, Clone, Copy, Default)]
pub struct SearchBackoff {
    failed: Option<(SearchProblem, f64, f64)>,
}

impl SearchBackoff {
    /// Whether to search now, at time `t` (s), for `problem`.
    pub fn should_search(&self, t: f64, problem: &SearchProblem) -> bool {
        match &self.failed {
            Some((p, retry_at, _)) if p.same_as(problem) => t >= *retry_at || t.is_nan(),
            _ => true,
        }
    }

    /// Records a search at `t` for `problem`: `found` a feasible formation or not.
    pub fn searched(&mut self, t: f64, problem: SearchProblem, found: bool) {
        if found {
            self.failed = None;
            return;
        }
        let interval = match &self.failed {
            Some((p, _, last)) if p.same_as(&problem) => {
                (2.0 * last).clamp(FIRST_WAIT_S, MAX_INTERVAL_S)
            }
            _ => 0.0,
        };
        self.failed = Some((problem, t + interval, interval));
    }

    /// The wait before the next search of the failed problem, s (`None` after a success).
    pub fn interval(&self) -> Option<f64> {
        self.failed.map(|(_, _, i)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(x: f64) -> SearchProblem {
        SearchProblem::new(Pose2::new(x, 0.0, 0.0), 0.005, &[0, 1, 2], None)
    }

    #[test]
    fn failures_of_the_same_problem_wait_twice_as_long_each_time_up_to_the_cap() {
        let mut b = SearchBackoff::default();
        let mut t = 0.0;
        let mut searches = Vec::new();
        while t < 40.0 {
            if b.should_search(t, &problem(0.0)) {
                searches.push(t);
                b.searched(t, problem(0.0), false);
            }
            t += 0.5;
        }
        // 0, 0.5, 1.5, 3.5, 7.5, 15.5, then every 8 s: 8 searches in 40 s instead of 80.
        assert_eq!(
            searches,
            vec![0.0, 0.5, 1.5, 3.5, 7.5, 15.5, 23.5, 31.5, 39.5]
        );
    }

    #[test]
    fn the_whole_ramp_is_the_searches_up_to_the_first_after_the_longest_wait() {
        // Counted on the schedule itself: searches of one failing problem every 0.5 s tick.
        let mut b = SearchBackoff::default();
        let (mut t, mut searches, mut first_after_longest) = (0.0, 0u32, None);
        while first_after_longest.is_none() {
            if b.should_search(t, &problem(0.0)) {
                let waited_longest = b.interval() == Some(MAX_INTERVAL_S);
                searches += 1;
                b.searched(t, problem(0.0), false);
                if waited_longest {
                    first_after_longest = Some(t);
                }
            }
            t += 0.5;
        }
        // The first search at 0, the tick's retry at 0.5: the ramp's time starts there.
        assert_eq!(whole_ramp(), (searches, first_after_longest.unwrap() - 0.5));
        assert_eq!(whole_ramp(), (6, 15.0));
    }

    #[test]
    fn a_changed_problem_or_a_success_searches_at_once() {
        let mut b = SearchBackoff::default();
        b.searched(0.0, problem(0.0), false);
        // The first failure is retried at the next tick.
        assert!(b.should_search(0.5, &problem(0.0)));
        b.searched(0.5, problem(0.0), false);
        assert!(!b.should_search(1.0, &problem(0.0)));
        // Within the rounding (also across a multiple of it): the same problem.
        assert!(!b.should_search(1.0, &problem(0.002)));
        assert!(!b.should_search(1.0, &problem(-0.003)));
        // The object moved, the team or the formation changed: another problem.
        assert!(b.should_search(1.0, &problem(0.01)));
        let other_team = SearchProblem::new(Pose2::new(0.0, 0.0, 0.0), 0.005, &[0, 1], None);
        assert!(b.should_search(1.0, &other_team));
        let other_formation =
            SearchProblem::new(Pose2::new(0.0, 0.0, 0.0), 0.005, &[0, 1, 2], Some(7));
        assert!(b.should_search(1.0, &other_formation));
        // A new problem that fails starts again.
        b.searched(1.0, problem(0.01), false);
        assert_eq!(b.interval(), Some(0.0));
        b.searched(1.5, problem(0.01), true);
        assert!(b.should_search(1.5, &problem(0.01)) && b.interval().is_none());
    }

    #[test]
    fn a_pose_that_is_not_a_number_is_never_skipped() {
        let nan = SearchProblem::new(Pose2::new(f64::NAN, 0.0, 0.0), 0.005, &[0], None);
        let mut b = SearchBackoff::default();
        b.searched(0.0, nan, false);
        b.searched(0.1, nan, false);
        assert!(b.should_search(0.1, &nan));
    }
}
