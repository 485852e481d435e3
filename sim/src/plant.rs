//! The plant: one rigid polygonal object sliding on the floor and N Mecanum robots pushing it.
//!
//! One [`Plant::step`] (dt, default 1 ms) does, in this order:
//! 1. wheels: each wheel speed follows its (saturated) command with a first-order lag;
//! 2. explicit forces: the compliant sensor-tip force `F = max(0, k δ + c δ̇)` along each robot's
//!    x-axis, on the object at the tip and reversed on the robot; plus any external test load;
//! 3. velocity-level impulses by projected Gauss–Seidel ([`crate::solver`]): Coulomb friction with
//!    true stiction at the support points; the wheels' grip, which drives each robot body to its
//!    wheel-commanded velocity with an impulse bounded by the traction limit (no slip below it,
//!    slip above it: the same disc constraint as floor friction, with a moving target); and
//!    non-penetration of robot discs against the object's edges and each other (pushing through
//!    the disc is therefore physical, and unmeasured). The robot's turn rate follows its
//!    wheel-commanded rate the same way, within the traction torque. While the object clearly
//!    slides, its friction block reaches the same fixed point by Newton on its twist
//!    (`slide.rs`); while it sticks, by exact stick candidates;
//! 4. positions from the new velocities (semi-implicit Euler).
//!
//! The step allocates nothing: every buffer is sized in [`Plant::new`].

mod build;

use build::uniform_sums;

use crate::contact::{disc_edge_contacts, tip_penetration};
use crate::floor::{Cover, Floor};
use crate::mecanum::MecanumGeometry;
use crate::pressure::LinearDensity;
use crate::slide::SlideSupport;
use crate::solver::{
    self, Drive, FrictionPoint, FrictionSum, NormalContact, Other, SolveSettings, Velocities,
};
use crate::support::support_grid;
use crate::{SimError, SimParams};
use geometry::{Polygon, Pose2, Vec2, cross2};

/// A rotation with its sine and cosine evaluated once (a `Pose2` evaluates them on every use).
#[derive(Debug, Clone, Copy)]
struct Rot {
    c: f64,
    s: f64,
}

impl Rot {
    fn of(pose: &Pose2) -> Self {
        let (s, c) = pose.theta.sin_cos();
        Self { c, s }
    }
    #[inline]
    fn apply(self, v: Vec2) -> Vec2 {
        Vec2::new(self.c * v.x - self.s * v.y, self.s * v.x + self.c * v.y)
    }
    #[inline]
    fn inv(self, v: Vec2) -> Vec2 {
        Vec2::new(self.c * v.x + self.s * v.y, -self.s * v.x + self.c * v.y)
    }
}

/// A load applied to the object in its own frame (it turns with the object): for tests and for
/// disturbances in scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalLoad {
    /// Force, object frame, N.
    pub force_s: Vec2,
    /// Point of application in the object frame `S` (origin at the footprint's centroid), m.
    pub point_s: Vec2,
    /// Additional pure torque, N·m.
    pub torque_nm: f64,
}

/// State of the object: pose of its frame `S` (origin at the footprint's centroid, where the
/// mass centre is too unless `SimParams::center_of_mass_m` moves it) in `W`, and its velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObjectState {
    /// Pose of `S` in `W`.
    pub pose: Pose2,
    /// Velocity of the origin of `S`, world frame, m/s.
    pub velocity: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
}

/// One support point as [`Plant::support_points`] reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportState {
    /// Position in the object frame `S`, m.
    pub r_s: Vec2,
    /// Normal load the floor carries there, N.
    pub normal_n: f64,
    /// Friction coefficient of the floor under it.
    pub mu: f64,
}

/// A support point's share of the footprint, the pressure on it and the floor's coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SupportLoad {
    area: f64,
    /// N/m².
    pressure: f64,
    mu: f64,
}

