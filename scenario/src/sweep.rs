//! The object swept along its path: every vertex of the footprint at every pose the path passes
//! through, not only the centroid at the given poses, must stay inside the lab.
//!
//! The path is followed as the control logic interpolates it (estimation::Path): position
//! linearly, orientation the short way (`wrap`). Since the lab is convex, a vertex that is inside
//! at two instants of pure translation is inside in between; rotation bends its track, so each
//! segment is sampled at least every [`MAX_TURN_STEP`] of turn, where the track leaves its chord
//! by at most `R (1 − cos(step/2))` (under 0.04 mm for a 1 m object).

use crate::Lab;
use geometry::{Polygon, Pose2, Vec2, wrap_angle};

/// Largest turn between two checked poses of a segment, rad (1°).
pub const MAX_TURN_STEP: f64 = std::f64::consts::PI / 180.0;

/// Where the swept object first crosses a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breach {
    /// Path segment (from pose `segment` to `segment + 1`); for a one-pose path, pose 0.
    pub segment: usize,
    /// Vertex of the footprint (object frame order).
    pub vertex: usize,
    /// Where that vertex is then, world frame, m.
    pub at: Vec2,
}

/// The first place where the object `shape` (object frame), carried along `path`, leaves `lab`;
/// `None` when it stays inside all the way.
pub fn first_breach(lab: &Lab, shape: &Polygon, path: &[Pose2]) -> Option<Breach> {
    let outside = |segment: usize, pose: Pose2| {
        shape.vertices().iter().enumerate().find_map(|(vertex, v)| {
            let at = pose.transform_point(*v);
            (!lab.contains(at, 0.0)).then_some(Breach {
                segment,
                vertex,
                at,
            })
        })
    };
    if let [only] = path {
        return outside(0, *only);
    }
    for (segment, w) in path.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let turn = wrap_angle(b.theta - a.theta);
        let steps = ((turn.abs() / MAX_TURN_STEP).ceil() as usize).max(1);
        for k in 0..=steps {
            let u = k as f64 / steps as f64;
            let pose = Pose2::new(
                a.x + u * (b.x - a.x),
                a.y + u * (b.y - a.y),
                a.theta + u * turn,
            );
            if let Some(breach) = outside(segment, pose) {
                return Some(breach);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_2;

    fn lab(w: f64, h: f64) -> Lab {
        Lab {
            min: [-w / 2.0, -h / 2.0],
            max: [w / 2.0, h / 2.0],
        }
    }

    #[test]
    fn an_object_larger_than_the_lab_is_caught_at_its_first_pose() {
        let shape = Polygon::rectangle(5.0, 0.3).unwrap();
        let path = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.1, 0.0, 0.0)];
        let b = first_breach(&lab(4.0, 3.0), &shape, &path).unwrap();
        assert_eq!(b.segment, 0);
        assert!(b.at.x.abs() > 2.0);
    }

    #[test]
    fn the_centroid_inside_is_not_enough() {
        // The centroid ends 0.1 m from the right wall; the object's half length is 0.28 m.
        let shape = Polygon::rectangle(0.56, 0.32).unwrap();
        let path = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.9, 0.0, 0.0)];
        let b = first_breach(&lab(4.0, 3.0), &shape, &path).unwrap();
        assert!(b.at.x > 2.0, "{b:?}");
    }

    #[test]
    fn a_turn_in_place_sweeps_the_corners_between_the_poses() {
        // A 2.3 m bar in a 2.2 m square lab: at ±30° it fits (its ends reach x ≈ 1.02 m),
        // but turning from −30° to +30° passes 0°, where it is longer than the lab is wide.
        let shape = Polygon::rectangle(2.3, 0.1).unwrap();
        let l = lab(2.2, 2.2);
        let a = Pose2::new(0.0, 0.0, -FRAC_PI_2 / 3.0);
        let b = Pose2::new(0.0, 0.0, FRAC_PI_2 / 3.0);
        assert!(first_breach(&l, &shape, &[a]).is_none());
        assert!(first_breach(&l, &shape, &[b]).is_none());
        assert!(first_breach(&l, &shape, &[a, b]).is_some());
    }

    #[test]
    fn the_builtin_scenarios_stay_inside() {
        for (name, _) in crate::builtin::BUILTIN {
            let s = crate::builtin::builtin(name).unwrap();
            let o = s.object().unwrap();
            assert!(first_breach(&s.lab, &o.shape, &s.path_poses().unwrap()).is_none());
        }
    }

    proptest! {
        /// Against a brute-force truth: sampling every segment 2000 times finds a breach
        /// exactly when `first_breach` does (up to the chord error of a 1° step).
        #[test]
        fn agrees_with_dense_sampling(
            x0 in -1.5..1.5f64, y0 in -1.0..1.0f64, t0 in -3.0..3.0f64,
            x1 in -1.5..1.5f64, y1 in -1.0..1.0f64, t1 in -3.0..3.0f64,
            w in 0.2..1.2f64, h in 0.1..0.6f64,
        ) {
            let shape = Polygon::rectangle(w, h).unwrap();
            let l = lab(4.0, 3.0);
            let (a, b) = (Pose2::new(x0, y0, t0), Pose2::new(x1, y1, t1));
            let turn = wrap_angle(t1 - t0);
            let mut worst = f64::INFINITY; // least wall clearance of any vertex, m
            for k in 0..=2000 {
                let u = k as f64 / 2000.0;
                let p = Pose2::new(x0 + u * (x1 - x0), y0 + u * (y1 - y0), t0 + u * turn);
                for v in shape.vertices() {
                    let q = p.transform_point(*v);
                    worst = worst
                        .min(q.x - l.min[0]).min(l.max[0] - q.x)
                        .min(q.y - l.min[1]).min(l.max[1] - q.y);
                }
            }
            let found = first_breach(&l, &shape, &[a, b]).is_some();
            // A tolerance band around the wall, where either answer is right.
            prop_assume!(worst.abs() > 1e-3);
            prop_assert_eq!(found, worst < 0.0);
        }
    }
}
