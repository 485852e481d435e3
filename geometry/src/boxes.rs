//! Objects assembled from the paper's wooden boxes (280 × 160 mm, 120 g each), laid out on a plane
//! and joined: the outline of the union of axis-aligned boxes becomes the object's polygon.

use crate::{Polygon, PolygonError, Vec2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Long side of one box, m.
pub const BOX_LENGTH: f64 = 0.28;
/// Short side of one box, m.
pub const BOX_WIDTH: f64 = 0.16;
/// Mass of one box, kg.
pub const BOX_MASS: f64 = 0.12;

/// One box of a layout: its centre, and whether it is turned by 90° (long side along y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxPlacement {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Long side along y instead of x.
    #[serde(default)]
    pub rotated: bool,
}

impl BoxPlacement {
    /// Box at `(x, y)`, long side along x.
    pub fn new(x: f64, y: f64) -> Self {
        Self {
            x,
            y,
            rotated: false,
        }
    }
    /// Box at `(x, y)`, long side along y.
    pub fn turned(x: f64, y: f64) -> Self {
        Self {
            x,
            y,
            rotated: true,
        }
    }
    fn half_extents(&self) -> (f64, f64) {
        if self.rotated {
            (BOX_WIDTH / 2.0, BOX_LENGTH / 2.0)
        } else {
            (BOX_LENGTH / 2.0, BOX_WIDTH / 2.0)
        }
    }
}

/// Why a box layout does not make one object.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LayoutError {
    /// No boxes.
    #[error("a box layout needs at least one box")]
    Empty,
    /// A centre coordinate is not finite.
    #[error("box {0} has a non-finite centre")]
    NonFinite(usize),
    /// Two boxes overlap (by more than 0.1 mm).
    #[error("boxes {0} and {1} overlap")]
    Overlap(usize, usize),
    /// The boxes do not form one edge-connected piece.
    #[error("the boxes do not form one connected object (box {0} is separate)")]
    Disconnected(usize),
    /// The union encloses a hole, which object shapes do not support.
    #[error("the boxes enclose a hole; objects with holes are not supported")]
    Hole,
    /// The outline is not a valid polygon.
    #[error("the outline is not a valid polygon: {0}")]
    Polygon(#[from] PolygonError),
}

/// The paper's objects as box layouts (our choice of layout; the paper shows only photos).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PaperObject {
    /// 2 × 2 boxes: 560 × 320 mm, 480 g.
    Rectangle,
    /// Five boxes in a +: 840 × 720 mm (a 840 mm bar crossed by a 720 mm one), 600 g.
    Plus,
    /// Five boxes: a 840 mm bar on a 560 mm stem (840 × 720 mm), 600 g.
    T,
    /// Three boxes: a 560 mm bar with one box standing at its left end (560 × 440 mm), 360 g.
    L,
}

impl PaperObject {
    /// The layout of boxes.
    pub fn layout(self) -> Vec<BoxPlacement> {
        let (l, w) = (BOX_LENGTH, BOX_WIDTH);
        match self {
            PaperObject::Rectangle => vec![
                BoxPlacement::new(-l / 2.0, -w / 2.0),
                BoxPlacement::new(l / 2.0, -w / 2.0),
                BoxPlacement::new(-l / 2.0, w / 2.0),
                BoxPlacement::new(l / 2.0, w / 2.0),
            ],
            PaperObject::Plus => vec![
                BoxPlacement::new(0.0, 0.0),
                BoxPlacement::new(-l, 0.0),
                BoxPlacement::new(l, 0.0),
                BoxPlacement::turned(0.0, (w + l) / 2.0),
                BoxPlacement::turned(0.0, -(w + l) / 2.0),
            ],
            PaperObject::T => vec![
                BoxPlacement::new(-l, 0.0),
                BoxPlacement::new(0.0, 0.0),
                BoxPlacement::new(l, 0.0),
                BoxPlacement::turned(0.0, -(w + l) / 2.0),
                BoxPlacement::turned(0.0, -(w + 3.0 * l) / 2.0),
            ],
            PaperObject::L => vec![
                BoxPlacement::new(l / 2.0, w / 2.0),
                BoxPlacement::new(3.0 * l / 2.0, w / 2.0),
                BoxPlacement::turned(w / 2.0, w + l / 2.0),
            ],
        }
    }
}

