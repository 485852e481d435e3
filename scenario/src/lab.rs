//! `[lab]`: the rectangle the run takes place in. Its own module because the scenario schema
//! holds it and the floor's patches are checked against it while the schema holds the floor:
//! with the lab in the schema, the two would each need the other.

use crate::error::ScenarioError;
use geometry::Vec2;
use serde::{Deserialize, Serialize};

/// The admissible workspace (the paper's lab is 4 m × 3 m), world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lab {
    /// Lower-left corner `[x, y]`, m.
    pub min: [f64; 2],
    /// Upper-right corner `[x, y]`, m.
    pub max: [f64; 2],
}

impl Default for Lab {
    fn default() -> Self {
        Self {
            min: [-2.0, -1.5],
            max: [2.0, 1.5],
        }
    }
}

impl Lab {
    /// Finite corners, `min` below and left of `max`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if let Some(v) = self.min.iter().chain(&self.max).find(|v| !v.is_finite()) {
            return Err(ScenarioError::invalid(
                "lab",
                format!("corners must be finite, got {v}"),
            ));
        }
        if !(self.min[0] < self.max[0] && self.min[1] < self.max[1]) {
            return Err(ScenarioError::invalid(
                "lab",
                "min must be below and left of max",
            ));
        }
        Ok(())
    }

    /// Whether a point lies inside with at least `margin` to every wall.
    pub fn contains(&self, p: Vec2, margin: f64) -> bool {
        p.x >= self.min[0] + margin
            && p.x <= self.max[0] - margin
            && p.y >= self.min[1] + margin
            && p.y <= self.max[1] - margin
    }
}
