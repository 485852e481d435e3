//! The admissible workspace as a shrunken rectangle.

use crate::config::WorkspaceConfig;
use geometry::Vec2;

/// Axis-aligned admissible region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    min: Vec2,
    max: Vec2,
}

impl Workspace {
    /// From a (validated) config; the margin is applied here.
    pub fn from_config(c: &WorkspaceConfig) -> Self {
        Self {
            min: Vec2::new(c.x_min_m + c.margin_m, c.y_min_m + c.margin_m),
            max: Vec2::new(c.x_max_m - c.margin_m, c.y_max_m - c.margin_m),
        }
    }

    /// True when a disc of radius `r` m at `p` lies inside (non-finite `p` is outside).
    pub fn contains_disc(&self, p: Vec2, r: f64) -> bool {
        p.x - r >= self.min.x
            && p.x + r <= self.max.x
            && p.y - r >= self.min.y
            && p.y + r <= self.max.y
    }

    /// True when a point lies inside.
    pub fn contains_point(&self, p: Vec2) -> bool {
        self.contains_disc(p, 0.0)
    }

    /// The first of `points` outside, if any (e.g. the object's vertices in the world frame).
    pub fn first_outside(&self, points: &[Vec2]) -> Option<Vec2> {
        points.iter().copied().find(|p| !self.contains_point(*p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_rectangle_with_margin_and_radius() {
        let w = Workspace::from_config(&WorkspaceConfig::default());
        assert!(w.contains_disc(Vec2::new(2.0, 1.5), 0.135));
        assert!(w.contains_disc(Vec2::new(0.19, 0.19), 0.135));
        assert!(!w.contains_disc(Vec2::new(0.18, 1.5), 0.135));
        assert!(!w.contains_disc(Vec2::new(3.96, 1.5), 0.0));
        assert!(!w.contains_point(Vec2::new(f64::NAN, 1.0)));
        let pts = [Vec2::new(1.0, 1.0), Vec2::new(1.0, 2.99)];
        assert_eq!(w.first_outside(&pts), Some(pts[1]));
    }
}
