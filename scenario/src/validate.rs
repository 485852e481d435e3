//! The one validation of a scenario: what `check` reports is what `run` and `launch` would
//! refuse. [`Scenario::validate`] runs on every load ([`Scenario::from_toml_str`],
//! [`Scenario::load`]) and builds, once, every part a run builds from the file — the simulated
//! world, a robot's controller, the control logic, the organizers' configuration, the network
//! and navigation settings — so a value that would stop a run at its start, or silently change
//! it, is refused here with the section and field named.

use crate::Scenario;
use crate::error::{ScenarioError, non_negative, positive};
use crate::fit::max_robots;
use crate::name::check_name;
use crate::sweep::first_breach;
#[cfg(feature = "sim")]
use rand::SeedableRng;

/// Shortest re-planning period, s: the organizers exchange messages every 10 ms, and planning
/// more often than they can hear each other is no plan at all.
pub const MIN_ORGANIZER_PERIOD: f64 = 0.01;

impl Scenario {
    /// Checks every section and their consistency: every number finite and in range, the object
    /// swept along its whole path inside the lab, the robots' count fitting on the object at
    /// their least spacing, robots inside the lab and clear of the object at the start, and
    /// every part of a run constructible from the file.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        check_name(&self.name)?;
        positive("time_limit", self.time_limit)?;
        self.lab.validate()?;
        let object = self.object.build()?;
        self.floor.validate(&self.lab)?;
        self.robots.validate()?;
        let path = self.path.poses()?;
        if let Some(b) = first_breach(&self.lab, &object.shape, &path) {
            return Err(ScenarioError::invalid(
                "path",
                format!(
                    "the object leaves the lab between poses {} and {}: its vertex {} reaches ({:.3}, {:.3}), the lab is [{}, {}] × [{}, {}] m",
                    b.segment,
                    (b.segment + 1).min(path.len() - 1),
                    b.vertex,
                    b.at.x,
                    b.at.y,
                    self.lab.min[0],
                    self.lab.max[0],
                    self.lab.min[1],
                    self.lab.max[1]
                ),
            ));
        }
        // The logic first: the robot's controller is built on the logic's path parameter.
        self.logic
            .validate()
            .map_err(|e| ScenarioError::invalid(format!("logic.{}", e.field), e.to_string()))?;
        self.check_sections_as_given(&object)?;
        // Before the fit on the edges: an object the simulation cannot carry must be named as
        // such, not as robots that do not fit.
        self.check_physically_possible(&object)?;
        control::logic::ControlLogic::new(
            self.logic.clone(),
            path.clone(),
            &object.shape,
            self.prior_load()?,
        )
        .map_err(|e| ScenarioError::invalid("logic", e.to_string()))?;
        self.logic_path()?;
        positive("path_error_limit", self.path_error_limit)?;
        self.check_organizer_timing()?;
        let organization = self.organizer_config()?;
        organization
            .validate()
            .map_err(|e| ScenarioError::invalid("organization", e.to_string()))?;
        self.network
            .validate()
            .map_err(|e| ScenarioError::invalid("network", e.to_string()))?;
        self.negotiation
            .validate()
            .map_err(|e| ScenarioError::invalid("negotiation", e.to_string()))?;
        comms::bus::validate_channel(&self.negotiation.channel)
            .map_err(|e| ScenarioError::invalid("negotiation.channel", e.to_string()))?;
        self.nav_config()
            .validate()
            .map_err(|e| ScenarioError::invalid("navigation (with [lab])", e.to_string()))?;

        let set = self.feasible_set_for(&object)?;
        let room = max_robots(&set, self.robots.min_distance);
        if room < self.robots.count {
            return Err(ScenarioError::invalid(
                "robots.count",
                format!(
                    "{} robots do not fit on the object: its feasible contact set ({:.3} m in {} pieces) has room for at most {room} robot(s) {} m apart (robots.min_distance)",
                    self.robots.count,
                    set.total_length(),
                    set.pieces().len(),
                    self.robots.min_distance
                ),
            ));
        }

        // A robot drops the part of its motion towards a teammate standing closer than the
        // clearance: with a clearance beyond d_min, a robot could never take a place d_min from a
        // teammate already there (small robots of the scale scenarios at the default 0.29 m,
        // meant for r = 13.5 cm, stopped for good a few centimetres from their places).
        let clearance = self.robot.modes.obstacle_clearance;
        if clearance >= self.robots.min_distance {
            return Err(ScenarioError::invalid(
                "robot.modes.obstacle_clearance",
                format!(
                    "{clearance} m must be below robots.min_distance = {} m, or robots could never stand next to each other at their least spacing (two radii and the body clearance, {:.3} m, is the contact distance)",
                    self.robots.min_distance,
                    2.0 * self.robots.radius + self.robots.body_clearance
                ),
            ));
        }

