//! Whether a body left on the floor is in the way of the object's remaining path: a robot that
//! left the team stays where it stopped, braked, and the team can push the object along its path
//! only if the object, swept along the rest of it, never overlaps that robot's disc. Pure, so the
//! organizer's verdict is the same in every process.

use estimation::Path;
use geometry::{Polygon, Vec2};

/// Spacing of the object poses tested along the path (arc parameter, m).
pub const SWEEP_STEP_M: f64 = 0.005;

/// A body in the way: which, and where along the path (fraction of its length) the object
/// would first overlap it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstruction {
    /// The body's index (the robot's).
    pub body: usize,
    /// Fraction of the path's length at which the object reaches it.
    pub progress: f64,
}

/// The first body of `bodies` (index, centre in W) whose disc of `radius` the object (`shape`,
/// body frame) overlaps when placed at the path's poses from `from_progress` (fraction of the
/// length) to the end, tested every [`SWEEP_STEP_M`]. A body that does not overlap the object
/// anywhere ahead is no obstruction, however close. A NaN progress tests the whole path; a
/// non-finite centre or radius counts as in the way at once (nothing unknown is assumed clear).
pub fn first_obstruction(
    path: &Path,
    shape: &Polygon,
    radius: f64,
    from_progress: f64,
    bodies: &[(usize, Vec2)],
) -> Option<Obstruction> {
    let length = path.length();
    let from = if from_progress.is_finite() {
        from_progress.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if let Some(&(body, _)) = bodies
        .iter()
        .find(|(_, c)| !(c.x.is_finite() && c.y.is_finite() && radius.is_finite()))
    {
        return Some(Obstruction {
            body,
            progress: from,
        });
    }
    let steps = ((1.0 - from) * length / SWEEP_STEP_M).ceil().max(0.0) as usize;
    (0..=steps).find_map(|k| {
        let s = (from * length + k as f64 * SWEEP_STEP_M).min(length);
        let pose = path.pose_at(s);
        bodies.iter().find_map(|&(body, c)| {
            let d = shape.signed_distance(pose.inverse_transform_point(c));
            (d < radius).then_some(Obstruction {
                body,
                progress: if length > 0.0 { s / length } else { 1.0 },
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Pose2;

    /// A 0.4 × 0.2 m box pushed 1 m along +x.
    fn straight() -> (Path, Polygon) {
        let path = Path::new(
            vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.0, 0.0, 0.0)],
            0.2,
        )
        .unwrap();
        (path, Polygon::rectangle(0.4, 0.2).unwrap())
    }

    #[test]
    fn a_body_ahead_is_reached_where_the_box_front_meets_its_disc() {
        let (path, shape) = straight();
        // Disc of 0.1 m at x = 0.8: the front (x + 0.2) touches it at x = 0.5.
        let o = first_obstruction(&path, &shape, 0.1, 0.0, &[(3, Vec2::new(0.8, 0.0))]).unwrap();
        assert_eq!(o.body, 3);
        assert!((o.progress - 0.5).abs() <= SWEEP_STEP_M + 1e-9, "{o:?}");
        // Already past half way from 0.6 on: reached at once.
        let o = first_obstruction(&path, &shape, 0.1, 0.6, &[(3, Vec2::new(0.8, 0.0))]).unwrap();
        assert!((o.progress - 0.6).abs() < 1e-9);
    }

    #[test]
    fn bodies_behind_or_beside_the_swept_band_are_clear() {
        let (path, shape) = straight();
        // Behind the start (the box moves away), and 1 mm outside the band's side.
        let behind = (0, Vec2::new(-0.31, 0.0));
        let beside = (1, Vec2::new(0.5, 0.1 + 0.1 + 0.001));
        assert_eq!(
            first_obstruction(&path, &shape, 0.1, 0.0, &[behind, beside]),
            None
        );
        // 1 mm inside the band's side is in the way.
        let inside = (2, Vec2::new(0.5, 0.1 + 0.1 - 0.001));
        assert_eq!(
            first_obstruction(&path, &shape, 0.1, 0.0, &[inside]).map(|o| o.body),
            Some(2)
        );
    }

    #[test]
    fn an_unknown_place_is_never_assumed_clear() {
        let (path, shape) = straight();
        let o = first_obstruction(&path, &shape, 0.1, 0.25, &[(4, Vec2::new(f64::NAN, 0.0))]);
        assert_eq!(
            o,
            Some(Obstruction {
                body: 4,
                progress: 0.25
            })
        );
        assert!(first_obstruction(&path, &shape, f64::NAN, 0.0, &[(1, Vec2::zeros())]).is_some());
    }
}
