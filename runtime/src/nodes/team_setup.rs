//! The team plan an organizer node executes after its team adopted a formation: every organizer
//! solves the same problem — the negotiation's starts and targets, the object where it stands,
//! the robots that left the team where they stopped — and so obtains the same plan; it hands its
//! own robot its trajectory and watches the whole team's progress along the plan.

use geometry::{Polygon, Pose2, Vec2};
use hal::Time;
use organization::navigation::{NavConfig, Obstacles};
use organization::negotiation::Outcome;
use organization::progress_watch::{Progress, ProgressWatch};
use organization::{
    SetupConfig, TeamMember, TeamPlan, TeamPlanConfig, TeamPlanError, TeamPlanMemo, Trajectory,
    plan_team,
};

/// The object pose a team plan is made for is rounded to this, m and rad: organizers that
/// adopt the same formation a few ticks apart read the resting object through different noise,
/// and the plan must come out the same on all of them (a millimetre moves the grid's cells).
pub(crate) const POSE_QUANTUM: f64 = 0.005;

/// A team plan being executed.
#[derive(Debug, Clone)]
pub struct TeamSetup {
    /// The plan (its members are `robots`, in that order).
    pub plan: TeamPlan,
    /// The robot index of each member of the plan.
    pub robots: Vec<usize>,
    /// The plan's time zero on this node's clock.
    pub start: Time,
    /// The robot (index) that waits where it stands until the others have arrived, when no
    /// priority order could plan them all at once.
    pub held: Option<usize>,
    watch: ProgressWatch,
}

/// A held robot sets off this long after the others' last planned arrival, s: the others' plan
/// clocks may lag their plan a little (each robot's reference never runs ahead of it), and the
/// held robot's way was planned round them at their goals, not on their way there.
const HELD_START_MARGIN_S: f64 = 1.0;

impl SetupProblem<'_> {
    /// [`plan_team`] on this problem's grid and settings with at most `budget` space-time
    /// expansions, through the process's memo if it has one (the outcome is the same either
    /// way); the expansions it spent come back in the plan or the error.
    fn plan_team(
        &self,
        obstacles: &Obstacles,
        members: &[TeamMember],
        first_order: usize,
        budget: usize,
    ) -> Result<TeamPlan, TeamPlanError> {
        let config = TeamPlanConfig {
            max_plan_expansions: budget.max(1),
            ..self.config.team_plan.clone()
        };
        let nav = self.nav;
        match self.memo {
            Some(memo) => memo.plan_team(nav, &config, obstacles, members, first_order),
            None => plan_team(nav, &config, obstacles, members, first_order),
        }
    }
}

/// The team planned with member `held` standing where it is (a static obstacle), then `held`
/// planned alone to its goal round the others at their goals, setting off once they are there;
/// at most `budget` expansions in all, which are taken off it.
fn plan_holding(
    problem: &SetupProblem<'_>,
    object: Pose2,
    members: &[TeamMember],
    held: usize,
    first_order: usize,
    budget: &mut usize,
) -> Result<TeamPlan, TeamPlanError> {
    let h = members[held];
    let others: Vec<TeamMember> = members
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != held)
        .map(|(_, m)| *m)
        .collect();
    let mut plan_with = |parked: Vec<Vec2>, team: &[TeamMember], first: usize| {
        if *budget == 0 {
            return Err(TeamPlanError::NoOrder {
                tried: 0,
                failures: Vec::new(),
                expansions: 0,
            });
        }
        let obstacles = Obstacles::new(Some(problem.shape), object, &parked)
            .map_err(TeamPlanError::Navigation)?;
        let result = problem.plan_team(&obstacles, team, first, *budget);
        *budget = budget.saturating_sub(spent(&result));
        result
    };
    let mut parked = problem.parked.to_vec();
    parked.push(h.start);
    let first = plan_with(parked, &others, first_order)?;
    let mut parked = problem.parked.to_vec();
    parked.extend(first.trajectories.iter().map(Trajectory::goal));
    let last = plan_with(parked, &[h], 0)?;
    let after = first.end_time().max(0.0) + HELD_START_MARGIN_S;
    let mut points = vec![(h.start, 0.0)];
    points.extend(
        last.trajectories[0]
            .points()
            .iter()
            .map(|&(p, t)| (p, t + after)),
    );
    let mut trajectories = first.trajectories;
    trajectories.insert(held, Trajectory::new(points)?);
    // Back to the members' indices: the others' skip `held`, which goes last.
    let mut order: Vec<usize> = first
        .order
        .iter()
        .map(|&k| if k >= held { k + 1 } else { k })
        .collect();
    order.push(held);
    Ok(TeamPlan {
        trajectories,
        order,
        order_index: first.order_index,
        rejected: first.rejected,
        expansions: first.expansions + last.expansions,
    })
}

