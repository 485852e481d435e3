//! What the node sees of the world: the tracking frames, bridged over a dropped frame or two, and
//! where its own robot was last seen. Every step plans from these poses, so they are read in one
//! place with one rule.

use crate::nodes::io::TrackingSource;
use geometry::{Pose2, Vec2};
use hal::Time;

/// A tracked pose and its capture time.
type Seen = (Pose2, Time);

/// A body missing from the newest frame is planned with its last tracked pose up to this old, s:
/// at the navigation speed (0.25 m/s) a robot moves 5 cm in it, well inside the planner's margin,
/// and one dropped frame no longer holds back a hand-over for a whole planning period.
const LAST_POSE_MAX_AGE_S: f64 = 0.2;

/// The tracking as the node reads it.
pub(super) struct Sight {
    tracking: Box<dyn TrackingSource>,
    /// The newest tracked pose of the object and of every robot, with its capture time: a body
    /// missing from one frame (a dropout) is planned with its last pose while that is recent.
    last_seen: (Option<Seen>, Vec<Option<Seen>>),
    /// Where this robot was last seen in any tracking frame (the fast tick's or the plan tick's).
    own_position: Option<Vec2>,
}

impl Sight {
    /// Reads `tracking` for a team of `n`, nothing seen yet.
    pub fn new(tracking: Box<dyn TrackingSource>, n: usize) -> Self {
        Self {
            tracking,
            last_seen: (None, vec![None; n]),
            own_position: None,
        }
    }

    /// Measured poses from the latest delivered tracking frame: object, robots — a body the
    /// frame lacks with its last pose if that is at most [`LAST_POSE_MAX_AGE_S`] old.
    pub fn observe(&mut self, now: Time) -> Option<(Pose2, Vec<Option<Pose2>>)> {
        let f = self.tracking.latest(now);
        if f.delivered > now {
            return None;
        }
        let recent = |seen: &Option<Seen>| {
            seen.and_then(|(p, at)| (now.secs_since(at) <= LAST_POSE_MAX_AGE_S).then_some(p))
        };
        if let Some(o) = f.object {
            self.last_seen.0 = Some((o, f.stamp));
        }
        let object = f.object.or_else(|| recent(&self.last_seen.0))?;
        let robots = f
            .robots
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let seen = self.last_seen.1.get_mut(i)?;
                if let Some(p) = p {
                    *seen = Some((*p, f.stamp));
                }
                p.or_else(|| recent(seen))
            })
            .collect();
        Some((object, robots))
    }

    /// Robot `index`'s pose in the latest delivered frame, if the frame has it (remembered as
    /// where the robot was last seen).
    pub fn track_own(&mut self, now: Time, index: usize) -> Option<Pose2> {
        let tracked = self.tracking.latest(now);
        if tracked.delivered <= now
            && let Some(Some(p)) = tracked.robots.get(index)
        {
            self.own_position = Some(p.position());
            return Some(*p);
        }
        None
    }

    /// Remembers where the own robot was seen by the plan tick.
    pub fn see_own(&mut self, pose: Pose2) {
        self.own_position = Some(pose.position());
    }

    /// Where this robot was last seen; `None`: never.
    pub fn own_position(&self) -> Option<Vec2> {
        self.own_position
    }

    /// The world's time at `now`, if the tracking knows it.
    pub fn world_time(&self, now: Time) -> Option<f64> {
        self.tracking.world_time(now)
    }

    /// The world's time `world` on this node's clock, if the tracking knows it.
    pub fn local_time(&self, world: f64) -> Option<Time> {
        self.tracking.local_time(world)
    }
}
