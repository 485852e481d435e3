//! Support points: a grid over the object's footprint where the floor carries the object.
//!
//! Each grid cell is clipped against the polygon; the cell's point sits at the centroid of the
//! clipped piece and carries the normal load of that piece under uniform pressure. Interior cells
//! (the vast majority) therefore carry exactly `m g / n` each, as a uniform grid would; boundary
//! cells carry their covered share. This keeps the support points' total load, centroid and
//! first moments exact for any polygon, so a push through the centre of mass does not rotate the
//! object for lack of grid symmetry.

use crate::SimError;
use geometry::{Polygon, Vec2, cross2};

/// One support point in the object frame `S` (centre of mass at the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportPoint {
    /// Position relative to the centre of mass, object frame, m.
    pub r: Vec2,
    /// Share of the footprint area it stands for, m².
    pub area: f64,
}

/// Builds the support points of `shape` (already centred on its centroid) on a grid of `spacing`.
pub fn support_grid(shape: &Polygon, spacing: f64) -> Result<Vec<SupportPoint>, SimError> {
    let (lo, hi) = shape.bounds();
    // The small slack keeps 0.28 / 0.04 = 7.000…1 from making an eighth, empty-ish column.
    let nx = ((hi.x - lo.x) / spacing - 1e-9).ceil().max(1.0) as usize;
    let ny = ((hi.y - lo.y) / spacing - 1e-9).ceil().max(1.0) as usize;
    // Centre the grid on the bounding box so symmetric shapes get symmetric grids.
    let x0 = 0.5 * (lo.x + hi.x) - 0.5 * nx as f64 * spacing;
    let y0 = 0.5 * (lo.y + hi.y) - 0.5 * ny as f64 * spacing;
    let cell_area = spacing * spacing;
    let mut out = Vec::new();
    let mut buf_a = Vec::with_capacity(shape.len() + 8);
    let mut buf_b = Vec::with_capacity(shape.len() + 8);
    for ix in 0..nx {
        for iy in 0..ny {
            let cx0 = x0 + ix as f64 * spacing;
            let cy0 = y0 + iy as f64 * spacing;
            clip_to_rect(
                shape.vertices(),
                [cx0, cy0, cx0 + spacing, cy0 + spacing],
                &mut buf_a,
                &mut buf_b,
            );
            let (area, centroid) = area_centroid(&buf_a);
            if area > 1e-9 * cell_area {
                out.push(SupportPoint { r: centroid, area });
            }
        }
    }
    if out.is_empty() {
        return Err(SimError::EmptySupportGrid { spacing });
    }
    Ok(out)
}

/// Sutherland–Hodgman clip of a (possibly non-convex) polygon against an axis-aligned rectangle
/// `[xmin, ymin, xmax, ymax]`. The result may contain degenerate bridge edges where the polygon
/// leaves and re-enters the rectangle; they have zero area, so area and centroid stay exact.
fn clip_to_rect(poly: &[Vec2], rect: [f64; 4], out: &mut Vec<Vec2>, tmp: &mut Vec<Vec2>) {
    out.clear();
    out.extend_from_slice(poly);
    // (axis, bound, keep-greater)
    let planes = [
        (0, rect[0], true),
        (0, rect[2], false),
        (1, rect[1], true),
        (1, rect[3], false),
    ];
    for (axis, bound, keep_greater) in planes {
        tmp.clear();
        let n = out.len();
        if n == 0 {
            break;
        }
        let inside = |p: &Vec2| {
            if keep_greater {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        for i in 0..n {
            let cur = out[i];
            let prev = out[(i + n - 1) % n];
            let (ci, pi) = (inside(&cur), inside(&prev));
            if ci != pi {
                let t = (bound - prev[axis]) / (cur[axis] - prev[axis]);
                tmp.push(prev + (cur - prev) * t);
            }
            if ci {
                tmp.push(cur);
            }
        }
        std::mem::swap(out, tmp);
    }
}

fn area_centroid(p: &[Vec2]) -> (f64, Vec2) {
    let n = p.len();
    if n < 3 {
        return (0.0, Vec2::zeros());
    }
    let mut a2 = 0.0;
    let mut c = Vec2::zeros();
    for i in 0..n {
        let (u, v) = (p[i], p[(i + 1) % n]);
        let w = cross2(u, v);
        a2 += w;
        c += (u + v) * w;
    }
    if a2.abs() < 1e-300 {
        return (0.0, Vec2::zeros());
    }
    (0.5 * a2, c / (3.0 * a2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::boxes::{PaperObject, outline};

    #[test]
    fn grid_reproduces_area_and_centroid_exactly() {
        for obj in [
            PaperObject::Rectangle,
            PaperObject::Plus,
            PaperObject::T,
            PaperObject::L,
        ] {
            let (shape, _) = outline(&obj.layout()).unwrap().centered();
            for spacing in [0.013, 0.04, 0.1] {
                let pts = support_grid(&shape, spacing).unwrap();
                let area: f64 = pts.iter().map(|p| p.area).sum();
                let moment: Vec2 = pts.iter().map(|p| p.r * p.area).sum();
                assert!((area - shape.area()).abs() < 1e-12, "{obj:?} {spacing}");
                assert!(moment.norm() < 1e-12, "{obj:?} {spacing}");
                assert!(pts.iter().all(|p| shape.contains(p.r)));
            }
        }
    }

    #[test]
    fn interior_cells_carry_equal_shares() {
        let shape = Polygon::rectangle(0.28, 0.16).unwrap();
        let pts = support_grid(&shape, 0.04).unwrap();
        assert_eq!(pts.len(), 28);
        assert!(pts.iter().all(|p| (p.area - 0.0016).abs() < 1e-12));
    }
}
