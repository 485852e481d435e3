//! The `sim` HAL backend: per-robot handles on a shared [`SimWorld`].
//!
//! Ownership: the world lives in an `Arc<Mutex<SimWorld>>` ([`SharedWorld`]). The driver steps it
//! at 1 kHz (lock, step, unlock); each robot's controller holds a [`SimRobot`] implementing
//! `Motors`, `LoadCell`, `Tracking` and `Clock` and calls it at its own rate (100 Hz). A call
//! locks the world only for the copy in or out, so the controller code runs unchanged on the
//! simulator and on hardware. A mutex rather than `Rc<RefCell>` so that handles are `Send`: robot
//! loops may run on their own threads in the same process; in a single-threaded lockstep loop the
//! lock is uncontended and costs a few nanoseconds. Clock reads go to a shared `ManualClock`
//! clone without locking.

use crate::SimWorld;
use hal::{
    Clock, Device, ForceSample, HalError, LoadCell, ManualClock, Motors, SampleStatus, Time,
    Tracking, TrackingSample, WheelReading, check_wheel_command,
};
use std::sync::{Arc, Mutex, MutexGuard};

/// The world shared by the driver and all robot handles.
pub type SharedWorld = Arc<Mutex<SimWorld>>;

/// Locks the world; a panic in another holder leaves plain data behind (no invariant spans a
/// lock), so a poisoned lock is simply taken over.
pub fn lock(world: &SharedWorld) -> MutexGuard<'_, SimWorld> {
    world
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// One simulated robot's hardware.
#[derive(Debug, Clone)]
pub struct SimRobot {
    world: SharedWorld,
    index: usize,
    clock: ManualClock,
    last_force_stamp: Option<Time>,
    last_frame_seq: u64,
}

impl SimRobot {
    /// Handle for robot `index`; `None` when the world has no such robot.
    pub fn new(world: &SharedWorld, index: usize) -> Option<Self> {
        let w = lock(world);
        (index < w.robot_count()).then(|| Self {
            world: world.clone(),
            index,
            clock: w.clock(),
            last_force_stamp: None,
            last_frame_seq: 0,
        })
    }

    /// All robots' handles, in index order.
    pub fn all(world: &SharedWorld) -> Vec<Self> {
        let n = lock(world).robot_count();
        (0..n).filter_map(|i| Self::new(world, i)).collect()
    }

    /// The robot's index in the world.
    pub fn index(&self) -> usize {
        self.index
    }
}

impl Motors for SimRobot {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        if let Err(e) = check_wheel_command(&rad_s) {
            // Stop rather than keep the last command, as the trait asks.
            let _ = lock(&self.world).set_wheel_speeds(self.index, [0.0; 4]);
            return Err(e);
        }
        lock(&self.world)
            .set_wheel_speeds(self.index, rad_s)
            .map_err(|_| HalError::Disconnected {
                device: Device::Motors,
            })
    }

    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        lock(&self.world)
            .wheel_reading(self.index)
            .map_err(|_| HalError::Disconnected {
                device: Device::Motors,
            })
    }

    fn stop(&mut self) -> Result<(), HalError> {
        self.set_wheel_speeds([0.0; 4])
    }
}

impl LoadCell for SimRobot {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        let sample = lock(&self.world)
            .load_cell(self.index)
            .map_err(|_| HalError::Disconnected {
                device: Device::LoadCell,
            })?
            .ok_or(HalError::NotReady {
                device: Device::LoadCell,
            })?;
        let fresh = self.last_force_stamp != Some(sample.stamp);
        self.last_force_stamp = Some(sample.stamp);
        Ok(ForceSample {
            status: if fresh {
                SampleStatus::Valid
            } else {
                SampleStatus::Stale
            },
            ..sample
        })
    }
}

impl Tracking for SimRobot {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        let w = lock(&self.world);
        let f = w.tracking_frame();
        if f.seq == 0 || f.seq == self.last_frame_seq {
            return Ok(None);
        }
        self.last_frame_seq = f.seq;
        Ok(Some(TrackingSample {
            stamp: f.stamp,
            robot: f.robots.get(self.index).copied().flatten(),
            object: f.object,
        }))
    }
}

impl Clock for SimRobot {
    fn now(&self) -> Time {
        self.clock.now()
    }
}
