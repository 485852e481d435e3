//! The transported object: shape (a paper preset, a box layout or a vertex list), mass, friction.

use crate::error::{ScenarioError, positive};
use geometry::boxes::{self, BoxPlacement, PaperObject};
use geometry::{Polygon, Vec2};
use serde::{Deserialize, Serialize};

/// How the object's footprint is given. Exactly one form per file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// One of the paper's objects built from 280 × 160 mm boxes: `{ preset = "plus" }`.
    Preset(PaperObject),
    /// A layout of 280 × 160 mm boxes: `{ boxes = [{ x = 0.0, y = 0.0, rotated = false }, …] }`.
    Boxes(Vec<BoxPlacement>),
    /// A simple polygon, counter-clockwise or clockwise: `{ vertices = [[x, y], …] }` (m).
    Vertices(Vec<[f64; 2]>),
}

/// `[object]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Footprint.
    pub shape: ShapeSpec,
    /// Mass, kg. Default: 0.12 kg per box for box shapes; required for a vertex list.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Coulomb friction coefficient between object and floor (wood on floor 0.25–0.45).
    #[serde(default = "default_friction")]
    pub friction: f64,
}

fn default_friction() -> f64 {
    0.3
}

/// The object as the rest of the framework sees it: footprint in its own frame S (centroid at
/// the origin), mass and friction.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Footprint in S (centroid at origin), counter-clockwise.
    pub shape: Polygon,
    /// Where S's origin lay in the coordinates the shape was given in.
    pub centroid_in_input: Vec2,
    /// Mass, kg.
    pub mass: f64,
    /// Friction coefficient.
    pub friction: f64,
}

impl Object {
    /// Moment of inertia about the centroid, kg·m² (uniform density).
    pub fn inertia(&self) -> f64 {
        self.mass * self.shape.polar_inertia_per_mass()
    }
}

impl ObjectSpec {
    /// Builds and validates the object.
    pub fn build(&self) -> Result<Object, ScenarioError> {
        let (polygon, default_mass) = match &self.shape {
            ShapeSpec::Preset(p) => {
                let layout = p.layout();
                let poly = boxes::outline(&layout)
                    .map_err(|e| ScenarioError::invalid("object.shape", e.to_string()))?;
                (poly, Some(layout.len() as f64 * boxes::BOX_MASS))
            }
            ShapeSpec::Boxes(layout) => {
                let poly = boxes::outline(layout)
                    .map_err(|e| ScenarioError::invalid("object.shape.boxes", e.to_string()))?;
                (poly, Some(layout.len() as f64 * boxes::BOX_MASS))
            }
            ShapeSpec::Vertices(v) => {
                let poly = Polygon::new(v.iter().map(|&[x, y]| Vec2::new(x, y)).collect())
                    .map_err(|e| ScenarioError::invalid("object.shape.vertices", e.to_string()))?;
                (poly, None)
            }
        };
        let mass = match (self.mass, default_mass) {
            (Some(m), _) => m,
            (None, Some(m)) => m,
            (None, None) => {
                return Err(ScenarioError::invalid(
                    "object.mass",
                    "required when the shape is a vertex list",
                ));
            }
        };
        positive("object.mass", mass)?;
        positive("object.friction", self.friction)?;
        if self.friction > 2.0 {
            return Err(ScenarioError::invalid(
                "object.friction",
                format!(
                    "{} is not a plausible Coulomb coefficient (expected ≤ 2)",
                    self.friction
                ),
            ));
        }
        let (shape, centroid_in_input) = polygon.centered();
        Ok(Object {
            shape,
            centroid_in_input,
            mass,
            friction: self.friction,
        })
    }
}
