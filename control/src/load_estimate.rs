//! Online identification of the object's friction load from what the robots can measure: the
//! net wrench their load cells exert on the object and the object's tracked motion.
//!
//! The model is the ellipsoidal limit surface of [`crate::friction`] about the tracked frame's
//! origin (the footprint's centroid): semi-axes `F` (the force that slides the object) and `T`
//! (the torque that turns it). Two facts identify them:
//!
//! - **Sliding** (quasi-static: at the logic's centimetres per second the object's momentum is
//!   negligible against its friction), the pushing wrench *is* the friction wrench, and the power
//!   it spends is the dissipation of the limit surface: `P = f·v + τω = √(F²|v|² + T²ω²)`. The
//!   power is measured as the work the push did over the window (each period's mean push times
//!   that period's motion) divided by its span, not as the window's mean push times its mean
//!   twist: a window in which the object slid and then stood (a team dropping out of Push, stick
//!   and slip) averages the standing periods' weak pushes into the mean push but adds nothing to
//!   the motion, and the product read the friction low — 64 robots' 17 kg box (50.9 N) was
//!   identified at 15–30 N after every stop, and crept. Standing periods do no work. Divided
//!   by the twist's size `s = √(|v|² + ρ²ω²)` and squared, `(P/s)²` is *linear* in `(F², T²)`:
//!   a Kalman filter on `θ = (F², δ)` with `T² = r̄² F² + δ` takes one measurement per logic
//!   period. `r̄` is the footprint's mean radius, so with `δ = 0` the torque is the uniform
//!   pressure's (`T = F r̄`, [`crate::friction::ObjectLoad::new`]) and a translation alone
//!   identifies both; turning moves `δ` where the pressure is not uniform (an off-centre mass,
//!   part of the object on a patch of other friction).
//! - **At rest** under a push, the push lies inside the static limit surface:
//!   `f²/F² + τ²/T² ≤ 1`. A push outside the estimated surface that does not move the object
//!   proves the surface larger: the estimate is scaled until the push lies on it (breakaway
//!   detection — the logic's next demand, made from the raised estimate, is a little larger,
//!   so an underestimated object is broken away in a few steps instead of never).
//!
//! A random walk on `θ` makes the filter forget (`memory_s`): a patch of other friction is
//! followed within a few seconds of sliding over it, and the covariance is the estimate's
//! uncertainty. The motion is judged over a window of `window` logic periods (the mean twist
//! between its ends, the mean push over it), so the tracking's noise does not make a standing
//! object look like a sliding one. Everything here is a function of the tracked object and the
//! robots' shared statuses: every robot's replica of the logic, fed the same, arrives at the
//! same estimate. docs/control.md ("Identifying the object's load") has the derivation and the
//! measured effect.

use crate::friction::{ObjectLoad, mean_radius};
use geometry::{Polygon, Pose2, Vec2, Vec3, wrap_angle};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest window the estimator keeps, logic periods.
pub const MAX_WINDOW: usize = 32;

/// Settings of the load identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoadEstimatorConfig {
    /// The estimate forgets a measurement over about this long of sliding, s: a patch of other
    /// friction is followed within it.
    pub memory_s: f64,
    /// Mean speed over the window (arc length, `ρ` for rotation) below which the object counts
    /// as standing, m/s. With the simulated tracking's 0.5 mm noise the mean over a 1 s window
    /// of a standing object is about 0.7 mm/s (σ) per axis.
    pub rest_speed: f64,
    /// Mean speed over the window above which the object counts as sliding, m/s (between the
    /// two nothing is learnt: creeping, or just breaking away).
    pub slide_speed: f64,
    /// Logic periods the motion is judged over (at most [`MAX_WINDOW`]).
    pub window: usize,
    /// Relative standard deviation of a prior (what the robots are told), e.g. 0.5 = "within a
    /// factor of about two".
    pub prior_rel_std: f64,
    /// Noise of one measured push, N (load cells and the velocity's direction), absolute part.
    pub push_noise_n: f64,
    /// Noise of one measured push, relative part.
    pub push_noise_rel: f64,
    /// A sliding measurement further than this many standard deviations from the estimate is
    /// held back (a robot's body brushing the object, a false start)…
    pub gate_sigma: f64,
    /// …unless this many in a row are: then the floor has changed, and the filter follows.
    pub max_consecutive_gated: u32,
}

