//! Building the plant: the object's support (its friction points, the pressure under an
//! off-centre mass, the floor's patches), the robots' bodies, and every buffer the step uses —
//! sized once here, so that [`Plant::step`] allocates nothing.

use super::*;

/// `μ m g dt` and `Σ c_k ‖r_k‖²` (`c_k = cap_k / Σ cap`) of a support under a uniform pressure on
/// a floor of one coefficient, where the first moment `Σ c_k r_k` vanishes.
pub(super) fn uniform_sums(points: &[FrictionPoint], params: &SimParams, mass: f64) -> (f64, f64) {
    let cap_total: f64 = points.iter().map(|p| p.cap).sum();
    let stick_j = if cap_total > 0.0 {
        points
            .iter()
            .map(|p| p.cap / cap_total * p.r.norm_squared())
            .sum()
    } else {
        0.0 // frictionless floor: the stick correction never applies
    };
    (
        params.mu * mass * params.gravity_m_s2 * params.dt_s,
        stick_j,
    )
}

impl Plant {
    /// Builds the plant. `shape` may be given in any frame: it is re-centred on its centroid, and
    /// `object_pose` is the pose of that frame `S` in `W`. The mass centre lies at
    /// `params.center_of_mass_m` in `S` (refused outside the footprint or where the floor could
    /// not carry it: [`crate::pressure`]); the floor has `params.floor_zones` over `params.mu`.
    /// Robots start at rest.
    pub fn new(
        params: &SimParams,
        shape: &Polygon,
        object_pose: Pose2,
        robot_poses: &[Pose2],
    ) -> Result<Self, SimError> {
        params.validate()?;
        if !object_pose.is_finite() {
            return Err(SimError::NonFinitePose {
                what: "object".into(),
            });
        }
        if let Some(i) = robot_poses.iter().position(|p| !p.is_finite()) {
            return Err(SimError::NonFinitePose {
                what: format!("robot {i}"),
            });
        }
        let (shape, _) = shape.centered();
        let mass = params.areal_density_kg_m2 * shape.area();
        let grid = support_grid(&shape, params.support_spacing(shape.area()))?;
        let [cx, cy] = params.center_of_mass_m;
        let com = (cx != 0.0 || cy != 0.0).then(|| Vec2::new(cx, cy));
        // N per m² of footprint under each support point.
        let (inertia, pressures, body_shape) = match com {
            None => {
                let pressure = params.gravity_m_s2 * params.areal_density_kg_m2;
                (
                    mass * shape.polar_inertia_per_mass(),
                    vec![pressure; grid.len()],
                    shape.clone(),
                )
            }
            Some(c) => {
                let rho = LinearDensity::fit(&shape, &grid, mass, c)?;
                let moved = Polygon::new(shape.vertices().iter().map(|v| v - c).collect())
                    .map_err(|e| SimError::CenterOfMass {
                        x: c.x,
                        y: c.y,
                        reason: e.to_string(),
                    })?;
                (
                    rho.inertia_about(&shape, c),
                    grid.iter()
                        .map(|s| params.gravity_m_s2 * rho.at(s.r))
                        .collect(),
                    moved,
                )
            }
        };
        let support: Vec<SupportLoad> = grid
            .iter()
            .zip(&pressures)
            .map(|(s, &pressure)| SupportLoad {
                area: s.area,
                pressure,
                mu: params.mu,
            })
            .collect();
        let points: Vec<FrictionPoint> = grid
            .iter()
            .zip(&support)
            .map(|(s, l)| {
                let r = match com {
                    None => s.r,
                    Some(c) => s.r - c,
                };
                let m_eff = 1.0 / (1.0 / mass + r.norm_squared() / inertia);
                FrictionPoint {
                    r,
                    cap: params.mu * l.pressure * l.area * params.dt_s,
                    m_eff,
                    inv_m_eff2: 1.0 / (m_eff * m_eff),
                    lambda: Vec2::zeros(),
                }
            })
            .collect();
        let slide = SlideSupport::new(points.iter().map(|p| (p.r.x, p.r.y, p.cap, p.m_eff)));
        let (friction_impulse, stick_j) = uniform_sums(&points, params, mass);
        let n = robot_poses.len();
        let e = shape.len();
        let robots = robot_poses
            .iter()
            .map(|&pose| RobotBody {
                pose,
                ..RobotBody::default()
            })
            .collect();
        let wheel_alpha = if params.wheel_lag_s > 0.0 {
            1.0 - (-params.dt_s / params.wheel_lag_s).exp()
        } else {
            1.0
        };
        let body_pose = match com {
            None => object_pose,
            Some(c) => {
                let rc = object_pose.rotate(c);
                Pose2::new(
                    object_pose.x + rc.x,
                    object_pose.y + rc.y,
                    object_pose.theta,
                )
            }
        };
        let body = ObjectState {
            pose: body_pose,
            ..ObjectState::default()
        };
        let mut plant = Self {
            bound_radius: body_shape.max_radius(),
            params: params.clone(),
            shape,
            body_shape,
            com,
            mass,
            inertia,
            body,
            object: body,
            robots,
            load: ExternalLoad::default(),
            points,
            support,
            floor: Floor::new(params)?,
            floor_pose: None,
            floor_all: None,
            slide,
            friction_sum: FrictionSum::default(),
            friction_impulse,
            stick_j,
            stick_d: Vec2::zeros(),
            contacts: Vec::with_capacity(n * (e + n)),
            warm: vec![0.0; n * (e + n)],
            robot_v: vec![Vec2::zeros(); n],
            drives: vec![
                Drive {
                    target: Vec2::zeros(),
                    cap: params.traction_force_max_n * params.dt_s,
                    lambda: Vec2::zeros(),
                };
                n
            ],
            geom: MecanumGeometry {
                wheel_radius: params.wheel_radius_m,
                half_wheelbase: params.half_wheelbase_m,
                half_track: params.half_track_m,
            },
            wheel_alpha,
            steps: 0,
            max_penetration: 0.0,
            last_iterations: 0,
        };
        if plant.com.is_some() {
            plant.refresh_support_sums();
        }
        if !plant.floor.is_uniform() {
            plant.update_floor();
        }
        plant.sync_view();
        Ok(plant)
    }
}
