//! Leaving a point inside an obstacle or its grown margin: a robot touching the object, standing
//! in a cavity or pressed against a teammate is never a dead end for the planner. It first
//! climbs the clearance field (the signed distance to the nearest obstacle, minus the margins)
//! by steepest ascent until its grid cell is free, and the plan continues from there.
//!
//! The clearance is 1-Lipschitz and a `min` of smooth terms, so its gradient is undefined where
//! two terms meet (a concave corner, the middle of a gap). The ascent therefore takes the best
//! of [`DIRECTIONS`] equally spaced unit steps rather than a finite-difference gradient: at a
//! corner that is the bisector, where a gradient would zig-zag. Where no direction increases
//! the clearance (a ridge still inside the margin, e.g. a slot narrower than the robot) the
//! robot drives straight to the nearest free cell: the least distance inside the margin there is.

use crate::grid::{NavConfig, NavError, Obstacles, OccupancyGrid, cell_centre};
use geometry::Vec2;

/// Directions tried per ascent step.
pub const DIRECTIONS: usize = 32;

/// The clearance at which a point's own grid cell is free and reachable from it in a straight
/// line: the cell centre lies within half a cell diagonal, where the grid wants half a cell
/// diagonal of clearance, m.
pub fn attachable_clearance(config: &NavConfig) -> f64 {
    config.resolution * std::f64::consts::SQRT_2
}

/// The way out from `from`: a polyline starting at `from` whose clearance grows at every vertex
/// and whose last vertex has [`attachable_clearance`] (only `from` itself when it already has) or,
/// where the ascent meets a ridge inside the margin, is the centre of the nearest free grid cell
/// (clearance at least half a cell diagonal, the grid's own rule).
///
/// Errors: a non-finite `from`, or no free cell anywhere in the grid.
pub fn escape_path(
    config: &NavConfig,
    obstacles: &Obstacles,
    grid: &OccupancyGrid,
    from: Vec2,
) -> Result<Vec<Vec2>, NavError> {
    if !(from.x.is_finite() && from.y.is_finite()) {
        return Err(NavError::NonFinite {
            what: "start",
            x: from.x,
            y: from.y,
        });
    }
    let target = attachable_clearance(config);
    let step = 0.5 * config.resolution;
    let diagonal =
        (config.lab_max[0] - config.lab_min[0]).hypot(config.lab_max[1] - config.lab_min[1]);
    // Each step gains at least a thousandth of its length, and clearance cannot exceed the
    // lab's size: the bound is never the reason to stop on a real layout.
    let max_steps = ((diagonal + 1.0) / (1e-3 * step)).ceil() as usize;
    let mut way = vec![from];
    let mut here = from;
    let mut c = obstacles.clearance(config, here);
    for _ in 0..max_steps {
        if c >= target {
            return Ok(way);
        }
        let best = (0..DIRECTIONS)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / DIRECTIONS as f64;
                let p = here + Vec2::new(a.cos(), a.sin()) * step;
                (obstacles.clearance(config, p), p)
            })
            // First of equals wins: the ascent is a deterministic function of the layout.
            .fold(None::<(f64, Vec2)>, |best, (cp, p)| match best {
                Some((cb, _)) if cb >= cp || cp.is_nan() => best,
                _ => Some((cp, p)),
            });
        match best {
            Some((cp, p)) if cp > c + 1e-3 * step => {
                here = p;
                c = cp;
                way.push(p);
            }
            _ => break,
        }
    }
    if c >= target {
        return Ok(way);
    }
    way.push(
        nearest_free_cell(config, grid, here).ok_or(NavError::NoFreeCell {
            x: from.x,
            y: from.y,
        })?,
    );
    Ok(way)
}