        let start = path[0];
        for (i, r) in self.robots.start_poses().iter().enumerate() {
            if !self.lab.contains(r.position(), self.robots.radius) {
                return Err(ScenarioError::invalid(
                    format!("robots.start[{i}]"),
                    "the robot is not inside the lab",
                ));
            }
            let local = start.inverse_transform_point(r.position());
            if object.shape.signed_distance(local) < self.robots.radius {
                return Err(ScenarioError::invalid(
                    format!("robots.start[{i}]"),
                    "the robot overlaps the object at its start pose",
                ));
            }
        }

        // The parts a run builds: any value they refuse is refused here, before anything runs.
        // Without the simulator (a robot process) the parameters and faults are still checked.
        let faults = self.fault_plan()?;
        let sim = self.sim_params()?;
        #[cfg(feature = "sim")]
        sim::SimWorld::new(
            &sim,
            &object.shape,
            start,
            &self.robots.start_poses(),
            sim::load_cell::SimRng::seed_from_u64(self.seed),
        )
        .map_err(crate::schema::sim_error)?
        .set_sensor_faults(faults.sensors.clone())
        .map_err(|e| ScenarioError::invalid("faults", e.to_string()))?;
        #[cfg(not(feature = "sim"))]
        faults
            .sensors
            .validate(self.robots.count)
            .map_err(|e| ScenarioError::invalid("faults", e.to_string()))?;
        faults
            .network_schedule(|i| vec![i as comms::RobotId])
            .validate()
            .map_err(|e| ScenarioError::invalid("faults", e.to_string()))?;
        self.check_load_cell_noise(&sim)?;
        control::robot::RobotController::new(
            0,
            self.robot_config_for_sim()?,
            &object.shape,
            self.robots.contact_params().offset(),
            self.logic_path()?,
        )
        .map_err(|e| ScenarioError::invalid("robot", e.to_string()))?;
        estimation::PoseFilter::new(self.robot.object_filter.clone())
            .map_err(|e| ScenarioError::invalid("robot.object_filter", e.to_string()))?;
        Ok(())
    }

    /// The sections whose values are partly replaced by those of other sections (`[sim]`'s
    /// friction and robot size, `[robot]`'s Mecanum geometry and workspace, `[navigation]`'s lab,
    /// `[organization]`'s force limit and spacing) are checked as written too: a NaN in a field
    /// that is overwritten is still a mistake in the file, not something to ignore.
    fn check_sections_as_given(&self, object: &crate::object::Object) -> Result<(), ScenarioError> {
        self.sim
            .validate()
            .map_err(|e| ScenarioError::invalid("sim", e.to_string()))?;
        control::robot::RobotController::new(
            0,
            self.robot.clone(),
            &object.shape,
            self.robots.contact_params().offset(),
            self.logic_path()?,
        )
        .map_err(|e| ScenarioError::invalid("robot", e.to_string()))?;
        self.navigation
            .validate()
            .map_err(|e| ScenarioError::invalid("navigation", e.to_string()))?;
        self.setup
            .validate()
            .map_err(|e| ScenarioError::invalid("setup", e.to_string()))?;
        self.organization
            .validate()
            .map_err(|e| ScenarioError::invalid("organization", e.to_string()))
    }

    /// A simulated load cell without noise repeats its reading exactly whenever the force is
    /// steady (every robot away from the object), which the stuck-load-cell watch rightly calls
    /// stuck: such a file would stop every run, so it is refused unless the watch's threshold is
    /// beyond the time limit.
    fn check_load_cell_noise(&self, sim: &sim_params::SimParams) -> Result<(), ScenarioError> {
        let threshold = self.robot_config_for_sim()?.safety.load_cell_stuck_after_s;
        match threshold {
            Some(t) if sim.sensor_noise_std_n == 0.0 && t < self.time_limit => {
                Err(ScenarioError::invalid(
                    "sim.sensor_noise_std_n",
                    format!(
                        "a noiseless load cell repeats its reading exactly, which the robots' safety reports as stuck after robot.safety.load_cell_stuck_after_s = {t} s: give the cells noise, or set that threshold above time_limit = {} s",
                        self.time_limit
                    ),
                ))
            }
            _ => Ok(()),
        }
    }

    /// `organizer_period` and `formation_min_hold` become timer periods and durations: finite,
    /// and the period within [`MIN_ORGANIZER_PERIOD`] and the time limit.
    fn check_organizer_timing(&self) -> Result<(), ScenarioError> {
        let p = self.organizer_period;
        if !(p.is_finite() && (MIN_ORGANIZER_PERIOD..=self.time_limit).contains(&p)) {
            return Err(ScenarioError::invalid(
                "organizer_period",
                format!(
                    "must be a number of seconds in [{MIN_ORGANIZER_PERIOD}, time_limit = {}], got {p}",
                    self.time_limit
                ),
            ));
        }
        match self.formation_min_hold {
            Some(h) => non_negative("formation_min_hold", h),
            None => Ok(()),
        }
    }
}