/// The space-time expansions a planning attempt spent.
fn spent(result: &Result<TeamPlan, TeamPlanError>) -> usize {
    match result {
        Ok(plan) => plan.expansions,
        Err(TeamPlanError::NoOrder { expansions, .. }) => *expansions,
        Err(_) => 0,
    }
}

/// What a team plan is made from.
pub struct SetupProblem<'a> {
    /// Navigation grid, robot size and margins.
    pub nav: &'a NavConfig,
    /// Set-up settings.
    pub config: &'a SetupConfig,
    /// The object's footprint in S.
    pub shape: &'a Polygon,
    /// The object's pose, W.
    pub object: Pose2,
    /// Robots that stand where they are and are not planned (they left the team), W.
    pub parked: &'a [Vec2],
    /// Plans the organizers of this process made already (none for an organizer alone).
    pub memo: Option<&'a TeamPlanMemo>,
}

/// The members (robot indices, sorted as the negotiation sorts them), their starts and goals as
/// the adopted `outcome` has them; `None` when the outcome does not describe every member. Every
/// member is planned, also one that stays on the object (it slides to its new place): which
/// robots stay is not in the outcome, and the first try at telling it from there (start within a
/// slide and a standoff of the goal) took robots for staying that had to go round a corner of
/// the L, unwatched — three l-circle seeds of 20 never finished.
pub fn members_of(outcome: &Outcome, members: &[usize]) -> Option<(Vec<usize>, Vec<TeamMember>)> {
    let n = members.len();
    if outcome.starts.len() != n || outcome.assignment.len() != n {
        return None;
    }
    let mut robots = members.to_vec();
    robots.sort_unstable();
    let team = outcome
        .starts
        .iter()
        .zip(&outcome.assignment)
        .map(|(s, &slot)| {
            let g = outcome.targets.get(slot)?;
            Some(TeamMember {
                start: Vec2::new(s[0], s[1]),
                goal: Vec2::new(g[0], g[1]),
            })
        })
        .collect::<Option<Vec<_>>>()?;
    Some((robots, team))
}

impl TeamSetup {
    /// Plans `members` (robot indices `robots`) from time zero `start`, trying priority orders
    /// from `first_order` on.
    pub fn plan(
        problem: &SetupProblem<'_>,
        robots: Vec<usize>,
        members: &[TeamMember],
        first_order: usize,
        start: Time,
    ) -> Result<Self, TeamPlanError> {
        let q = |v: f64| (v / POSE_QUANTUM).round() * POSE_QUANTUM;
        let o = problem.object;
        let object = Pose2::new(q(o.x), q(o.y), q(o.theta));
        let obstacles = Obstacles::new(Some(problem.shape), object, problem.parked)
            .map_err(TeamPlanError::Navigation)?;
        // One budget of expansions for the whole set-up, the held robots' tries included: a
        // team of 64 whose every order fails would otherwise try each robot held in turn, six
        // orders each, for minutes.
        let mut budget = problem.config.team_plan.max_plan_expansions;
        let first = problem.plan_team(&obstacles, members, first_order, budget);
        budget = budget.saturating_sub(spent(&first));
        let (plan, held) = match first {
            Ok(plan) => (plan, None),
            // No order works: one robot is in the others' way. Each in turn waits where it
            // stands while the rest are planned round it, and goes last.
            Err(e @ TeamPlanError::NoOrder { .. }) => (0..members.len())
                .find_map(|k| {
                    plan_holding(problem, object, members, k, first_order, &mut budget)
                        .ok()
                        .map(|p| (p, Some(robots[k])))
                })
                .ok_or(e)?,
            Err(e) => return Err(e),
        };
        let c = problem.config;
        let watch = ProgressWatch::new(
            &plan,
            0.0,
            c.stuck_window,
            c.stuck_min_advance,
            c.arrived_within,
        )
        .map_err(|e| TeamPlanError::BadParameter {
            field: e.field,
            value: e.value,
            expected: "finite, > 0",
        })?;
        Ok(Self {
            plan,
            robots,
            start,
            held,
            watch,
        })
    }

    /// The trajectory of robot `robot` (its index in the team), if it is a member.
    pub fn trajectory_of(&self, robot: usize) -> Option<&Trajectory> {
        let k = self.robots.iter().position(|&r| r == robot)?;
        self.plan.trajectories.get(k)
    }

