//! The object's desired path: explicit poses or a generated square, sinusoid or circle.
//! Every form becomes a list of poses `[x, y, θ]` (m, m, rad) that the framework interpolates
//! linearly (pure-rotation segments allowed).

use crate::error::{ScenarioError, positive};
use geometry::{Pose2, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A sinusoid `y = y0 + A sin(2π k (x − x0)/L)` from `start` over the x-extent `extent`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sine {
    /// Start point `[x, y]`, m.
    pub start: [f64; 2],
    /// Extent along x, m (the arc length is longer).
    pub extent: f64,
    /// Amplitude, m.
    pub amplitude: f64,
    /// Number of periods over the extent.
    #[serde(default = "one")]
    pub periods: f64,
    /// Orientation at the start, rad.
    #[serde(default)]
    pub heading: f64,
    /// The object turns with the tangent (translation + rotation), keeping the same edge in front.
    #[serde(default)]
    pub follow_tangent: bool,
    /// Number of poses generated.
    #[serde(default = "default_samples")]
    pub samples: usize,
}

/// A circle (one full turn by default), starting at `start_angle` on it, counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre `[x, y]`, m.
    pub center: [f64; 2],
    /// Radius, m.
    pub radius: f64,
    /// Polar angle of the first pose on the circle, rad.
    #[serde(default = "minus_half_pi")]
    pub start_angle: f64,
    /// Number of turns (negative: clockwise).
    #[serde(default = "one")]
    pub turns: f64,
    /// Orientation at the start, rad.
    #[serde(default)]
    pub heading: f64,
    /// The object turns with the tangent.
    #[serde(default)]
    pub follow_tangent: bool,
    /// Number of poses generated.
    #[serde(default = "default_samples")]
    pub samples: usize,
}

fn one() -> f64 {
    1.0
}
fn minus_half_pi() -> f64 {
    -PI / 2.0
}
fn default_samples() -> usize {
    72
}

/// `[path]` section: exactly one of the forms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum PathSpec {
    /// Explicit poses `[[x, y, θ], …]`; consecutive equal positions with different θ are pure
    /// rotations.
    Waypoints(Vec<[f64; 3]>),
    /// A sinusoid.
    Sine(Sine),
    /// A circle.
    Circle(Circle),
}

impl PathSpec {
    /// The poses of the path, validated: ≥ 2 poses, finite, no two consecutive identical poses.
    pub fn poses(&self) -> Result<Vec<Pose2>, ScenarioError> {
        let poses = match self {
            PathSpec::Waypoints(w) => {
                for (i, p) in w.iter().enumerate() {
                    if p.iter().any(|v| !v.is_finite()) {
                        return Err(ScenarioError::invalid(
                            format!("path.waypoints[{i}]"),
                            "coordinates must be finite",
                        ));
                    }
                }
                // θ is not wrapped between waypoints here: the interpolation takes the short way.
                w.iter()
                    .map(|&[x, y, t]| Pose2::new(x, y, t))
                    .collect::<Vec<_>>()
            }
            PathSpec::Sine(s) => {
                positive("path.sine.extent", s.extent)?;
                positive("path.sine.periods", s.periods)?;
                finite("path.sine.amplitude", s.amplitude)?;
                finite("path.sine.start[0]", s.start[0])?;
                finite("path.sine.start[1]", s.start[1])?;
                finite("path.sine.heading", s.heading)?;
                samples_ok("path.sine.samples", s.samples)?;
                let k = 2.0 * PI * s.periods / s.extent;
                let slope0 = (s.amplitude * k).atan();
                (0..s.samples)
                    .map(|i| {
                        let u = s.extent * i as f64 / (s.samples - 1) as f64;
                        let y = s.amplitude * (k * u).sin();
                        let slope = (s.amplitude * k * (k * u).cos()).atan();
                        let theta = if s.follow_tangent {
                            s.heading + slope - slope0
                        } else {
                            s.heading
                        };
                        Pose2::new(s.start[0] + u, s.start[1] + y, theta)
                    })
                    .collect()
            }
            PathSpec::Circle(c) => {
                positive("path.circle.radius", c.radius)?;
                finite("path.circle.turns", c.turns)?;
                finite("path.circle.center[0]", c.center[0])?;
                finite("path.circle.center[1]", c.center[1])?;
                finite("path.circle.start_angle", c.start_angle)?;
                finite("path.circle.heading", c.heading)?;
                if c.turns == 0.0 {
                    return Err(ScenarioError::invalid(
                        "path.circle.turns",
                        "must not be zero",
                    ));
                }
                samples_ok("path.circle.samples", c.samples)?;
                (0..c.samples)
                    .map(|i| {
                        let a = 2.0 * PI * c.turns * i as f64 / (c.samples - 1) as f64;
                        let phi = c.start_angle + a;
                        let theta = if c.follow_tangent {
                            c.heading + a
                        } else {
                            c.heading
                        };
                        Pose2::new(
                            c.center[0] + c.radius * phi.cos(),
                            c.center[1] + c.radius * phi.sin(),
                            theta,
                        )
                    })
                    .collect()
            }
        };
        if poses.len() < 2 {
            return Err(ScenarioError::invalid("path", "needs at least 2 poses"));
        }
        // Finite inputs can still overflow (a 1e308 m extent); no non-finite pose goes on.
        if let Some(i) = poses.iter().position(|p| !p.is_finite()) {
            return Err(ScenarioError::invalid(
                format!("path pose {i}"),
                "is not finite (the path's numbers are too large)",
            ));
        }
        for i in 1..poses.len() {
            let (a, b) = (poses[i - 1], poses[i]);
            if (a.position() - b.position()).norm() < 1e-9
                && wrap_angle(a.theta - b.theta).abs() < 1e-9
            {
                return Err(ScenarioError::invalid(
                    format!("path pose {i}"),
                    "repeats the previous pose (zero-length segment)",
                ));
            }
        }
        Ok(poses)
    }
}

fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            field,
            format!("must be finite, got {v}"),
        ))
    }
}

fn samples_ok(field: &str, n: usize) -> Result<(), ScenarioError> {
    if (2..=100_000).contains(&n) {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            field,
            format!("must be between 2 and 100000, got {n}"),
        ))
    }
}

/// Translational length of a pose list, m.
pub fn translational_length(poses: &[Pose2]) -> f64 {
    poses
        .windows(2)
        .map(|w| (w[1].position() - w[0].position()).norm())
        .sum()
}

/// Total rotation of a pose list (sum of |Δθ| taking the short way), rad.
pub fn total_rotation(poses: &[Pose2]) -> f64 {
    poses
        .windows(2)
        .map(|w| wrap_angle(w[1].theta - w[0].theta).abs())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_has_its_circumference() {
        let c = PathSpec::Circle(Circle {
            center: [0.0, 0.0],
            radius: 0.4,
            start_angle: -PI / 2.0,
            turns: 1.0,
            heading: 0.0,
            follow_tangent: false,
            samples: 2001,
        });
        let p = c.poses().unwrap();
        assert!((translational_length(&p) - 2.0 * PI * 0.4).abs() < 1e-5);
        assert!((p[0].position() - p[p.len() - 1].position()).norm() < 1e-12);
    }

    #[test]
    fn sine_follows_tangent() {
        let s = PathSpec::Sine(Sine {
            start: [0.0, 0.0],
            extent: 1.0,
            amplitude: 0.1,
            periods: 1.0,
            heading: 0.0,
            follow_tangent: true,
            samples: 101,
        });
        let p = s.poses().unwrap();
        assert!(p[0].theta.abs() < 1e-12);
        // at the quarter period the tangent is horizontal: θ = −slope0
        let slope0 = (0.1f64 * 2.0 * PI).atan();
        assert!((p[25].theta + slope0).abs() < 1e-9);
    }

    #[test]
    fn a_nan_or_infinite_parameter_of_a_generated_path_is_refused() {
        let circle = Circle {
            center: [0.0, 0.0],
            radius: 0.4,
            start_angle: 0.0,
            turns: 1.0,
            heading: 0.0,
            follow_tangent: false,
            samples: 11,
        };
        let sine = Sine {
            start: [0.0, 0.0],
            extent: 1.0,
            amplitude: 0.1,
            periods: 1.0,
            heading: 0.0,
            follow_tangent: true,
            samples: 11,
        };
        for bad in [f64::NAN, f64::INFINITY] {
            let cases = [
                (
                    "heading",
                    PathSpec::Circle(Circle {
                        heading: bad,
                        ..circle.clone()
                    }),
                ),
                (
                    "start_angle",
                    PathSpec::Circle(Circle {
                        start_angle: bad,
                        ..circle.clone()
                    }),
                ),
                (
                    "center",
                    PathSpec::Circle(Circle {
                        center: [bad, 0.0],
                        ..circle.clone()
                    }),
                ),
                (
                    "heading",
                    PathSpec::Sine(Sine {
                        heading: bad,
                        ..sine.clone()
                    }),
                ),
                (
                    "start",
                    PathSpec::Sine(Sine {
                        start: [0.0, bad],
                        ..sine.clone()
                    }),
                ),
            ];
            for (field, spec) in cases {
                let e = spec.poses().expect_err(field).to_string();
                assert!(e.contains(field), "{e}");
            }
        }
        // Finite numbers whose sum overflows: x reaches 1.7e308 + 1e308 = ∞.
        let huge = PathSpec::Sine(Sine {
            start: [1.7e308, 0.0],
            extent: 1e308,
            ..sine
        });
        assert!(huge.poses().unwrap_err().to_string().contains("not finite"));
    }

    #[test]
    fn repeated_pose_is_rejected() {
        let w = PathSpec::Waypoints(vec![[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        assert!(w.poses().unwrap_err().to_string().contains("path pose 1"));
        let short = PathSpec::Waypoints(vec![[0.0, 0.0, 0.0]]);
        assert!(short.poses().is_err());
    }
}
