//! The control logic node (10 Hz): object pose from tracking → desired wrench for the robots, the
//! look-ahead for the organizers, and the path-error standstill.

use super::node_io::TrackingSource;
use super::robot_node::channels;
use comms::{Bus, DesiredWrenchMsg, Message, StandstillMsg};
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
    last_seq: u64,
    path_error_limit: f64,
    stopped: bool,
    /// The latest output.
    pub last: Option<LogicOutput>,
    lookahead: Vec<Vec3>,
}

impl LogicNode {
    /// A logic node.
    pub fn new(
        logic: ControlLogic,
        filter: PoseFilter,
        tracking: Box<dyn TrackingSource>,
        bus: Box<dyn Bus>,
        path_error_limit: f64,
    ) -> Self {
        Self {
            logic,
            filter,
            tracking,
            bus,
            last_seq: 0,
            path_error_limit,
            stopped: false,
            last: None,
            lookahead: Vec::new(),
        }
    }

    /// The logic.
    pub fn logic(&self) -> &ControlLogic {
        &self.logic
    }

    /// One 10 Hz tick. Returns a standstill reason when the path error limit was exceeded.
    pub fn tick(&mut self, now: Time) -> Option<String> {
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
        let est = self.filter.estimate(now)?;
        let out = self.logic.update(
            now.as_secs_f64(),
            &est.pose,
            est.velocity.linear(),
            est.velocity.omega,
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
        let _ = self
            .bus
            .publish(channels::WRENCH, Message::DesiredWrench(msg));
        if out.path_error > self.path_error_limit && !self.stopped {
            self.stopped = true;
            let reason = format!(
                "path error {:.3} m exceeds the limit {:.3} m",
                out.path_error, self.path_error_limit
            );
            let _ = self.bus.publish(
                channels::STANDSTILL,
                Message::Standstill(StandstillMsg {
                    source: self.bus.id(),
                    reason: reason.clone(),
                }),
            );
            return Some(reason);
        }
        None
    }
}