impl Default for LoadEstimatorConfig {
    fn default() -> Self {
        Self {
            memory_s: 4.0,
            rest_speed: 0.002,
            slide_speed: 0.005,
            window: 10,
            prior_rel_std: 0.5,
            push_noise_n: 0.05,
            push_noise_rel: 0.1,
            gate_sigma: 3.0,
            max_consecutive_gated: 10,
        }
    }
}

/// A load-identification setting is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid load estimator setting {field} = {value}: {expected}")]
pub struct LoadEstimatorConfigError {
    /// Field name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

impl LoadEstimatorConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), LoadEstimatorConfigError> {
        for (field, value) in [
            ("memory_s", self.memory_s),
            ("rest_speed", self.rest_speed),
            ("slide_speed", self.slide_speed),
            ("prior_rel_std", self.prior_rel_std),
            ("push_noise_n", self.push_noise_n),
            ("gate_sigma", self.gate_sigma),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LoadEstimatorConfigError {
                    field,
                    value,
                    expected: "finite and > 0",
                });
            }
        }
        if !(self.push_noise_rel.is_finite() && self.push_noise_rel >= 0.0) {
            return Err(LoadEstimatorConfigError {
                field: "push_noise_rel",
                value: self.push_noise_rel,
                expected: "finite and ≥ 0",
            });
        }
        if self.slide_speed < self.rest_speed {
            return Err(LoadEstimatorConfigError {
                field: "slide_speed",
                value: self.slide_speed,
                expected: "at least rest_speed",
            });
        }
        if !(2..=MAX_WINDOW).contains(&self.window) {
            return Err(LoadEstimatorConfigError {
                field: "window",
                value: self.window as f64,
                expected: "2 to 32 logic periods",
            });
        }
        Ok(())
    }
}

/// How the object moved over the last window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Motion {
    /// Not enough data yet (or a push of unknown size in the window).
    Unknown,
    /// It stood.
    Resting,
    /// It crept, or was breaking away: nothing is learnt.
    Creeping,
    /// It slid.
    Sliding,
}

/// The current estimate of the object's load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadEstimate {
    /// The friction the logic feeds forward and leads by.
    pub load: ObjectLoad,
    /// One standard deviation of `load.friction_force`, N (infinite before anything is known).
    pub force_std: f64,
    /// The object's motion over the last window.
    pub motion: Motion,
    /// The largest push the object has withstood at rest since it last slid, N (the proven lower
    /// bound of its sliding force; 0 when it slid last).
    pub withstood_n: f64,
    /// Times the object broke away (went from standing to sliding).
    pub breakaways: u32,
}

/// One logic period's data in the window.
#[derive(Debug, Clone, Copy)]
struct WindowEntry {
    t: f64,
    pose: Pose2,
    push: Option<Vec3>,
    /// Work the push did on the object since the previous period, J (the two periods' mean
    /// push times the motion between them; `None` when either push is unknown or this is the
    /// first period).
    work: Option<f64>,
}

/// The online estimator of the object's friction load (module docs).
#[derive(Debug, Clone)]
pub struct LoadEstimator {
    cfg: LoadEstimatorConfig,
    /// Footprint's mean radius about the centroid, m.
    r_bar: f64,
    /// Footprint's largest distance from the centroid, m (the largest torque a force F can meet).
    r_max: f64,
    /// Arc length per radian of the path parameter, m.
    rho: f64,
    /// `(F², δ)`, `T² = r̄² F² + δ`.
    theta: [f64; 2],
    /// Covariance of `theta`.
    cov: [[f64; 2]; 2],
    window: [WindowEntry; MAX_WINDOW],
    len: usize,
    head: usize,
    last_t: Option<f64>,
    motion: Motion,
    withstood: f64,
    breakaways: u32,
    was_resting: bool,
    gated: u32,
}

