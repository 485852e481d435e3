//! Validated simple polygons (possibly non-convex): the object's footprint.

use crate::{Vec2, cross2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a vertex list is not an acceptable object shape. Indices refer to the input list.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PolygonError {
    /// Fewer than three vertices.
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// A coordinate is NaN or infinite.
    #[error("vertex {index} has a non-finite coordinate ({x}, {y})")]
    NonFinite {
        /// Offending vertex.
        index: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
    /// Two consecutive vertices coincide (closer than 1 µm).
    #[error("vertices {a} and {b} coincide")]
    DuplicateVertex {
        /// First vertex.
        a: usize,
        /// The next one.
        b: usize,
    },
    /// The enclosed area is (numerically) zero.
    #[error("the polygon has zero area (all vertices collinear?)")]
    ZeroArea,
    /// Two non-adjacent edges intersect, or adjacent edges fold back onto each other.
    #[error(
        "the polygon is not simple: edge {edge_a} (vertices {}→{}) intersects edge {edge_b} (vertices {}→{})",
        edge_a, (edge_a + 1) % n, edge_b, (edge_b + 1) % n
    )]
    SelfIntersecting {
        /// First edge (from vertex `edge_a` to the next).
        edge_a: usize,
        /// Second edge.
        edge_b: usize,
        /// Number of vertices (for the message).
        n: usize,
    },
}

/// A simple polygon with counter-clockwise vertices and non-zero area.
///
/// Constructed only through [`Polygon::new`], so every value is valid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Polygon {
    vertices: Vec<Vec2>,
}

