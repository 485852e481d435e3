//! Mecanum kinematics of the simulated robots.
//!
//! The sim keeps its own copy (it must not depend on `control`); both follow the contract in
//! `hal::motors`: wheel order `[FL, FR, RL, RR]`, robot x forward (the sensor axis), y left,
//! positive wheel speed drives the robot towards +x, rollers in an "X" seen from above. With wheel
//! radius `r`, half wheel-base `lx`, half track `ly`, `L = lx + ly`:
//!
//! ```text
//! inverse:  ω_fl = (v_x − v_y − L ω)/r   ω_fr = (v_x + v_y + L ω)/r
//!           ω_rl = (v_x + v_y − L ω)/r   ω_rr = (v_x − v_y + L ω)/r
//! forward:  v_x = r/4 ( ω_fl + ω_fr + ω_rl + ω_rr)
//!           v_y = r/4 (−ω_fl + ω_fr + ω_rl − ω_rr)
//!           ω   = r/(4L) (−ω_fl + ω_fr − ω_rl + ω_rr)
//! ```

/// Wheel geometry of one Mecanum robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MecanumGeometry {
    /// Wheel radius, m.
    pub wheel_radius: f64,
    /// Half wheel-base (along x), m.
    pub half_wheelbase: f64,
    /// Half track (along y), m.
    pub half_track: f64,
}

impl MecanumGeometry {
    /// Body twist `[v_x, v_y, ω]` in the robot frame (m/s, m/s, rad/s) from wheel speeds (rad/s).
    #[inline]
    pub fn forward(&self, w: [f64; 4]) -> [f64; 3] {
        let r = self.wheel_radius;
        let l = self.half_wheelbase + self.half_track;
        [
            r / 4.0 * (w[0] + w[1] + w[2] + w[3]),
            r / 4.0 * (-w[0] + w[1] + w[2] - w[3]),
            r / (4.0 * l) * (-w[0] + w[1] - w[2] + w[3]),
        ]
    }

    /// Wheel speeds (rad/s) that produce the body twist `[v_x, v_y, ω]` in the robot frame.
    #[inline]
    pub fn inverse(&self, twist: [f64; 3]) -> [f64; 4] {
        let r = self.wheel_radius;
        let l = self.half_wheelbase + self.half_track;
        let [vx, vy, om] = twist;
        [
            (vx - vy - l * om) / r,
            (vx + vy + l * om) / r,
            (vx + vy - l * om) / r,
            (vx - vy + l * om) / r,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const G: MecanumGeometry = MecanumGeometry {
        wheel_radius: 0.03,
        half_wheelbase: 0.07,
        half_track: 0.09,
    };

    proptest! {
        #[test]
        fn forward_inverts_inverse(vx in -1.0..1.0f64, vy in -1.0..1.0f64, om in -3.0..3.0f64) {
            let t = G.forward(G.inverse([vx, vy, om]));
            prop_assert!((t[0] - vx).abs() < 1e-12 && (t[1] - vy).abs() < 1e-12 && (t[2] - om).abs() < 1e-12);
        }
    }

    #[test]
    fn pure_motions_have_the_documented_wheel_signs() {
        // Forward: all wheels positive. Left: FL and RR backwards. CCW turn: left side backwards.
        assert!(G.inverse([0.1, 0.0, 0.0]).iter().all(|&w| w > 0.0));
        let left = G.inverse([0.0, 0.1, 0.0]);
        assert!(left[0] < 0.0 && left[1] > 0.0 && left[2] > 0.0 && left[3] < 0.0);
        let ccw = G.inverse([0.0, 0.0, 1.0]);
        assert!(ccw[0] < 0.0 && ccw[1] > 0.0 && ccw[2] < 0.0 && ccw[3] > 0.0);
    }
}
