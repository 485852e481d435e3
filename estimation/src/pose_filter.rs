//! Pose and velocity of one rigid body (robot or object) from the 50 Hz tracking feed.
//!
//! Three independent constant-velocity Kalman axes (x, y, θ; θ wrapped). Measurements are applied
//! at their *measurement* stamp, and estimates are predicted to the time asked for, which removes
//! the tracking latency (10–20 ms) from the estimate. Dropouts are predicted through; the
//! estimate carries its age so safety can decide when it is too old. A gap longer than
//! `reinit_gap_s`, or `max_consecutive_gated` gated measurements in a row, re-initialises the
//! filter at the next measurement (the body evidently moved in a way the model did not follow).

use crate::error::{ConfigError, check};
use crate::kalman::CvAxis;
use geometry::{Pose2, Vec2};
use hal::Time;
use serde::{Deserialize, Serialize};
use std::time::Duration;
use thiserror::Error;

/// Planar velocity of a body in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist2 {
    /// Velocity of the body frame's origin along world x, m/s.
    pub vx: f64,
    /// Velocity of the body frame's origin along world y, m/s.
    pub vy: f64,
    /// Angular velocity, rad/s (counter-clockwise).
    pub omega: f64,
}

impl Twist2 {
    /// Linear velocity of the origin, m/s.
    pub fn linear(&self) -> Vec2 {
        Vec2::new(self.vx, self.vy)
    }

    /// Velocity of a point of the body at offset `r_w` from the origin (world axes): `v + ω × r`.
    pub fn velocity_at(&self, r_w: Vec2) -> Vec2 {
        Vec2::new(self.vx - self.omega * r_w.y, self.vy + self.omega * r_w.x)
    }
}

/// Pose-filter parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseFilterConfig {
    /// Standard deviation of the tracked position, m.
    pub position_noise_m: f64,
    /// Standard deviation of the tracked angle, rad.
    pub angle_noise_rad: f64,
    /// White-noise acceleration intensity of the translation, m²/s³ (larger = follows faster).
    pub accel_intensity: f64,
    /// White-noise angular acceleration intensity, rad²/s³.
    pub angular_accel_intensity: f64,
    /// Prior standard deviation of the speed at initialisation, m/s.
    pub initial_speed_sigma: f64,
    /// Prior standard deviation of the turn rate at initialisation, rad/s.
    pub initial_rate_sigma: f64,
    /// Innovation gate, in standard deviations; 0 disables gating.
    pub gate_sigma: f64,
    /// Gated measurements in a row after which the filter re-initialises, count.
    pub max_consecutive_gated: u32,
    /// Gap between measurements after which the filter re-initialises, s.
    pub reinit_gap_s: f64,
    /// Longest extrapolation when predicting to a later time, s; beyond it the pose is held.
    pub max_prediction_s: f64,
}

impl Default for PoseFilterConfig {
    fn default() -> Self {
        Self {
            position_noise_m: 0.0005,
            angle_noise_rad: 0.1f64.to_radians(),
            accel_intensity: 0.01,
            angular_accel_intensity: 0.01,
            initial_speed_sigma: 0.5,
            initial_rate_sigma: 1.0,
            gate_sigma: 8.0,
            max_consecutive_gated: 5,
            reinit_gap_s: 0.5,
            max_prediction_s: 0.2,
        }
    }
}

impl PoseFilterConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const C: &str = "PoseFilterConfig";
        let pos = |x: f64| x.is_finite() && x > 0.0;
        check(
            pos(self.position_noise_m),
            C,
            "position_noise_m",
            self.position_noise_m,
            "finite and > 0 m",
        )?;
        check(
            pos(self.angle_noise_rad),
            C,
            "angle_noise_rad",
            self.angle_noise_rad,
            "finite and > 0 rad",
        )?;
        check(
            pos(self.accel_intensity),
            C,
            "accel_intensity",
            self.accel_intensity,
            "finite and > 0 m²/s³",
        )?;
        check(
            pos(self.angular_accel_intensity),
            C,
            "angular_accel_intensity",
            self.angular_accel_intensity,
            "finite and > 0 rad²/s³",
        )?;
        check(
            pos(self.initial_speed_sigma),
            C,
            "initial_speed_sigma",
            self.initial_speed_sigma,
            "finite and > 0 m/s",
        )?;
        check(
            pos(self.initial_rate_sigma),
            C,
            "initial_rate_sigma",
            self.initial_rate_sigma,
            "finite and > 0 rad/s",
        )?;
        check(
            self.gate_sigma == 0.0 || (self.gate_sigma >= 1.0 && self.gate_sigma.is_finite()),
            C,
            "gate_sigma",
            self.gate_sigma,
            "0 (off) or finite and ≥ 1",
        )?;
        check(
            self.max_consecutive_gated >= 1,
            C,
            "max_consecutive_gated",
            self.max_consecutive_gated as f64,
            "≥ 1",
        )?;
        check(
            pos(self.reinit_gap_s),
            C,
            "reinit_gap_s",
            self.reinit_gap_s,
            "finite and > 0 s",
        )?;
        check(
            self.max_prediction_s.is_finite() && self.max_prediction_s >= 0.0,
            C,
            "max_prediction_s",
            self.max_prediction_s,
            "finite and ≥ 0 s",
        )
    }
}

