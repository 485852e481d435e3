//! Contact geometry between robots and the object: the sensor tip's penetration along its axis,
//! and robot discs against the object's edges and against each other.

use geometry::polygon::closest_point_on_segment;
use geometry::{Polygon, Vec2, cross2};

/// Penetration of the sensor tip into the polygon, measured along the sensor axis.
///
/// `tip` and the unit sensor axis `axis` (pointing from the robot towards the tip) are in the
/// polygon's frame. Casts a ray from the tip backwards (`−axis`): an odd number of boundary
/// crossings means the tip is inside, and the first crossing is where the runner entered, so its
/// distance is the compression δ. Returns 0 when the tip is outside.
pub fn tip_penetration(shape: &Polygon, tip: Vec2, axis: Vec2) -> f64 {
    let d = -axis;
    let mut crossings = 0usize;
    let mut first = f64::INFINITY;
    let v = shape.vertices();
    let n = v.len();
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let e = b - a;
        let denom = cross2(d, e);
        if denom.abs() < 1e-15 {
            continue; // parallel edge: never crossed transversally
        }
        let ap = a - tip;
        // t along the ray, s along the edge ([0, 1) half-open so a vertex counts once); compare
        // numerators against the denominator first so that only hits pay for a division.
        let (t_num, s_num) = (cross2(ap, e), cross2(ap, d));
        let (t_num, s_num, den) = if denom > 0.0 {
            (t_num, s_num, denom)
        } else {
            (-t_num, -s_num, -denom)
        };
        if t_num > 0.0 && s_num >= 0.0 && s_num < den {
            crossings += 1;
            first = first.min(t_num / den);
        }
    }
    if crossings % 2 == 1 { first } else { 0.0 }
}

/// A robot disc overlapping one edge of the object, in the object frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeContact {
    /// Edge index.
    pub edge: usize,
    /// Closest point on the edge (the contact point), object frame.
    pub point: Vec2,
    /// Unit normal from the contact point towards the disc centre, object frame.
    pub normal: Vec2,
    /// Overlap depth, m (> 0).
    pub depth: f64,
}

/// Calls `f` for every edge of `shape` that the disc (`centre`, `radius`; object frame) overlaps.
///
/// Each edge is its own constraint "the disc does not overlap this segment"; at a concave corner
/// both edges report, at a convex corner both report the shared vertex (harmless duplicates).
pub fn disc_edge_contacts(
    shape: &Polygon,
    centre: Vec2,
    radius: f64,
    mut f: impl FnMut(EdgeContact),
) {
    let v = shape.vertices();
    let n = v.len();
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        // Cheap reject: farther from the edge's line than the radius (no division, no root).
        let e = b - a;
        let c = cross2(e, centre - a);
        if c * c >= radius * radius * e.norm_squared() {
            continue;
        }
        let p = closest_point_on_segment(centre, a, b);
        let off = centre - p;
        let dist = off.norm();
        if dist < radius {
            let normal = if dist > 1e-12 {
                off / dist
            } else {
                // Centre exactly on the edge: push out along the edge's outer normal.
                let t = (b - a).normalize();
                Vec2::new(t.y, -t.x)
            };
            f(EdgeContact {
                edge: i,
                point: p,
                normal,
                depth: radius - dist,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tip_penetration_along_the_axis() {
        let sq = Polygon::rectangle(1.0, 1.0).unwrap();
        // Tip 1 cm inside the left edge, axis +x.
        let d = tip_penetration(&sq, Vec2::new(-0.49, 0.1), Vec2::new(1.0, 0.0));
        assert!((d - 0.01).abs() < 1e-12);
        // Tilted axis by 30°: penetration measured along the axis is 1 cm / cos 30°.
        let ax = Vec2::new(30f64.to_radians().cos(), 30f64.to_radians().sin());
        let d = tip_penetration(&sq, Vec2::new(-0.49, 0.0), ax);
        assert!((d - 0.01 / 30f64.to_radians().cos()).abs() < 1e-12);
        assert_eq!(
            tip_penetration(&sq, Vec2::new(-0.51, 0.0), Vec2::new(1.0, 0.0)),
            0.0
        );
    }

    #[test]
    fn disc_touches_both_edges_of_a_concave_corner() {
        let l = Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 2.0),
            Vec2::new(0.0, 2.0),
        ])
        .unwrap();
        let mut hits = Vec::new();
        disc_edge_contacts(&l, Vec2::new(1.1, 1.1), 0.15, |c| hits.push(c));
        assert_eq!(hits.len(), 2);
        for h in &hits {
            assert!((h.depth - 0.05).abs() < 1e-12);
        }
    }
}
