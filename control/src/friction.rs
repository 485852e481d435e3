//! The Coulomb friction a pushed object offers, as the control logic feeds it forward.
//!
//! An object of mass `m` on the floor with friction coefficient `μ` and a uniform pressure over
//! its footprint `A` resists sliding with the force `μ m g` and rotating about its centroid with
//! the torque `μ m g r̄`, `r̄ = (1/A) ∫_A |r| dA` the footprint's mean distance from the centroid.
//! For a motion that both translates and rotates, the friction wrench lies on the *limit
//! surface*; its usual ellipsoidal approximation (Lee & Cutkosky 1991; Goyal, Ruina & Papadopoulos
//! 1991) with these two semi-axes is what [`ObjectLoad::breakaway`] returns.
//!
//! A proportional law without this term leaves the object standing until the position error
//! alone asks for `μ m g`; with an upper bound below `μ m g` (a heavy object), never.

use geometry::{Polygon, Vec2, Vec3};
use thiserror::Error;

/// Standard gravity, m/s².
pub const G: f64 = 9.81;

/// What is wrong with an object's friction parameters.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObjectLoadError {
    /// A parameter is negative, zero where it must not be, or not finite.
    #[error("object {field} = {value} must be finite and {expected}")]
    Invalid {
        /// Which parameter.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
}

/// The friction of one object against the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectLoad {
    /// Sliding friction force `μ m g`, N.
    pub friction_force: f64,
    /// Friction torque against rotation about the centroid `μ m g r̄`, N·m.
    pub friction_torque: f64,
}

impl ObjectLoad {
    /// No friction to feed forward (the logic's law is then the paper's pure proportional one).
    pub const NONE: ObjectLoad = ObjectLoad {
        friction_force: 0.0,
        friction_torque: 0.0,
    };

    /// The friction of an object of `mass` (kg) with floor friction `mu` whose footprint is
    /// `shape` (centroid at the origin, as the scenario builds it).
    pub fn new(shape: &Polygon, mass: f64, mu: f64) -> Result<Self, ObjectLoadError> {
        for (field, value, ok, expected) in [
            ("mass", mass, mass > 0.0, "> 0 kg"),
            ("friction", mu, mu >= 0.0, "≥ 0"),
        ] {
            if !(value.is_finite() && ok) {
                return Err(ObjectLoadError::Invalid {
                    field,
                    value,
                    expected,
                });
            }
        }
        let f = mu * mass * G;
        Ok(Self {
            friction_force: f,
            friction_torque: f * mean_radius(shape),
        })
    }

    /// The friction wrench `[f_x, f_y, τ]` that opposes a motion in the direction `direction`
    /// (`[v_x, v_y, ω·ρ]`, any scale; `ρ` converts rotation into arc length), *with the sign of
    /// the motion*: the push that just overcomes friction, on the ellipsoidal limit surface.
    /// Zero for a zero direction.
    pub fn breakaway(&self, direction: Vec3, rho: f64) -> Vec3 {
        // The limit surface (f/F)² + (τ/T)² = 1 and the maximum-dissipation rule give the friction
        // wrench for a twist (v, ω): f = F² v / D, τ = T² ω / D, D = sqrt(F² |v|² + T² ω²).
        let (big_f, big_t) = (self.friction_force, self.friction_torque);
        let v = Vec2::new(direction.x, direction.y);
        let omega = if rho > 0.0 { direction.z / rho } else { 0.0 };
        let d = (big_f * big_f * v.norm_squared() + big_t * big_t * omega * omega).sqrt();
        if d.is_nan() || d <= 1e-12 {
            return Vec3::zeros();
        }
        let f = v * (big_f * big_f / d);
        Vec3::new(f.x, f.y, big_t * big_t * omega / d)
    }
}

