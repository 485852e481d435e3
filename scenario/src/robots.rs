//! `[robots]`: how many, their size, force limit and where they start.

use crate::error::{ScenarioError, positive};
use geometry::Pose2;
use serde::{Deserialize, Serialize};

/// `[robots]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotsSpec {
    /// Number of robots, ≥ 3 (the paper's N ∈ ℤ≥3).
    pub count: usize,
    /// Disc radius r_r, m (paper: 0.135).
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Protrusion a_i of the force-sensing unit beyond the disc, m.
    #[serde(default = "default_sensor")]
    pub sensor_length: f64,
    /// Pushing limit f̄_i, N (paper: 5).
    #[serde(default = "default_max_force")]
    pub max_force: f64,
    /// Least centre distance between two robots d_min, m (> 2 r_r).
    #[serde(default = "default_d_min")]
    pub min_distance: f64,
    /// Least distance of a contact point from either end of its edge, m.
    #[serde(default = "default_corner_margin")]
    pub corner_margin: f64,
    /// Least gap between a pushing robot's disc and the object's other edges, m.
    #[serde(default = "default_body_clearance")]
    pub body_clearance: f64,
    /// Start poses `[[x, y, θ], …]` in the world, one per robot.
    pub start: Vec<[f64; 3]>,
}

fn default_radius() -> f64 {
    0.135
}
fn default_sensor() -> f64 {
    0.03
}
fn default_max_force() -> f64 {
    5.0
}
fn default_d_min() -> f64 {
    0.32
}
fn default_corner_margin() -> f64 {
    0.03
}
fn default_body_clearance() -> f64 {
    geometry::ContactParams::default().body_clearance
}

impl RobotsSpec {
    /// Validates counts, sizes and start poses (no two robots overlapping at the start).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.count < 3 {
            return Err(ScenarioError::invalid(
                "robots.count",
                format!("the scheme needs at least 3 robots, got {}", self.count),
            ));
        }
        let max = control::allocation::MAX_ROBOTS;
        if self.count > max {
            return Err(ScenarioError::invalid(
                "robots.count",
                format!(
                    "at most {max} robots are supported (the force allocation's and the wire's capacity), got {}",
                    self.count
                ),
            ));
        }
        positive("robots.radius", self.radius)?;
        positive("robots.sensor_length", self.sensor_length)?;
        positive("robots.max_force", self.max_force)?;
        positive("robots.min_distance", self.min_distance)?;
        crate::error::non_negative("robots.corner_margin", self.corner_margin)?;
        crate::error::non_negative("robots.body_clearance", self.body_clearance)?;
        if self.min_distance <= 2.0 * self.radius {
            return Err(ScenarioError::invalid(
                "robots.min_distance",
                format!("must exceed twice the radius ({} m)", 2.0 * self.radius),
            ));
        }
        if self.start.len() != self.count {
            return Err(ScenarioError::invalid(
                "robots.start",
                format!("{} start poses for {} robots", self.start.len(), self.count),
            ));
        }
        let poses = self.start_poses();
        for (i, p) in poses.iter().enumerate() {
            if !p.is_finite() {
                return Err(ScenarioError::invalid(
                    format!("robots.start[{i}]"),
                    "must be finite",
                ));
            }
            for (j, q) in poses.iter().enumerate().skip(i + 1) {
                if (p.position() - q.position()).norm() < 2.0 * self.radius {
                    return Err(ScenarioError::invalid(
                        format!("robots.start[{j}]"),
                        format!("overlaps robot {i} at the start"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Contact geometry parameters for the feasible set.
    pub fn contact_params(&self) -> geometry::ContactParams {
        geometry::ContactParams {
            robot_radius: self.radius,
            sensor_length: self.sensor_length,
            corner_margin: self.corner_margin,
            body_clearance: self.body_clearance,
        }
    }

    /// Start poses as [`Pose2`].
    pub fn start_poses(&self) -> Vec<Pose2> {
        self.start
            .iter()
            .map(|&[x, y, t]| Pose2::new(x, y, t))
            .collect()
    }
}
