//! The set-up step: the team plan an organizer makes once its team adopted a formation (the same
//! on every organizer, [`crate::nodes::team_setup`]), and the watch over it — dropped once every
//! robot is at its place, re-planned from where the robots stand when none gets on.

use super::context::Context;
use super::note::{NoTeamPlan, SetupNote};
use super::sight::Sight;
use super::view::TeamView;
use crate::nodes::team_setup::{SetupProblem, TeamSetup, members_of};
use control::robot::Mode;
use geometry::{Pose2, Vec2};
use hal::Time;
use organization::negotiation::Outcome;
use organization::{Progress, SetupConfig, TeamMember, TeamPlanMemo};
use std::sync::Arc;

/// The team plan of the formation adopted, and how it is made.
pub(super) struct Setup {
    /// How the team sets up after adopting a formation.
    config: SetupConfig,
    /// The team plan being executed, if the team sets up by one.
    plan: Option<TeamSetup>,
    /// Team plans shared with the other organizers of this process (see [`TeamPlanMemo`]).
    memo: Option<Arc<TeamPlanMemo>>,
}

impl Setup {
    /// Sets up by `config` (validated), no plan yet.
    pub fn new(config: SetupConfig) -> anyhow::Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            plan: None,
            memo: None,
        })
    }

    /// Shares team plans with the other organizers of this process.
    pub fn share(&mut self, memo: Arc<TeamPlanMemo>) {
        self.memo = Some(memo);
    }

    /// The team plan being executed, for the hand-over (which drops one its robot refuses).
    pub fn plan_mut(&mut self) -> &mut Option<TeamSetup> {
        &mut self.plan
    }

    /// Whether a team plan is being executed.
    pub fn planned(&self) -> bool {
        self.plan.is_some()
    }

    /// Drops the team plan: its formation is gone.
    pub fn drop_plan(&mut self) {
        self.plan = None;
    }

    /// Plans the whole team's set-up for the adopted `outcome` among the negotiation's
    /// `members` (robot indices), from the outcome's time zero; a team plan that cannot be
    /// made is noted (the hand-over then drops the formation).
    #[allow(clippy::too_many_arguments)]
    pub fn plan_for(
        &mut self,
        ctx: &Context,
        sight: &mut Sight,
        team: &TeamView,
        now: Time,
        outcome: &Outcome,
        members: &[usize],
        notes: &mut Vec<SetupNote>,
    ) {
        self.plan = None;
        let Some((robots, members)) = members_of(outcome, members) else {
            notes.push(SetupNote::NoTeamPlan {
                why: NoTeamPlan::Incomplete,
            });
            return;
        };
        let Some((object, _)) = sight.observe(now) else {
            notes.push(SetupNote::NoTrackingYet);
            return;
        };
        // Time zero is the team's, not this organizer's commit moment: organizers commit
        // ticks apart, and trajectories kept apart in time are only apart on one clock.
        let Some(start) = outcome.time_zero.and_then(|z| sight.local_time(z)) else {
            notes.push(SetupNote::NoTeamPlan {
                why: NoTeamPlan::NoTimeZero {
                    time_zero: outcome.time_zero,
                },
            });
            return;
        };
        self.plan = self.team_plan(ctx, team, start, object, robots, &members, &[], 0, notes);
    }

    /// A team plan for `members` (robot indices `robots`) from time zero `start`, noted either
    /// way.
    #[allow(clippy::too_many_arguments)]
    fn team_plan(
        &self,
        ctx: &Context,
        team: &TeamView,
        start: Time,
        object: Pose2,
        robots: Vec<usize>,
        members: &[TeamMember],
        staying: &[Vec2],
        first_order: usize,
        notes: &mut Vec<SetupNote>,
    ) -> Option<TeamSetup> {
        // The robots that left the team stay where they stopped: obstacles, not members; so do
        // the robots already on the object when a plan is re-made (`staying`).
        let parked: Vec<Vec2> = team
            .left()
            .map(|(_, p)| p)
            .chain(staying.iter().copied())
            .collect();
        let problem = SetupProblem {
            nav: &ctx.nav,
            config: &self.config,
            shape: &ctx.shape,
            object,
            parked: &parked,
            memo: self.memo.as_deref(),
        };
        match TeamSetup::plan(&problem, robots, members, first_order, start) {
            Ok(s) => {
                notes.push(SetupNote::Planned {
                    order: s.plan.order.clone(),
                    order_index: s.plan.order_index,
                    last_arrival_s: s.plan.end_time(),
                });
                if let Some(robot) = s.held {
                    notes.push(SetupNote::HeldBack { robot });
                }
                Some(s)
            }
            Err(e) => {
                notes.push(SetupNote::NoTeamPlan {
                    why: NoTeamPlan::Planner {
                        error: e.to_string(),
                    },
                });
                None
            }
        }
    }

    /// Watches the team plan in force (of formation `committed`): dropped once every robot is
    /// there; re-planned from where the robots stand, with the next priority order, when no
    /// robot gets on. Whether it was re-planned (or dropped for want of a plan): then the robot
    /// is to be handed its part again.
    pub fn watch(
        &mut self,
        ctx: &Context,
        sight: &mut Sight,
        team: &TeamView,
        committed: Option<u64>,
        now: Time,
        notes: &mut Vec<SetupNote>,
    ) -> bool {
        let Some(mut setup) = self.plan.take() else {
            return false;
        };
        let Some((object, robots)) = sight.observe(now) else {
            self.plan = Some(setup);
            return false;
        };
        let positions: Vec<Option<Vec2>> = robots.iter().map(|p| p.map(|p| p.position())).collect();
        let modes = team.modes();
        // On the object *in this formation*: its status names the formation being set up. A
        // status from before the robot took the plan (the robot still pushing in the old one, its
        // newer statuses lost) made every robot look arrived, and the watch ended at once: that
        // organizer never re-planned its robot, which stood in front of a teammate for good
        // (rect-square with 50 % loss, seed 1).
        let formations = team.formations();
        let on_object = |i: usize| {
            matches!(
                modes.get(i),
                Some(Mode::Approach | Mode::Contact | Mode::Push)
            ) && committed.is_some()
                && formations.get(i).copied().flatten() == committed
        };
        match setup.observe(now, &positions, on_object) {
            Progress::Arrived => false,
            Progress::Moving => {
                self.plan = Some(setup);
                false
            }
            Progress::Stuck {
                since,
                robots: stuck,
            } => {
                notes.push(SetupNote::Stuck {
                    robots: stuck.iter().map(|&k| setup.robots[k]).collect(),
                    since_s: since,
                });
                // The robots on the object now are at their places: obstacles where they stand
                // (as members they would be thought at their pre-contact places, a standoff
                // off); the rest move on from where they are.
                let (mut robots_moving, mut members, mut staying) =
                    (Vec::new(), Vec::new(), Vec::new());
                for (&i, tr) in setup.robots.iter().zip(&setup.plan.trajectories) {
                    // A robot on the object does not move: out of this frame, it stands where
                    // it was last tracked.
                    let seen = positions.get(i).copied().flatten();
                    let last = || team.place(i);
                    match seen.or_else(|| on_object(i).then(last).flatten()) {
                        Some(p) if on_object(i) => staying.push(p),
                        Some(p) => {
                            robots_moving.push(i);
                            members.push(TeamMember {
                                start: p,
                                goal: tr.goal(),
                            });
                        }
                        None => {
                            // Kept and re-judged on the next plan tick: dropped, its robot would
                            // keep a trajectory nobody watches any more.
                            notes.push(SetupNote::Untracked { robot: i });
                            self.plan = Some(setup);
                            return false;
                        }
                    }
                }
                // The view's robots the plan does not move (on the object since an earlier
                // re-plan, or keeping their places) stand where they are: obstacles too. Left
                // out, a second re-plan sent a robot through a teammate in contact.
                for &i in team.view().members() {
                    if setup.robots.contains(&i) {
                        continue;
                    }
                    let last = || team.place(i);
                    if let Some(p) = positions.get(i).copied().flatten().or_else(last) {
                        staying.push(p);
                    }
                }
                let next = setup.plan.order_index + 1;
                self.plan = self.team_plan(
                    ctx,
                    team,
                    now,
                    object,
                    robots_moving,
                    &members,
                    &staying,
                    next,
                    notes,
                );
                // Re-planned or not (then the formation is dropped), the robot's organizer acts.
                true
            }
        }
    }
}
