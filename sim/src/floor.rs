//! The floor under the object: which friction coefficient a support point meets where it stands.
//!
//! The plant asks once per step for every support point, so each patch keeps its bounding box:
//! a patch whose box the object's bounding disc misses is skipped for all points, and a point
//! outside a box needs no polygon test. When the disc lies wholly inside a rectangular patch with
//! nothing above it, or touches no patch at all, every point has the same coefficient and
//! [`Floor::prepare`] says so, so the plant need not look at the points.

use crate::{SimError, SimParams};
use geometry::Vec2;

/// One patch in the lab frame, ready for point queries.
#[derive(Debug, Clone)]
pub(crate) struct Patch {
    vertices: Vec<Vec2>,
    lo: Vec2,
    hi: Vec2,
    mu: f64,
    /// Whether the patch is its bounding box (an axis-aligned rectangle).
    is_box: bool,
    /// Whether the object's bounding disc reaches the box this step (see [`Floor::prepare`]).
    near: bool,
}

/// What the floor under the object's bounding disc is this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Cover {
    /// One coefficient under the whole disc.
    All(f64),
    /// Patch edges cross the disc: ask [`Floor::mu_at`] point by point.
    Mixed,
}

impl Patch {
    fn contains(&self, p: Vec2) -> bool {
        if p.x < self.lo.x || p.x > self.hi.x || p.y < self.lo.y || p.y > self.hi.y {
            return false;
        }
        // Crossing number (even–odd); a point exactly on an edge falls on one side or the
        // other, deterministically.
        let v = &self.vertices;
        let mut inside = false;
        let mut j = v.len() - 1;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[j]);
            if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
                inside = !inside;
            }
            j = i;
        }
        inside
    }
}

/// The floor's patches of other friction over the coefficient `mu` everywhere else.
#[derive(Debug, Clone)]
pub(crate) struct Floor {
    patches: Vec<Patch>,
    mu: f64,
}

impl Floor {
    /// The floor of `params` (`mu`, `floor_zones`); the zones are validated again here.
    pub(crate) fn new(params: &SimParams) -> Result<Self, SimError> {
        let mut patches = Vec::with_capacity(params.floor_zones.len());
        for (index, zone) in params.floor_zones.iter().enumerate() {
            zone.validate()
                .map_err(|source| SimError::InvalidZone { index, source })?;
            let poly = zone
                .polygon()
                .map_err(|source| SimError::InvalidZone { index, source })?;
            let (lo, hi) = poly.bounds();
            let is_box = poly.len() == 4
                && poly
                    .vertices()
                    .iter()
                    .all(|v| (v.x == lo.x || v.x == hi.x) && (v.y == lo.y || v.y == hi.y));
            patches.push(Patch {
                vertices: poly.vertices().to_vec(),
                lo,
                hi,
                mu: zone.friction,
                is_box,
                near: true,
            });
        }
        Ok(Self {
            patches,
            mu: params.mu,
        })
    }

    /// Whether there are patches at all (without, every point has `mu`).
    pub(crate) fn is_uniform(&self) -> bool {
        self.patches.is_empty()
    }

    /// Marks the patches the object, within `radius` of `centre`, can touch this step, and says
    /// whether the whole disc has one coefficient.
    pub(crate) fn prepare(&mut self, centre: Vec2, radius: f64) -> Cover {
        let mut cover = Cover::All(self.mu);
        for p in &mut self.patches {
            let nearest = Vec2::new(
                centre.x.clamp(p.lo.x, p.hi.x),
                centre.y.clamp(p.lo.y, p.hi.y),
            );
            p.near = (centre - nearest).norm_squared() <= radius * radius;
            if !p.near {
                continue;
            }
            // Later patches lie on top: a patch under the whole disc hides everything below.
            let whole = p.is_box
                && centre.x - radius >= p.lo.x
                && centre.x + radius <= p.hi.x
                && centre.y - radius >= p.lo.y
                && centre.y + radius <= p.hi.y;
            cover = if whole {
                Cover::All(p.mu)
            } else {
                Cover::Mixed
            };
        }
        cover
    }

