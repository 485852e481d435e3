//! `[floor]`: patches of the lab's floor whose friction against the object differs from the
//! object's own coefficient (`[object] friction`). The simulator applies each patch's coefficient
//! to the part of the object's support standing on it; the robots are not told.

use crate::error::ScenarioError;
use crate::lab::Lab;
use geometry::{Polygon, Vec2};
use serde::{Deserialize, Serialize};
use sim_params::floor::MAX_FRICTION;

/// `[floor]` section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorSpec {
    /// `[[floor.zones]]`: patches in the lab frame; where two overlap, the later lies on top.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<ZoneSpec>,
}

/// One `[[floor.zones]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneSpec {
    /// A simple polygon `[[x, y], …]` in the lab frame, m (either orientation).
    #[serde(deserialize_with = "crate::pair::points")]
    pub vertices: Vec<[f64; 2]>,
    /// Coulomb coefficient object–floor on the patch.
    pub friction: f64,
}

impl FloorSpec {
    /// Whether the floor is one coefficient everywhere.
    pub fn is_empty(&self) -> bool {
        self.zones.is_empty()
    }

    /// Every patch a simple polygon inside the lab, with a finite coefficient in [0, 2].
    pub fn validate(&self, lab: &Lab) -> Result<(), ScenarioError> {
        for (i, z) in self.zones.iter().enumerate() {
            let field = |f: &str| format!("floor.zones[{i}].{f}");
            let points: Vec<Vec2> = z.vertices.iter().map(|&[x, y]| Vec2::new(x, y)).collect();
            Polygon::new(points.clone())
                .map_err(|e| ScenarioError::invalid(field("vertices"), e.to_string()))?;
            if let Some((j, v)) = points
                .iter()
                .enumerate()
                .find(|(_, v)| !lab.contains(**v, 0.0))
            {
                return Err(ScenarioError::invalid(
                    field("vertices"),
                    format!(
                        "vertex {j} ({}, {}) lies outside the lab [{}, {}] × [{}, {}] m",
                        v.x, v.y, lab.min[0], lab.max[0], lab.min[1], lab.max[1]
                    ),
                ));
            }
            let mu = z.friction;
            if !(mu.is_finite() && (0.0..=MAX_FRICTION).contains(&mu)) {
                return Err(ScenarioError::invalid(
                    field("friction"),
                    format!(
                        "must be a finite Coulomb coefficient in [0, {MAX_FRICTION}], got {mu}"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The patches as the simulator takes them.
    pub fn zones(&self) -> Vec<sim_params::FloorZone> {
        self.zones
            .iter()
            .map(|z| sim_params::FloorZone {
                vertices: z.vertices.clone(),
                friction: z.friction,
            })
            .collect()
    }
}