/// The least friction torque the estimate admits, as a share of the uniform pressure's `F r̄`.
/// A flat-bottomed rigid object cannot concentrate its weight at the centroid; half the uniform
/// torque is what a linear pressure with its resultant at the footprint's edge gives a
/// rectangle, the most off-centre load a statically stable object has. Without a floor, rotation
/// data too weak to place `T` could drive it to zero, and a withstood torque would then scale
/// the whole estimate without bound.
const TORQUE_FLOOR: f64 = 0.5;

/// How much slower than `F²` the torque's share `δ` drifts: the pressure's distribution changes
/// only when the object reaches a patch, its sliding force whenever the floor changes.
const DELTA_DRIFT: f64 = 0.1;

/// Variance given to a parameter nothing is known of, in units of `F²` (N⁴): a force of up to
/// 100 N is within one standard deviation.
const UNKNOWN_VAR: f64 = 1e8;

impl LoadEstimator {
    /// An estimator for an object of footprint `shape` (centroid at the origin) and a path whose
    /// rotation counts as arc length at `rho`, starting from `prior` (what the robots are told;
    /// `None`: nothing but the shape).
    pub fn new(
        cfg: LoadEstimatorConfig,
        shape: &Polygon,
        rho: f64,
        prior: Option<ObjectLoad>,
    ) -> Result<Self, LoadEstimatorConfigError> {
        cfg.validate()?;
        if !(rho.is_finite() && rho > 0.0) {
            return Err(LoadEstimatorConfigError {
                field: "characteristic_radius",
                value: rho,
                expected: "finite and > 0",
            });
        }
        let r_bar = mean_radius(shape);
        let r_max = shape
            .vertices()
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let (theta, cov) = match prior {
            Some(p) if p.friction_force.is_finite() && p.friction_force > 0.0 => {
                let f2 = p.friction_force * p.friction_force;
                let t2 = p.friction_torque.max(0.0).powi(2);
                let delta = t2 - r_bar * r_bar * f2;
                // The prior's F within a factor (1 ± rel): F² within about (1 ± 2 rel).
                let var = (2.0 * cfg.prior_rel_std * f2).powi(2);
                (
                    [f2, delta],
                    [[var, 0.0], [0.0, var * (r_bar * r_bar).max(1e-4).powi(2)]],
                )
            }
            _ => (
                [0.0, 0.0],
                [
                    [UNKNOWN_VAR, 0.0],
                    [0.0, UNKNOWN_VAR * (r_bar * r_bar).max(1e-4).powi(2) * 0.25],
                ],
            ),
        };
        Ok(Self {
            cfg,
            r_bar,
            r_max,
            rho,
            theta,
            cov,
            window: [WindowEntry {
                t: 0.0,
                pose: Pose2::identity(),
                push: None,
                work: None,
            }; MAX_WINDOW],
            len: 0,
            head: 0,
            last_t: None,
            motion: Motion::Unknown,
            withstood: 0.0,
            breakaways: 0,
            was_resting: false,
            gated: 0,
        })
    }

    /// The current estimate.
    pub fn estimate(&self) -> LoadEstimate {
        let f2 = self.theta[0].max(0.0);
        let f = f2.sqrt();
        let t = self.torque_for(f);
        let force_std = if f > 1e-9 {
            self.cov[0][0].max(0.0).sqrt() / (2.0 * f)
        } else {
            self.cov[0][0].max(0.0).sqrt().sqrt()
        };
        LoadEstimate {
            load: ObjectLoad {
                friction_force: f,
                friction_torque: t,
            },
            force_std,
            motion: self.motion,
            withstood_n: self.withstood,
            breakaways: self.breakaways,
        }
    }

