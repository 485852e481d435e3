//! A rigid body's 3-D pose in Motive's axes as a planar pose in the scenario's world: the
//! ground-plane position and the heading of the body's x axis, refused when the quaternion is
//! not a rotation or the body is tilted so far that its heading means nothing.

use crate::config::UpAxis;
use crate::natnet::RigidBody;
use geometry::Pose2;
use thiserror::Error;

/// Why a body's pose is not used.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum BodyFault {
    /// NaN or infinite position or orientation.
    #[error("non-finite pose")]
    NotFinite,
    /// The quaternion's norm is off 1 by more than 1 %.
    #[error("quaternion of norm {0} is not a rotation")]
    NotRotation(f64),
    /// Tilted beyond the configured limit.
    #[error("tilted {0:.1} deg from level")]
    Tilted(f64),
}

/// The body's planar pose in Motive's ground frame (x, y in the ground plane, right-handed
/// with the up axis; θ the heading of the body's x axis), or why not. `min_cos_tilt` is the
/// cosine of the largest tilt accepted.
pub fn ground_pose(b: &RigidBody, up: UpAxis, min_cos_tilt: f64) -> Result<Pose2, BodyFault> {
    let p = b.position.map(f64::from);
    let q = b.orientation.map(f64::from);
    if !p.iter().chain(q.iter()).all(|x| x.is_finite()) {
        return Err(BodyFault::NotFinite);
    }
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (n - 1.0).abs() > 0.01 {
        return Err(BodyFault::NotRotation(n));
    }
    let [x, y, z, w] = q.map(|c| c / n);
    // Columns of the rotation matrix: the body's x axis and its up axis in Motive's frame.
    let ex = [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    ];
    let (cos_tilt, heading, pos) = match up {
        UpAxis::Z => (1.0 - 2.0 * (x * x + y * y), (ex[0], ex[1]), (p[0], p[1])),
        // Ground x = Motive x, ground y = −Motive z: right-handed about +y (up).
        UpAxis::Y => (1.0 - 2.0 * (x * x + z * z), (ex[0], -ex[2]), (p[0], -p[2])),
    };
    if cos_tilt < min_cos_tilt {
        return Err(BodyFault::Tilted(
            cos_tilt.clamp(-1.0, 1.0).acos().to_degrees(),
        ));
    }
    Ok(Pose2::new(pos.0, pos.1, heading.1.atan2(heading.0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::axis_quaternion;

    fn body(position: [f32; 3], orientation: [f32; 4]) -> RigidBody {
        RigidBody {
            id: 1,
            position,
            orientation,
            mean_error: 0.0,
            tracked: true,
        }
    }

    #[test]
    fn heading_about_the_up_axis() {
        let cos20 = 20f64.to_radians().cos();
        for a in [-3.0, -1.0, 0.0, 0.5, 2.0, 3.1] {
            let z = ground_pose(
                &body([1.0, 2.0, 0.3], axis_quaternion(2, a)),
                UpAxis::Z,
                cos20,
            )
            .unwrap();
            assert!((z.x - 1.0).abs() < 1e-6 && (z.y - 2.0).abs() < 1e-6);
            assert!(geometry::wrap_angle(z.theta - a).abs() < 1e-6, "{a}: {z:?}");
            // Y up: a positive turn about +y takes x towards −z, i.e. towards ground +y.
            let y = ground_pose(
                &body([1.0, 0.3, -2.0], axis_quaternion(1, a)),
                UpAxis::Y,
                cos20,
            )
            .unwrap();
            assert!(
                (y.x - 1.0).abs() < 1e-6 && (y.y - 2.0).abs() < 1e-6,
                "{y:?}"
            );
            assert!(geometry::wrap_angle(y.theta - a).abs() < 1e-6, "{a}: {y:?}");
        }
    }

    #[test]
    fn faults() {
        let c = 20f64.to_radians().cos();
        assert_eq!(
            ground_pose(
                &body([f32::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
                UpAxis::Z,
                c
            ),
            Err(BodyFault::NotFinite)
        );
        assert!(matches!(
            ground_pose(&body([0.0; 3], [0.0, 0.0, 0.0, 0.5]), UpAxis::Z, c),
            Err(BodyFault::NotRotation(_))
        ));
        // 30° about x tilts a body whichever axis is up (x lies in both ground planes).
        for up in [UpAxis::Z, UpAxis::Y] {
            let e = ground_pose(
                &body([0.0; 3], axis_quaternion(0, std::f64::consts::FRAC_PI_6)),
                up,
                c,
            );
            assert!(
                matches!(e, Err(BodyFault::Tilted(t)) if (t - 30.0).abs() < 0.01),
                "{e:?}"
            );
        }
        // 10° is accepted.
        assert!(ground_pose(&body([0.0; 3], axis_quaternion(0, 0.1745)), UpAxis::Z, c).is_ok());
    }
}
