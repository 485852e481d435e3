//! A tiny closed-loop "fake world" for one `RobotController` on the `MockHal`, shared by the
//! robot-runtime tests and the tick benchmark (included with `#[path]`).
//!
//! Physics, as little as the controller needs to close its loops: the robot pose integrates the
//! last commanded wheel speeds through `Mecanum::forward` (ideal motors, command held for one
//! tick); the object stands still or moves at a constant velocity; the load cell reads
//! `bias + k · penetration` of the sensor tip into the object (an uncalibrated offset, so the
//! tare matters); tracking frames arrive at 50 Hz without noise or latency.
#![allow(dead_code)]

use control::allocation::MAX_ROBOTS;
use control::kinematics::{Mecanum, MecanumConfig};
use control::robot::{Assignment, RobotConfig, RobotController, TickReport};
use estimation::Path;
use geometry::{ContactParams, ContactPoint, FeasibleSet, Polygon, Pose2, Vec2, Vec3};
use hal::Clock;
use hal::mock::{MockHal, MockHalParts};
use std::time::Duration;

/// Control period, s.
pub const DT: f64 = 0.01;
/// Object: 0.6 m × 0.4 m rectangle, centre of mass at the origin of S.
pub const WIDTH: f64 = 0.6;
/// See [`WIDTH`].
pub const HEIGHT: f64 = 0.4;
/// Object pose in the world at the start.
pub const OBJECT_START: Pose2 = Pose2 {
    x: 2.0,
    y: 1.5,
    theta: 0.0,
};
/// Contact stiffness of the sensor unit, N/m.
pub const STIFFNESS: f64 = 1000.0;
/// Uncalibrated load-cell offset, N.
pub const BIAS: f64 = 0.7;

pub struct World {
    pub mock: MockHal,
    pub hal: MockHalParts,
    pub mecanum: Mecanum,
    pub shape: Polygon,
    pub feasible: FeasibleSet,
    pub robot: Pose2,
    pub object: Pose2,
    /// Object velocity in the world, m/s.
    pub object_velocity: Vec2,
    /// The world writes the load-cell reading each tick (off: the test scripts the cell).
    pub force_from_world: bool,
    /// The sensor tip touches the object at all (off: "the sensor slipped off the edge").
    pub contact_enabled: bool,
    /// Tracking frames are sent.
    pub tracking_on: bool,
    /// Desired wrench sent at 10 Hz, if any.
    pub wrench: Option<Vec3>,
    pub ticks: u64,
    /// Stamp of the latest tracking frame sent.
    pub last_tracking: Option<hal::Time>,
}

impl World {
    pub fn new(robot: Pose2) -> Self {
        let mock = MockHal::new();
        let hal = mock.hal();
        let shape = Polygon::rectangle(WIDTH, HEIGHT).expect("a rectangle is a valid polygon");
        let feasible = FeasibleSet::new(&shape, &ContactParams::default())
            .expect("robots fit along a 0.6 m × 0.4 m rectangle");
        World {
            mock,
            hal,
            mecanum: Mecanum::new(MecanumConfig::default()).expect("default geometry is valid"),
            shape,
            feasible,
            robot,
            object: OBJECT_START,
            object_velocity: Vec2::zeros(),
            force_from_world: true,
            contact_enabled: true,
            tracking_on: true,
            wrench: None,
            ticks: 0,
            last_tracking: None,
        }
    }

    /// Robot centre → sensor tip distance, m.
    pub fn offset() -> f64 {
        ContactParams::default().offset()
    }

    /// The object's path: 1 m straight ahead (+x) from its start pose.
    pub fn path() -> Path {
        let end = Pose2::new(OBJECT_START.x + 1.0, OBJECT_START.y, OBJECT_START.theta);
        Path::new(
            vec![OBJECT_START, end],
            estimation::DEFAULT_CHARACTERISTIC_RADIUS_M,
        )
        .expect("a 1 m straight path is valid")
    }

    /// A controller for this world with the given configuration.
    pub fn controller(&self, cfg: RobotConfig) -> RobotController {
        RobotController::new(7, cfg, &self.shape, Self::offset(), Self::path())
            .expect("valid configuration")
    }

    /// The feasible robot position closest to `center_s` (object frame).
    pub fn place(&self, center_s: Vec2) -> ContactPoint {
        self.feasible
            .closest(center_s)
            .expect("the feasible set is not empty")
    }

    /// Penetration of the sensor tip into the object, m.
    pub fn penetration(&self) -> f64 {
        if !self.contact_enabled {
            return 0.0;
        }
        let tip_w = self.robot.transform_point(Vec2::new(Self::offset(), 0.0));
        let tip_s = self.object.inverse_transform_point(tip_w);
        (-self.shape.signed_distance(tip_s)).max(0.0)
    }

    /// The force the sensor unit feels, N.
    pub fn contact_force(&self) -> f64 {
        STIFFNESS * self.penetration()
    }

    pub fn now(&self) -> hal::Time {
        self.mock.clock.now()
    }