/// Centre of the free cell nearest to `p` (ties: lowest index), searched ring by ring.
fn nearest_free_cell(config: &NavConfig, grid: &OccupancyGrid, p: Vec2) -> Option<Vec2> {
    let (nx, ny) = grid.size();
    let res = config.resolution;
    let cx = ((p.x - config.lab_min[0]) / res).floor() as isize;
    let cy = ((p.y - config.lab_min[1]) / res).floor() as isize;
    let max_ring = nx.max(ny) as isize + cx.abs().max(cy.abs());
    let mut best: Option<(f64, Vec2)> = None;
    for ring in 0..=max_ring {
        // A cell on ring k is at least (k - 1) cells away: once that exceeds the best, stop.
        if let Some((d, _)) = best
            && (ring as f64 - 1.0) * res > d
        {
            break;
        }
        for iy in (cy - ring)..=(cy + ring) {
            for ix in (cx - ring)..=(cx + ring) {
                let on_ring = (ix - cx).abs() == ring || (iy - cy).abs() == ring;
                if !on_ring || ix < 0 || iy < 0 || grid.is_blocked(ix as usize, iy as usize) {
                    continue;
                }
                let c = cell_centre(config, ix as usize, iy as usize);
                let d = (c - p).norm();
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, c));
                }
            }
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::{Polygon, Pose2};

    fn lab() -> NavConfig {
        NavConfig::default()
    }

    #[test]
    fn a_free_point_stays_where_it_is() {
        let cfg = lab();
        let obs = Obstacles::new(None, Pose2::identity(), &[]).unwrap();
        let grid = OccupancyGrid::build(&cfg, &obs).unwrap();
        let p = Vec2::new(2.0, 1.5);
        assert_eq!(escape_path(&cfg, &obs, &grid, p).unwrap(), vec![p]);
    }

    /// Touching a square's right edge: the way out runs along +x (the edge's normal) and ends
    /// at the attachable clearance, each vertex clearer than the one before.
    #[test]
    fn touching_an_edge_leaves_along_its_normal() {
        let cfg = lab();
        let square = Polygon::rectangle(0.6, 0.6).unwrap();
        let obs = Obstacles::new(Some(&square), Pose2::new(2.0, 1.5, 0.0), &[]).unwrap();
        let grid = OccupancyGrid::build(&cfg, &obs).unwrap();
        let from = Vec2::new(2.3 + cfg.robot_radius + 0.0005, 1.5);
        let way = escape_path(&cfg, &obs, &grid, from).unwrap();
        let last = *way.last().unwrap();
        assert!(obs.clearance(&cfg, last) >= attachable_clearance(&cfg));
        assert!((last.y - 1.5).abs() < 1e-9, "{last:?}");
        assert!(last.x > from.x);
        for w in way.windows(2) {
            assert!(obs.clearance(&cfg, w[1]) > obs.clearance(&cfg, w[0]));
        }
        // Deeper than the margin (centre inside the object itself) works the same way.
        let inside = Vec2::new(2.25, 1.5);
        let way = escape_path(&cfg, &obs, &grid, inside).unwrap();
        assert!(obs.clearance(&cfg, *way.last().unwrap()) >= attachable_clearance(&cfg));
    }

    /// Inside a ring of teammates too tight to stand in, every direction lowers the clearance
    /// (the centre is a maximum below zero): the way out is the straight run to the nearest free
    /// cell, outside the ring.
    #[test]
    fn a_maximum_inside_the_margin_ends_at_the_nearest_free_cell() {
        let cfg = lab();
        let centre = Vec2::new(2.0, 1.5);
        let ring: Vec<Vec2> = (0..6)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 6.0;
                centre + Vec2::new(a.cos(), a.sin()) * 0.28
            })
            .collect();
        let obs = Obstacles::new(None, Pose2::identity(), &ring).unwrap();
        assert!(obs.clearance(&cfg, centre) < 0.0);
        let grid = OccupancyGrid::build(&cfg, &obs).unwrap();
        let way = escape_path(&cfg, &obs, &grid, centre).unwrap();
        assert_eq!(way.len(), 2, "{way:?}");
        let last = way[1];
        assert!(obs.clearance(&cfg, last) >= cfg.resolution * std::f64::consts::FRAC_1_SQRT_2);
        // Nearest: no free cell centre is closer (brute force over the grid).
        let (nx, ny) = grid.size();
        let nearest = (0..ny)
            .flat_map(|iy| (0..nx).map(move |ix| (ix, iy)))
            .filter(|&(ix, iy)| !grid.is_blocked(ix, iy))
            .map(|(ix, iy)| (cell_centre(&cfg, ix, iy) - centre).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(((last - centre).norm() - nearest).abs() < 1e-12);
        // A lab with no free cell at all is an error, not a hang.
        let wall = Polygon::rectangle(10.0, 10.0).unwrap();
        let full = Obstacles::new(Some(&wall), Pose2::new(2.0, 1.5, 0.0), &[]).unwrap();
        let grid = OccupancyGrid::build(&cfg, &full).unwrap();
        assert!(matches!(
            escape_path(&cfg, &full, &grid, Vec2::new(2.0, 1.5)),
            Err(NavError::NoFreeCell { .. })
        ));
    }
}