    /// The friction torque for the sliding force `f`: `T² = r̄² F² + δ`, within
    /// [`TORQUE_FLOOR`]` · F r̄` and what a force `F` at the footprint's farthest point opposes
    /// (`F r_max`).
    fn torque_for(&self, f: f64) -> f64 {
        let t2 = self.r_bar * self.r_bar * f * f + self.theta[1];
        t2.max(0.0).sqrt().clamp(
            TORQUE_FLOOR * f * self.r_bar,
            f * self.r_max.max(self.r_bar),
        )
    }

    /// One logic period at `t_s` (s): the object's tracked `pose` and the net wrench the robots'
    /// load cells exert on it, `push` = `[f_x, f_y, τ]` in the world frame, the torque about the
    /// object's origin (`None`: some robot's force is not known this period, nothing is learnt
    /// from the window that holds it).
    pub fn update(&mut self, t_s: f64, pose: &Pose2, push: Option<Vec3>) -> LoadEstimate {
        let finite_push = push.filter(|w| w.iter().all(|c| c.is_finite()));
        let dt = self.last_t.map_or(0.0, |last| (t_s - last).clamp(0.0, 1.0));
        if !t_s.is_finite() || !pose.x.is_finite() || !pose.y.is_finite() || !pose.theta.is_finite()
        {
            return self.estimate();
        }
        if self.last_t.is_some_and(|last| t_s <= last) {
            // A repeated or out-of-order period: nothing new.
            return self.estimate();
        }
        self.last_t = Some(t_s);
        self.forget(dt);
        let cap = self.cfg.window;
        let work = if self.len > 0 {
            let prev = self.window[(self.head + cap - 1) % cap];
            match (prev.push, finite_push) {
                (Some(a), Some(b)) => {
                    let mean = (a + b) * 0.5;
                    let step = Vec3::new(
                        pose.x - prev.pose.x,
                        pose.y - prev.pose.y,
                        wrap_angle(pose.theta - prev.pose.theta),
                    );
                    Some(mean.dot(&step))
                }
                _ => None,
            }
        } else {
            None
        };
        self.window[self.head] = WindowEntry {
            t: t_s,
            pose: *pose,
            push: finite_push,
            work,
        };
        self.head = (self.head + 1) % cap;
        self.len = (self.len + 1).min(cap);
        if self.len < cap {
            self.motion = Motion::Unknown;
            return self.estimate();
        }
        // Oldest entry is at `head` (the ring is full).
        let oldest = self.window[self.head];
        let newest = self.window[(self.head + cap - 1) % cap];
        let span = newest.t - oldest.t;
        let mut sum = Vec3::zeros();
        let mut work = 0.0;
        let mut known = true;
        for k in 0..cap {
            let entry = &self.window[k];
            match entry.push {
                Some(w) => sum += w,
                None => known = false,
            }
            // The oldest period's work was done before the window began.
            if k != self.head {
                match entry.work {
                    Some(w) => work += w,
                    None => known = false,
                }
            }
        }
        if !known || span <= 1e-6 {
            self.motion = Motion::Unknown;
            return self.estimate();
        }
        let push = sum / cap as f64;
        let power = work / span;
        let v = (newest.pose.position() - oldest.pose.position()) / span;
        let omega = wrap_angle(newest.pose.theta - oldest.pose.theta) / span;
        let speed = (v.norm_squared() + (self.rho * omega).powi(2)).sqrt();
        self.motion = if speed < self.cfg.rest_speed {
            Motion::Resting
        } else if speed > self.cfg.slide_speed {
            Motion::Sliding
        } else {
            Motion::Creeping
        };
        match self.motion {
            Motion::Resting => {
                self.withstood = self.withstood.max(Vec2::new(push.x, push.y).norm());
                self.bound_from_rest(push);
                self.was_resting = true;
            }
            Motion::Sliding => {
                if self.was_resting {
                    self.breakaways += 1;
                }
                self.was_resting = false;
                self.withstood = 0.0;
                self.measure_sliding(power, v, omega, speed);
            }
            Motion::Creeping | Motion::Unknown => {}
        }
        self.estimate()
    }

