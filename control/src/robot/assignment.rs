//! What organization hands one robot: its place in a formation and how to get there. Fixed
//! capacity and `Copy`, so handing it over in the loop allocates nothing.

use crate::allocation::MAX_ROBOTS;
use geometry::{ContactPoint, Vec2, Vec3};

/// Most waypoints of a navigation path.
pub const MAX_WAYPOINTS: usize = 32;

/// One robot's slot in an agreed formation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assignment {
    /// Identifies the formation (all robots of one formation share it).
    pub formation_id: u64,
    /// This robot's slot (column of the grasp map).
    pub slot: usize,
    /// Number of robots in the formation.
    pub n: usize,
    /// Grasp-map columns of all slots, object frame S.
    pub columns: [Vec3; MAX_ROBOTS],
    /// Force limits of all slots, N.
    pub f_max: [f64; MAX_ROBOTS],
    /// This robot's contact point (object frame S).
    pub target: ContactPoint,
    /// Navigation waypoints in the world frame, ending near the pre-contact pose.
    pub waypoints: [Vec2; MAX_WAYPOINTS],
    /// Number of valid waypoints.
    pub n_waypoints: usize,
}

impl Assignment {
    /// An assignment from slices. Errors (as text) when sizes exceed the fixed capacity or the
    /// slot is out of range.
    pub fn new(
        formation_id: u64,
        slot: usize,
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        waypoints: &[Vec2],
    ) -> Result<Self, String> {
        let n = columns.len();
        if n == 0 || n > MAX_ROBOTS || f_max.len() != n {
            return Err(format!(
                "formation of {n} columns and {} force limits (at most {MAX_ROBOTS})",
                f_max.len()
            ));
        }
        if slot >= n {
            return Err(format!("slot {slot} outside a formation of {n}"));
        }
        // Keep the last waypoints when a path is longer than the capacity: the tail leads to
        // the pre-contact pose; the follower heads straight for the first kept one.
        let skip = waypoints.len().saturating_sub(MAX_WAYPOINTS);
        let kept = &waypoints[skip..];
        let mut a = Assignment {
            formation_id,
            slot,
            n,
            columns: [Vec3::zeros(); MAX_ROBOTS],
            f_max: [0.0; MAX_ROBOTS],
            target,
            waypoints: [Vec2::zeros(); MAX_WAYPOINTS],
            n_waypoints: kept.len(),
        };
        a.columns[..n].copy_from_slice(columns);
        a.f_max[..n].copy_from_slice(f_max);
        a.waypoints[..kept.len()].copy_from_slice(kept);
        Ok(a)
    }

    /// Grasp-map columns of the formation.
    pub fn columns(&self) -> &[Vec3] {
        &self.columns[..self.n]
    }

    /// Force limits of the formation.
    pub fn f_max(&self) -> &[f64] {
        &self.f_max[..self.n]
    }

    /// Navigation waypoints.
    pub fn waypoints(&self) -> &[Vec2] {
        &self.waypoints[..self.n_waypoints]
    }
}

/// Whether a robot pushing at `from` takes a new place `to` by sliding along its edge (no
/// release, no path): the same edge direction and within `slide_tolerance` (m) — what the lateral
/// position loop reaches. The robot's controller and its organizer judge by this one rule.
pub fn reached_by_sliding(from: &ContactPoint, to: &ContactPoint, slide_tolerance: f64) -> bool {
    (from.robot_center - to.robot_center).norm() < slide_tolerance
        && from.normal.dot(&to.normal) > 0.9999
}
