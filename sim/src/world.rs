//! `SimWorld`: the plant plus the robots' sensors, the tracking system and the simulated clock,
//! stepped together in lockstep. One [`SimWorld::step`] advances the plant by `dt`, moves the
//! clock by exactly `dt` (integer nanoseconds, so 1 ms steps never drift), then lets the load
//! cells convert and the tracking system capture and deliver whatever is due at the new time.

use crate::faults::SensorFaults;
use crate::load_cell::{LoadCellModel, SimRng};
use crate::tracking::TrackingModel;
use crate::{Plant, SimError, SimParams};
use geometry::{Polygon, Pose2};
use hal::TrackingFrame;
use hal::{Clock, ManualClock, Time, WheelReading};
use rand::SeedableRng;

/// The simulated world. See the module documentation.
#[derive(Debug)]
pub struct SimWorld {
    plant: Plant,
    clock: ManualClock,
    dt_ns: u64,
    load_cells: Vec<LoadCellModel>,
    tracking: TrackingModel,
    sensor_rng: SimRng,
    tracking_rng: SimRng,
    robot_poses: Vec<Pose2>,
}

impl SimWorld {
    /// Builds the world at time zero. All noise comes from `rng` (split into one stream for the
    /// load cells and one for tracking, so changing one model's draws leaves the other's alone).
    pub fn new(
        params: &SimParams,
        shape: &Polygon,
        object_pose: Pose2,
        robot_poses: &[Pose2],
        mut rng: SimRng,
    ) -> Result<Self, SimError> {
        let plant = Plant::new(params, shape, object_pose, robot_poses)?;
        let dt_ns = (params.dt_s * 1e9).round() as u64;
        let period = (1e9 / params.sensor_rate_hz).round() as u64;
        let load_cells = robot_poses
            .iter()
            .map(|_| LoadCellModel::new(params.sensor_offset_n, params.sensor_noise_std_n, period))
            .collect();
        let sensor_rng = SimRng::from_rng(&mut rng);
        let tracking_rng = SimRng::from_rng(&mut rng);
        let mut world = Self {
            plant,
            clock: ManualClock::new(Time::ZERO),
            dt_ns,
            load_cells,
            tracking: TrackingModel::new(params, robot_poses.len()),
            sensor_rng,
            tracking_rng,
            robot_poses: robot_poses.to_vec(),
        };
        world.sample(); // conversions and the first capture at t = 0
        Ok(world)
    }

    fn sample(&mut self) {
        let now = self.clock.now();
        for (lc, r) in self.load_cells.iter_mut().zip(self.plant.robots()) {
            lc.update(now, r.sensor_force_n, &mut self.sensor_rng);
        }
        for (dst, r) in self.robot_poses.iter_mut().zip(self.plant.robots()) {
            *dst = r.pose;
        }
        let obj = self.plant.object().pose;
        self.tracking
            .update(now, obj, &self.robot_poses, &mut self.tracking_rng);
    }

    /// Advances everything by one plant step.
    pub fn step(&mut self) {
        self.plant.step();
        self.clock
            .advance(std::time::Duration::from_nanos(self.dt_ns));
        self.sample();
    }

    /// Schedules sensor faults on the simulated clock (replacing earlier tracking dropouts; a
    /// load-cell fault replaces its robot's earlier one). Refused, with nothing changed, when
    /// [`SensorFaults::validate`] refuses them.
    pub fn set_sensor_faults(&mut self, faults: SensorFaults) -> Result<(), SimError> {
        faults.validate(self.robot_count())?;
        for f in &faults.load_cell_faults {
            self.load_cells[f.robot].fail_from(f.from, f.mode);
        }
        self.tracking.set_dropouts(faults.tracking_dropouts);
        Ok(())
    }

    /// Steps until the clock reaches `t` (no step when it already has).
    pub fn run_until(&mut self, t: Time) {
        while self.clock.now() < t {
            self.step();
        }
    }

    /// Current simulated time.
    pub fn now(&self) -> Time {
        self.clock.now()
    }

    /// A handle on the simulated clock (clones share the time).
    pub fn clock(&self) -> ManualClock {
        self.clock.clone()
    }

    /// The plant (true state).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, mutable: for external loads and test set-ups.
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// Number of robots.
    pub fn robot_count(&self) -> usize {
        self.load_cells.len()
    }

    /// Commands robot `i`'s wheel speeds, rad/s `[FL, FR, RL, RR]`.
    pub fn set_wheel_speeds(&mut self, i: usize, rad_s: [f64; 4]) -> Result<(), SimError> {
        self.plant.set_wheel_command(i, rad_s)
    }

    /// Robot `i`'s encoders: the actual wheel speeds now.
    pub fn wheel_reading(&self, i: usize) -> Result<WheelReading, SimError> {
        Ok(WheelReading {
            stamp: self.now(),
            rad_s: self.plant.robot(i)?.wheel_rad_s,
        })
    }

    /// Robot `i`'s newest load-cell conversion.
    pub fn load_cell(&self, i: usize) -> Result<Option<hal::ForceSample>, SimError> {
        self.load_cells
            .get(i)
            .map(|lc| lc.latest())
            .ok_or(SimError::NoSuchRobot {
                index: i,
                count: self.load_cells.len(),
            })
    }

    /// The newest delivered tracking frame (all bodies).
    pub fn tracking_frame(&self) -> &TrackingFrame {
        self.tracking.latest()
    }
}
