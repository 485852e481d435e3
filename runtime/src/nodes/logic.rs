//! The control logic node (10 Hz): object pose from tracking and the robots' measured forces →
//! desired wrench and the look-ahead for the organizers. Every robot runs its own replica (bus id
//! `channels::logic_id(i)`): the law is a function of the tracked object, the shared path and
//! the robots' broadcast statuses, so the replicas agree, and a lost packet or a lost robot
//! costs no other robot its wrench. The path-error limit is not watched here but by every
//! robot's safety monitor (docs/safety.md).

use super::io::TrackingSource;
use super::team_push::TeamPush;
use crate::channels;
use comms::{Bus, DesiredWrenchMsg, Message};
use control::logic::{ControlLogic, LogicOutput};
use estimation::PoseFilter;
use geometry::Vec3;
use hal::Time;

/// The logic node.
pub struct LogicNode {
    logic: ControlLogic,
    filter: PoseFilter,
    tracking: Box<dyn TrackingSource>,
    bus: Box<dyn Bus>,
    push: TeamPush,
    last_seq: u64,
    /// The latest output.
    pub last: Option<LogicOutput>,
    lookahead: Vec<Vec3>,
}

impl LogicNode {
    /// A logic node for a team of `n` robots whose load cells touch the object `offset` (m) in
    /// front of their centres (`geometry::ContactParams::offset`): it reads their statuses on
    /// `bus` to know how hard the team pushes.
    pub fn new(
        logic: ControlLogic,
        filter: PoseFilter,
        tracking: Box<dyn TrackingSource>,
        mut bus: Box<dyn Bus>,
        n: usize,
        offset: f64,
    ) -> anyhow::Result<Self> {
        let push = TeamPush::new(bus.subscribe(channels::STATUS)?, n, offset);
        Ok(Self {
            logic,
            filter,
            tracking,
            bus,
            push,
            last_seq: 0,
            last: None,
            lookahead: Vec::new(),
        })
    }

    /// The latest desired wrench in the object frame, once the object has been tracked.
    pub fn wrench(&self) -> Option<Vec3> {
        self.last.map(|o| o.f_d_s)
    }

    /// The logic.
    pub fn logic(&self) -> &ControlLogic {
        &self.logic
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
        self.push.receive(now.as_secs_f64());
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