    /// Feeds the team's tracked positions at `now` (by robot index; `None`: not seen; a robot
    /// already on the object, `on_object(i)`, counts as arrived).
    pub fn observe(
        &mut self,
        now: Time,
        positions: &[Option<Vec2>],
        on_object: impl Fn(usize) -> bool,
    ) -> Progress {
        let at: Vec<Option<Vec2>> = self
            .robots
            .iter()
            .zip(&self.plan.trajectories)
            .map(|(&i, tr)| {
                if on_object(i) {
                    Some(tr.goal())
                } else {
                    positions.get(i).copied().flatten()
                }
            })
            .collect();
        self.watch
            .observe(&self.plan, now.secs_since(self.start), &at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two robots below a 0.8 m × 0.4 m box at (2, 1.5) swap sides to reach places above it.
    fn outcome() -> Outcome {
        Outcome {
            round: 3,
            chosen: Some(0),
            positions: vec![0.1, 0.2],
            targets: vec![[1.6, 1.9], [2.4, 1.9]],
            // Robot 0 takes slot 1 (the right one), robot 1 slot 0.
            assignment: vec![1, 0],
            my_slot: Some(1),
            starts: vec![[1.5, 0.8], [2.5, 0.8]],
            digest: 7,
            time_zero: Some(1.0),
        }
    }

    fn problem_at(object: Pose2, f: impl FnOnce(&SetupProblem<'_>) -> TeamSetup) -> TeamSetup {
        let nav = NavConfig::default();
        let config = SetupConfig::default();
        let shape = Polygon::rectangle(0.8, 0.4).unwrap();
        f(&SetupProblem {
            nav: &nav,
            config: &config,
            shape: &shape,
            object,
            parked: &[],
            memo: None,
        })
    }

    #[test]
    fn members_take_their_starts_and_their_slots_targets() {
        let (robots, team) = members_of(&outcome(), &[1, 0]).unwrap();
        assert_eq!(robots, vec![0, 1]);
        assert_eq!(team[0].start, Vec2::new(1.5, 0.8));
        assert_eq!(team[0].goal, Vec2::new(2.4, 1.9));
        assert_eq!(team[1].goal, Vec2::new(1.6, 1.9));
        // An outcome for another team size describes nobody.
        assert!(members_of(&outcome(), &[0, 1, 2]).is_none());
    }

    #[test]
    fn every_organizer_gets_the_same_plan_through_the_tracking_noise() {
        let (robots, team) = members_of(&outcome(), &[0, 1]).unwrap();
        let plan = |object| {
            problem_at(object, |p| {
                TeamSetup::plan(p, robots.clone(), &team, 0, Time::ZERO).unwrap()
            })
        };
        let a = plan(Pose2::new(2.0, 1.5, 0.0));
        // The resting object seen through a millimetre of noise by another organizer.
        let b = plan(Pose2::new(2.001, 1.4992, 0.0008));
        assert_eq!(a.plan, b.plan);
        for (k, m) in team.iter().enumerate() {
            let tr = a.trajectory_of(robots[k]).unwrap();
            assert_eq!((tr.start(), tr.goal()), (m.start, m.goal));
        }
        assert!(a.trajectory_of(5).is_none());
    }

    #[test]
    fn a_held_robot_waits_where_it_stands_and_goes_last_clear_of_everyone() {
        let (_, team) = members_of(&outcome(), &[0, 1]).unwrap();
        let nav = NavConfig::default();
        let config = SetupConfig::default();
        let shape = Polygon::rectangle(0.8, 0.4).unwrap();
        let object = Pose2::new(2.0, 1.5, 0.0);
        let problem = SetupProblem {
            nav: &nav,
            config: &config,
            shape: &shape,
            object,
            parked: &[],
            memo: None,
        };
        let mut budget = usize::MAX;
        let plan = plan_holding(&problem, object, &team, 0, 0, &mut budget).unwrap();
        assert_eq!(plan.order, vec![1, 0], "the held robot goes last");
        let (held, other) = (&plan.trajectories[0], &plan.trajectories[1]);
        // It stands still until the other has arrived, then drives to its own goal.
        let go = other.end_time() + HELD_START_MARGIN_S;
        assert_eq!(held.sample(go), team[0].start);
        assert_eq!((held.goal(), other.goal()), (team[0].goal, team[1].goal));
        assert!(held.end_time() > go);
        // Never closer than two radii and the margin (sampled every 10 ms).
        let least = (0..=((held.end_time() / 0.01) as usize))
            .map(|k| (held.sample(k as f64 * 0.01) - other.sample(k as f64 * 0.01)).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            least >= 2.0 * nav.robot_radius + nav.robot_margin - 0.01,
            "{least}"
        );
    }

    #[test]
    fn a_team_that_does_not_get_on_is_stuck_and_one_on_the_object_has_arrived() {
        let (robots, team) = members_of(&outcome(), &[0, 1]).unwrap();
        let mut s = problem_at(Pose2::new(2.0, 1.5, 0.0), |p| {
            TeamSetup::plan(p, robots.clone(), &team, 0, Time::ZERO).unwrap()
        });
        let stand = [Some(team[0].start), Some(team[1].start)];
        let at = |secs: f64| Time::from_secs_f64(secs);
        assert_eq!(s.observe(at(1.0), &stand, |_| false), Progress::Moving);
        assert!(matches!(
            s.observe(at(4.5), &stand, |_| false),
            Progress::Stuck { .. }
        ));
        assert_eq!(s.observe(at(5.0), &stand, |_| true), Progress::Arrived);
    }
}