impl Polygon {
    /// Validates a vertex list. Clockwise input is reversed to counter-clockwise; the first vertex
    /// stays first (error indices always refer to the input order).
    pub fn new(vertices: Vec<Vec2>) -> Result<Self, PolygonError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PolygonError::TooFewVertices(n));
        }
        for (index, v) in vertices.iter().enumerate() {
            if !v.x.is_finite() || !v.y.is_finite() {
                return Err(PolygonError::NonFinite {
                    index,
                    x: v.x,
                    y: v.y,
                });
            }
        }
        for a in 0..n {
            let b = (a + 1) % n;
            if (vertices[a] - vertices[b]).norm() < 1e-6 {
                return Err(PolygonError::DuplicateVertex { a, b });
            }
        }
        let scale = vertices.iter().map(|v| v.norm()).fold(1.0, f64::max);
        let area2 = signed_area2(&vertices);
        if area2.abs() < 1e-12 * scale * scale && is_collinear(&vertices) {
            return Err(PolygonError::ZeroArea);
        }
        if let Some((edge_a, edge_b)) = first_self_intersection(&vertices) {
            return Err(PolygonError::SelfIntersecting { edge_a, edge_b, n });
        }
        if area2.abs() < 1e-12 * scale * scale {
            return Err(PolygonError::ZeroArea);
        }
        let mut vertices = vertices;
        if area2 < 0.0 {
            vertices[1..].reverse();
        }
        Ok(Self { vertices })
    }

    /// Axis-aligned rectangle of the given width (x) and height (y) centred at the origin.
    pub fn rectangle(width: f64, height: f64) -> Result<Self, PolygonError> {
        let (a, b) = (width / 2.0, height / 2.0);
        Self::new(vec![
            Vec2::new(-a, -b),
            Vec2::new(a, -b),
            Vec2::new(a, b),
            Vec2::new(-a, b),
        ])
    }

    /// Vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// Number of vertices (= number of edges).
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Always false: a valid polygon has at least three vertices.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Edge `i` from vertex `i` to vertex `i + 1` (cyclic).
    pub fn edge(&self, i: usize) -> (Vec2, Vec2) {
        let n = self.vertices.len();
        (self.vertices[i % n], self.vertices[(i + 1) % n])
    }

    /// Iterator over the edges `(start, end)`, counter-clockwise.
    pub fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        (0..self.len()).map(|i| self.edge(i))
    }

    /// Inner unit normal of edge `i` (points into the polygon: left of a CCW edge).
    pub fn inner_normal(&self, i: usize) -> Vec2 {
        let (a, b) = self.edge(i);
        let t = (b - a).normalize();
        Vec2::new(-t.y, t.x)
    }

    /// Area, m².
    pub fn area(&self) -> f64 {
        0.5 * signed_area2(&self.vertices)
    }

    /// Centroid (centre of mass of a uniform lamina).
    pub fn centroid(&self) -> Vec2 {
        let mut c = Vec2::zeros();
        let n = self.len();
        for i in 0..n {
            let (p, q) = (self.vertices[i], self.vertices[(i + 1) % n]);
            c += (p + q) * cross2(p, q);
        }
        c / (3.0 * signed_area2(&self.vertices))
    }

    /// Polar moment of inertia about the centroid per unit mass, m² (multiply by the mass for kg·m²).
    pub fn polar_inertia_per_mass(&self) -> f64 {
        let n = self.len();
        let mut j0 = 0.0;
        for i in 0..n {
            let (p, q) = (self.vertices[i], self.vertices[(i + 1) % n]);
            j0 += cross2(p, q) * (p.dot(&p) + p.dot(&q) + q.dot(&q));
        }
        // ∫ r² dA about the origin, divided by the area, then parallel axis to the centroid.
        let area = self.area();
        let about_origin = j0 / 12.0 / area;
        about_origin - self.centroid().norm_squared()
    }

    /// The same polygon translated so its centroid is the origin, and the centroid it had.
    pub fn centered(&self) -> (Polygon, Vec2) {
        let c = self.centroid();
        let vertices = self.vertices.iter().map(|v| v - c).collect();
        (Polygon { vertices }, c)
    }

    /// Whether a point lies inside (boundary counts as inside within 1e-12).
    pub fn contains(&self, p: Vec2) -> bool {
        if self.distance_to_boundary(p) < 1e-12 {
            return true;
        }
        let mut inside = false;
        let n = self.len();
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[j]);
            if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
                inside = !inside;
            }
            j = i;
        }
        inside
    }

    /// Euclidean distance from a point to the polygon's boundary.
    pub fn distance_to_boundary(&self, p: Vec2) -> f64 {
        self.edges()
            .map(|(a, b)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Signed distance: negative inside, positive outside.
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        let d = self.distance_to_boundary(p);
        if self.contains(p) { -d } else { d }
    }

    /// Bounding box `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let mut lo = Vec2::repeat(f64::INFINITY);
        let mut hi = Vec2::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }

    /// Radius of the smallest origin-centred disc containing the polygon.
    pub fn max_radius(&self) -> f64 {
        self.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max)
    }

    /// Whether vertex `i` is convex (interior angle < π).
    pub fn is_convex_vertex(&self, i: usize) -> bool {
        let n = self.len();
        let prev = self.vertices[(i + n - 1) % n];
        let cur = self.vertices[i % n];
        let next = self.vertices[(i + 1) % n];
        cross2(cur - prev, next - cur) > 0.0
    }
}

impl<'de> Deserialize<'de> for Polygon {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let raw: Vec<[f64; 2]> = Vec::deserialize(d)?;
        Polygon::new(raw.into_iter().map(|[x, y]| Vec2::new(x, y)).collect())
            .map_err(serde::de::Error::custom)
    }
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    (p - closest_point_on_segment(p, a, b)).norm()
}

/// Closest point to `p` on the segment `a`–`b`.
pub fn closest_point_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 {
        return a;
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

/// Whether the closed segments `p1–p2` and `q1–q2` intersect.
pub fn segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let d1 = cross2(q2 - q1, p1 - q1);
    let d2 = cross2(q2 - q1, p2 - q1);
    let d3 = cross2(p2 - p1, q1 - p1);
    let d4 = cross2(p2 - p1, q2 - p1);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: Vec2, b: Vec2, p: Vec2, d: f64| d == 0.0 && point_segment_distance(p, a, b) == 0.0;
    on(q1, q2, p1, d1) || on(q1, q2, p2, d2) || on(p1, p2, q1, d3) || on(p1, p2, q2, d4)
}

fn is_collinear(v: &[Vec2]) -> bool {
    let d = v[1] - v[0];
    v.iter()
        .all(|p| cross2(d, p - v[0]).abs() <= 1e-12 * d.norm() * (p - v[0]).norm().max(1.0))
}

