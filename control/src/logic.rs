//! The control logic (10 Hz): turns the object's deviation from its path into the desired wrench
//! `f_d = [f_t,des; τ_des]` in the object frame S (paper §5: "chosen proportional to the current
//! deviation retrieved from the path parametrization, but upper bounded").
//!
//! The reference is a *carrot* on the path: it advances at `reference_speed` along the path's arc
//! parameter but never more than [`carrot_lead`] ahead of the object's progress (the closest path
//! point, which never goes backwards): the lag at which the law slides the object at that speed,
//! with a margin, at most `max_lead`. The design first read the reference as "progress + look-ahead"
//! (docs/design-notes.md); with pushing-only robots that demands a constant force whenever the
//! object is on the path, and the object then accelerates until the robots saturate. A carrot
//! moving at a set speed makes the lag — and so the force — just large enough to keep the object
//! sliding at that speed, while the lead cap keeps a stopped object (during reorganization) from
//! being left behind. See docs/control.md.
//!
//! What the object needs to slide is not told but identified while pushing
//! ([`crate::load_estimate`]: from the robots' measured forces and the object's tracked motion,
//! starting from a prior if the robots are told one): the carrot's lead, the friction
//! feed-forward and the look-ahead wrenches follow the estimate. An underestimate is raised
//! whenever the object withstands a push, so the demand grows until the object breaks away;
//! an overestimate is corrected as soon as it slides.
//!
//! On top of the proportional–derivative law the logic feeds forward the object's friction
//! ([`crate::friction::ObjectLoad::breakaway`]: `μ m g` along the wanted motion, `μ m g r̄` for
//! rotation, on the ellipsoidal limit surface), ramped in linearly over the carrot's lead: zero at
//! the reference, the whole friction at `max_lead` — when the proportional part alone could not
//! slide the object within `max_lead`. Ramped in over the lead, the total force grows
//! continuously with the deviation, so a stuck object breaks away as soon as the total reaches
//! `μ m g` — with no force to spare, as in the paper's law (a step of `μ m g` at any deviation
//! launched objects after every reorganization in trials: the carrot had run to its full lead
//! while nobody pushed). Either way the lead is the lag at which the *whole* law (with the
//! feed-forward when it is on) asks for what sliding at the reference speed needs, so the demand
//! at rest is about `(μ m g + D_t v)(1 + lead_margin)` for any object: what the team must be
//! able to exert, and no more.

use crate::friction::ObjectLoad;
use crate::load_estimate::{
    LoadEstimate, LoadEstimator, LoadEstimatorConfig, LoadEstimatorConfigError, Motion,
};
use crate::planar::saturate_norm;
use estimation::{Path, PathTracker, PathTrackerConfig};
use geometry::{Polygon, Pose2, Vec2, Vec3, wrap_angle};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Gains and limits of the control logic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogicConfig {
    /// Translational gain K_t, N/m.
    pub k_t: f64,
    /// Rotational gain K_τ, N·m/rad.
    pub k_tau: f64,
    /// Translational velocity damping, N·s/m (0 = pure proportional law, as in the paper).
    pub d_t: f64,
    /// Rotational velocity damping, N·m·s/rad.
    pub d_tau: f64,
    /// Upper bound of the proportional–derivative part of ‖f_t,des‖, N (the friction
    /// feed-forward comes on top).
    pub max_force: f64,
    /// Upper bound of the proportional–derivative part of |τ_des|, N·m (the friction
    /// feed-forward comes on top).
    pub max_torque: f64,
    /// When to feed the object's friction forward (`μ m g`, `μ m g r̄`, ramped in over
    /// `max_lead`; see the module docs).
    pub friction_feedforward: FrictionFeedforward,
    /// Speed of the reference along the path's arc parameter, m/s.
    pub reference_speed: f64,
    /// The reference is at most this far ahead of the object's progress, m (arc parameter):
    /// the bound of [`carrot_lead`], which for a light object is shorter.
    pub max_lead: f64,
    /// The carrot leads by at most the lag at which the law slides the object at
    /// `reference_speed` (its friction known), times `1 + lead_margin`, and never more than
    /// `max_lead` ([`carrot_lead`]).
    pub lead_margin: f64,
    /// How far ahead the closest path point is searched, m.
    pub search_window: f64,
    /// The path is finished when the progress is within this of its end and the object within
    /// `finish_tolerance` of the final pose, m. A proportional law leaves the object short of
    /// the end by the friction dead zone μmg/K_t (3.5 cm for the rectangle), so this must
    /// exceed it.
    pub finish_tolerance: f64,
    /// Spacing of the look-ahead wrenches handed to the organizer, m (arc parameter).
    pub lookahead_spacing: f64,
    /// Number of look-ahead wrenches.
    pub lookahead_count: usize,
    /// Characteristic radius converting rotation into arc length for the path parameter, m.
    pub characteristic_radius: f64,
    /// How the object's load is identified while pushing (`[logic.identification]`).
    pub identification: LoadEstimatorConfig,
    /// The team stops with `ObjectTooHeavy` once the whole team (every robot in Push) has pushed
    /// this long at the limit of its formation's reach (a robot's allocation falls short of the
    /// demand) without the object advancing `immovable_advance_m` along its path, s. The demand
    /// grows whenever the object withstands a push, so a team that pushes at the limit of its
    /// formation, for this long, without moving the object, cannot move it; the organizers have
    /// this long to find a formation that reaches further (re-forming restarts the count).
    pub immovable_after_s: f64,
    /// The advance along the path that shows the object is movable and restarts the count of
    /// `immovable_after_s`, m (arc parameter): a heavy object the team can only just slide
    /// creeps — it is not immovable.
    pub immovable_advance_m: f64,
}

