//! The top-level scenario schema and its cross-section validation.

use crate::error::ScenarioError;
use crate::faults::{FaultPlan, FaultSpec};
use crate::floor::FloorSpec;
use crate::lab::Lab;
use crate::object::{Object, ObjectSpec};
use crate::path::PathSpec;
use crate::robots::RobotsSpec;
use geometry::Pose2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A value of the robot's own configuration that differs from the simulator's model of it
/// ([`Scenario::model_mismatches`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelMismatch {
    /// The field of `[robot.mecanum]`.
    pub robot_field: &'static str,
    /// Its value.
    pub robot: f64,
    /// The field of `[sim]` that models it.
    pub sim_field: &'static str,
    /// Its value.
    pub sim: f64,
}

impl std::fmt::Display for ModelMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "[robot.mecanum] {} = {} but [sim] {} = {}",
            self.robot_field, self.robot, self.sim_field, self.sim
        )
    }
}

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (the file stem by convention).
    pub name: String,
    /// What the scenario reproduces.
    #[serde(default)]
    pub description: String,
    /// Default seed of the run (`--seed` overrides).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The run is a failure if the path is not completed within this time, s.
    #[serde(default = "default_time_limit")]
    pub time_limit: f64,
    /// Admissible workspace.
    #[serde(default)]
    pub lab: Lab,
    /// The object as it is, and (`[object.prior]`) what the robots are told of it.
    pub object: ObjectSpec,
    /// The floor's patches of other friction (`[[floor.zones]]`).
    #[serde(default, skip_serializing_if = "FloorSpec::is_empty")]
    pub floor: FloorSpec,
    /// The robots.
    pub robots: RobotsSpec,
    /// The object's path; its first pose is where the object starts.
    pub path: PathSpec,
    /// Control logic (desired wrench from the path).
    #[serde(default)]
    pub logic: control::logic::LogicConfig,
    /// The organizers: the shared problem (3) (`[organization.problem]`; its `f_max` and
    /// `d_min` are taken from `[robots]`: `max_force`, `min_distance`) and each organizer's own
    /// section (`[organization.force]`, …); an untagged `[organization]` is the force-based one's
    /// (see `organization::registry`).
    #[serde(default)]
    pub organization: organization::OrganizationConfig,
    /// Onboard runtime of every robot (modes, hybrid controller, QP, filters, safety, its
    /// `[robot.mecanum]` geometry and limits). A robot on hardware runs it as written
    /// ([`Scenario::robot_config_deployed`]); a simulated robot takes the Mecanum geometry
    /// from `[sim]` ([`Scenario::robot_config_for_sim`]), so its model and its plant agree.
    #[serde(default)]
    pub robot: control::robot::RobotConfig,
    /// Simulator parameters. `mu`, the areal density, the centre of mass, the floor's patches
    /// and the robot dimensions are taken from `[object]`, `[floor]` and `[robots]`.
    #[serde(default)]
    pub sim: sim_params::SimParams,
    /// Network faults of the in-process bus (latency, loss, duplication, reordering).
    #[serde(default)]
    pub network: comms::FaultConfig,
    /// Faults at given times (`[[faults]]`: robot loss, tracking dropout, load-cell fault,
    /// network partition, loss burst); see [`Scenario::fault_plan`] and docs/faults.md.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultSpec>,
    /// Negotiation protocol.
    #[serde(default)]
    pub negotiation: organization::negotiation::NegotiationConfig,
    /// Navigation grid (the lab bounds and robot radius come from `[lab]` and `[robots]`).
    #[serde(default)]
    pub navigation: organization::navigation::NavConfig,
    /// How the team sets up after adopting a formation (`[setup]`: the team planner's settings
    /// and its progress watch).
    #[serde(default)]
    pub setup: organization::SetupConfig,
    /// Re-planning period of each robot's organizer, s.
    #[serde(default = "default_organizer_period")]
    pub organizer_period: f64,
    /// Least time a working formation is kept before a merely better (cheaper) one replaces it,
    /// s. Unset (the default): a formation is replaced only when it can no longer exert the
    /// current and look-ahead wrenches — a reorganization costs the team its whole set-up
    /// (back off, drive round, approach, contact: 8–12 s on the paper's objects), which the
    /// formation cost, a heuristic (paper §3), does not weigh.
    #[serde(default)]
    pub formation_min_hold: Option<f64>,
    /// Every robot's safety stops it (a latched standstill, which ends the run) when the
    /// object's centre of mass, as the robot tracks it, is farther than this from the path, m.
    /// The one path-error limit: copied into each robot's `safety.path_error_limit_m`.
    #[serde(default = "default_path_error_limit")]
    pub path_error_limit: f64,
}