/// State of one robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotBody {
    /// Pose of the robot frame (x = sensor axis) in `W`.
    pub pose: Pose2,
    /// Velocity of the centre, world frame, m/s.
    pub velocity: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
    /// Actual wheel speeds `[FL, FR, RL, RR]`, rad/s (what the encoders see; slipping wheels
    /// still turn).
    pub wheel_rad_s: [f64; 4],
    /// Commanded wheel speeds, rad/s (before saturation).
    pub wheel_cmd_rad_s: [f64; 4],
    /// True force in the sensor unit (what the load cell sees before offset and noise), N.
    pub sensor_force_n: f64,
    /// Compression δ of the sensor unit along its axis, m.
    pub sensor_compression_m: f64,
    /// Drive force the wheels transmitted in the last step, world frame, N.
    pub drive_force: Vec2,
}

/// The planar plant. See the module documentation for the model.
#[derive(Debug, Clone)]
pub struct Plant {
    params: SimParams,
    /// Footprint in the centroid frame `S` (what the world sees).
    shape: Polygon,
    /// Footprint about the mass centre (frame `B`: `S` shifted by `com`), what the step uses.
    body_shape: Polygon,
    /// Offset of the mass centre from the centroid in `S`; `None` when it is exactly zero.
    com: Option<Vec2>,
    /// Radius of the smallest disc about the mass centre containing the footprint.
    bound_radius: f64,
    mass: f64,
    /// About the mass centre.
    inertia: f64,
    /// The mass centre's state (frame `B`).
    body: ObjectState,
    /// The same motion as the centroid frame `S` moves: what [`Plant::object`] reports.
    object: ObjectState,
    robots: Vec<RobotBody>,
    load: ExternalLoad,
    /// Levers from the mass centre (object frame), bounds and warm-start impulses.
    points: Vec<FrictionPoint>,
    /// Each point's share of the footprint, pressure and current friction coefficient.
    support: Vec<SupportLoad>,
    floor: Floor,
    /// The pose the support's coefficients were last looked up at.
    floor_pose: Option<Pose2>,
    /// The one coefficient every point has, when the last look-up found one under all of them.
    floor_all: Option<f64>,
    slide: SlideSupport,
    friction_sum: FrictionSum,
    /// `Σ cap` (with patches or an offset) or `μ m g dt`.
    friction_impulse: f64,
    stick_j: f64,
    stick_d: Vec2,
    contacts: Vec<NormalContact>,
    warm: Vec<f64>,
    robot_v: Vec<Vec2>,
    drives: Vec<Drive>,
    geom: MecanumGeometry,
    wheel_alpha: f64,
    steps: u64,
    max_penetration: f64,
    last_iterations: usize,
}