    /// The random walk that makes the filter forget: over `memory_s` the standard deviation of
    /// `F²` grows by about the estimate itself.
    fn forget(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let scale = self.theta[0].abs().max(self.cfg.push_noise_n.powi(2));
        let q = scale * scale * dt / self.cfg.memory_s;
        self.cov[0][0] = (self.cov[0][0] + q).min(UNKNOWN_VAR);
        let r2 = (self.r_bar * self.r_bar).max(1e-4);
        self.cov[1][1] = (self.cov[1][1] + DELTA_DRIFT * q * r2 * r2).min(UNKNOWN_VAR * r2 * r2);
    }

    /// Sliding at the mean twist `(v, ω)` of size `s` while the push spent `power` (W):
    /// `(P/s)² = θ₁ (|v|² + r̄² ω²)/s² + θ₂ ω²/s²`, one Kalman update.
    fn measure_sliding(&mut self, power: f64, v: Vec2, omega: f64, s: f64) {
        let q = power / s;
        if !(q.is_finite() && q > 0.0) {
            // Pushed against its motion (coasting into a robot): not friction.
            return;
        }
        let y = q * q;
        let x = [
            (v.norm_squared() + self.r_bar * self.r_bar * omega * omega) / (s * s),
            omega * omega / (s * s),
        ];
        let sigma = self.cfg.push_noise_n + self.cfg.push_noise_rel * q;
        // Var(q²) ≈ (2 q σ)², and the window's measurements overlap: count each as a share.
        let r = (2.0 * q * sigma).powi(2) * self.cfg.window as f64;
        let px = [
            self.cov[0][0] * x[0] + self.cov[0][1] * x[1],
            self.cov[1][0] * x[0] + self.cov[1][1] * x[1],
        ];
        let innovation_var = x[0] * px[0] + x[1] * px[1] + r;
        if !(innovation_var.is_finite() && innovation_var > 0.0) {
            return;
        }
        let innovation = y - (x[0] * self.theta[0] + x[1] * self.theta[1]);
        let mut px = px;
        let mut innovation_var = innovation_var;
        if innovation * innovation > (self.cfg.gate_sigma.powi(2)) * innovation_var {
            self.gated += 1;
            if self.gated < self.cfg.max_consecutive_gated {
                return;
            }
            // The floor has changed: the estimate is as uncertain as the disagreement is large,
            // so the new floor is learnt at once rather than at the forgetting's pace.
            let grow = innovation * innovation / (x[0] * x[0] + x[1] * x[1]).max(1e-12);
            self.cov[0][0] += grow;
            px = [
                self.cov[0][0] * x[0] + self.cov[0][1] * x[1],
                self.cov[1][0] * x[0] + self.cov[1][1] * x[1],
            ];
            innovation_var = x[0] * px[0] + x[1] * px[1] + r;
        }
        self.gated = 0;
        let k = [px[0] / innovation_var, px[1] / innovation_var];
        self.theta[0] += k[0] * innovation;
        self.theta[1] += k[1] * innovation;
        for (row, k_i) in self.cov.iter_mut().zip(k) {
            for (c, px_j) in row.iter_mut().zip(px) {
                *c -= k_i * px_j;
            }
        }
        // Symmetric and positive, whatever rounding did.
        let off = 0.5 * (self.cov[0][1] + self.cov[1][0]);
        self.cov[0][1] = off;
        self.cov[1][0] = off;
        self.cov[0][0] = self.cov[0][0].max(1e-12);
        self.cov[1][1] = self.cov[1][1].max(1e-12);
        self.theta[0] = self.theta[0].max(0.0);
        // δ keeps T within its bounds (`torque_for`).
        let f2 = self.theta[0];
        let r2 = self.r_bar * self.r_bar;
        self.theta[1] = self.theta[1].clamp(
            (TORQUE_FLOOR * TORQUE_FLOOR - 1.0) * r2 * f2,
            (self.r_max * self.r_max - r2).max(0.0) * f2,
        );
    }