/// Outline of the union of the boxes as a counter-clockwise polygon (collinear vertices merged).
pub fn outline(boxes: &[BoxPlacement]) -> Result<Polygon, LayoutError> {
    if boxes.is_empty() {
        return Err(LayoutError::Empty);
    }
    let mut rects = Vec::with_capacity(boxes.len());
    for (i, b) in boxes.iter().enumerate() {
        if !b.x.is_finite() || !b.y.is_finite() {
            return Err(LayoutError::NonFinite(i));
        }
        let (hx, hy) = b.half_extents();
        rects.push([b.x - hx, b.y - hy, b.x + hx, b.y + hy]);
    }
    const TOL: f64 = 1e-4;
    for i in 0..rects.len() {
        for j in (i + 1)..rects.len() {
            let (a, b) = (rects[i], rects[j]);
            let ox = a[2].min(b[2]) - a[0].max(b[0]);
            let oy = a[3].min(b[3]) - a[1].max(b[1]);
            if ox > TOL && oy > TOL {
                return Err(LayoutError::Overlap(i, j));
            }
        }
    }
    // Cell grid over all distinct box coordinates; a cell is filled when a box covers its centre.
    let coords = |k: [usize; 2]| {
        let mut c: Vec<f64> = rects.iter().flat_map(|r| [r[k[0]], r[k[1]]]).collect();
        c.sort_by(f64::total_cmp);
        c.dedup_by(|a, b| (*a - *b).abs() < TOL);
        c
    };
    let xs = coords([0, 2]);
    let ys = coords([1, 3]);
    let (nx, ny) = (xs.len() - 1, ys.len() - 1);
    let mut owner = vec![None; nx * ny];
    for ix in 0..nx {
        for iy in 0..ny {
            let (cx, cy) = ((xs[ix] + xs[ix + 1]) / 2.0, (ys[iy] + ys[iy + 1]) / 2.0);
            owner[ix * ny + iy] = rects
                .iter()
                .position(|r| cx > r[0] && cx < r[2] && cy > r[1] && cy < r[3]);
        }
    }
    let filled = |ix: isize, iy: isize| {
        ix >= 0
            && iy >= 0
            && (ix as usize) < nx
            && (iy as usize) < ny
            && owner[ix as usize * ny + iy as usize].is_some()
    };
    check_connected(&owner, nx, ny, boxes.len())?;
    // Directed boundary edges with the filled cell on the left (counter-clockwise outline).
    let mut edges: Vec<((usize, usize), (usize, usize))> = Vec::new();
    for ix in 0..nx as isize {
        for iy in 0..ny as isize {
            if !filled(ix, iy) {
                continue;
            }
            let (x, y) = (ix as usize, iy as usize);
            if !filled(ix, iy - 1) {
                edges.push(((x, y), (x + 1, y)));
            }
            if !filled(ix + 1, iy) {
                edges.push(((x + 1, y), (x + 1, y + 1)));
            }
            if !filled(ix, iy + 1) {
                edges.push(((x + 1, y + 1), (x, y + 1)));
            }
            if !filled(ix - 1, iy) {
                edges.push(((x, y + 1), (x, y)));
            }
        }
    }
    // Walk the loop. A grid vertex with two outgoing edges (boxes touching only at a corner) is
    // not a simple outline; the connectivity check above rules it out.
    let total = edges.len();
    let mut loop_pts = vec![edges[0].0];
    let mut current = edges[0].1;
    let mut used = 1;
    while current != loop_pts[0] {
        let next = edges
            .iter()
            .find(|e| e.0 == current)
            .ok_or(LayoutError::Hole)?;
        loop_pts.push(current);
        current = next.1;
        used += 1;
        if used > total {
            return Err(LayoutError::Hole);
        }
    }
    if used != total {
        return Err(LayoutError::Hole);
    }
    // Drop collinear vertices.
    let n = loop_pts.len();
    let pts: Vec<Vec2> = (0..n)
        .filter(|&i| {
            let (p, c, q) = (
                loop_pts[(i + n - 1) % n],
                loop_pts[i],
                loop_pts[(i + 1) % n],
            );
            !((p.0 == c.0 && c.0 == q.0) || (p.1 == c.1 && c.1 == q.1))
        })
        .map(|i| Vec2::new(xs[loop_pts[i].0], ys[loop_pts[i].1]))
        .collect();
    Ok(Polygon::new(pts)?)
}

