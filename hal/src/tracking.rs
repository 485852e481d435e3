//! The external tracking system (the paper's OptiTrack, 50 Hz over the network).

use crate::{HalError, Time};
use geometry::Pose2;

/// One frame of the tracking system, as seen by one robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingSample {
    /// When the cameras measured the frame (not when it arrived): latency = now − stamp.
    pub stamp: Time,
    /// This robot's pose in the world frame `W`; `None` when its markers were not seen.
    pub robot: Option<Pose2>,
    /// The object's pose (frame `S`, centre of mass) in `W`; `None` when its markers were not seen.
    pub object: Option<Pose2>,
}

/// A tracking feed that is polled without blocking.
pub trait Tracking {
    /// The newest frame not yet returned, or `None` when no new frame arrived since the last call.
    /// Older unreturned frames are dropped: the control loop only wants the newest.
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError>;
}

impl<T: Tracking + ?Sized> Tracking for &mut T {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        (**self).poll()
    }
}

impl<T: Tracking + ?Sized> Tracking for Box<T> {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        (**self).poll()
    }
}

/// One frame of the motion-capture system: every tracked body at one capture time (the
/// simulator produces them; over LCM they arrive on the `TRACKING` channel).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingFrame {
    /// Capture time.
    pub stamp: Time,
    /// Delivery time (capture + latency).
    pub delivered: Time,
    /// Sequence number, counting from 1.
    pub seq: u64,
    /// Object pose, `None` when it dropped out of this frame.
    pub object: Option<Pose2>,
    /// Robot poses by robot index, `None` for dropouts.
    pub robots: Vec<Option<Pose2>>,
}