    /// At rest under `push`: the push lies inside the static limit surface. If it lies outside
    /// the estimated one, scale the estimate until it lies on it.
    fn bound_from_rest(&mut self, push: Vec3) {
        let f = Vec2::new(push.x, push.y).norm();
        let tau = push.z.abs();
        if f <= 0.0 && tau <= 0.0 {
            return;
        }
        let f_hat = self.theta[0].max(0.0).sqrt();
        let t_hat = self.torque_for(f_hat);
        if f_hat <= 1e-9 {
            // Nothing known: the uniform pressure's surface through the push.
            let r2 = (self.r_bar * self.r_bar).max(1e-12);
            self.theta = [f * f + tau * tau / r2, 0.0];
            self.bound_uncertainty();
            return;
        }
        let g = (f / f_hat).powi(2) + (tau / t_hat).powi(2);
        if g > 1.0 {
            self.theta[0] *= g;
            self.theta[1] *= g;
            self.bound_uncertainty();
        }
    }

    /// A withstood push is knowledge like a prior: the load is at least it, and (the demand
    /// grows from it by steps of a tenth) not many times more. Without this a team told nothing
    /// kept the "unknown" variance while its estimate rose to 9.7 N under a 3.5 kg block, and the
    /// first sliding window after it — the block jolted by the robots' springs as they backed
    /// off to re-form, the push gone — took the estimate to 0.35 N (heavy-block, seed 1).
    fn bound_uncertainty(&mut self) {
        let cap = (2.0 * self.cfg.prior_rel_std * self.theta[0]).powi(2);
        self.cov[0][0] = self.cov[0][0].min(cap);
        self.cov[0][1] = 0.0;
        self.cov[1][0] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::G;

    fn rect(a: f64, b: f64) -> Polygon {
        Polygon::new(vec![
            Vec2::new(-a / 2.0, -b / 2.0),
            Vec2::new(a / 2.0, -b / 2.0),
            Vec2::new(a / 2.0, b / 2.0),
            Vec2::new(-a / 2.0, b / 2.0),
        ])
        .unwrap()
    }

    /// Drives the estimator with an object that slides under the friction wrench of `truth`
    /// along `twist` (v_x, v_y, ω) for `seconds`, at 10 Hz.
    fn slide(
        est: &mut LoadEstimator,
        truth: &ObjectLoad,
        pose: &mut Pose2,
        t: &mut f64,
        twist: Vec3,
        seconds: f64,
    ) -> LoadEstimate {
        let rho = est.rho;
        let mut last = est.estimate();
        for _ in 0..(seconds * 10.0) as usize {
            *t += 0.1;
            pose.x += twist.x * 0.1;
            pose.y += twist.y * 0.1;
            pose.theta += twist.z * 0.1;
            let w = truth.breakaway(Vec3::new(twist.x, twist.y, twist.z * rho), rho);
            last = est.update(*t, pose, Some(w));
        }
        last
    }

    #[test]
    fn a_translation_identifies_the_sliding_force_from_nothing() {
        let shape = rect(0.56, 0.32);
        let truth = ObjectLoad::new(&shape, 0.48, 0.3).unwrap();
        let mut est =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, None).unwrap();
        let (mut pose, mut t) = (Pose2::identity(), 0.0);
        let e = slide(
            &mut est,
            &truth,
            &mut pose,
            &mut t,
            Vec3::new(0.02, 0.0, 0.0),
            5.0,
        );
        assert_eq!(e.motion, Motion::Sliding);
        let f = e.load.friction_force;
        assert!(
            (f - truth.friction_force).abs() < 0.02 * truth.friction_force,
            "{f} vs {}",
            truth.friction_force
        );
        // With no turning, the torque is the uniform pressure's.
        assert!(
            (e.load.friction_torque - truth.friction_torque).abs() < 0.03 * truth.friction_torque
        );
        assert!(e.force_std < 0.2 * f, "std {}", e.force_std);
    }