impl Default for LogicConfig {
    fn default() -> Self {
        Self {
            k_t: 40.0,
            k_tau: 6.0,
            d_t: 20.0,
            d_tau: 2.0,
            max_force: 6.0,
            max_torque: 0.6,
            friction_feedforward: FrictionFeedforward::Auto,
            reference_speed: 0.02,
            max_lead: 0.06,
            lead_margin: 0.1,
            search_window: 0.3,
            finish_tolerance: 0.05,
            lookahead_spacing: 0.04,
            lookahead_count: 4,
            characteristic_radius: estimation::DEFAULT_CHARACTERISTIC_RADIUS_M,
            identification: LoadEstimatorConfig::default(),
            immovable_after_s: 10.0,
            immovable_advance_m: 0.01,
        }
    }
}

/// When the control logic feeds the object's friction forward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrictionFeedforward {
    /// Never: the paper's proportional law alone.
    Off,
    /// Always.
    On,
    /// Only for an object the proportional–derivative part alone cannot slide at the reference
    /// speed within `max_lead` (`(μ m g + D_t v)(1 + lead_margin) > K_t · max_lead`). For the
    /// paper's objects (μ m g = 1.1–1.8 N) the law stays the paper's; in trials the feed-forward
    /// there (with the lead then fixed at `max_lead`) raised the force every formation must be
    /// able to exert by μ m g, and l-circle (three robots on an L) then failed 3 of 4 seeds on the
    /// path-error limit against 0 of 4 without it.
    Auto,
}

/// A control-logic configuration value is out of range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid control logic setting {field} = {value}: {expected}")]
pub struct LogicConfigError {
    /// Field name.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

impl LogicConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), LogicConfigError> {
        let pos = [
            ("k_t", self.k_t),
            ("k_tau", self.k_tau),
            ("max_force", self.max_force),
            ("max_torque", self.max_torque),
            ("reference_speed", self.reference_speed),
            ("max_lead", self.max_lead),
            ("search_window", self.search_window),
            ("lookahead_spacing", self.lookahead_spacing),
            ("characteristic_radius", self.characteristic_radius),
            ("immovable_after_s", self.immovable_after_s),
            ("immovable_advance_m", self.immovable_advance_m),
        ];
        for (field, value) in pos {
            if !(value.is_finite() && value > 0.0) {
                return Err(LogicConfigError {
                    field,
                    value,
                    expected: "finite and > 0",
                });
            }
        }
        for (field, value) in [
            ("d_t", self.d_t),
            ("d_tau", self.d_tau),
            ("finish_tolerance", self.finish_tolerance),
            ("lead_margin", self.lead_margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(LogicConfigError {
                    field,
                    value,
                    expected: "finite and ≥ 0",
                });
            }
        }
        if self.lookahead_count > 64 {
            return Err(LogicConfigError {
                field: "lookahead_count",
                value: self.lookahead_count as f64,
                expected: "at most 64",
            });
        }
        Ok(())
    }
}

/// What one control-logic update produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogicOutput {
    /// Desired wrench in the object frame S `[f_x, f_y, τ]`.
    pub f_d_s: Vec3,
    /// The carrot the object is steered to.
    pub reference: Pose2,
    /// Distance of the object's centre of mass to the closest point of the whole path, m.
    pub path_error: f64,
    /// Progress along the path in [0, 1].
    pub progress: f64,
    /// The path has been completed.
    pub finished: bool,
    /// What the logic believes the object needs to slide, with its uncertainty.
    pub load: LoadEstimate,
    /// How long the whole team has pushed at its formation's reach, in this stretch of pushing,
    /// since the object last advanced `immovable_advance_m` along its path, s
    /// (`immovable_after_s` of it stops the team).
    pub withstood_for_s: f64,
}

/// The robots' net push on the object in one logic period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamPush {
    /// `[f_x, f_y, τ]`, world frame, the torque about the object's origin.
    pub wrench: Vec3,
    /// Every robot heard from is in Push: the team pushes as the logic asks.
    pub all_pushing: bool,
    /// A robot in Push reports that its formation cannot exert the whole demand: the robots
    /// exert the largest part of it they can (control's allocation::reach), the most this
    /// formation can do.
    pub at_reach: bool,
}

/// The control logic for one path.
#[derive(Debug, Clone)]
pub struct ControlLogic {
    cfg: LogicConfig,
    load: ObjectLoad,
    estimator: LoadEstimator,
    path: Path,
    tracker: PathTracker,
    s_ref: f64,
    last_update_s: Option<f64>,
    finished: bool,
    withstood_for_s: f64,
    /// The progress at which the count of `withstood_for_s` last restarted, m.
    withstood_from_s: f64,
    /// The last push heard was at the formation's reach.
    at_reach: bool,
    /// The team left Push since the count last ran, and the new stretch's first push at reach
    /// has not been judged yet.
    stretch_fresh: bool,
    /// The robots were told a prior of the load.
    told_prior: bool,
}

/// Why the control logic cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LogicError {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] LogicConfigError),
    /// Bad path.
    #[error("invalid path: {0}")]
    Path(String),
    /// Bad identification settings.
    #[error(transparent)]
    Identification(#[from] LoadEstimatorConfigError),
}

