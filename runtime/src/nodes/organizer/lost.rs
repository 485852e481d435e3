//! The robots that left the team, as bodies on the floor: braked where they stopped, they can
//! stand where the object must pass, or next to the edge a pusher needs, and too few may be left
//! to finish the path. These verdicts are judged when the view changes; the places the robots
//! that left will take beside the moving object are kept free of every formation.

use super::context::Context;
use super::demand::Demand;
use super::view::TeamView;
use geometry::{Pose2, Vec2, Vec3};
use hal::Time;
use safety::StandstillReason;

/// How long the team waits for a robot that left and stands in the object's way to come back
/// (a healed partition, a restarted process) before it concludes the path is obstructed for
/// good, s. A robot cut off or restarting speaks again within seconds; a dead one never does.
pub const REJOIN_WINDOW_S: f64 = 10.0;

/// Whether the robots left can finish the path: given how many are left, the object's
/// progress along the path (fraction of its length) and the control logic's current look-ahead
/// wrenches (which carry its estimate of the object's load), `Some(need)` when they are too few (the remaining
/// path needs `need`), `None` when they suffice. The binary builds it from the scenario's path
/// (organization's robots-needed search over the path's remaining wrenches).
pub type TeamSizeCheck = Box<dyn FnMut(usize, f64, &[Vec3]) -> Option<usize>>;

/// What the node judges of the robots that left.
#[derive(Default)]
pub(super) struct LostRobots {
    /// Judges whether the robots left can finish the path; `None`: never judged.
    team_size_check: Option<TeamSizeCheck>,
    /// The object's path, to judge whether a robot that left stands in its way; `None`: never
    /// judged.
    path: Option<estimation::Path>,
    /// How far along the path (arc length, m) the places of robots that left are kept free of
    /// the formation ([`Self::occupied_ahead`]).
    sweep_ahead: f64,
    /// A robot that left stands in the object's way: the verdict, and since when (s). The node
    /// does not organize meanwhile, and latches the verdict after [`REJOIN_WINDOW_S`].
    obstructed: Option<(StandstillReason, f64)>,
}

impl LostRobots {
    /// Sets the check of whether the robots left can finish the path.
    pub fn set_team_size_check(&mut self, check: TeamSizeCheck) {
        self.team_size_check = Some(check);
    }

    /// Sets the object's path and how far ahead along it (arc length, m) the places of robots
    /// that left are kept free.
    pub fn set_path(&mut self, path: estimation::Path, ahead: f64) {
        self.path = Some(path);
        self.sweep_ahead = if ahead.is_finite() {
            ahead.max(0.0)
        } else {
            0.0
        };
    }

    /// A robot that left stands in the object's way: why it would stop the team, and since when
    /// the node waits for it (s).
    pub fn obstructed(&self) -> Option<(StandstillReason, f64)> {
        self.obstructed
    }

    /// The places robots that left (`lost`: index, centre in S at the object's pose `object`)
    /// take next to the object, in S: where they stand now, and where they will stand relative
    /// to it while it moves along the path's next `sweep_ahead` from `progress` — a teammate
    /// moves with the object and keeps its place in S, a braked robot does not, and a pusher on
    /// the edge it stands by would run into it (rect-square, robot 2 lost below the bottom edge:
    /// robot 1 pushed along that edge into it and the object stood for a minute). The formation
    /// must keep (3c) from all of them over the stretch it must exert the look-ahead wrenches for.
    pub fn occupied_ahead(
        &self,
        object: Pose2,
        lost: &[(usize, Vec2)],
        progress: f64,
    ) -> Vec<Vec2> {
        let mut occupied: Vec<Vec2> = lost.iter().map(|(_, c)| *c).collect();
        let Some(path) = self.path.as_ref().filter(|_| !lost.is_empty()) else {
            return occupied;
        };
        let length = path.length();
        let from = if progress.is_finite() {
            progress.clamp(0.0, 1.0) * length
        } else {
            0.0
        };
        let until = (from + self.sweep_ahead).min(length);
        let steps = ((until - from) / crate::obstruction::SWEEP_STEP_M).ceil() as usize;
        for k in 1..=steps {
            let pose =
                path.pose_at((from + k as f64 * crate::obstruction::SWEEP_STEP_M).min(until));
            for (_, c) in lost {
                // Its place in W, from where it is seen now, then in S at the pose ahead.
                occupied.push(pose.inverse_transform_point(object.transform_point(*c)));
            }
        }
        occupied
    }

    /// How far the object has come along its path at `progress`, m; NaN without a path.
    pub fn progress_m(&self, progress: f64) -> f64 {
        match &self.path {
            Some(path) if progress.is_finite() => progress * path.length(),
            _ => f64::NAN,
        }
    }

    /// Judges the team of the new view at `now`: the standstill when the robots left cannot
    /// finish the path; else whether one that left stands in the object's way (then the node
    /// waits for it to rejoin, [`Self::obstructed`]).
    pub fn judge(
        &mut self,
        ctx: &Context,
        team: &TeamView,
        demand: &Demand,
        now: Time,
    ) -> Option<StandstillReason> {
        let have = team.view().members().len();
        if let Some(need) = self
            .team_size_check
            .as_mut()
            .and_then(|check| check(have, demand.progress, &demand.lookahead))
        {
            return Some(StandstillReason::TooFewRobots {
                need: need as u32,
                have: have as u32,
            });
        }
        self.obstructed = self.obstruction(ctx, team, demand.progress).map(|reason| {
            tracing::warn!(
                robot = ctx.index,
                %reason,
                "waiting up to {REJOIN_WINDOW_S} s for the robot in the way to rejoin"
            );
            (reason, now.as_secs_f64())
        });
        None
    }

    /// A robot that left standing where the object must pass on the rest of its path.
    fn obstruction(
        &self,
        ctx: &Context,
        team: &TeamView,
        progress: f64,
    ) -> Option<StandstillReason> {
        let path = self.path.as_ref()?;
        let left: Vec<(usize, Vec2)> = team.left().collect();
        let o = crate::obstruction::first_obstruction(
            path,
            &ctx.shape,
            ctx.nav.robot_radius,
            progress,
            &left,
        )?;
        Some(StandstillReason::PathObstructed {
            robot: o.body as u32,
            progress: o.progress,
        })
    }
}