/// Mean distance of the footprint's points from the origin (its centroid), m: exact, in closed
/// form.
///
/// The polygon is the signed sum of the triangles (origin, a, b) over its edges. In polar
/// coordinates a triangle contributes `∫ r(θ)³/3 dθ` with `r(θ) = h / cos u` on the edge's line
/// (`h` its distance from the origin, `u` the angle from the foot of the perpendicular); with
/// `w = h tan u` the primitive is `h (|q| w + h² asinh(w/h)) / 6`, `q` the point of the line at
/// `w`. Dividing by the (signed) area gives `r̄`. The midpoint rule on a grid is the reference of
/// the tests.
pub fn mean_radius(shape: &Polygon) -> f64 {
    let (mut integral, mut twice_area) = (0.0, 0.0);
    for (a, b) in shape.edges() {
        let cross = a.x * b.y - a.y * b.x;
        twice_area += cross;
        let length = (b - a).norm();
        let h = cross.abs() / length;
        if h.is_nan() || h <= 1e-15 {
            // The origin lies on the edge's line: a triangle of no area.
            continue;
        }
        // Arc coordinate along the line, counter-clockwise about the origin.
        let tangent = (b - a) * (cross.signum() / length);
        let primitive = |q: Vec2| {
            let w = q.dot(&tangent);
            h * (q.norm() * w + h * h * (w / h).asinh()) / 6.0
        };
        integral += primitive(b) - primitive(a);
    }
    if twice_area == 0.0 {
        0.0
    } else {
        integral / (twice_area / 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(a: f64, b: f64) -> Polygon {
        Polygon::new(vec![
            Vec2::new(-a / 2.0, -b / 2.0),
            Vec2::new(a / 2.0, -b / 2.0),
            Vec2::new(a / 2.0, b / 2.0),
            Vec2::new(-a / 2.0, b / 2.0),
        ])
        .unwrap()
    }

    /// The midpoint rule on an `n × n` grid over the bounding box: the reference.
    fn mean_radius_on_a_grid(shape: &Polygon, n: usize) -> f64 {
        let (lo, hi) = shape.bounds();
        let (dx, dy) = ((hi.x - lo.x) / n as f64, (hi.y - lo.y) / n as f64);
        let (mut sum, mut count) = (0.0, 0usize);
        for i in 0..n {
            for j in 0..n {
                let p = Vec2::new(lo.x + (i as f64 + 0.5) * dx, lo.y + (j as f64 + 0.5) * dy);
                if shape.contains(p) {
                    sum += p.norm();
                    count += 1;
                }
            }
        }
        sum / count as f64
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// Star-shaped, non-convex polygons in either orientation, the origin inside or not.
        #[test]
        fn mean_radius_equals_the_midpoint_rule(radii in proptest::collection::vec(0.05..0.6f64, 3..12),
                                                 shift in (-0.1..0.1f64, -0.1..0.1f64),
                                                 clockwise in proptest::bool::ANY) {
            let n = radii.len();
            let mut vertices: Vec<Vec2> = radii
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    Vec2::new(shift.0 + r * a.cos(), shift.1 + r * a.sin())
                })
                .collect();
            if clockwise {
                vertices.reverse();
            }
            let Ok(poly) = Polygon::new(vertices) else { return Ok(()) };
            let exact = mean_radius(&poly);
            let grid = mean_radius_on_a_grid(&poly, 300);
            proptest::prop_assert!((exact - grid).abs() < 2e-3 * grid, "{exact} vs {grid}");
        }
    }

    #[test]
    fn mean_radius_of_a_square_matches_its_closed_form() {
        // Square of side a: r̄ = a (√2 + ln(1 + √2)) / 6 ≈ 0.3826 a.
        let a = 0.5;
        let exact = a * (2f64.sqrt() + (1.0 + 2f64.sqrt()).ln()) / 6.0;
        let r = mean_radius(&rect(a, a));
        assert!((r - exact).abs() < 1e-12, "{r} vs {exact}");
    }

    #[test]
    fn mean_radius_of_a_disc_like_polygon_is_two_thirds_of_its_radius() {
        let n = 256;
        let poly = Polygon::new(
            (0..n)
                .map(|k| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    Vec2::new(0.3 * a.cos(), 0.3 * a.sin())
                })
                .collect(),
        )
        .unwrap();
        let r = mean_radius(&poly);
        assert!((r - 0.2).abs() < 2e-3, "{r}");
    }

    #[test]
    fn breakaway_is_on_the_limit_surface_and_along_the_motion() {
        let load = ObjectLoad::new(&rect(0.56, 0.32), 0.48, 0.3).unwrap();
        assert!((load.friction_force - 0.3 * 0.48 * G).abs() < 1e-12);
        // Pure translation: the whole sliding friction, along the motion.
        let w = load.breakaway(Vec3::new(0.0, -2.0, 0.0), 0.2);
        assert!(w.x.abs() < 1e-12 && (w.y + load.friction_force).abs() < 1e-12);
        // Pure rotation: the whole friction torque.
        let w = load.breakaway(Vec3::new(0.0, 0.0, 0.01), 0.2);
        assert!((w.z - load.friction_torque).abs() < 1e-12 && w.x == 0.0);
        // Any mixture lies on the ellipse (f/F)² + (τ/T)² = 1 and pushes along the motion.
        for (vx, vy, wr) in [(1.0, 0.5, 0.3), (-0.2, 0.1, -0.9), (0.01, 0.0, 1.0)] {
            let w = load.breakaway(Vec3::new(vx, vy, wr), 0.2);
            let e = (w.x.hypot(w.y) / load.friction_force).powi(2)
                + (w.z / load.friction_torque).powi(2);
            assert!((e - 1.0).abs() < 1e-9, "{e}");
            assert!(w.x * vx + w.y * vy + w.z * wr > 0.0);
        }
        assert_eq!(load.breakaway(Vec3::zeros(), 0.2), Vec3::zeros());
    }

    #[test]
    fn bad_parameters_are_named() {
        let err = ObjectLoad::new(&rect(1.0, 1.0), f64::NAN, 0.3).unwrap_err();
        assert!(err.to_string().contains("mass"), "{err}");
        let err = ObjectLoad::new(&rect(1.0, 1.0), 1.0, -0.1).unwrap_err();
        assert!(err.to_string().contains("friction"), "{err}");
    }
}
