//! Where the current assignment puts the robot, in the world frame: the contact frame, the
//! pre-contact point a stand-off outside it, and the robot's errors against them. Recomputed
//! from the object estimate every tick, so that the targets ride along with a moving object.

use crate::hybrid::contact_frame_w;
use crate::planar::point_velocity;
use estimation::PoseEstimate;
use geometry::{ContactPoint, Pose2, Vec2, wrap_angle};

/// The robot centre's place before it closes in on `target`: its place at contact, backed off
/// along the outward normal by `standoff`, world frame (object at `object_w`).
pub(crate) fn pre_contact_point(object_w: &Pose2, target: &ContactPoint, standoff: f64) -> Vec2 {
    let normal_w = object_w.rotate(target.normal);
    let robot_w = object_w.transform_point(target.robot_center);
    robot_w - normal_w * standoff
}

/// Targets of the current assignment in the world frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Targets {
    /// The contact frame: at the sensor's contact point, x along the pushing normal.
    pub(crate) contact_w: Pose2,
    /// [`pre_contact_point`] for the current object estimate.
    pub(crate) pre_contact_w: Vec2,
    /// Robot centre in the contact frame.
    pub(crate) rel: Vec2,
    /// Robot heading against the contact frame's, rad.
    pub(crate) heading_error: f64,
}

impl Targets {
    /// The targets of `target` (with `standoff`) for the robot at `r` and the object at `o`.
    pub(crate) fn new(
        target: &ContactPoint,
        standoff: f64,
        r: &PoseEstimate,
        o: &PoseEstimate,
    ) -> Self {
        let contact_w = contact_frame_w(&o.pose, target.contact, target.normal);
        let pre_contact_w = pre_contact_point(&o.pose, target, standoff);
        Self {
            contact_w,
            pre_contact_w,
            rel: contact_w.inverse_transform_point(r.pose.position()),
            heading_error: wrap_angle(r.pose.theta - contact_w.theta),
        }
    }

    /// The pre-contact pose: the pre-contact point, facing along the contact normal.
    pub(crate) fn pre_contact_pose(&self) -> Pose2 {
        Pose2::new(
            self.pre_contact_w.x,
            self.pre_contact_w.y,
            self.contact_w.theta,
        )
    }

    /// How far the robot centre at `p` is from the pre-contact point, m.
    pub(crate) fn pre_contact_distance(&self, p: Vec2) -> f64 {
        (self.pre_contact_w - p).norm()
    }

    /// The robot centre's coordinate along the contact normal (contact frame) where the sensor
    /// touches: the pre-contact point carried `standoff` in, m. `rel.x` approaches it from below.
    pub(crate) fn touch_x(&self, standoff: f64) -> f64 {
        self.contact_w.inverse_transform_point(self.pre_contact_w).x + standoff
    }

    /// How fast the pre-contact point moves with the object `o`, world frame.
    pub(crate) fn pre_contact_velocity(&self, o: &PoseEstimate) -> Vec2 {
        let arm = self.pre_contact_w - o.pose.position();
        point_velocity(o.velocity.linear(), o.velocity.omega, arm)
    }

    /// How fast the desired contact point moves with the object `o`, world frame.
    pub(crate) fn contact_velocity(&self, o: &PoseEstimate) -> Vec2 {
        let arm = self.contact_w.position() - o.pose.position();
        point_velocity(o.velocity.linear(), o.velocity.omega, arm)
    }
}