impl ControlLogic {
    /// Control logic for the path through `poses`, pushing an object of footprint `shape`
    /// (centroid at the origin) about whose friction the robots are told `prior` (`None`: the
    /// shape only, the paper's assumption); the load is identified while pushing.
    pub fn new(
        cfg: LogicConfig,
        poses: Vec<Pose2>,
        shape: &Polygon,
        prior: Option<ObjectLoad>,
    ) -> Result<Self, LogicError> {
        cfg.validate()?;
        let path = Path::new(poses, cfg.characteristic_radius)
            .map_err(|e| LogicError::Path(e.to_string()))?;
        let estimator = LoadEstimator::new(
            cfg.identification.clone(),
            shape,
            cfg.characteristic_radius,
            prior,
        )?;
        let told_prior = prior.is_some();
        let load = estimator.estimate().load;
        let tracker = PathTracker::new(PathTrackerConfig {
            search_window_m: cfg.search_window,
            look_ahead_m: carrot_lead(&cfg, &load),
            finish_tolerance_m: cfg.finish_tolerance,
        })
        .map_err(|e| LogicError::Path(e.to_string()))?;
        Ok(Self {
            cfg,
            load,
            estimator,
            path,
            tracker,
            s_ref: 0.0,
            last_update_s: None,
            finished: false,
            withstood_for_s: 0.0,
            withstood_from_s: 0.0,
            at_reach: false,
            told_prior,
            stretch_fresh: false,
        })
    }

    /// The object's load as the logic currently believes it.
    pub fn load(&self) -> &ObjectLoad {
        &self.load
    }

