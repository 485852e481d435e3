//! The robot stack and the rig in one process over an in-memory CAN bus: the robot's
//! `RobotController` on `CanMotors` + `CanLoadCell` + `CanTracking` (everything over CAN), the
//! [`HilRig`] on the other end of the bus. Stepped on the simulated clock (tests:
//! deterministic) or on the wall clock (`cotransport-hil-rig --loopback`).
//!
//! The robot is given one contact position (the middle of the object's left edge, or the edge
//! facing the robot), a desired wrench equal to its own grasp column times
//! [`LoopbackSetup::push_force_n`], and "team ready" as soon as it is in contact near its target
//! (a team of one), so it goes Navigate → Approach → Contact → Push and pushes the object.

use super::{HilRig, RigConfig};
use control::robot::{Assignment, RobotController, TickReport};
use geometry::{ContactPoint, Pose2, Vec2, Vec3};
use hal::can::{CanLoadCell, CanMotors, CanNode, CanNodeConfig, CanTracking, InMemoryBus};
use hal::{Hal, ManualClock};
use rand::SeedableRng;
use sim::SimWorld;
use std::sync::{Arc, Mutex};

/// How to set the loopback up.
#[derive(Debug, Clone)]
pub struct LoopbackSetup {
    /// Scenario the object, simulator and robot parameters come from.
    pub scenario: scenario::Scenario,
    /// Seed of the simulator's noise.
    pub seed: u64,
    /// Where, in the object frame S, the robot is asked to stand (the closest feasible
    /// position is taken), m.
    pub target_s: Vec2,
    /// Distance of the robot's start from its pre-contact pose, straight back along the
    /// contact normal, m.
    pub start_distance_m: f64,
    /// Force the robot is asked to push with, N.
    pub push_force_n: f64,
    /// Rig parameters.
    pub rig: RigConfig,
    /// Robot-side CAN parameters.
    pub node: CanNodeConfig,
}

impl LoopbackSetup {
    /// The built-in default scenario, the robot behind the middle of the object's left edge.
    pub fn new(scenario: scenario::Scenario) -> Self {
        Self {
            scenario,
            seed: 1,
            target_s: Vec2::new(-10.0, 0.0),
            start_distance_m: 0.25,
            push_force_n: 2.0,
            rig: RigConfig::default(),
            node: CanNodeConfig::default(),
        }
    }
}

/// The robot's HAL on the rig.
pub type RigRobotHal = Hal<
    CanMotors<InMemoryBus, ManualClock>,
    CanLoadCell<InMemoryBus, ManualClock>,
    CanTracking<InMemoryBus, ManualClock>,
    ManualClock,
>;

/// Robot and rig, connected.
pub struct Loopback {
    /// The rig (owns the simulated world).
    pub rig: HilRig<InMemoryBus>,
    /// The robot's controller.
    pub ctrl: RobotController,
    /// The robot's HAL: motors, load cell and tracking over CAN.
    pub hal: RigRobotHal,
    /// The robot's contact position.
    pub target: ContactPoint,
    /// The desired wrench sent to the robot (object frame S).
    pub f_d_s: Vec3,
    /// Plant steps per robot tick.
    pub steps_per_tick: u64,
    /// When false, the robot's loop is not ticked (its commands and heartbeats stop).
    pub robot_running: bool,
    /// When false, the rig is not stepped (its frames and heartbeats stop; the plant freezes).
    pub rig_running: bool,
    steps: u64,
}

impl Loopback {
    /// Builds world, rig and robot.
    pub fn new(setup: &LoopbackSetup) -> anyhow::Result<Self> {
        let s = &setup.scenario;
        let object = s.object()?;
        let set = s.feasible_set()?;
        let params = s.sim_params()?;
        let cfg = s.robot_config_for_sim()?;
        let offset = s.robots.contact_params().offset();
        let object_pose = s.path_poses()?[0];
        let target = set
            .closest(setup.target_s)
            .ok_or_else(|| anyhow::anyhow!("the object has no feasible contact position"))?;
        let normal_w = object_pose.rotate(target.normal);
        let pre = object_pose.transform_point(target.robot_center)
            - normal_w * (cfg.modes.standoff + setup.start_distance_m);
        let start = Pose2::new(pre.x, pre.y, object_pose.theta + target.heading);
        let world = SimWorld::new(
            &params,
            &object.shape,
            object_pose,
            &[start],
            sim::load_cell::SimRng::seed_from_u64(setup.seed),
        )?;
        let world = Arc::new(Mutex::new(world));
        let (robot_bus, rig_bus) = InMemoryBus::pair(256);
        let rig_cfg = RigConfig {
            node: setup.node.node,
            ..setup.rig.clone()
        };
        let rig = HilRig::new(world, 0, rig_bus, rig_cfg)?;
        let clock = rig.clock().clone();
        let (motors, load_cell, tracking) =
            CanNode::split_with_tracking(robot_bus, clock.clone(), setup.node.clone())?;
        let hal = Hal::new(motors, load_cell, tracking, clock);
        let mut ctrl = RobotController::new(
            setup.node.node.into(),
            cfg,
            &object.shape,
            offset,
            s.logic_path()?,
        )?;
        let a = Assignment::new(
            1,
            0,
            &[target.generator()],
            &[s.robots.max_force],
            target,
            &[],
        )
        .map_err(anyhow::Error::msg)?;
        ctrl.assign(a);
        let steps_per_tick = (0.01 / params.dt_s).round().max(1.0) as u64;
        Ok(Self {
            rig,
            ctrl,
            hal,
            target,
            f_d_s: target.generator() * setup.push_force_n,
            steps_per_tick,
            robot_running: true,
            rig_running: true,
            steps: 0,
        })
    }

    /// One plant step; every `steps_per_tick` steps the robot ticks too (its report returned).
    /// When the rig is paused, the clock still advances (the robot's time goes on).
    pub fn step(&mut self) -> anyhow::Result<Option<TickReport>> {
        if self.rig_running {
            self.rig.step()?;
        } else {
            let dt = sim::hal_backend::lock(self.rig.world())
                .plant()
                .params()
                .dt_s;
            self.rig
                .clock()
                .advance(std::time::Duration::from_secs_f64(dt));
        }
        self.steps += 1;
        if !(self.robot_running && self.steps.is_multiple_of(self.steps_per_tick)) {
            return Ok(None);
        }
        let now = hal::Clock::now(&self.hal);
        self.ctrl.set_wrench(self.f_d_s, now);
        let st = self.ctrl.status();
        self.ctrl.set_team_ready(st.in_contact && st.near_target);
        Ok(Some(self.ctrl.tick(&mut self.hal)))
    }

    /// The object's true pose.
    pub fn object_pose(&self) -> Pose2 {
        sim::hal_backend::lock(self.rig.world())
            .plant()
            .object()
            .pose
    }

    /// The true force on the robot's sensor, N.
    pub fn sensor_force_n(&self) -> f64 {
        sim::hal_backend::lock(self.rig.world())
            .plant()
            .robots()
            .first()
            .map_or(0.0, |r| r.sensor_force_n)
    }

    /// The robot's commanded wheel speeds in the plant, rad/s.
    pub fn plant_wheel_command(&self) -> [f64; 4] {
        sim::hal_backend::lock(self.rig.world())
            .plant()
            .robots()
            .first()
            .map_or([0.0; 4], |r| r.wheel_cmd_rad_s)
    }
}
