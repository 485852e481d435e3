//! The transported object as it is — shape (a paper preset, a box layout or a vertex list), mass,
//! friction, where its mass centre lies — and, apart from it, what the robots are told of it
//! (`[object.prior]`).

use crate::error::{ScenarioError, non_negative, positive};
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

/// `[object]` section: the object as it is (the simulator's truth; the robots know only its
/// shape, and `prior` if given).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Footprint.
    pub shape: ShapeSpec,
    /// Mass, kg. Default: 0.12 kg per box for box shapes; required for a vertex list.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Coulomb friction coefficient between object and floor (wood on floor 0.25–0.45), where
    /// no `[[floor.zones]]` patch says otherwise.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Offset `[x, y]` of the centre of mass from the footprint's centroid in the object frame,
    /// m (default: at the centroid). Strictly inside the footprint; the floor then carries the
    /// weight with a linear pressure whose resultant passes through it (docs/sim.md).
    #[serde(
        default,
        deserialize_with = "crate::pair::optional_point",
        skip_serializing_if = "Option::is_none"
    )]
    pub center_of_mass: Option<[f64; 2]>,
    /// `[object.prior]`: what the robots are told of the mass and friction (none: the shape only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<PriorSpec>,
}

/// `[object.prior]`: the object's mass and friction as the robots are told them, which need not
/// be the truth of `[object]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorSpec {
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Coulomb friction coefficient against the floor (≥ 0).
    pub friction: f64,
}

impl PriorSpec {
    /// Finite, the mass positive and the coefficient non-negative.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("object.prior.mass", self.mass)?;
        non_negative("object.prior.friction", self.friction)
    }
}

fn default_friction() -> f64 {
    0.3
}

/// The object as it is: footprint in its own frame S (centroid at the origin), mass, friction
/// and the centre of mass.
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
    /// The centre of mass in S (zero: at the centroid), m.
    pub center_of_mass: Vec2,
}

impl Object {
    /// Moment of inertia about the centroid, kg·m², of a uniform density (the simulator's
    /// inertia about the true mass centre follows `center_of_mass`: docs/sim.md).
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
        let center_of_mass = match self.center_of_mass {
            None => Vec2::zeros(),
            Some([x, y]) => {
                let c = Vec2::new(x, y);
                if !(x.is_finite() && y.is_finite()) {
                    return Err(ScenarioError::invalid(
                        "object.center_of_mass",
                        format!("must be finite, got [{x}, {y}]"),
                    ));
                }
                // Strictly: a mass centre on the outline would need all the weight on an edge.
                if shape.signed_distance(c).is_nan() || shape.signed_distance(c) >= 0.0 {
                    return Err(ScenarioError::invalid(
                        "object.center_of_mass",
                        format!(
                            "[{x}, {y}] m from the footprint's centroid must lie strictly inside the footprint"
                        ),
                    ));
                }
                c
            }
        };
        if let Some(prior) = &self.prior {
            prior.validate()?;
        }
        Ok(Object {
            shape,
            centroid_in_input,
            mass,
            friction: self.friction,
            center_of_mass,
        })
    }
}
