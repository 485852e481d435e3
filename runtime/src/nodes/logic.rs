//! The control logic node (10 Hz): object pose from tracking and the robots' measured forces →
//! desired wrench and the look-ahead for the organizers. Every robot runs its own replica (bus id
//! `channels::logic_id(i)`): the law is a function of the tracked object, the shared path and
//! the robots' broadcast statuses, so the replicas agree, and a lost packet or a lost robot
//! costs no other robot its wrench. The path-error limit is not watched here but by every
//! robot's safety monitor (docs/safety.md).

use super::io::TrackingSource;
use super::team_push::TeamPushReader;
use crate::channels;
use comms::{Bus, DesiredWrenchMsg, Message};
use control::logic::{ControlLogic, LogicOutput};
use estimation::PoseFilter;
use geometry::Vec3;
use hal::Time;

/// What the logic node must know of the team to read its pushes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamForces {
    /// Robots in the team.
    pub robots: usize,
    /// Distance from a robot's centre to where its runner touches the object, m
    /// (`geometry::ContactParams::offset`).
    pub offset: f64,
    /// One robot's force limit, N.
    pub max_force: f64,
}

/// The logic node.
pub struct LogicNode {
    logic: ControlLogic,
    filter: PoseFilter,
    tracking: Box<dyn TrackingSource>,
    bus: Box<dyn Bus>,
    push: TeamPushReader,
    max_force: f64,
    now_s: f64,
    last_seq: u64,
    /// The latest output.
    pub last: Option<LogicOutput>,
    lookahead: Vec<Vec3>,
    /// Whole-team pushing without the object advancing: the team's last word on a stuck run.
    progress_watch: safety::ProgressWatch,
    /// What the watch said last (latched: the standstill it causes ends the pushing).
    stuck: Option<safety::NoProgress>,
}

impl LogicNode {
    /// A logic node for a team of `team.robots` robots: it reads their statuses on `bus` to
    /// know how hard the team pushes.
    pub fn new(
        logic: ControlLogic,
        filter: PoseFilter,
        tracking: Box<dyn TrackingSource>,
        mut bus: Box<dyn Bus>,
        team: TeamForces,
    ) -> anyhow::Result<Self> {
        let push = TeamPushReader::new(bus.subscribe(channels::STATUS)?, team.robots, team.offset);
        let progress_watch = safety::ProgressWatch::new(
            safety::NO_PROGRESS_LIMIT_S,
            safety::NO_PROGRESS_MIN_ADVANCE_M,
        )
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(Self {
            logic,
            filter,
            tracking,
            bus,
            push,
            max_force: team.max_force,
            now_s: 0.0,
            last_seq: 0,
            last: None,
            lookahead: Vec::new(),
            progress_watch,
            stuck: None,
        })
    }

    /// The latest desired wrench in the object frame, once the object has been tracked.
    pub fn wrench(&self) -> Option<Vec3> {
        self.last.map(|o| o.f_d_s)
    }

    /// The object's sliding force as identified so far, N
    /// ([`ControlLogic::identified_friction`]; `None` before the object has been tracked).
    pub fn object_friction(&self) -> Option<f64> {
        self.last.and(self.logic.identified_friction())
    }

    /// The logic.
    pub fn logic(&self) -> &ControlLogic {
        &self.logic
    }

    /// The team cannot move the object: the standstill that says so, once the logic has seen
    /// the object withstand the whole team's hardest push for `immovable_after_s`
    /// ([`ControlLogic::immovable`]). The caller latches it on its robot.
    ///
    /// Failing that, once the whole team has pushed for `safety::NO_PROGRESS_LIMIT_S` in all
    /// without the object advancing along its path, `NoProgress`: every robot's replica counts
    /// the same pushing from the same statuses, so the team stops on every robot — in `run`,
    /// over LCM and on the hardware robot alike — rather than running into a time limit.
    pub fn verdict(&self) -> Option<safety::StandstillReason> {
        self.logic
            .immovable()
            .map(|withstood_n| safety::StandstillReason::ObjectTooHeavy {
                withstood_n,
                team_limit_n: self.push.team_limit(self.now_s, self.max_force),
            })
            .or_else(|| self.stuck.map(safety::StandstillReason::from))
    }

    /// One 10 Hz tick: publishes the desired wrench once the object has been tracked.
    pub fn tick(&mut self, now: Time) {
        {
            let f = self.tracking.latest(now);
            if f.seq != self.last_seq && f.delivered <= now {
                self.last_seq = f.seq;
                if let Some(p) = f.object {
                    // A gated or out-of-order frame is simply not used.
                    let _ = self.filter.update(f.stamp, &p);
                }
            }
        }
        self.now_s = now.as_secs_f64();
        self.push.receive(self.now_s);
        let Some(est) = self.filter.estimate(now) else {
            return;
        };
        let push = self.push.net_push(&est.pose, now.as_secs_f64());
        let out = self.logic.update(
            now.as_secs_f64(),
            &est.pose,
            est.velocity.linear(),
            est.velocity.omega,
            push,
        );
        self.last = Some(out);
        let pushing = push.is_some_and(|p| p.all_pushing);
        let progress_m = out.progress * self.logic.path().length();
        if let Some(stuck) = self.progress_watch.update(self.now_s, progress_m, pushing) {
            self.stuck.get_or_insert(stuck);
        }
        self.logic.lookahead(&mut self.lookahead);
        let msg = DesiredWrenchMsg {
            stamp: now.as_secs_f64(),
            f_d: [out.f_d_s.x, out.f_d_s.y, out.f_d_s.z],
            lookahead: self.lookahead.iter().map(|w| [w.x, w.y, w.z]).collect(),
            progress: out.progress,
            finished: out.finished,
        };
        // A lost message is replaced by the next tick's; the robots watch its age.
        let _ = self
            .bus
            .publish(channels::WRENCH, Message::DesiredWrench(msg));
    }
}
