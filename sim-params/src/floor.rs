//! Patches of the floor whose friction differs from the object's own coefficient: the plant gives
//! each support point the coefficient of the patch it stands on, as the object moves.

use geometry::{Polygon, PolygonError, Vec2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest friction coefficient accepted for a patch (the object's own bound in the scenario).
pub const MAX_FRICTION: f64 = 2.0;

/// One patch of floor (the scenario's `[[floor.zones]]`): a simple polygon in the lab frame and
/// the Coulomb coefficient between the object and the floor inside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorZone {
    /// Vertices `[x, y]`, lab frame, m (either orientation).
    pub vertices: Vec<[f64; 2]>,
    /// Coulomb friction coefficient object–floor inside the patch (≥ 0).
    pub friction: f64,
}

/// Why a [`FloorZone`] is not acceptable.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FloorZoneError {
    /// The vertices do not form a simple polygon.
    #[error("vertices: {0}")]
    Polygon(#[from] PolygonError),
    /// The coefficient is negative, above [`MAX_FRICTION`] or not finite.
    #[error("friction = {0} must be a finite coefficient in [0, {MAX_FRICTION}]")]
    Friction(f64),
}

impl FloorZone {
    /// The patch's outline, validated (simple, finite, non-zero area), counter-clockwise.
    pub fn polygon(&self) -> Result<Polygon, FloorZoneError> {
        Ok(Polygon::new(
            self.vertices
                .iter()
                .map(|&[x, y]| Vec2::new(x, y))
                .collect(),
        )?)
    }

    /// Checks the outline and the coefficient.
    pub fn validate(&self) -> Result<(), FloorZoneError> {
        self.polygon()?;
        let mu = self.friction;
        if !(mu.is_finite() && (0.0..=MAX_FRICTION).contains(&mu)) {
            return Err(FloorZoneError::Friction(mu));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(mu: f64) -> FloorZone {
        FloorZone {
            vertices: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            friction: mu,
        }
    }

    #[test]
    fn a_square_patch_is_valid_and_bad_ones_say_why() {
        square(0.6).validate().unwrap();
        square(0.0).validate().unwrap();
        for mu in [-0.1, f64::NAN, f64::INFINITY, 2.5] {
            let e = square(mu).validate().unwrap_err();
            assert!(matches!(e, FloorZoneError::Friction(_)), "{mu}: {e}");
            assert!(e.to_string().contains("friction"), "{e}");
        }
        let bow_tie = FloorZone {
            vertices: vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]],
            friction: 0.3,
        };
        let e = bow_tie.validate().unwrap_err();
        assert!(
            matches!(
                e,
                FloorZoneError::Polygon(PolygonError::SelfIntersecting { .. })
            ),
            "{e}"
        );
        let nan = FloorZone {
            vertices: vec![[0.0, 0.0], [f64::NAN, 0.0], [1.0, 1.0]],
            friction: 0.3,
        };
        assert!(matches!(
            nan.validate(),
            Err(FloorZoneError::Polygon(PolygonError::NonFinite {
                index: 1,
                ..
            }))
        ));
    }
}