    #[test]
    fn stopping_and_going_does_not_read_the_friction_low() {
        // Half a second sliding at 2 cm/s under the friction, half a second standing under a
        // fifth of it (a team dropping out of Push and coming back), again and again: a window
        // straddles both. Its mean push times its mean twist read about 60 % of the friction.
        let shape = rect(0.56, 0.32);
        let truth = ObjectLoad::new(&shape, 0.48, 0.3).unwrap();
        let mut est =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, None).unwrap();
        let (mut pose, mut t) = (Pose2::identity(), 0.0);
        let weak = Vec3::new(0.2 * truth.friction_force, 0.0, 0.0);
        let mut seen = Vec::new();
        for _ in 0..30 {
            let e = slide(
                &mut est,
                &truth,
                &mut pose,
                &mut t,
                Vec3::new(0.02, 0.0, 0.0),
                0.5,
            );
            seen.push(e.load.friction_force);
            for _ in 0..5 {
                t += 0.1;
                seen.push(est.update(t, &pose, Some(weak)).load.friction_force);
            }
        }
        let f = truth.friction_force;
        let late = &seen[seen.len() / 2..];
        let lowest = late.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(lowest > 0.9 * f, "lowest {lowest:.3} N of {f:.3} N");
        let highest = late.iter().copied().fold(0.0, f64::max);
        assert!(highest < 1.1 * f, "highest {highest:.3} N of {f:.3} N");
    }

    #[test]
    fn a_wrong_prior_is_corrected_by_sliding_and_a_patch_is_followed() {
        let shape = rect(0.56, 0.32);
        let truth = ObjectLoad::new(&shape, 0.48, 0.3).unwrap();
        let prior = ObjectLoad::new(&shape, 0.96, 0.6).unwrap();
        let mut est =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, Some(prior)).unwrap();
        let (mut pose, mut t) = (Pose2::identity(), 0.0);
        let twist = Vec3::new(0.015, 0.01, 0.02);
        let e = slide(&mut est, &truth, &mut pose, &mut t, twist, 10.0);
        let rel = (e.load.friction_force - truth.friction_force).abs() / truth.friction_force;
        assert!(rel < 0.05, "{rel}: {e:?}");
        // Then onto a floor twice as rough: followed within the memory.
        let rough = ObjectLoad::new(&shape, 0.48, 0.6).unwrap();
        let e = slide(&mut est, &rough, &mut pose, &mut t, twist, 12.0);
        let rel = (e.load.friction_force - rough.friction_force).abs() / rough.friction_force;
        assert!(rel < 0.05, "{rel}: {e:?}");
    }

    #[test]
    fn turning_identifies_a_torque_other_than_the_uniform_pressures() {
        let shape = rect(0.56, 0.32);
        let uniform = ObjectLoad::new(&shape, 0.48, 0.3).unwrap();
        // Pressure concentrated towards the rim: 40 % more torque than uniform.
        let truth = ObjectLoad {
            friction_force: uniform.friction_force,
            friction_torque: 1.4 * uniform.friction_torque,
        };
        let mut est =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, None).unwrap();
        let (mut pose, mut t) = (Pose2::identity(), 0.0);
        // Translate, then turn while translating.
        slide(
            &mut est,
            &truth,
            &mut pose,
            &mut t,
            Vec3::new(0.02, 0.0, 0.0),
            5.0,
        );
        let e = slide(
            &mut est,
            &truth,
            &mut pose,
            &mut t,
            Vec3::new(0.01, 0.0, 0.08),
            8.0,
        );
        let rel_f = (e.load.friction_force - truth.friction_force).abs() / truth.friction_force;
        let rel_t = (e.load.friction_torque - truth.friction_torque).abs() / truth.friction_torque;
        assert!(rel_f < 0.05 && rel_t < 0.05, "{rel_f} {rel_t}: {e:?}");
    }

    #[test]
    fn a_push_withstood_at_rest_raises_an_underestimate_to_it_and_no_further() {
        let shape = rect(0.56, 0.32);
        let told = ObjectLoad::new(&shape, 0.24, 0.3).unwrap();
        let mut est =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, Some(told)).unwrap();
        let pose = Pose2::new(0.3, -0.2, 0.4);
        let push = Vec3::new(1.2, 0.5, 0.05);
        let mut e = est.estimate();
        for k in 1..=10 {
            e = est.update(k as f64 * 0.1, &pose, Some(push));
        }
        assert_eq!(e.motion, Motion::Resting);
        let on_surface =
            (1.3f64 / e.load.friction_force).powi(2) + (0.05 / e.load.friction_torque).powi(2);
        assert!((on_surface - 1.0).abs() < 1e-9, "{on_surface}");
        assert!((e.withstood_n - 1.3).abs() < 1e-9);
        // A smaller push at rest changes nothing.
        let before = e.load;
        for k in 11..=20 {
            e = est.update(k as f64 * 0.1, &pose, Some(push * 0.5));
        }
        assert_eq!(e.load, before);
        // Nothing known at all: the uniform surface through the push.
        let mut blank =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, None).unwrap();
        for k in 1..=10 {
            e = blank.update(k as f64 * 0.1, &pose, Some(Vec3::new(2.0, 0.0, 0.0)));
        }
        assert!((e.load.friction_force - 2.0).abs() < 1e-9, "{e:?}");
        assert_eq!(e.breakaways, 0);
    }

    #[test]
    fn unknown_pushes_and_bad_input_teach_nothing() {
        let shape = rect(0.56, 0.32);
        let mut est =
            LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, None).unwrap();
        let pose = Pose2::identity();
        for k in 1..=10 {
            let push = if k == 5 {
                None
            } else {
                Some(Vec3::new(3.0, 0.0, 0.0))
            };
            est.update(k as f64 * 0.1, &pose, push);
        }
        // The window with the unknown push is skipped; the later full window is not.
        let e = est.update(1.1, &pose, Some(Vec3::new(f64::NAN, 0.0, 0.0)));
        assert_eq!(e.motion, Motion::Unknown);
        let nan_pose = Pose2::new(f64::NAN, 0.0, 0.0);
        let before = est.estimate();
        assert_eq!(est.update(1.2, &nan_pose, Some(Vec3::zeros())), before);
        assert_eq!(
            est.update(0.5, &pose, Some(Vec3::zeros())),
            before,
            "out of order"
        );
        assert!(
            LoadEstimator::new(
                LoadEstimatorConfig {
                    window: 1,
                    ..Default::default()
                },
                &shape,
                0.2,
                None
            )
            .is_err()
        );
        let _ = G;
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(40))]
        /// Whatever the object (mass 60 g to 3 kg, μ 0.1 to 0.8) and prior (none, or off by up
        /// to a factor of 3), ten seconds of sliding in any direction identify `F` within 10 %
        /// or a fifth of the push noise, whichever is larger: a 60 g object at μ 0.1 slides at
        /// 0.06 N, about the load cells' own noise (`push_noise_n` 0.05 N), and a prior three
        /// times too low is then corrected at the pace the noise allows (0.0505 N after 10 s).
        #[test]
        fn sliding_identifies_any_object(mass in 0.06..3.0f64, mu in 0.1..0.8f64,
                                         prior_factor in proptest::option::of(0.33..3.0f64),
                                         heading in -3.1..3.1f64, turn in -0.05..0.05f64) {
            let shape = rect(0.56, 0.32);
            let truth = ObjectLoad::new(&shape, mass, mu).unwrap();
            let prior = prior_factor.map(|k| ObjectLoad::new(&shape, mass * k.sqrt(), mu * k.sqrt()).unwrap());
            let mut est = LoadEstimator::new(LoadEstimatorConfig::default(), &shape, 0.2, prior).unwrap();
            let (mut pose, mut t) = (Pose2::identity(), 0.0);
            let twist = Vec3::new(0.02 * heading.cos(), 0.02 * heading.sin(), turn);
            let e = slide(&mut est, &truth, &mut pose, &mut t, twist, 10.0);
            let error = (e.load.friction_force - truth.friction_force).abs();
            let tolerance = (0.1 * truth.friction_force).max(0.2 * LoadEstimatorConfig::default().push_noise_n);
            proptest::prop_assert!(error < tolerance, "{} vs {}", e.load.friction_force, truth.friction_force);
        }
    }
}