    /// The coefficient at lab point `p`: the topmost (last listed) patch prepared as near that
    /// contains it, else the floor's own.
    pub(crate) fn mu_at(&self, p: Vec2) -> f64 {
        self.patches
            .iter()
            .rev()
            .find(|z| z.near && z.contains(p))
            .map_or(self.mu, |z| z.mu)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FloorZone;

    fn floor() -> Floor {
        let p = SimParams {
            mu: 0.3,
            floor_zones: vec![
                FloorZone {
                    vertices: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
                    friction: 0.6,
                },
                // An L on top of the square's upper-right quarter and beyond.
                FloorZone {
                    vertices: vec![
                        [0.5, 0.5],
                        [2.0, 0.5],
                        [2.0, 0.7],
                        [0.7, 0.7],
                        [0.7, 2.0],
                        [0.5, 2.0],
                    ],
                    friction: 0.15,
                },
            ],
            ..SimParams::default()
        };
        Floor::new(&p).unwrap()
    }

    #[test]
    fn points_take_the_topmost_patch_they_stand_on() {
        let mut f = floor();
        f.prepare(Vec2::new(0.5, 0.5), 10.0);
        assert_eq!(f.mu_at(Vec2::new(0.2, 0.2)), 0.6);
        assert_eq!(
            f.mu_at(Vec2::new(0.6, 0.6)),
            0.15,
            "the later patch lies on top"
        );
        assert_eq!(f.mu_at(Vec2::new(0.9, 0.9)), 0.6, "in the L's notch");
        assert_eq!(f.mu_at(Vec2::new(1.5, 0.6)), 0.15);
        assert_eq!(
            f.mu_at(Vec2::new(1.5, 1.5)),
            0.3,
            "inside the L's box, outside the L"
        );
        assert_eq!(f.mu_at(Vec2::new(-0.1, 0.5)), 0.3);
    }

    #[test]
    fn a_disc_under_one_coefficient_is_reported_as_such() {
        let mut f = floor();
        assert_eq!(f.prepare(Vec2::new(-1.0, -1.0), 0.5), Cover::All(0.3));
        assert_eq!(f.prepare(Vec2::new(0.25, 0.25), 0.2), Cover::All(0.6));
        // Inside the square but the L (above it) is near: mixed.
        assert_eq!(f.prepare(Vec2::new(0.4, 0.4), 0.2), Cover::Mixed);
        // Inside the L's box, which is no rectangle: mixed.
        assert_eq!(f.prepare(Vec2::new(1.3, 1.3), 0.1), Cover::Mixed);
        assert_eq!(f.prepare(Vec2::new(0.5, -0.05), 0.2), Cover::Mixed);
        // Whatever it reports, the points agree.
        for (c, r) in [(Vec2::new(-1.0, -1.0), 0.5), (Vec2::new(0.25, 0.25), 0.2)] {
            let Cover::All(mu) = f.prepare(c, r) else {
                panic!("uniform")
            };
            for k in 0..100 {
                let a = k as f64 * 0.7;
                let p = c + Vec2::new(a.cos(), a.sin()) * (r * (k as f64 / 100.0));
                assert_eq!(f.mu_at(p), mu);
            }
        }
    }

    #[test]
    fn a_patch_out_of_the_objects_reach_is_skipped_and_agrees_with_the_full_test() {
        let mut f = floor();
        // The object near the origin, radius 0.2: the L's box starts at 0.5, 0.5.
        f.prepare(Vec2::new(0.1, 0.1), 0.2);
        for i in 0..30 {
            for j in 0..30 {
                let p = Vec2::new(-0.1 + 0.01 * i as f64, -0.1 + 0.01 * j as f64);
                if (p - Vec2::new(0.1, 0.1)).norm() <= 0.2 {
                    let near = f.mu_at(p);
                    let mut all = f.clone();
                    all.prepare(p, 100.0);
                    assert_eq!(near, all.mu_at(p), "{p:?}");
                }
            }
        }
    }

    #[test]
    fn crossing_test_agrees_with_the_polygons_own() {
        let f = floor();
        let l = geometry::Polygon::new(f.patches[1].vertices.clone()).unwrap();
        for i in 0..60 {
            for j in 0..60 {
                // Off the edges' lines, where both tests are unambiguous.
                let p = Vec2::new(0.4 + 0.0291 * i as f64, 0.4 + 0.0293 * j as f64);
                assert_eq!(f.patches[1].contains(p), l.contains(p), "{p:?}");
            }
        }
    }
}