/// Why a pose measurement was not used.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum PoseRejection {
    /// A component was NaN or infinite.
    #[error("pose measurement at {stamp} is not finite")]
    NonFinite {
        /// Measurement stamp.
        stamp: Time,
    },
    /// Not newer than the last applied measurement.
    #[error("pose measurement at {stamp} is not newer than the last one at {last}")]
    OutOfOrder {
        /// Measurement stamp.
        stamp: Time,
        /// Last applied stamp.
        last: Time,
    },
    /// The innovation exceeded the gate (an outlier or a marker swap).
    #[error("pose measurement at {stamp} is {sigma:.1} σ off the prediction")]
    Gated {
        /// Measurement stamp.
        stamp: Time,
        /// Largest per-axis normalised innovation.
        sigma: f64,
    },
}

/// A pose estimate predicted to some time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// Time the estimate is for.
    pub at: Time,
    /// Estimated pose in the world frame.
    pub pose: Pose2,
    /// Estimated velocity in the world frame.
    pub velocity: Twist2,
    /// Stamp of the newest applied measurement.
    pub measured_at: Time,
    /// `at − measured_at` (zero if `at` is earlier): how stale the information is.
    pub age: Duration,
    /// Standard deviations of x, y (m) and θ (rad) at the last measurement.
    pub sigma: [f64; 3],
    /// Standard deviations of vx, vy (m/s) and ω (rad/s) at the last measurement.
    pub sigma_velocity: [f64; 3],
}

/// Constant-velocity Kalman filter over (x, y, θ).
#[derive(Debug, Clone)]
pub struct PoseFilter {
    cfg: PoseFilterConfig,
    axes: Option<[CvAxis; 3]>,
    stamp: Time,
    consecutive_gated: u32,
}