fn check_connected(
    owner: &[Option<usize>],
    nx: usize,
    ny: usize,
    boxes: usize,
) -> Result<(), LayoutError> {
    let start = owner
        .iter()
        .position(|o| o.is_some())
        .ok_or(LayoutError::Empty)?;
    let mut seen = vec![false; owner.len()];
    let mut stack = vec![start];
    seen[start] = true;
    while let Some(k) = stack.pop() {
        let (ix, iy) = (k / ny, k % ny);
        let mut push = |jx: usize, jy: usize| {
            let j = jx * ny + jy;
            if owner[j].is_some() && !seen[j] {
                seen[j] = true;
                stack.push(j);
            }
        };
        if ix > 0 {
            push(ix - 1, iy);
        }
        if ix + 1 < nx {
            push(ix + 1, iy);
        }
        if iy > 0 {
            push(ix, iy - 1);
        }
        if iy + 1 < ny {
            push(ix, iy + 1);
        }
    }
    for b in 0..boxes {
        let reached = owner.iter().zip(&seen).any(|(o, s)| *o == Some(b) && *s);
        if !reached {
            return Err(LayoutError::Disconnected(b));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_objects_have_expected_outlines() {
        // Boxes, vertices, and the outer size the doc comments state (m).
        let cases = [
            (PaperObject::Rectangle, 4, 4, (0.56, 0.32)),
            (PaperObject::Plus, 5, 12, (0.84, 0.72)),
            (PaperObject::T, 5, 8, (0.84, 0.72)),
            (PaperObject::L, 3, 6, (0.56, 0.44)),
        ];
        for (obj, boxes, vertices, (width, height)) in cases {
            let p = outline(&obj.layout()).unwrap();
            assert_eq!(p.len(), vertices, "{obj:?}");
            let expected_area = boxes as f64 * BOX_LENGTH * BOX_WIDTH;
            assert!((p.area() - expected_area).abs() < 1e-12, "{obj:?}");
            let (lo, hi) = p.bounds();
            let size = hi - lo;
            assert!((size.x - width).abs() < 1e-12, "{obj:?}: {size:?}");
            assert!((size.y - height).abs() < 1e-12, "{obj:?}: {size:?}");
        }
    }

    #[test]
    fn bad_layouts_are_reported() {
        assert_eq!(outline(&[]), Err(LayoutError::Empty));
        let overlap = [BoxPlacement::new(0.0, 0.0), BoxPlacement::new(0.1, 0.0)];
        assert_eq!(outline(&overlap), Err(LayoutError::Overlap(0, 1)));
        let apart = [BoxPlacement::new(0.0, 0.0), BoxPlacement::new(1.0, 0.0)];
        assert_eq!(outline(&apart), Err(LayoutError::Disconnected(1)));
        let l = BOX_LENGTH;
        let w = BOX_WIDTH;
        // Ring of boxes around a hole.
        let ring = [
            BoxPlacement::new(0.0, 0.0),
            BoxPlacement::new(l, 0.0),
            BoxPlacement::new(2.0 * l, 0.0),
            BoxPlacement::new(0.0, 2.0 * w),
            BoxPlacement::new(l, 2.0 * w),
            BoxPlacement::new(2.0 * l, 2.0 * w),
            BoxPlacement::new(0.0, w),
            BoxPlacement::new(2.0 * l, w),
        ];
        assert_eq!(outline(&ring), Err(LayoutError::Hole));
    }
}