impl Plant {
    /// Advances the plant by one step `dt_s`.
    pub fn step(&mut self) {
        if !self.floor.is_uniform() {
            self.update_floor();
        }
        let p = &self.params;
        let dt = p.dt_s;
        let n = self.robots.len();
        let e = self.body_shape.len();
        let obj_pose = self.body.pose;
        let obj_c = obj_pose.position();
        let obj_rot = Rot::of(&obj_pose);
        let to_obj = |q: Vec2| obj_rot.inv(q - obj_c);
        let reach = p.sensor_reach_m();

        // External load (object frame, follows the object).
        let f_ext = obj_rot.apply(self.load.force_s);
        let mut f_obj = f_ext;
        let lever = match self.com {
            None => self.load.point_s,
            Some(c) => self.load.point_s - c,
        };
        let mut tau_obj = cross2(obj_rot.apply(lever), f_ext) + self.load.torque_nm;

        for (r, drive) in self.robots.iter_mut().zip(self.drives.iter_mut()) {
            // 1. Wheel velocity loops.
            for k in 0..4 {
                let cmd =
                    r.wheel_cmd_rad_s[k].clamp(-p.wheel_speed_max_rad_s, p.wheel_speed_max_rad_s);
                r.wheel_rad_s[k] += (cmd - r.wheel_rad_s[k]) * self.wheel_alpha;
            }
            // 2a. Drive force towards the wheel-commanded twist, clipped by traction.
            let tw = self.geom.forward(r.wheel_rad_s);
            let rot = Rot::of(&r.pose);
            let v_target = rot.apply(Vec2::new(tw[0], tw[1]));
            drive.target = v_target;
            // Nothing else in the step exerts a torque on a robot (every contact normal and the
            // sensor force pass through its centre), so the turn rate is solved exactly here.
            let dl_max = p.traction_torque_max_nm * dt;
            let dl = ((tw[2] - r.omega) * p.robot_inertia_kg_m2).clamp(-dl_max, dl_max);
            r.omega += dl / p.robot_inertia_kg_m2;

            // 2b. Sensor tip: compliant, unilateral, along the robot's x-axis.
            let axis = Vec2::new(rot.c, rot.s);
            let tip = r.pose.position() + axis * reach;
            let tip_s = to_obj(tip);
            let delta = if tip_s.norm_squared() <= self.bound_radius * self.bound_radius {
                tip_penetration(&self.body_shape, tip_s, obj_rot.inv(axis))
            } else {
                0.0
            };
            // The damper acts on the penetration rate, which cannot exceed the bodies' relative
            // speed at the tip: δ *jumps* when the tip enters the footprint across a side edge
            // or a corner (a robot sliding along an edge past a corner), and that jump over one
            // 1 ms step, read as a rate, gave 40 N spikes from robots that barely moved. The
            // finite difference itself is kept (it is what keeps the axial spring consistent
            // with the energy it stores), only bounded.
            let delta_dot = if delta > 0.0 {
                let arm_r = tip - r.pose.position();
                let arm_o = tip - obj_c;
                let v_tip = r.velocity + Vec2::new(-arm_r.y, arm_r.x) * r.omega;
                let v_obj = self.body.velocity + Vec2::new(-arm_o.y, arm_o.x) * self.body.omega;
                let bound = (v_tip - v_obj).norm();
                ((delta - r.sensor_compression_m) / dt).clamp(-bound, bound)
            } else {
                0.0
            };
            let force = if delta > 0.0 {
                (p.sensor_stiffness_n_m * delta + p.sensor_damping_n_s_m * delta_dot).max(0.0)
            } else {
                0.0
            };
            r.sensor_compression_m = delta;
            r.sensor_force_n = force;
            f_obj += axis * force;
            tau_obj += cross2(tip - obj_c, axis * force);

            r.velocity -= axis * (force * dt / p.robot_mass_kg);
        }
        self.body.velocity += f_obj * (dt / self.mass);
        self.body.omega += tau_obj * (dt / self.inertia);

        // 3. Contacts at the current positions, warm-started from last step's impulses.
        self.contacts.clear();
        let radius = p.robot_radius_m;
        let inv_m = 1.0 / self.mass;
        let inv_i = 1.0 / self.inertia;
        let inv_mr = 1.0 / p.robot_mass_kg;
        // Capped so that a large overlap (a bad initial placement) is undone gently, not fired apart.
        let bias_of = |depth: f64| {
            (p.contact_baumgarte * (depth - p.contact_slop_m).max(0.0) / dt)
                .min(p.contact_max_correction_m_s)
        };
        let mut max_pen = self.max_penetration;
        for i in 0..n {
            let c_s = to_obj(self.robots[i].pose.position());
            if c_s.norm_squared() < (self.bound_radius + radius).powi(2) {
                let (contacts, warm) = (&mut self.contacts, &self.warm);
                disc_edge_contacts(&self.body_shape, c_s, radius, |c| {
                    max_pen = max_pen.max(c.depth);
                    let rn = cross2(c.point, c.normal);
                    let key = i * (e + n) + c.edge;
                    contacts.push(NormalContact {
                        robot: i,
                        other: Other::Object {
                            r: c.point,
                            n_s: c.normal,
                        },
                        n: obj_rot.apply(c.normal),
                        bias: bias_of(c.depth),
                        m_eff: 1.0 / (inv_mr + inv_m + rn * rn * inv_i),
                        lambda: warm[key],
                        key,
                    });
                });
            }
            for j in (i + 1)..n {
                let d = self.robots[i].pose.position() - self.robots[j].pose.position();
                let dist = d.norm();
                if dist < 2.0 * radius {
                    let depth = 2.0 * radius - dist;
                    max_pen = max_pen.max(depth);
                    let nrm = if dist > 1e-12 {
                        d / dist
                    } else {
                        Vec2::new(1.0, 0.0)
                    };
                    let key = i * (e + n) + e + j;
                    self.contacts.push(NormalContact {
                        robot: i,
                        other: Other::Robot(j),
                        n: nrm,
                        bias: bias_of(depth),
                        m_eff: 1.0 / (2.0 * inv_mr),
                        lambda: self.warm[key],
                        key,
                    });
                }
            }
        }
        self.max_penetration = max_pen;

        // 4. PGS on friction and contact impulses.
        for (v, r) in self.robot_v.iter_mut().zip(&self.robots) {
            *v = r.velocity;
        }
        let mut vel = Velocities {
            obj_v: obj_rot.inv(self.body.velocity),
            obj_w: self.body.omega,
            inv_m,
            inv_i,
            robot_v: &mut self.robot_v,
            inv_m_robot: inv_mr,
        };
        solver::warm_start(&self.friction_sum, &self.contacts, &self.drives, &mut vel);
        let settings = SolveSettings {
            max_iter: p.pgs_iterations,
            tol: p.pgs_tolerance_m_s,
            reach: self.bound_radius,
            friction_impulse: self.friction_impulse,
            lever: (self.inertia / self.mass).sqrt(),
            rel_tol: p.pgs_sliding_rel_tol,
            sliding_speed: p.pgs_sliding_speed_m_s,
            stick_j: self.stick_j,
            stick_d: self.stick_d,
        };
        self.last_iterations = solver::solve(
            &mut self.points,
            &mut self.friction_sum,
            &mut self.contacts,
            &mut self.drives,
            &mut vel,
            &settings,
            &mut self.slide,
        );
        self.body.velocity = obj_rot.apply(vel.obj_v);
        self.body.omega = vel.obj_w;
        self.warm.iter_mut().for_each(|w| *w = 0.0);
        for c in &self.contacts {
            self.warm[c.key] = c.lambda;
        }

        // 5. Positions.
        for ((r, v), d) in self.robots.iter_mut().zip(&self.robot_v).zip(&self.drives) {
            r.velocity = *v;
            r.drive_force = d.lambda / dt;
            r.pose = Pose2::new(
                r.pose.x + v.x * dt,
                r.pose.y + v.y * dt,
                r.pose.theta + r.omega * dt,
            );
        }
        let o = &mut self.body;
        o.pose = Pose2::new(
            o.pose.x + o.velocity.x * dt,
            o.pose.y + o.velocity.y * dt,
            o.pose.theta + o.omega * dt,
        );
        self.steps += 1;
        self.sync_view();
    }