fn signed_area2(v: &[Vec2]) -> f64 {
    let n = v.len();
    (0..n).map(|i| cross2(v[i], v[(i + 1) % n])).sum()
}

fn first_self_intersection(v: &[Vec2]) -> Option<(usize, usize)> {
    let n = v.len();
    for i in 0..n {
        let (a1, a2) = (v[i], v[(i + 1) % n]);
        for j in (i + 1)..n {
            let (b1, b2) = (v[j], v[(j + 1) % n]);
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                // Adjacent edges share one vertex; they are bad only if they fold back (overlap).
                let (shared, other_a, other_b) = if j == i + 1 {
                    (a2, a1, b2)
                } else {
                    (a1, a2, b1)
                };
                let (da, db) = (other_a - shared, other_b - shared);
                if cross2(da, db).abs() <= 1e-12 * da.norm() * db.norm() && da.dot(&db) > 0.0 {
                    return Some((i, j));
                }
            } else if segments_intersect(a1, a2, b1, b2) {
                return Some((i, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    #[test]
    fn rectangle_area_centroid_inertia_match_closed_form() {
        let r = Polygon::new(vec![v(0.0, 0.0), v(0.28, 0.0), v(0.28, 0.16), v(0.0, 0.16)]).unwrap();
        assert!((r.area() - 0.28 * 0.16).abs() < 1e-15);
        assert!((r.centroid() - v(0.14, 0.08)).norm() < 1e-15);
        let j = (0.28f64.powi(2) + 0.16f64.powi(2)) / 12.0;
        assert!((r.polar_inertia_per_mass() - j).abs() < 1e-15);
    }

    #[test]
    fn clockwise_input_is_normalised() {
        let cw = Polygon::new(vec![v(0.0, 0.0), v(0.0, 1.0), v(1.0, 1.0), v(1.0, 0.0)]).unwrap();
        assert!(cw.area() > 0.0);
        assert_eq!(cw.vertices()[0], v(0.0, 0.0));
    }

    #[test]
    fn bad_input_names_the_problem() {
        assert_eq!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0)]),
            Err(PolygonError::TooFewVertices(2))
        );
        assert_eq!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0)]),
            Err(PolygonError::ZeroArea)
        );
        let bow = Polygon::new(vec![v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0), v(0.0, 1.0)]);
        match bow {
            Err(PolygonError::SelfIntersecting {
                edge_a: 0,
                edge_b: 2,
                ..
            }) => {}
            other => panic!("expected self-intersection of edges 0 and 2, got {other:?}"),
        }
        let msg = bow.unwrap_err().to_string();
        assert!(
            msg.contains("edge 0 (vertices 0→1)") && msg.contains("edge 2 (vertices 2→3)"),
            "{msg}"
        );
        assert!(matches!(
            Polygon::new(vec![v(0.0, 0.0), v(f64::NAN, 0.0), v(0.0, 1.0)]),
            Err(PolygonError::NonFinite { index: 1, .. })
        ));
        assert_eq!(
            Polygon::new(vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 0.0), v(0.0, 1.0)]),
            Err(PolygonError::DuplicateVertex { a: 1, b: 2 })
        );
    }

    #[test]
    fn l_shape_centroid_and_containment() {
        // L from two unit squares side by side plus one on top of the left: area 3.
        let l = Polygon::new(vec![
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ])
        .unwrap();
        assert!((l.area() - 3.0).abs() < 1e-12);
        // centroid = mean of the three square centres
        let c = (v(0.5, 0.5) + v(1.5, 0.5) + v(0.5, 1.5)) / 3.0;
        assert!((l.centroid() - c).norm() < 1e-12);
        assert!(l.contains(v(0.5, 1.5)));
        assert!(!l.contains(v(1.5, 1.5)));
        assert!(!l.is_convex_vertex(3));
        assert!(l.is_convex_vertex(0));
        // inertia: sum of squares' own (1/6 each per unit mass) plus parallel-axis terms
        let expected = [v(0.5, 0.5), v(1.5, 0.5), v(0.5, 1.5)]
            .iter()
            .map(|p| 1.0 / 6.0 + (p - c).norm_squared())
            .sum::<f64>()
            / 3.0;
        assert!((l.polar_inertia_per_mass() - expected).abs() < 1e-12);
    }
}