impl PoseFilter {
    /// An uninitialised filter. Errors when the config is invalid.
    pub fn new(cfg: PoseFilterConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            axes: None,
            stamp: Time::ZERO,
            consecutive_gated: 0,
        })
    }

    /// Forgets everything; the next measurement initialises.
    pub fn reset(&mut self) {
        self.axes = None;
        self.consecutive_gated = 0;
    }

    /// True after the first measurement.
    pub fn is_initialized(&self) -> bool {
        self.axes.is_some()
    }

    /// Stamp of the newest applied measurement.
    pub fn last_measurement(&self) -> Option<Time> {
        self.axes.map(|_| self.stamp)
    }

    fn init(&mut self, stamp: Time, z: &Pose2) {
        let c = &self.cfg;
        let rp = c.position_noise_m * c.position_noise_m;
        let ra = c.angle_noise_rad * c.angle_noise_rad;
        let vv = c.initial_speed_sigma * c.initial_speed_sigma;
        let wv = c.initial_rate_sigma * c.initial_rate_sigma;
        self.axes = Some([
            CvAxis::init(z.x, rp, vv, false),
            CvAxis::init(z.y, rp, vv, false),
            CvAxis::init(geometry::wrap_angle(z.theta), ra, wv, true),
        ]);
        self.stamp = stamp;
        self.consecutive_gated = 0;
    }

    /// Applies a measurement taken at `stamp`.
    pub fn update(&mut self, stamp: Time, z: &Pose2) -> Result<(), PoseRejection> {
        if !z.is_finite() {
            return Err(PoseRejection::NonFinite { stamp });
        }
        let Some(mut axes) = self.axes else {
            self.init(stamp, z);
            return Ok(());
        };
        if stamp <= self.stamp {
            return Err(PoseRejection::OutOfOrder {
                stamp,
                last: self.stamp,
            });
        }
        let dt = stamp.secs_since(self.stamp);
        if dt > self.cfg.reinit_gap_s {
            tracing::debug!(gap_s = dt, "pose filter re-initialised after a gap");
            self.init(stamp, z);
            return Ok(());
        }
        let c = &self.cfg;
        let rp = c.position_noise_m * c.position_noise_m;
        let ra = c.angle_noise_rad * c.angle_noise_rad;
        let q = [
            c.accel_intensity,
            c.accel_intensity,
            c.angular_accel_intensity,
        ];
        let r = [rp, rp, ra];
        let zs = [z.x, z.y, z.theta];
        let mut innov = [(0.0, 0.0); 3];
        let mut worst = 0.0f64;
        for k in 0..3 {
            axes[k].predict(dt, q[k]);
            innov[k] = axes[k].innovation(zs[k], r[k]);
            worst = worst.max(innov[k].0.abs() / innov[k].1.sqrt());
        }
        if c.gate_sigma > 0.0 && worst > c.gate_sigma {
            self.consecutive_gated += 1;
            if self.consecutive_gated >= c.max_consecutive_gated {
                tracing::debug!(
                    sigma = worst,
                    "pose filter re-initialised after repeated gating"
                );
                self.init(stamp, z);
                return Ok(());
            }
            return Err(PoseRejection::Gated {
                stamp,
                sigma: worst,
            });
        }
        for k in 0..3 {
            axes[k].correct(innov[k].0, innov[k].1);
        }
        self.axes = Some(axes);
        self.stamp = stamp;
        self.consecutive_gated = 0;
        Ok(())
    }

    /// The estimate predicted to `at` (extrapolation capped at `max_prediction_s`; an `at`
    /// before the last measurement gives the estimate at that measurement). `None` before the
    /// first measurement.
    pub fn estimate(&self, at: Time) -> Option<PoseEstimate> {
        let axes = self.axes?;
        let dt = at
            .secs_since(self.stamp)
            .clamp(0.0, self.cfg.max_prediction_s);
        Some(PoseEstimate {
            at,
            pose: Pose2::new(
                axes[0].position_after(dt),
                axes[1].position_after(dt),
                axes[2].position_after(dt),
            ),
            velocity: Twist2 {
                vx: axes[0].v,
                vy: axes[1].v,
                omega: axes[2].v,
            },
            measured_at: self.stamp,
            age: at.saturating_since(self.stamp),
            sigma: [axes[0].p00.sqrt(), axes[1].p00.sqrt(), axes[2].p00.sqrt()],
            sigma_velocity: [axes[0].p11.sqrt(), axes[1].p11.sqrt(), axes[2].p11.sqrt()],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::f64::consts::PI;

    fn filter() -> PoseFilter {
        PoseFilter::new(PoseFilterConfig::default()).unwrap()
    }

    /// Truth: x = 0.1 + 0.2 t, y = −0.05 t, θ = 0.3 t.
    fn truth(t: f64) -> Pose2 {
        Pose2::new(0.1 + 0.2 * t, -0.05 * t, 0.3 * t)
    }

    #[test]
    fn converges_on_a_constant_velocity_ramp_with_noise_and_latency() {
        let mut f = filter();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let np = Normal::new(0.0, 0.0005).unwrap();
        let na = Normal::new(0.0, 0.1f64.to_radians()).unwrap();
        for k in 0..250 {
            let t = 0.02 * k as f64;
            let p = truth(t);
            let z = Pose2::new(
                p.x + np.sample(&mut rng),
                p.y + np.sample(&mut rng),
                p.theta + na.sample(&mut rng),
            );
            f.update(Time::from_secs_f64(t), &z).unwrap();
        }
        // Ask 15 ms after the last measurement (the tracking latency): prediction removes it.
        let now = 0.02 * 249.0 + 0.015;
        let e = f.estimate(Time::from_secs_f64(now)).unwrap();
        let p = truth(now);
        // Within 4 σ of the filter's own steady-state uncertainty (an overconfident filter fails).
        let sv = e.sigma_velocity;
        assert!(sv[0] < 0.03 && sv[2] < 0.03, "velocity σ {sv:?}");
        assert!((e.pose.x - p.x).abs() < 1e-3 && (e.pose.y - p.y).abs() < 1e-3);
        assert!(geometry::wrap_angle(e.pose.theta - p.theta).abs() < 3e-3);
        assert!(
            (e.velocity.vx - 0.2).abs() < 4.0 * sv[0],
            "vx {} σ {}",
            e.velocity.vx,
            sv[0]
        );
        assert!((e.velocity.vy + 0.05).abs() < 4.0 * sv[1]);
        assert!((e.velocity.omega - 0.3).abs() < 4.0 * sv[2]);
        assert_eq!(e.age, Duration::from_millis(15));
    }

    #[test]
    fn exact_ramp_without_noise_is_tracked_exactly_in_the_limit() {
        let mut f = filter();
        for k in 0..500 {
            let t = 0.02 * k as f64;
            f.update(Time::from_secs_f64(t), &truth(t)).unwrap();
        }
        let e = f.estimate(Time::from_secs_f64(9.98)).unwrap();
        assert!((e.velocity.vx - 0.2).abs() < 1e-6);
        assert!((e.pose.x - truth(9.98).x).abs() < 1e-7);
    }

    #[test]
    fn angle_wraps_across_pi() {
        let mut f = filter();
        // θ = π − 0.2 + 0.5 t crosses π at t = 0.4.
        for k in 0..100 {
            let t = 0.02 * k as f64;
            f.update(
                Time::from_secs_f64(t),
                &Pose2::new(0.0, 0.0, PI - 0.2 + 0.5 * t),
            )
            .unwrap();
        }
        let e = f.estimate(Time::from_secs_f64(1.98)).unwrap();
        let want = geometry::wrap_angle(PI - 0.2 + 0.5 * 1.98);
        assert!(geometry::wrap_angle(e.pose.theta - want).abs() < 1e-4);
        assert!(e.pose.theta > -PI && e.pose.theta <= PI);
        assert!((e.velocity.omega - 0.5).abs() < 1e-3);
    }

    #[test]
    fn rejects_nan_and_old_measurements() {
        let mut f = filter();
        assert!(matches!(
            f.update(
                Time::ZERO,
                &Pose2 {
                    x: f64::NAN,
                    y: 0.0,
                    theta: 0.0
                }
            ),
            Err(PoseRejection::NonFinite { .. })
        ));
        assert!(!f.is_initialized());
        f.update(Time::from_millis(20), &Pose2::new(1.0, 2.0, 0.0))
            .unwrap();
        assert!(matches!(
            f.update(Time::from_millis(20), &Pose2::new(1.0, 2.0, 0.0)),
            Err(PoseRejection::OutOfOrder { .. })
        ));
        assert!(
            f.update(
                Time::from_millis(40),
                &Pose2 {
                    x: 1.0,
                    y: f64::INFINITY,
                    theta: 0.0
                }
            )
            .is_err()
        );
        let e = f.estimate(Time::from_millis(60)).unwrap();
        assert!(e.pose.is_finite());
        assert_eq!(e.measured_at, Time::from_millis(20));
    }

    #[test]
    fn predicts_through_dropouts_and_reports_age() {
        let mut f = filter();
        for k in 0..100 {
            let t = 0.02 * k as f64;
            f.update(Time::from_secs_f64(t), &truth(t)).unwrap();
        }
        // 100 ms dropout: the prediction follows the ramp.
        let e = f.estimate(Time::from_secs_f64(1.98 + 0.1)).unwrap();
        assert!((e.pose.x - truth(2.08).x).abs() < 1e-5);
        assert_eq!(e.age, Duration::from_millis(100));
        // Extrapolation is capped at max_prediction_s.
        let far = f.estimate(Time::from_secs_f64(1.98 + 5.0)).unwrap();
        assert!((far.pose.x - truth(1.98 + 0.2).x).abs() < 1e-5);
        // After the dropout the next measurement is taken up smoothly.
        f.update(Time::from_secs_f64(2.1), &truth(2.1)).unwrap();
        assert!((f.estimate(Time::from_secs_f64(2.1)).unwrap().pose.x - truth(2.1).x).abs() < 1e-5);
        // A long gap re-initialises at the measurement.
        f.update(Time::from_secs_f64(3.0), &Pose2::new(5.0, 5.0, 1.0))
            .unwrap();
        let r = f.estimate(Time::from_secs_f64(3.0)).unwrap();
        assert_eq!((r.pose.x, r.velocity.vx), (5.0, 0.0));
    }

    #[test]
    fn outlier_is_gated_then_a_real_jump_is_accepted() {
        let mut f = filter();
        for k in 0..50 {
            f.update(Time::from_millis(20 * k), &Pose2::new(1.0, 1.0, 0.0))
                .unwrap();
        }
        let jump = Pose2::new(1.5, 1.0, 0.0);
        assert!(matches!(
            f.update(Time::from_millis(1000), &jump),
            Err(PoseRejection::Gated { .. })
        ));
        for k in 1..4 {
            assert!(f.update(Time::from_millis(1000 + 20 * k), &jump).is_err());
        }
        // The fifth in a row re-initialises.
        f.update(Time::from_millis(1080), &jump).unwrap();
        assert_eq!(f.estimate(Time::from_millis(1080)).unwrap().pose.x, 1.5);
    }

    #[test]
    fn velocity_at_a_point() {
        let t = Twist2 {
            vx: 1.0,
            vy: 0.0,
            omega: 2.0,
        };
        assert_eq!(t.velocity_at(Vec2::new(0.0, 0.5)), Vec2::new(0.0, 0.0));
        assert_eq!(t.velocity_at(Vec2::new(0.5, 0.0)), Vec2::new(1.0, 1.0));
    }
}