    /// Gives every support point the friction coefficient of the floor where it stands now; where
    /// one changed, its impulse bound (the warm-start impulse is pulled into the new disc) and the
    /// support's sums follow. Nothing to do while the object has not moved, or while one
    /// coefficient lies under all of it and every point has it already.
    fn update_floor(&mut self) {
        let pose = self.body.pose;
        if self.floor_pose == Some(pose) {
            return;
        }
        self.floor_pose = Some(pose);
        let centre = pose.position();
        let rot = Rot::of(&pose);
        let all = match self.floor.prepare(centre, self.bound_radius) {
            Cover::All(mu) if self.floor_all == Some(mu) => return,
            Cover::All(mu) => Some(mu),
            Cover::Mixed => None,
        };
        self.floor_all = all;
        let dt = self.params.dt_s;
        let (mut changed, mut clamped) = (false, false);
        for (k, pt) in self.points.iter_mut().enumerate() {
            let s = &mut self.support[k];
            let mu = match all {
                Some(mu) => mu,
                None => self.floor.mu_at(centre + rot.apply(pt.r)),
            };
            if mu == s.mu {
                continue;
            }
            s.mu = mu;
            let cap = mu * s.pressure * s.area * dt;
            pt.cap = cap;
            self.slide.set_cap(k, cap);
            let n = pt.lambda.norm();
            if n > cap {
                pt.lambda = if n > 0.0 {
                    pt.lambda * (cap / n)
                } else {
                    Vec2::zeros()
                };
                clamped = true;
            }
            changed = true;
        }
        if clamped {
            let (mut f, mut t) = (Vec2::zeros(), 0.0);
            for pt in &self.points {
                f += pt.lambda;
                t += cross2(pt.r, pt.lambda);
            }
            self.friction_sum = FrictionSum {
                force: f,
                torque: t,
            };
        }
        if changed {
            self.refresh_support_sums();
        }
    }