    /// The configuration.
    pub fn config(&self) -> &LogicConfig {
        &self.cfg
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// One update at time `t_s` (s) with the object's pose and velocity (world frame) and the
    /// net wrench the robots' load cells exert on it (`[f_x, f_y, τ]`, world frame, torque about
    /// the object's origin; `None` when some robot's force is not known this period).
    pub fn update(
        &mut self,
        t_s: f64,
        object: &Pose2,
        velocity: Vec2,
        omega: f64,
        push: Option<TeamPush>,
    ) -> LogicOutput {
        let dt = self
            .last_update_s
            .map_or(0.0, |last| (t_s - last).clamp(0.0, 1.0));
        self.last_update_s = Some(t_s);
        let load = self.estimator.update(t_s, object, push.map(|p| p.wrench));
        self.load = load.load;
        let lead = carrot_lead(&self.cfg, &self.load);
        self.tracker.set_look_ahead(lead);
        let r = self.tracker.update(&self.path, object);
        // The clock of the immovable verdict: whole-team pushing since the object last advanced
        // (the progress never goes backwards, so a creeping object restarts it).
        if r.progress_s - self.withstood_from_s >= self.cfg.immovable_advance_m {
            self.withstood_from_s = r.progress_s;
            self.withstood_for_s = 0.0;
        }
        // Only pushing at the formation's reach counts. A re-formation (everyone leaves Push)
        // brings a formation that may reach further: if its push at reach is harder than any the
        // object has withstood, the count restarts — the object has not withstood it yet; if it
        // is not, the new formation cannot do what the old could not, and the count goes on
        // (restarting it at every re-formation let a team re-form five times round an
        // immovable L and name it 77 s after the first push).
        self.at_reach = false;
        match push {
            Some(p) if p.all_pushing && p.at_reach => {
                if self.stretch_fresh {
                    self.stretch_fresh = false;
                    let harder = Vec2::new(p.wrench.x, p.wrench.y).norm() > load.withstood_n;
                    if harder {
                        self.withstood_for_s = 0.0;
                    }
                }
                self.withstood_for_s += dt;
                self.at_reach = true;
            }
            Some(p) if !p.all_pushing => self.stretch_fresh = true,
            _ => {}
        }
        // The carrot advances at the reference speed, but not beyond the lead cap.
        self.s_ref = (self.s_ref + self.cfg.reference_speed * dt)
            .min(carrot_cap(&self.path, object, r.progress_s, lead))
            .max(r.progress_s);
        let reference = self.path.pose_at(self.s_ref);
        let end = self.path.end();
        let at_end = (object.position() - end.position()).norm() <= self.cfg.finish_tolerance
            && wrap_angle(object.theta - end.theta).abs()
                <= self.cfg.finish_tolerance / self.cfg.characteristic_radius;
        if r.finished && at_end {
            self.finished = true;
        }
        let path_error = self.path.closest_point(object.position()).distance;
        let progress = if self.path.length() > 0.0 {
            r.progress_s / self.path.length()
        } else {
            1.0
        };
        let f_d_s = self.wrench(object, &reference, velocity, omega);
        LogicOutput {
            f_d_s,
            reference,
            path_error,
            progress,
            finished: self.finished,
            load,
            withstood_for_s: self.withstood_for_s,
        }
    }

    /// Desired wrench (in S) that steers `object` to `reference` ([`wrench_law`]).
    pub fn wrench(&self, object: &Pose2, reference: &Pose2, velocity: Vec2, omega: f64) -> Vec3 {
        wrench_law(&self.cfg, &self.load, object, reference, velocity, omega)
    }

    /// The wrenches the path will need from the current reference on: at `lookahead_count`
    /// points `lookahead_spacing` apart, the wrench the logic demands when the object sits on the
    /// path there and the carrot leads by `max_lead`. Writes into `out` (cleared first).
    pub fn lookahead(&self, out: &mut Vec<Vec3>) {
        out.clear();
        for k in 0..self.cfg.lookahead_count {
            let s = (self.s_ref + k as f64 * self.cfg.lookahead_spacing).min(self.path.length());
            out.push(demanded_wrench(&self.path, &self.cfg, &self.load, s));
        }
    }

    /// Whether the object has proved immovable by this team: the whole team pushed
    /// `immovable_after_s` at the limit of its formation's reach without it advancing
    /// `immovable_advance_m`, and still does. Returns the push it withstood, N.
    pub fn immovable(&self) -> Option<f64> {
        (self.at_reach && self.withstood_for_s >= self.cfg.immovable_after_s)
            .then(|| self.estimator.estimate().withstood_n)
    }

    /// How heavy the object may be, N: the upper bound (two standard deviations) of its sliding
    /// force once the estimate is a measure of it — the object has slid under the robots'
    /// push, or the robots were told a prior. `None` while all that is known is that it withstood
    /// the pushes so far: a lower bound, which on a heavy object is a small fraction of its
    /// friction. The robots scale their forces down by it (`RobotController::set_object_friction`)
    /// only as far as the object is known to be light.
    pub fn identified_friction(&self) -> Option<f64> {
        let e = self.estimator.estimate();
        let measured = e.breakaways > 0 || e.motion == Motion::Sliding || self.told_prior;
        (measured && e.force_std.is_finite()).then_some(e.load.friction_force + 2.0 * e.force_std)
    }

    /// Whether the path is completed.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Progress along the path, m (arc parameter).
    pub fn progress_s(&self) -> f64 {
        self.tracker.progress()
    }
}

/// The one desired-wrench law (paper §5: proportional to the deviation, upper bounded), in S:
/// `f_t,des = sat_F(K_t (p_ref − p_obj) − D_t v) + f_fric`, `τ_des = sat_T(K_τ wrap(θ_ref − θ_obj) − D_τ ω) + τ_fric`
/// with the object's velocity `velocity`, `omega` (world frame). `sat_F` scales the force to
/// norm ≤ `max_force` (direction kept), `sat_T` clamps to ±`max_torque`; the friction
/// feed-forward `(f_fric, τ_fric)` of `load` is added as the module docs describe.
pub fn wrench_law(
    cfg: &LogicConfig,
    load: &ObjectLoad,
    object: &Pose2,
    reference: &Pose2,
    velocity: Vec2,
    omega: f64,
) -> Vec3 {
    let e_w = reference.position() - object.position();
    let e_theta = wrap_angle(reference.theta - object.theta);
    let mut f_w = saturate_norm(cfg.k_t * e_w - cfg.d_t * velocity, cfg.max_force);
    let mut tau = (cfg.k_tau * e_theta - cfg.d_tau * omega).clamp(-cfg.max_torque, cfg.max_torque);
    if feeds_friction(cfg, load) {
        let rho = cfg.characteristic_radius;
        let wanted = Vec3::new(e_w.x, e_w.y, e_theta * rho);
        // Rotation counts as arc length at the characteristic radius, as in the path parameter.
        let ramp = (wanted.norm() / cfg.max_lead).min(1.0);
        let ff = load.breakaway(wanted, rho) * ramp;
        let (gain_f, gain_tau) = capped_lead_gains(cfg, load);
        f_w += Vec2::new(ff.x, ff.y) * gain_f;
        tau += ff.z * gain_tau;
    }
    let f_s = object.rotate_inv(f_w);
    Vec3::new(f_s.x, f_s.y, tau)
}

/// Whether the law feeds `load`'s friction forward: always, never, or (`Auto`) when the
/// proportional–derivative part alone could not slide the object at the reference speed within
/// `max_lead` (see [`FrictionFeedforward::Auto`]).
pub fn feeds_friction(cfg: &LogicConfig, load: &ObjectLoad) -> bool {
    match cfg.friction_feedforward {
        FrictionFeedforward::Off => false,
        FrictionFeedforward::On => true,
        FrictionFeedforward::Auto => {
            let need =
                (load.friction_force + cfg.d_t * cfg.reference_speed) * (1.0 + cfg.lead_margin);
            need > cfg.k_t * cfg.max_lead
        }
    }
}

/// How much the friction feed-forward is raised where [`carrot_lead`]'s lead is capped at
/// `max_lead`: `(force, torque)` gains, each at least 1.
///
/// Below the cap the lead is the lag at which the law asks `(F + D_t v)(1 + lead_margin)`. An
/// object heavy enough that this lag exceeds `max_lead` (translating, with the defaults:
/// `0.1 F + 1.1 D_t v > K_t max_lead`, from about 20 N of friction) was asked only
/// `F + K_t max_lead` at the cap — its friction and 2.4 N, a margin of 5 % at 50 N, which the
/// team's force-tracking losses ate: 64 robots crept their 17 kg object at 2 mm/s. Raising the
/// feed-forward by the ratio that restores `(F + D_t v)(1 + lead_margin)` at the cap (the
/// proportional part counted within its saturation, `max_force` and `max_torque`) keeps the
/// margin in the object's measure for any weight; where that margin is met without it (every
/// object of the paper's size) both gains are 1 and the law is unchanged.
pub fn capped_lead_gains(cfg: &LogicConfig, load: &ObjectLoad) -> (f64, f64) {
    let (f, t) = (load.friction_force, load.friction_torque);
    let v = cfg.reference_speed;
    let rho = cfg.characteristic_radius;
    let margin = 1.0 + cfg.lead_margin;
    let gain = |friction: f64, damping: f64, at_cap: f64| {
        let g = ((friction + damping) * margin - at_cap) / friction;
        // Not a number (no friction known): the law as written.
        if friction > 0.0 && g.is_finite() {
            g.max(1.0)
        } else {
            1.0
        }
    };
    // What the proportional part asks at the cap, within its saturation.
    (
        gain(f, cfg.d_t * v, (cfg.k_t * cfg.max_lead).min(cfg.max_force)),
        gain(
            t,
            cfg.d_tau * v / rho,
            (cfg.k_tau / rho * cfg.max_lead).min(cfg.max_torque),
        ),
    )
}

/// How far the carrot may lead the object's progress, m (arc parameter): the lag at which the
/// whole law slides the object at the reference speed `v`, times `1 + lead_margin`, at most
/// `max_lead`. Translating, the law at lag `L` asks `K_t L + φ F L / max_lead` (`φ` = 1 when
/// the friction `F` is fed forward, [`feeds_friction`]; the ramp) and sliding at `v` needs
/// `F + D_t v`; turning at `v / ρ` likewise with `K_τ / ρ`, `T` and `D_τ v / ρ`. The larger of
/// the two lags. `max_lead` while nothing is known of the friction (`F = 0`: no prior and no
/// push measured yet), the paper's proportional law.
///
/// The carrot runs to its full lead whenever the object stands (while the team re-forms), so
/// the first push after every re-formation demands the force at the full lead. With a fixed
/// 6 cm lead that was 2.4 N against the L's 1.06 N of friction: the object broke away and
/// overshot, the allocation left the formation's reach and the team re-formed again (l-circle,
/// 49 % of the time after the first all-Push out of Push). A lead that slides the object at the
/// reference speed asks for what the path needs, for any object; with the feed-forward counted
/// in it, a heavy object's demand is its friction and a margin, not its friction on top of the
/// proportional part's full force (5.2 N against 2.8 N of friction for the rectangle on a floor
/// of μ 0.6, more than the one robot that fits on its short side can push).
pub fn carrot_lead(cfg: &LogicConfig, load: &ObjectLoad) -> f64 {
    let (f, t) = (load.friction_force, load.friction_torque);
    if !(f.is_finite() && t.is_finite() && f > 0.0 && t >= 0.0) {
        return cfg.max_lead;
    }
    let v = cfg.reference_speed;
    let rho = cfg.characteristic_radius;
    let ff = if feeds_friction(cfg, load) { 1.0 } else { 0.0 };
    let margin = 1.0 + cfg.lead_margin;
    let translating = (f + cfg.d_t * v) * margin / (cfg.k_t + ff * f / cfg.max_lead);
    let turning = (t + cfg.d_tau * v / rho) * margin / (cfg.k_tau / rho + ff * t / cfg.max_lead);
    // `min` keeps `max_lead` should the lag not be a number.
    cfg.max_lead.min(translating.max(turning))
}

/// How far along the path (arc parameter, m) the carrot may run ahead of an object at `object`
/// whose progress is `from_s`: to the first path pose at pose distance `lead` from the object
/// (`√(|Δp|² + (ρ Δθ)²)`, the metric of the path parameter), or the path's end.
///
/// The lead is the *deviation* at which the law asks for what sliding the object needs, so it is
/// measured from the object, not along the path: at a corner the path point `lead` further along
/// in arc length lies closer than `lead` to an object standing in the corner (about `lead / √2`
/// at a right angle), and a cap in arc length there asked 30 % less than the object's friction —
/// it crept round the corner for 10–20 s (rect-square, every corner).
pub fn carrot_cap(path: &Path, object: &Pose2, from_s: f64, lead: f64) -> f64 {
    let length = path.length();
    let rho = path.characteristic_radius();
    let distance = |s: f64| {
        let p = path.pose_at(s);
        let d = p.position() - object.position();
        (d.norm_squared() + (rho * wrap_angle(p.theta - object.theta)).powi(2)).sqrt()
    };
    if !(lead.is_finite() && lead > 0.0) {
        return from_s.min(length);
    }
    // The distance grows along the path from the object's progress, at most one for one; steps of
    // an eighth of the lead, then one linear refinement. A path folding back on itself could
    // bring the distance down again: the first crossing is the one taken.
    let step = lead / 8.0;
    let (mut s, mut d) = (from_s.min(length), distance(from_s.min(length)));
    if d >= lead {
        return s;
    }
    let limit = (from_s + 4.0 * lead).min(length);
    while s < limit {
        let next = (s + step).min(limit);
        let dn = distance(next);
        if dn >= lead {
            let frac = if dn > d { (lead - d) / (dn - d) } else { 1.0 };
            return s + frac.clamp(0.0, 1.0) * (next - s);
        }
        (s, d) = (next, dn);
    }
    limit
}

/// The wrench the control logic demands with the object at rest on the path at arc parameter
/// `s` and the reference [`carrot_lead`] ahead: what a formation must be able to exert there.
pub fn demanded_wrench(path: &Path, cfg: &LogicConfig, load: &ObjectLoad, s: f64) -> Vec3 {
    let here = path.pose_at(s);
    let ahead = path.pose_at(carrot_cap(path, &here, s, carrot_lead(cfg, load)));
    wrench_law(cfg, load, &here, &ahead, Vec2::zeros(), 0.0)
}

/// The demanded wrench at every `spacing` along the whole path (for `analyze` and
/// `robots-needed`).
pub fn demanded_wrenches(
    path: &Path,
    cfg: &LogicConfig,
    load: &ObjectLoad,
    spacing: f64,
) -> Vec<(f64, Vec3)> {
    let n = (path.length() / spacing.max(1e-3)).ceil() as usize;
    (0..n)
        .map(|k| {
            let s = (k as f64 * spacing).min(path.length());
            (s, demanded_wrench(path, cfg, load, s))
        })
        .filter(|(_, w)| w.norm() > 1e-9)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One of the paper's boxes, 280 × 160 mm.
    fn one_box() -> Polygon {
        Polygon::new(vec![
            Vec2::new(-0.14, -0.08),
            Vec2::new(0.14, -0.08),
            Vec2::new(0.14, 0.08),
            Vec2::new(-0.14, 0.08),
        ])
        .unwrap()
    }

    /// The paper's pure proportional law (no friction feed-forward).
    fn straight() -> ControlLogic {
        ControlLogic::new(
            LogicConfig::default(),
            vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.0, 0.0, 0.0)],
            &one_box(),
            None,
        )
        .unwrap()
    }

    #[test]
    fn the_friction_is_handed_on_once_it_is_measured() {
        let shape = Polygon::rectangle(0.56, 0.32).unwrap();
        let poses = vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(1.0, 0.0, 0.0)];
        let cfg = LogicConfig::default();
        // Told nothing: a standing object's estimate is only a lower bound.
        let mut logic = ControlLogic::new(cfg.clone(), poses.clone(), &shape, None).unwrap();
        let push = TeamPush {
            wrench: Vec3::new(0.3, 0.0, 0.0),
            all_pushing: true,
            at_reach: false,
        };
        for k in 0..40 {
            let t = 0.1 * f64::from(k);
            logic.update(t, &Pose2::identity(), Vec2::zeros(), 0.0, Some(push));
        }
        assert_eq!(logic.identified_friction(), None);
        // Sliding at 2 cm/s under 1.2 N: measured.
        for k in 0..60 {
            let t = 4.0 + 0.1 * f64::from(k);
            let x = 0.002 * f64::from(k);
            let slide = TeamPush {
                wrench: Vec3::new(1.2, 0.0, 0.0),
                ..push
            };
            logic.update(
                t,
                &Pose2::new(x, 0.0, 0.0),
                Vec2::new(0.02, 0.0),
                0.0,
                Some(slide),
            );
        }
        let f = logic.identified_friction().expect("measured once it slid");
        let e = logic.estimator.estimate();
        assert!((e.load.friction_force - 1.2).abs() < 0.2, "{e:?}");
        assert!((f - e.load.friction_force - 2.0 * e.force_std).abs() < 1e-12);
        // A prior is a measure from the start, as uncertain as the robots are told it is.
        let told = ObjectLoad::new(&shape, 0.48, 0.3).unwrap();
        let logic = ControlLogic::new(cfg, poses, &shape, Some(told)).unwrap();
        let e = logic.estimator.estimate();
        assert_eq!(e.load.friction_force, told.friction_force);
        assert_eq!(
            logic.identified_friction(),
            Some(told.friction_force + 2.0 * e.force_std)
        );
    }

    #[test]
    fn a_heavy_object_is_asked_its_margin_at_the_capped_lead() {
        let cfg = LogicConfig::default();
        let (v, rho, margin) = (
            cfg.reference_speed,
            cfg.characteristic_radius,
            1.0 + cfg.lead_margin,
        );
        let o = Pose2::new(0.0, 0.0, 0.0);
        // 50 N (64 robots' 17 kg box): the lead that slides it at v is beyond max_lead.
        let heavy = ObjectLoad {
            friction_force: 50.0,
            friction_torque: 8.0,
        };
        assert_eq!(carrot_lead(&cfg, &heavy), cfg.max_lead);
        let w = wrench_law(
            &cfg,
            &heavy,
            &o,
            &Pose2::new(cfg.max_lead, 0.0, 0.0),
            Vec2::zeros(),
            0.0,
        );
        let wanted = (50.0 + cfg.d_t * v) * margin;
        assert!((w.x - wanted).abs() < 1e-9, "{w:?} against {wanted}");
        // Turning by the capped lead: the friction torque with its margin.
        let w = wrench_law(
            &cfg,
            &heavy,
            &o,
            &Pose2::new(0.0, 0.0, cfg.max_lead / rho),
            Vec2::zeros(),
            0.0,
        );
        let wanted = (8.0 + cfg.d_tau * v / rho) * margin;
        assert!((w.z - wanted).abs() < 1e-9, "{w:?} against {wanted}");
        // Wherever the lead is not capped, the law is as written (gains exactly 1).
        for f in [0.2, 1.41, 5.9, 12.0, 19.0] {
            let load = ObjectLoad {
                friction_force: f,
                friction_torque: 0.15 * f,
            };
            if carrot_lead(&cfg, &load) < cfg.max_lead {
                assert_eq!(capped_lead_gains(&cfg, &load), (1.0, 1.0), "{f} N");
            }
        }
        // Nothing known: the law as written.
        let unknown = ObjectLoad {
            friction_force: 0.0,
            friction_torque: 0.0,
        };
        assert_eq!(capped_lead_gains(&cfg, &unknown), (1.0, 1.0));
    }

    #[test]
    fn friction_is_fed_forward_along_the_wanted_motion_and_fades_at_the_reference() {
        let load = ObjectLoad {
            friction_force: 13.0,
            friction_torque: 2.0,
        };
        let cfg = LogicConfig::default();
        let o = Pose2::new(0.0, 0.0, 0.0);
        // 13 N of friction is more than K_t · max_lead = 2.4 N: `Auto` feeds it forward.
        // Far behind the reference (beyond the ramp): μmg + the bounded PD part, along +x.
        let w = wrench_law(
            &cfg,
            &load,
            &o,
            &Pose2::new(0.06, 0.0, 0.0),
            Vec2::zeros(),
            0.0,
        );
        assert!(
            (w.x - (13.0 + 40.0 * 0.06)).abs() < 1e-9 && w.y.abs() < 1e-12,
            "{w:?}"
        );
        // Half the lead: half the friction.
        let w = wrench_law(
            &cfg,
            &load,
            &o,
            &Pose2::new(0.03, 0.0, 0.0),
            Vec2::zeros(),
            0.0,
        );
        assert!((w.x - (6.5 + 40.0 * 0.03)).abs() < 1e-9, "{w:?}");
        // At the reference: nothing.
        assert_eq!(
            wrench_law(&cfg, &load, &o, &o, Vec2::zeros(), 0.0),
            Vec3::zeros()
        );
        // Pure rotation beyond the lead (0.5 rad at ρ = 0.15 m is 7.5 cm): the friction torque.
        let w = wrench_law(
            &cfg,
            &load,
            &o,
            &Pose2::new(0.0, 0.0, 0.5),
            Vec2::zeros(),
            0.0,
        );
        assert!(
            (w.z - (2.0 + 0.6)).abs() < 1e-9 && w.x.abs() < 1e-12,
            "{w:?}"
        );
        // Switched off: the paper's law.
        let off = LogicConfig {
            friction_feedforward: FrictionFeedforward::Off,
            ..LogicConfig::default()
        };
        let w = wrench_law(
            &off,
            &load,
            &o,
            &Pose2::new(0.06, 0.0, 0.0),
            Vec2::zeros(),
            0.0,
        );
        assert!((w.x - 40.0 * 0.06).abs() < 1e-9);
        // A light object (1.4 N < 2.4 N): `Auto` leaves the paper's law alone, `On` does not.
        let light = ObjectLoad {
            friction_force: 1.4,
            friction_torque: 0.2,
        };
        let far = Pose2::new(0.06, 0.0, 0.0);
        let w = wrench_law(&cfg, &light, &o, &far, Vec2::zeros(), 0.0);
        assert!((w.x - 40.0 * 0.06).abs() < 1e-9);
        let on = LogicConfig {
            friction_feedforward: FrictionFeedforward::On,
            ..LogicConfig::default()
        };
        let w = wrench_law(&on, &light, &o, &far, Vec2::zeros(), 0.0);
        assert!((w.x - (1.4 + 40.0 * 0.06)).abs() < 1e-9);
    }

    #[test]
    fn carrot_advances_at_reference_speed_and_is_capped() {
        let mut l = straight();
        let o = Pose2::new(0.0, 0.0, 0.0);
        l.update(0.0, &o, Vec2::zeros(), 0.0, None);
        let out = l.update(1.0, &o, Vec2::zeros(), 0.0, None);
        // 1 s at 0.02 m/s: carrot 2 cm ahead, force K_t · 0.02 along +x (S = W here).
        assert!((out.reference.x - 0.02).abs() < 1e-9);
        assert!((out.f_d_s.x - 40.0 * 0.02).abs() < 1e-9 && out.f_d_s.y.abs() < 1e-12);
        // Object stuck: the carrot stops at max_lead.
        let mut out = l.update(2.0, &o, Vec2::zeros(), 0.0, None);
        for k in 3..100 {
            out = l.update(k as f64, &o, Vec2::zeros(), 0.0, None);
        }
        assert!((out.reference.x - 0.06).abs() < 1e-9);
        assert!((out.f_d_s.x - 40.0 * 0.06).abs() < 1e-9);
    }

    #[test]
    fn wrench_is_expressed_in_the_object_frame_and_saturated() {
        let l = straight();
        // Object rotated by +90°: a world +x error is −y in S.
        let o = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let r = Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2 + 1.0);
        let w = l.wrench(&o, &r, Vec2::zeros(), 0.0);
        assert!(w.x.abs() < 1e-12 && (w.y + 6.0).abs() < 1e-12, "{w:?}");
        assert!((w.z - 0.6).abs() < 1e-12);
    }

    #[test]
    fn torque_wraps_the_short_way_and_velocity_damps() {
        let cfg = LogicConfig::default();
        // −3 − 3 = −6 rad wraps to +0.283 rad: a positive torque (saturated), not a negative one.
        let w = wrench_law(
            &cfg,
            &ObjectLoad::NONE,
            &Pose2::new(0.0, 0.0, 3.0),
            &Pose2::new(0.0, 0.0, -3.0),
            Vec2::zeros(),
            0.0,
        );
        let expected = (cfg.k_tau * wrap_angle(-6.0)).clamp(-cfg.max_torque, cfg.max_torque);
        assert!(expected > 0.0 && (w.z - expected).abs() < 1e-12, "{w:?}");
        // On the reference and moving: damping alone, against the motion.
        let p = Pose2::identity();
        let w = wrench_law(&cfg, &ObjectLoad::NONE, &p, &p, Vec2::new(0.01, 0.0), 0.02);
        assert!((w.x + cfg.d_t * 0.01).abs() < 1e-12 && w.y == 0.0);
        assert!((w.z + cfg.d_tau * 0.02).abs() < 1e-12);
    }

    #[test]
    fn finishes_at_the_end() {
        let mut l = straight();
        let end = Pose2::new(1.0, 0.0, 0.0);
        let mut t = 0.0;
        // Walk the object along the path behind the carrot.
        for k in 0..=200 {
            let o = Pose2::new((k as f64 / 200.0).min(1.0), 0.0, 0.0);
            t += 1.0;
            l.update(t, &o, Vec2::zeros(), 0.0, None);
        }
        let out = l.update(t + 1.0, &end, Vec2::zeros(), 0.0, None);
        assert!(out.finished && (out.progress - 1.0).abs() < 1e-9);
    }

    #[test]
    fn demanded_wrench_on_pure_rotation_is_pure_torque() {
        let path = Path::new(
            vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.0, 0.0, 1.5)],
            0.2,
        )
        .unwrap();
        let w = demanded_wrench(&path, &LogicConfig::default(), &ObjectLoad::NONE, 0.05);
        assert!(w.x.abs() < 1e-12 && w.y.abs() < 1e-12 && w.z > 0.0);
    }

    /// The lead is the lag at which the law slides the object at the reference speed (closed
    /// form), with the margin; bounded by `max_lead`; `max_lead` without a known friction.
    #[test]
    fn the_carrot_leads_by_the_lag_that_slides_the_object_at_the_reference_speed() {
        let cfg = LogicConfig::default();
        // The L of l-circle: 360 g, μ = 0.3.
        let l = ObjectLoad {
            friction_force: 0.3 * 0.36 * 9.81,
            friction_torque: 0.3 * 0.36 * 9.81 * 0.15,
        };
        let lag = (l.friction_force + cfg.d_t * cfg.reference_speed) / cfg.k_t;
        let lead = carrot_lead(&cfg, &l);
        assert!(
            (lead - lag * (1.0 + cfg.lead_margin)).abs() < 1e-12,
            "{lead} vs {lag}"
        );
        assert!(lead < cfg.max_lead);
        // With the carrot standing at that lead, the law's force balances friction and damping
        // at (1 + margin)-ish of the reference speed: the object slides on, it is not launched.
        let v_terminal = (cfg.k_t * lead - l.friction_force) / cfg.d_t;
        assert!(v_terminal > cfg.reference_speed && v_terminal < 2.0 * cfg.reference_speed);
        // A heavy object: its friction is fed forward, and the lead is the lag at which the
        // proportional part and the ramped feed-forward together ask for what sliding at the
        // reference speed needs, with the margin — not the bound, where they asked F + 2.4 N.
        let heavy = ObjectLoad {
            friction_force: 13.0,
            friction_torque: 2.0,
        };
        assert!(feeds_friction(&cfg, &heavy));
        let lead = carrot_lead(&cfg, &heavy);
        assert!(lead < cfg.max_lead, "{lead}");
        let need = (13.0 + cfg.d_t * cfg.reference_speed) * (1.0 + cfg.lead_margin);
        let asked = cfg.k_t * lead + 13.0 * lead / cfg.max_lead;
        assert!((asked - need).abs() < 1e-9, "{asked} vs {need}");
        // The same from the law itself: at rest, the carrot `lead` ahead on a straight path.
        let w = wrench_law(
            &cfg,
            &heavy,
            &Pose2::new(0.0, 0.0, 0.0),
            &Pose2::new(lead, 0.0, 0.0),
            Vec2::zeros(),
            0.0,
        );
        assert!((w.x - need).abs() < 1e-9, "{w:?}");
        // Turning dominates for a wide, light object.
        let wide = ObjectLoad {
            friction_force: 0.5,
            friction_torque: 1.0,
        };
        let rho = cfg.characteristic_radius;
        let turning = rho * (1.0 + cfg.d_tau * cfg.reference_speed / rho) / cfg.k_tau;
        assert!(turning > (0.5 + cfg.d_t * cfg.reference_speed) / cfg.k_t);
        let expected = cfg.max_lead.min(turning * (1.0 + cfg.lead_margin));
        assert!((carrot_lead(&cfg, &wide) - expected).abs() < 1e-12);
        // Unknown or broken friction: the bound, never NaN.
        for bad in [
            ObjectLoad::NONE,
            ObjectLoad {
                friction_force: f64::NAN,
                friction_torque: 0.1,
            },
        ] {
            assert_eq!(carrot_lead(&cfg, &bad), cfg.max_lead);
        }
    }

    /// The verdict on an object the team cannot move, against its three conditions: the whole
    /// team pushing, the object not advancing `immovable_advance_m`, the formation at its reach.
    #[test]
    fn immovable_only_when_the_team_pushes_at_its_reach_and_the_object_does_not_advance() {
        let cfg = LogicConfig::default();
        let push = |at_reach| {
            Some(TeamPush {
                wrench: Vec3::new(3.0, 0.0, 0.0),
                all_pushing: true,
                at_reach,
            })
        };
        // When the verdict comes, for an object moving at `speed` under `push_at(period)`.
        let verdict = |speed: f64, seconds: f64, push_at: &dyn Fn(usize) -> Option<TeamPush>| {
            let mut l = straight();
            (0..=(seconds * 10.0) as usize).find_map(|k| {
                let t = k as f64 * 0.1;
                let obj = Pose2::new(speed * t, 0.0, 0.0);
                l.update(t, &obj, Vec2::new(speed, 0.0), 0.0, push_at(k));
                l.immovable().map(|_| t)
            })
        };
        // Standing, at reach: named after immovable_after_s of pushing.
        let t = verdict(0.0, 40.0, &|_| push(true)).expect("an object that stands at reach");
        assert!((t - cfg.immovable_after_s).abs() <= 0.15, "{t}");
        // Standing, but the formation could push harder: not yet.
        assert_eq!(verdict(0.0, 40.0, &|_| push(false)), None);
        // Creeping at 2 mm/s (1 cm in 5 s): movable, never named.
        assert_eq!(verdict(0.002, 60.0, &|_| push(true)), None);
        // A re-formation (the team out of Push at 5 s) that pushes no harder than the object
        // has withstood: the count goes on.
        let reforming = |k: usize| {
            push(true).map(|p| TeamPush {
                all_pushing: k != 50,
                ..p
            })
        };
        let t = verdict(0.0, 30.0, &reforming).expect("named in the second stretch");
        assert!((t - cfg.immovable_after_s).abs() <= 0.25, "{t}");
        // One that pushes harder (4 N after 3 N withstood) restarts it.
        let harder = |k: usize| {
            push(true).map(|p| TeamPush {
                all_pushing: k != 50,
                wrench: if k > 50 {
                    Vec3::new(4.0, 0.0, 0.0)
                } else {
                    p.wrench
                },
                ..p
            })
        };
        let t = verdict(0.0, 30.0, &harder).expect("named after the second stretch");
        assert!((t - 5.0 - cfg.immovable_after_s).abs() <= 0.25, "{t}");
    }
}
