//! The hand-over step: giving the robot its place in the adopted formation, with its trajectory
//! of the team plan — or, for a place on the edge it pushes on, the slide there — and keeping an
//! assignment back until there is a tracking frame to plan it with.

use super::context::Context;
use super::note::{NoTeamPlan, SetupNote};
use super::sight::Sight;
use crate::nodes::io::AssignmentSink;
use crate::nodes::team_setup::TeamSetup;
use control::robot::{Mode, ModeConfig, reached_by_sliding};
use geometry::{ContactPoint, Vec2, Vec3};
use hal::Time;
use organization::navigation::pre_contact_pose;

/// How a hand-over went.
pub(super) enum HandOver {
    /// The robot has its assignment.
    Done,
    /// Kept back for want of a tracking frame (retried on the next plan tick), or refused by
    /// the robot: why.
    NotYet(String),
    /// No trajectory of a team plan: the formation is to be dropped, and the team looks for
    /// another.
    NoTeamPlan(String),
}

impl HandOver {
    /// What went wrong, for the log.
    pub fn nav_error(self) -> Option<String> {
        match self {
            Self::Done => None,
            Self::NotYet(e) | Self::NoTeamPlan(e) => Some(e),
        }
    }
}

/// The robot's side of the adopted formation.
pub(super) struct Handover {
    /// The robot this organizer serves.
    robot: Box<dyn AssignmentSink>,
    /// Force limit per robot, N.
    f_max: f64,
    /// The robot's mode settings: its slide tolerance, judged from here too.
    robot_modes: ModeConfig,
    /// The contact point last handed to the robot.
    handed: Option<ContactPoint>,
    /// An agreed assignment whose path could not be planned yet (retried on every plan tick).
    unplanned: Option<(u64, Vec<f64>, usize)>,
}

impl Handover {
    /// Hands over to `robot`, whose force limit is `f_max` (N) and mode settings `robot_modes`.
    pub fn new(robot: Box<dyn AssignmentSink>, f_max: f64, robot_modes: ModeConfig) -> Self {
        Self {
            robot,
            f_max,
            robot_modes,
            handed: None,
            unplanned: None,
        }
    }

    /// The assignment kept back, if any, to be handed over now.
    pub fn take_unplanned(&mut self) -> Option<(u64, Vec<f64>, usize)> {
        self.unplanned.take()
    }

    /// Forgets the assignment kept back: a newer formation, or none, replaces it.
    pub fn forget_unplanned(&mut self) {
        self.unplanned = None;
    }

    /// Latches the robot's standstill for `reason` at `now`.
    pub fn stand_still(
        &mut self,
        reason: safety::StandstillReason,
        now: Time,
    ) -> Result<(), String> {
        self.robot.stand_still(reason, now)
    }

    /// Whether the robot, on the object now (in `mode`), takes `target` by sliding along the
    /// edge it pushes on (the controller's rule, `RobotController::slides_to`, judged from here).
    fn slides_to(&self, mode: Mode, target: &ContactPoint) -> bool {
        let on_object = matches!(mode, Mode::Approach | Mode::Contact | Mode::Push);
        on_object
            && self.handed.as_ref().is_some_and(|cur| {
                reached_by_sliding(cur, target, self.robot_modes.slide_tolerance)
            })
    }

    /// Hands the robot (in `mode`) its `slot` of formation `digest` at `positions` and its
    /// trajectory of the team plan `setup` (or, for a place on the edge it pushes on, the slide
    /// there). Without a tracking frame the assignment is kept back and retried on the next
    /// plan tick; a plan whose trajectory the robot refuses is dropped (noted in `notes`).
    #[allow(clippy::too_many_arguments)]
    pub fn hand_over(
        &mut self,
        ctx: &Context,
        sight: &mut Sight,
        mode: Mode,
        setup: &mut Option<TeamSetup>,
        now: Time,
        digest: u64,
        positions: &[f64],
        slot: usize,
        notes: &mut Vec<SetupNote>,
    ) -> HandOver {
        let Some((object, robots)) = sight.observe(now) else {
            self.unplanned = Some((digest, positions.to_vec(), slot));
            return HandOver::NotYet("no tracking frame to plan with".into());
        };
        let columns: Vec<Vec3> = positions.iter().map(|w| ctx.set.generator(*w)).collect();
        let f_max = vec![self.f_max; columns.len()];
        let target = ctx.set.point(positions[slot]);
        if robots[ctx.index].is_none() {
            self.unplanned = Some((digest, positions.to_vec(), slot));
            return HandOver::NotYet("own pose not tracked".into());
        }
        let goal = pre_contact_pose(&ctx.set, positions[slot], object, ctx.nav.standoff);
        // A place on the edge the robot pushes on now is reached by sliding: no path needed
        // (and none may exist from a start deep in the grid's grown object).
        if self.slides_to(mode, &target) {
            let r = self.robot.assign(
                digest,
                slot,
                positions,
                &columns,
                &f_max,
                target,
                &[goal.position()],
            );
            return match r {
                Ok(()) => {
                    self.handed = Some(target);
                    HandOver::Done
                }
                Err(e) => HandOver::NotYet(e),
            };
        }
        // On a team plan: the robot's own trajectory of it, timed from the plan's time zero.
        let timed = setup.as_ref().and_then(|s| {
            let tr = s.trajectory_of(ctx.index)?;
            let (points, times): (Vec<Vec2>, Vec<f64>) = tr.points().iter().copied().unzip();
            Some((points, times, s.start))
        });
        if let Some((points, times, start)) = timed {
            let r = self.robot.assign_timed(
                digest, slot, positions, &columns, &f_max, target, &points, &times, start,
            );
            match r {
                Ok(()) => {
                    self.handed = Some(target);
                    return HandOver::Done;
                }
                Err(e) => {
                    notes.push(SetupNote::NoTeamPlan {
                        why: NoTeamPlan::Trajectory {
                            robot: ctx.index,
                            error: e.to_string(),
                        },
                    });
                    *setup = None;
                }
            }
        }
        // No trajectory of a team plan: the planner said why (a `setup` note). Every organizer
        // made the same plan from the same outcome, so every one drops the formation, and the
        // team looks for another from where the robots stand now — the same places too.
        HandOver::NoTeamPlan("no team plan for this formation: looking for another".into())
    }
}