    /// The friction scale `Σ cap` and the stick corrections' `Σ c_k ‖r_k‖²` and `Σ c_k r_k`
    /// (`c_k = cap_k / Σ cap`) of the current bounds: for a support whose bounds are not
    /// proportional to a pressure with its resultant at the mass centre.
    fn refresh_support_sums(&mut self) {
        if self.com.is_none() && self.support.iter().all(|s| s.mu == self.params.mu) {
            // Off every patch again: exactly the sums of a floor without patches.
            (self.friction_impulse, self.stick_j) =
                uniform_sums(&self.points, &self.params, self.mass);
            self.stick_d = Vec2::zeros();
            return;
        }
        let total: f64 = self.points.iter().map(|p| p.cap).sum();
        self.friction_impulse = total;
        if total > 0.0 {
            let (mut j, mut d) = (0.0, Vec2::zeros());
            for p in &self.points {
                let c = p.cap / total;
                j += c * p.r.norm_squared();
                d += p.r * c;
            }
            self.stick_j = j;
            self.stick_d = d;
        } else {
            // Frictionless floor under the whole object: the stick corrections never apply.
            self.stick_j = 0.0;
            self.stick_d = Vec2::zeros();
        }
    }

    /// The object's state as seen from outside (the footprint's centroid frame) from the state
    /// of its mass centre.
    fn sync_view(&mut self) {
        self.object = match self.com {
            None => self.body,
            Some(c) => {
                let b = &self.body;
                let rc = b.pose.rotate(c);
                ObjectState {
                    pose: Pose2::new(b.pose.x - rc.x, b.pose.y - rc.y, b.pose.theta),
                    velocity: b.velocity - Vec2::new(-rc.y, rc.x) * b.omega,
                    omega: b.omega,
                }
            }
        };
    }

    /// Sets a robot's wheel-speed command `[FL, FR, RL, RR]`, rad/s. Non-finite values command
    /// zero (the HAL backend rejects them before they get here).
    pub fn set_wheel_command(&mut self, robot: usize, rad_s: [f64; 4]) -> Result<(), SimError> {
        let count = self.robots.len();
        let r = self.robots.get_mut(robot).ok_or(SimError::NoSuchRobot {
            index: robot,
            count,
        })?;
        r.wheel_cmd_rad_s = rad_s.map(|w| if w.is_finite() { w } else { 0.0 });
        Ok(())
    }

    /// Sets the external load on the object (replaces the previous one).
    pub fn set_object_load(&mut self, load: ExternalLoad) {
        self.load = load;
    }

