//! One axis of a constant-velocity Kalman filter, written out in scalars (no allocation, no
//! matrix library): state `[p, v]`, white-noise acceleration of intensity `q`, position
//! measurements of variance `r`. Variable time steps come for free, which is what makes dropouts
//! harmless: the covariance simply grows over the gap.

use geometry::wrap_angle;

/// State and covariance of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CvAxis {
    /// Position (m or rad).
    pub p: f64,
    /// Velocity (m/s or rad/s).
    pub v: f64,
    /// Covariance `[[p00, p01], [p01, p11]]`.
    pub p00: f64,
    /// Cross covariance.
    pub p01: f64,
    /// Velocity variance.
    pub p11: f64,
    /// True for an angle: innovations and the state are wrapped to (−π, π].
    pub angular: bool,
}

impl CvAxis {
    /// Starts at a measured position with zero velocity.
    pub fn init(z: f64, r: f64, v_var: f64, angular: bool) -> Self {
        Self {
            p: z,
            v: 0.0,
            p00: r,
            p01: 0.0,
            p11: v_var,
            angular,
        }
    }

    /// Propagates by `dt` s (≥ 0) with acceleration intensity `q`.
    pub fn predict(&mut self, dt: f64, q: f64) {
        let dt2 = dt * dt;
        self.p += self.v * dt;
        if self.angular {
            self.p = wrap_angle(self.p);
        }
        self.p00 += 2.0 * dt * self.p01 + dt2 * self.p11 + q * dt2 * dt / 3.0;
        self.p01 += dt * self.p11 + q * dt2 / 2.0;
        self.p11 += q * dt;
    }

    /// Innovation and its variance for a measurement `z` of variance `r`.
    pub fn innovation(&self, z: f64, r: f64) -> (f64, f64) {
        let y = z - self.p;
        let y = if self.angular { wrap_angle(y) } else { y };
        (y, self.p00 + r)
    }

    /// Measurement update with innovation `y` of variance `s` (from [`CvAxis::innovation`]).
    pub fn correct(&mut self, y: f64, s: f64) {
        let k0 = self.p00 / s;
        let k1 = self.p01 / s;
        self.p += k0 * y;
        if self.angular {
            self.p = wrap_angle(self.p);
        }
        self.v += k1 * y;
        let (p00, p01) = (self.p00, self.p01);
        self.p00 = (1.0 - k0) * p00;
        self.p01 = (1.0 - k0) * p01;
        self.p11 -= k1 * p01;
    }

    /// Position extrapolated by `dt` s (no covariance change).
    pub fn position_after(&self, dt: f64) -> f64 {
        let p = self.p + self.v * dt;
        if self.angular { wrap_angle(p) } else { p }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_steady_state_matches_riccati_fixed_point() {
        // Iterate the filter's covariance recursion and compare with one more iteration: at the
        // fixed point the prior variance satisfies P⁻ = F P⁺ Fᵀ + Q.
        let (dt, q, r) = (0.02, 0.1, 1e-6);
        let mut a = CvAxis::init(0.0, r, 1.0, false);
        for _ in 0..5000 {
            a.predict(dt, q);
            let (y, s) = a.innovation(0.0, r);
            a.correct(y, s);
        }
        let before = a;
        a.predict(dt, q);
        let (_, s) = a.innovation(0.0, r);
        a.correct(0.0, s);
        assert!((a.p00 - before.p00).abs() < 1e-15 && (a.p11 - before.p11).abs() < 1e-12);
        // Posterior position variance below the measurement variance.
        assert!(a.p00 < r);
    }
}