    /// Advances the world by one control period and writes the sensors, without ticking.
    pub fn advance(&mut self, ctrl: &mut RobotController) {
        let w = self.mock.motors.last_command().unwrap_or([0.0; 4]);
        let t = self.mecanum.forward(&w);
        let v = self.robot.rotate(Vec2::new(t.vx, t.vy));
        self.robot = Pose2::new(
            self.robot.x + v.x * DT,
            self.robot.y + v.y * DT,
            self.robot.theta + t.omega * DT,
        );
        self.object = Pose2::new(
            self.object.x + self.object_velocity.x * DT,
            self.object.y + self.object_velocity.y * DT,
            self.object.theta,
        );
        self.mock.clock.advance(Duration::from_millis(10));
        let now = self.now();
        if self.force_from_world {
            self.mock.load_cell.push_force(BIAS + self.contact_force());
        }
        if self.tracking_on && self.ticks.is_multiple_of(2) {
            self.mock.tracking.push_poses(now, self.robot, self.object);
            self.last_tracking = Some(now);
        }
        if let Some(f_d) = self.wrench
            && self.ticks.is_multiple_of(10)
        {
            ctrl.set_wrench(f_d, now);
        }
        self.ticks += 1;
    }

    /// One control period: the world moves, then the controller ticks.
    pub fn step(&mut self, ctrl: &mut RobotController) -> TickReport {
        self.advance(ctrl);
        ctrl.tick(&mut self.hal)
    }
}

/// A formation: robot centres in S (slot 0 is the robot under test) and equal force limits.
pub struct Formation {
    pub places: Vec<ContactPoint>,
    pub f_max: Vec<f64>,
}

impl Formation {
    /// Five robots: two on the left edge (slot 0 at y = +0.15), one each on the bottom, top and
    /// right edges.
    pub fn five(world: &World) -> Self {
        let h = WIDTH / 2.0 + World::offset();
        let v = HEIGHT / 2.0 + World::offset();
        let centres = [
            Vec2::new(-h, 0.15),
            Vec2::new(-h, -0.15),
            Vec2::new(-0.1, -v),
            Vec2::new(0.0, v),
            Vec2::new(h, 0.0),
        ];
        Self::from_centres(world, &centres)
    }

    /// Four robots after a reorganization: slot 0 moved to the middle of the left edge.
    pub fn four_moved(world: &World) -> Self {
        let h = WIDTH / 2.0 + World::offset();
        let v = HEIGHT / 2.0 + World::offset();
        let centres = [
            Vec2::new(-h, 0.0),
            Vec2::new(-0.1, -v),
            Vec2::new(0.0, v),
            Vec2::new(h, 0.0),
        ];
        Self::from_centres(world, &centres)
    }

    /// `n` robots: slot 0 as in [`Formation::five`], the others spread evenly along the
    /// outline at the sensor's offset (closer than real robots could stand once `n` is large: a
    /// formation for timing the allocation at a team size, not a physical one).
    pub fn around(world: &World, n: usize) -> Self {
        let h = WIDTH / 2.0 + World::offset();
        let v = HEIGHT / 2.0 + World::offset();
        let perimeter = 4.0 * (h + v);
        let mut centres = vec![Vec2::new(-h, 0.15)];
        for k in 1..n {
            // Arc length from the bottom-left corner, counter-clockwise, half a spacing in.
            let s = (k as f64 - 0.5) / (n - 1) as f64 * perimeter;
            let c = if s < 2.0 * h {
                Vec2::new(-h + s, -v)
            } else if s < 2.0 * (h + v) {
                Vec2::new(h, -v + (s - 2.0 * h))
            } else if s < 4.0 * h + 2.0 * v {
                Vec2::new(h - (s - 2.0 * (h + v)), v)
            } else {
                Vec2::new(-h, v - (s - 4.0 * h - 2.0 * v))
            };
            centres.push(c);
        }
        Self::from_centres(world, &centres)
    }

    pub fn from_centres(world: &World, centres: &[Vec2]) -> Self {
        assert!(centres.len() <= MAX_ROBOTS);
        Formation {
            places: centres.iter().map(|c| world.place(*c)).collect(),
            f_max: vec![5.0; centres.len()],
        }
    }

    pub fn columns(&self) -> Vec<Vec3> {
        self.places.iter().map(|p| p.generator()).collect()
    }

    /// Slot 0's assignment, no waypoints.
    pub fn assignment(&self, formation_id: u64) -> Assignment {
        Assignment::new(
            formation_id,
            0,
            &self.columns(),
            &self.f_max,
            self.places[0],
            &[],
        )
        .expect("a formation within capacity")
    }

    /// Pre-contact pose of slot 0 in the world (object at `object`), with `standoff` m.
    pub fn pre_contact_w(&self, object: &Pose2, standoff: f64) -> Pose2 {
        let p = &self.places[0];
        let c = object.transform_point(p.robot_center) - object.rotate(p.normal) * standoff;
        Pose2::new(c.x, c.y, object.theta + p.heading)
    }
}