    /// Overrides the object's velocity (of the origin of `S`, world frame) — for tests and
    /// scenario initial conditions.
    pub fn set_object_velocity(&mut self, velocity: Vec2, omega: f64) {
        self.body.velocity = match self.com {
            None => velocity,
            Some(c) => {
                let rc = self.body.pose.rotate(c);
                velocity + Vec2::new(-rc.y, rc.x) * omega
            }
        };
        self.body.omega = omega;
        self.sync_view();
    }

    /// The object's state.
    pub fn object(&self) -> &ObjectState {
        &self.object
    }

    /// All robots' states, in robot-index order.
    pub fn robots(&self) -> &[RobotBody] {
        &self.robots
    }

    /// One robot's state.
    pub fn robot(&self, robot: usize) -> Result<&RobotBody, SimError> {
        self.robots.get(robot).ok_or(SimError::NoSuchRobot {
            index: robot,
            count: self.robots.len(),
        })
    }

    /// The object's outline in its frame `S` (centroid at the origin).
    pub fn shape(&self) -> &Polygon {
        &self.shape
    }

    /// Where the mass centre lies in `S` (zero unless `SimParams::center_of_mass_m` moves it), m.
    pub fn center_of_mass(&self) -> Vec2 {
        self.com.unwrap_or_else(Vec2::zeros)
    }

    /// The support points as the floor carries them now: position in `S`, normal load and the
    /// friction coefficient of the floor under it.
    pub fn support_points(&self) -> impl Iterator<Item = SupportState> + '_ {
        let c = self.center_of_mass();
        self.points
            .iter()
            .zip(&self.support)
            .map(move |(p, s)| SupportState {
                r_s: p.r + c,
                normal_n: s.pressure * s.area,
                mu: s.mu,
            })
    }

    /// Object mass, kg.
    pub fn object_mass(&self) -> f64 {
        self.mass
    }

    /// Object moment of inertia about its centre of mass, kg·m².
    pub fn object_inertia(&self) -> f64 {
        self.inertia
    }

    /// Number of support points under the object.
    pub fn support_point_count(&self) -> usize {
        self.points.len()
    }

    /// Friction wrench the floor exerted on the object in the last step: force in the world
    /// frame, N, and torque about the origin of `S` (the footprint's centroid), N·m.
    pub fn friction_wrench(&self) -> (Vec2, f64) {
        let dt = self.params.dt_s;
        let s = &self.friction_sum;
        let f = self.body.pose.rotate(s.force) / dt;
        let tau = s.torque / dt;
        match self.com {
            None => (f, tau),
            Some(c) => (f, tau + cross2(self.body.pose.rotate(c), f)),
        }
    }

    /// Kinetic energy of object and robots, J.
    pub fn kinetic_energy(&self) -> f64 {
        let o = &self.body;
        let mut e =
            0.5 * self.mass * o.velocity.norm_squared() + 0.5 * self.inertia * o.omega * o.omega;
        for r in &self.robots {
            e += 0.5 * self.params.robot_mass_kg * r.velocity.norm_squared()
                + 0.5 * self.params.robot_inertia_kg_m2 * r.omega * r.omega;
        }
        e
    }

    /// Largest disc overlap (robot–object edge or robot–robot) seen at any step so far, m.
    pub fn max_penetration_m(&self) -> f64 {
        self.max_penetration
    }

    /// Gauss–Seidel friction sweeps used in the last step (0 when the warm start, a stick candidate
    /// or the sliding Newton solve already solved it).
    pub fn last_pgs_iterations(&self) -> usize {
        self.last_iterations
    }

    /// Steps taken since construction.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// Simulated time since construction, s.
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.params.dt_s
    }

    /// The parameters the plant was built with.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The Mecanum geometry of the robots.
    pub fn mecanum(&self) -> MecanumGeometry {
        self.geom
    }
}