fn default_organizer_period() -> f64 {
    0.5
}
fn default_path_error_limit() -> f64 {
    0.15
}

fn default_seed() -> u64 {
    1
}
fn default_time_limit() -> f64 {
    600.0
}

impl Scenario {
    /// Parses and validates a scenario from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let parse_error = |message: String| ScenarioError::Parse {
            origin: origin.to_string(),
            message,
        };
        let s: Scenario = toml::from_str(text).map_err(|e| parse_error(e.to_string()))?;
        let written: toml::Value = toml::from_str(text).map_err(|e| parse_error(e.to_string()))?;
        s.check_array_lengths(&written)?;
        s.validate()?;
        Ok(s)
    }

    /// Every array of the file at the length its field holds (`crate::exact`): the parser cuts
    /// a longer array to a fixed-size field's length without a word.
    fn check_array_lengths(&self, written: &toml::Value) -> Result<(), ScenarioError> {
        let internal = |e: String| {
            ScenarioError::invalid("(scenario)", format!("cannot be serialized again: {e}"))
        };
        let mut held = toml::Value::try_from(self).map_err(|e| internal(e.to_string()))?;
        // `[organization]` is kept as written until an organizer parses its section: compare
        // with what the sections' configs hold.
        if let (Some(toml::Value::Table(w)), toml::Value::Table(h)) =
            (written.get("organization"), &mut held)
        {
            let org = self
                .organization
                .held_in_layout_of(w)
                .map_err(|e| ScenarioError::invalid("organization", e.to_string()))?;
            h.insert("organization".into(), toml::Value::Table(org));
        }
        match crate::exact::first_length_mismatch(written, &held) {
            Some(m) => Err(ScenarioError::invalid(
                m.field,
                format!(
                    "{} values written where the field holds {}: an array longer than its meaning is refused, not cut",
                    m.written, m.held
                ),
            )),
            None => Ok(()),
        }
    }

    /// A scenario named on a command line: a file when `arg` names one (or looks like a path:
    /// it ends in `.toml` or has a `/`, so a missing file is reported as such), otherwise a
    /// built-in scenario by name (`rect-square`, …).
    pub fn from_arg(arg: &str) -> Result<Self, ScenarioError> {
        let path = Path::new(arg);
        if path.exists() || arg.ends_with(".toml") || arg.contains('/') {
            return Self::load(path);
        }
        crate::builtin::builtin(arg)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The validated object (footprint in S, mass, friction).
    pub fn object(&self) -> Result<Object, ScenarioError> {
        self.object.build()
    }

    /// The object's true friction against the floor (`[object]` mass and friction, uniform
    /// pressure, ignoring `[[floor.zones]]`): the simulator's truth, which the robots are not
    /// told (they start from [`Self::prior_load`] and identify the load while pushing).
    pub fn object_load(&self) -> Result<control::friction::ObjectLoad, ScenarioError> {
        let object = self.object()?;
        control::friction::ObjectLoad::new(&object.shape, object.mass, object.friction)
            .map_err(|e| ScenarioError::invalid("object", e.to_string()))
    }

    /// The friction the robots are told of (`[object.prior]`'s mass and friction over the
    /// object's shape), or `None` when they are told nothing but the shape.
    pub fn prior_load(&self) -> Result<Option<control::friction::ObjectLoad>, ScenarioError> {
        let object = self.object()?;
        self.object
            .prior
            .map(|prior| {
                control::friction::ObjectLoad::new(&object.shape, prior.mass, prior.friction)
                    .map_err(|e| ScenarioError::invalid("object.prior", e.to_string()))
            })
            .transpose()
    }

    /// The floor's patches as the simulator takes them (lab frame; later ones on top).
    pub fn floor_zones(&self) -> Vec<sim_params::FloorZone> {
        self.floor.zones()
    }

    /// Simulator parameters with the object as it is — friction, density, centre of mass — the
    /// floor's patches and the robots' size: everything the plant is to know of the truth.
    pub fn sim_params(&self) -> Result<sim_params::SimParams, ScenarioError> {
        let object = self.object()?;
        let mut p = self.sim.clone();
        p.mu = object.friction;
        p.areal_density_kg_m2 = object.mass / object.shape.area();
        p.center_of_mass_m = [object.center_of_mass.x, object.center_of_mass.y];
        p.floor_zones = self.floor_zones();
        p.robot_radius_m = self.robots.radius;
        p.sensor_length_m = self.robots.sensor_length;
        p.validate().map_err(sim_error)?;
        Ok(p)
    }

    /// The robots' onboard configuration as deployed on a robot (`cotransport-robot --hal
    /// can|rpi`): `[robot]` as written — its `[robot.mecanum]` geometry and limits included —
    /// with the scenario's lab as the safety's workspace and its path-error limit. Where it
    /// differs from what `[sim]` models, [`Scenario::model_mismatches`] says so (`cotransport
    /// check` prints it).
    pub fn robot_config_deployed(&self) -> Result<control::robot::RobotConfig, ScenarioError> {
        let mut c = self.robot.clone();
        c.safety.workspace.x_min_m = self.lab.min[0];
        c.safety.workspace.y_min_m = self.lab.min[1];
        c.safety.workspace.x_max_m = self.lab.max[0];
        c.safety.workspace.y_max_m = self.lab.max[1];
        c.safety.path_error_limit_m = self.path_error_limit;
        // The approach MPC's boxes keep the planner's object clearance from the object's side
        // walls (control/src/approach/corridor.rs): the robot's radius and the margin the
        // planner keeps.
        c.approach.corridor.object_clearance = self.robots.radius + self.navigation.object_margin;
        // Every scenario run watches for a stuck load cell; only a robot's own section may set
        // another threshold.
        c.safety
            .load_cell_stuck_after_s
            .get_or_insert(safety::LOAD_CELL_STUCK_AFTER_S);
        c.mecanum
            .validate()
            .map_err(|e| ScenarioError::invalid("robot.mecanum", e.to_string()))?;
        Ok(c)
    }

    /// The onboard configuration of a simulated robot: [`Scenario::robot_config_deployed`]
    /// with the Mecanum geometry and wheel-speed limit of the robot `[sim]` models, so that the
    /// simulated robot's controller knows its plant (a robot on hardware knows only its own
    /// `[robot.mecanum]`).
    pub fn robot_config_for_sim(&self) -> Result<control::robot::RobotConfig, ScenarioError> {
        let p = self.sim_params()?;
        let mut c = self.robot_config_deployed()?;
        c.mecanum.wheel_radius = p.wheel_radius_m;
        c.mecanum.lx = p.half_wheelbase_m;
        c.mecanum.ly = p.half_track_m;
        c.mecanum.max_wheel_speed = p.wheel_speed_max_rad_s;
        Ok(c)
    }

    /// Where the robot's own configuration (`[robot.mecanum]`) differs from the robot `[sim]`
    /// models: a robot on hardware drives by the former, the simulator by the latter, so a
    /// simulation of this scenario is not a simulation of the deployed robot there. Empty when
    /// they agree (to 1e-9, relative).
    pub fn model_mismatches(&self) -> Result<Vec<ModelMismatch>, ScenarioError> {
        let p = self.sim_params()?;
        let m = &self.robot.mecanum;
        let pairs = [
            (
                "wheel_radius",
                m.wheel_radius,
                "wheel_radius_m",
                p.wheel_radius_m,
            ),
            ("lx", m.lx, "half_wheelbase_m", p.half_wheelbase_m),
            ("ly", m.ly, "half_track_m", p.half_track_m),
            (
                "max_wheel_speed",
                m.max_wheel_speed,
                "wheel_speed_max_rad_s",
                p.wheel_speed_max_rad_s,
            ),
        ];
        Ok(pairs
            .into_iter()
            .filter(|(_, robot, _, sim)| {
                let agree = (robot - sim).abs() <= 1e-9 * robot.abs().max(sim.abs());
                // NaN never passes as agreement.
                !agree
            })
            .map(|(robot_field, robot, sim_field, sim)| ModelMismatch {
                robot_field,
                robot,
                sim_field,
                sim,
            })
            .collect())
    }

    /// The scenario's `[[faults]]`, typed for the layers that inject them: `sensors` for
    /// `sim::SimWorld::set_sensor_faults`, [`FaultPlan::network_schedule`] for
    /// [`comms::InProcessNetwork::set_schedule`], `robot_losses` for the runner's nodes.
    pub fn fault_plan(&self) -> Result<FaultPlan, ScenarioError> {
        crate::faults::validate(&self.faults, self.robots.count, self.time_limit)?;
        FaultPlan::from_specs(&self.faults, self.seed)
    }

    /// The scenario's `[[faults]]` and `extra` robot losses (a command line's `--kill-robot`,
    /// named `extra_name` in errors) under the one rule of [`crate::faults::validate_named`],
    /// for a run that ends at `limit` (the scenario's time limit, or a command line's).
    pub fn check_faults_for_run(
        &self,
        extra: &[crate::RobotLoss],
        extra_name: &str,
        limit: crate::faults::RunLimit<'_>,
    ) -> Result<(), ScenarioError> {
        let file = self.faults.len();
        let specs: Vec<FaultSpec> = self
            .faults
            .iter()
            .cloned()
            .chain(extra.iter().map(|l| FaultSpec::RobotLoss {
                robot: l.robot,
                at: l.at.into(),
            }))
            .collect();
        crate::faults::validate_named(&specs, self.robots.count, limit, &|i, name| {
            if i < file {
                format!("faults[{i}].{name}")
            } else {
                let part = if name == "robot" {
                    "the robot before @"
                } else {
                    "the time after @"
                };
                format!("{extra_name} ({part})")
            }
        })
    }

    /// Navigation grid configuration for this lab and these robots.
    pub fn nav_config(&self) -> organization::navigation::NavConfig {
        let mut c = self.navigation.clone();
        c.lab_min = self.lab.min;
        c.lab_max = self.lab.max;
        c.robot_radius = self.robots.radius;
        c.standoff = self.robot.modes.standoff;
        // Paths must stay clear of the safety's workspace margin, or a robot going round the
        // object near a wall latches a standstill.
        c.wall_margin = c
            .wall_margin
            .max(self.robot.safety.workspace.margin_m + 0.03);
        // The robots' follower may cut a corner by its waypoint tolerance; keep that much more
        // clearance from the object than the grid's own margin.
        c.object_margin = c
            .object_margin
            .max(self.robot.modes.waypoint_tolerance + 0.02);
        c
    }

    /// Problem (3) of this scenario: the shared `[organization.problem]` with the robots' force
    /// limit and spacing.
    pub fn formation_params(&self) -> organization::FormationParams {
        let mut p = self.organization.problem.clone();
        p.f_max = self.robots.max_force;
        p.d_min = self.robots.min_distance;
        p
    }

    /// The force-based organizer's configuration (its section, or the defaults) with this
    /// scenario's problem (3): what `analyze` and `robots-needed` search with.
    pub fn organizer_config(&self) -> Result<organization::ForceBasedConfig, ScenarioError> {
        let mut c = self
            .organization
            .config::<organization::ForceBasedOrganizer>()
            .map_err(|e| ScenarioError::invalid("organization", e.to_string()))?;
        c.problem = self.formation_params();
        Ok(c)
    }

    /// Organizer `which` of robot `robot_id` for a run with `seed`, built from its section.
    pub fn build_organizer(
        &self,
        which: &organization::Registration,
        robot_id: u32,
        seed: u64,
    ) -> Result<Box<dyn organization::Organizer>, ScenarioError> {
        let ctx = organization::registry::BuildContext {
            robot_id,
            seed,
            problem: self.formation_params(),
        };
        which
            .build(&self.organization, &ctx)
            .map_err(|e| ScenarioError::invalid("organization", e.to_string()))
    }

    /// Where robots can push this object.
    pub fn feasible_set(&self) -> Result<geometry::FeasibleSet, ScenarioError> {
        self.feasible_set_for(&self.object()?)
    }

    pub(crate) fn feasible_set_for(
        &self,
        object: &Object,
    ) -> Result<geometry::FeasibleSet, ScenarioError> {
        geometry::FeasibleSet::new(&object.shape, &self.robots.contact_params())
            .map_err(|e| ScenarioError::invalid("robots", format!("no feasible contact set: {e}")))
    }

    /// The path as the control logic sees it.
    pub fn logic_path(&self) -> Result<estimation::Path, ScenarioError> {
        estimation::Path::new(self.path_poses()?, self.logic.characteristic_radius)
            .map_err(|e| ScenarioError::invalid("path", e.to_string()))
    }

    /// The validated path poses.
    pub fn path_poses(&self) -> Result<Vec<Pose2>, ScenarioError> {
        self.path.poses()
    }
}

/// A refusal of the simulator's parameters or world, named by the scenario field it comes from:
/// the centre of mass (`[object]`), a floor patch (`[[floor.zones]]`), else `[sim]`.
pub(crate) fn sim_error(e: sim_params::SimError) -> ScenarioError {
    match &e {
        sim_params::SimError::CenterOfMass { .. } => {
            ScenarioError::invalid("object.center_of_mass", e.to_string())
        }
        sim_params::SimError::InvalidZone { index, source } => {
            ScenarioError::invalid(format!("floor.zones[{index}]"), source.to_string())
        }
        _ => ScenarioError::invalid("sim", e.to_string()),
    }
}
