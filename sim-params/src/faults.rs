//! Sensor faults the simulator injects on its clock: tracking dropouts and load-cell faults. They
//! are scheduled once (`sim::SimWorld::set_sensor_faults`) and act on what the robots' HAL sees,
//! never on the plant. Injecting one draws no random numbers and skips none: the noise a healthy
//! sensor would have shown is drawn as usual, so a run with a fault is the run without it, up to
//! the fault's own effect. Defined here, apart from the simulator, so that a scenario's fault
//! plan can be read without linking it.

use crate::SimError;
use hal::Time;

/// A span of simulated time, `from` included, `until` excluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeWindow {
    /// First instant inside.
    pub from: Time,
    /// First instant after it.
    pub until: Time,
}

impl TimeWindow {
    /// The window of `duration_s` seconds starting `from_s` seconds into the run.
    pub fn from_secs(from_s: f64, duration_s: f64) -> Self {
        let from = Time::from_secs_f64(from_s);
        Self {
            from,
            until: from + hal::time::duration_from_secs_f64(duration_s),
        }
    }

    /// Whether `t` lies inside.
    pub fn contains(&self, t: Time) -> bool {
        self.from <= t && t < self.until
    }
}

/// Which tracked bodies drop out of the frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrackedBodies {
    /// The object and every robot: the tracking system delivers empty frames.
    All,
    /// Only the object.
    Object,
    /// These robots (indices in the world).
    Robots(Vec<usize>),
}

/// The tracking system loses some bodies for a while: frames captured in the window carry no
/// pose for them, so each robot's tracked pose of them goes stale.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrackingDropout {
    /// Capture times affected.
    pub window: TimeWindow,
    /// Bodies missing from those frames.
    pub bodies: TrackedBodies,
}

/// What a faulty load cell reports, from the fault's start to the end of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadCellFaultMode {
    /// Every conversion repeats the last reading before the fault, without noise (the stamps
    /// still advance: the converter runs, its input is frozen).
    Stuck,
    /// Every conversion reads NaN.
    NotANumber,
    /// Every conversion reads this much more than a healthy one would, N.
    Offset {
        /// Added force, N.
        offset_n: f64,
    },
}

/// A load cell fails at a time and stays failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadCellFault {
    /// The robot whose cell fails.
    pub robot: usize,
    /// First conversion affected.
    pub from: Time,
    /// What it reports from then on.
    pub mode: LoadCellFaultMode,
}

/// Every sensor fault of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensorFaults {
    /// Tracking dropouts, in any order; overlapping ones add up.
    pub tracking_dropouts: Vec<TrackingDropout>,
    /// Load-cell faults, at most one per robot.
    pub load_cell_faults: Vec<LoadCellFault>,
}

impl SensorFaults {
    /// Checks the faults against a world of `robots` robots: every robot index exists, no robot
    /// has two load-cell faults, offsets are finite, no window ends before it starts.
    pub fn validate(&self, robots: usize) -> Result<(), SimError> {
        let robot = |index: usize| {
            if index < robots {
                Ok(())
            } else {
                Err(SimError::NoSuchRobot {
                    index,
                    count: robots,
                })
            }
        };
        for d in &self.tracking_dropouts {
            if d.window.until < d.window.from {
                return Err(SimError::InvalidFault {
                    fault: "tracking dropout",
                    reason: "its window ends before it starts",
                });
            }
            if let TrackedBodies::Robots(list) = &d.bodies {
                list.iter().try_for_each(|&i| robot(i))?;
            }
        }
        for (k, f) in self.load_cell_faults.iter().enumerate() {
            robot(f.robot)?;
            if self.load_cell_faults[..k]
                .iter()
                .any(|g| g.robot == f.robot)
            {
                return Err(SimError::InvalidFault {
                    fault: "load-cell fault",
                    reason: "a robot's load cell can fail only once",
                });
            }
            if let LoadCellFaultMode::Offset { offset_n } = f.mode
                && !offset_n.is_finite()
            {
                return Err(SimError::InvalidFault {
                    fault: "load-cell fault",
                    reason: "its offset must be finite",
                });
            }
        }
        Ok(())
    }
}

impl TrackingDropout {
    /// Whether robot `robot`'s pose (`None`: the object's) drops out of a frame captured at `t`.
    pub fn removes(&self, t: Time, robot: Option<usize>) -> bool {
        self.window.contains(t)
            && match (&self.bodies, robot) {
                (TrackedBodies::All, _) => true,
                (TrackedBodies::Object, None) => true,
                (TrackedBodies::Robots(list), Some(i)) => list.contains(&i),
                _ => false,
            }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_holds_its_start_and_not_its_end() {
        let w = TimeWindow::from_secs(1.0, 0.5);
        assert!(!w.contains(Time::from_millis(999)));
        assert!(w.contains(Time::from_millis(1000)));
        assert!(w.contains(Time::from_millis(1499)));
        assert!(!w.contains(Time::from_millis(1500)));
    }

    #[test]
    fn which_bodies_drop_out() {
        let w = TimeWindow::from_secs(1.0, 1.0);
        let d = |bodies| TrackingDropout { window: w, bodies };
        let t = Time::from_millis(1500);
        let all = d(TrackedBodies::All);
        assert!(all.removes(t, None) && all.removes(t, Some(3)));
        assert!(!all.removes(Time::from_millis(2000), None));
        let obj = d(TrackedBodies::Object);
        assert!(obj.removes(t, None) && !obj.removes(t, Some(0)));
        let some = d(TrackedBodies::Robots(vec![1, 2]));
        assert!(!some.removes(t, None) && !some.removes(t, Some(0)));
        assert!(some.removes(t, Some(2)));
    }

    #[test]
    fn invalid_faults_are_refused_with_what_is_wrong() {
        let stuck = |robot| LoadCellFault {
            robot,
            from: Time::ZERO,
            mode: LoadCellFaultMode::Stuck,
        };
        let faults = |load_cell_faults| SensorFaults {
            load_cell_faults,
            ..Default::default()
        };
        assert!(faults(vec![stuck(0), stuck(2)]).validate(3).is_ok());
        assert!(matches!(
            faults(vec![stuck(3)]).validate(3),
            Err(SimError::NoSuchRobot { index: 3, count: 3 })
        ));
        assert!(matches!(
            faults(vec![stuck(1), stuck(1)]).validate(3),
            Err(SimError::InvalidFault { .. })
        ));
        let nan_offset = LoadCellFault {
            mode: LoadCellFaultMode::Offset { offset_n: f64::NAN },
            ..stuck(0)
        };
        assert!(faults(vec![nan_offset]).validate(3).is_err());
        let dropout = SensorFaults {
            tracking_dropouts: vec![TrackingDropout {
                window: TimeWindow::from_secs(0.0, 1.0),
                bodies: TrackedBodies::Robots(vec![0, 5]),
            }],
            ..Default::default()
        };
        assert!(matches!(
            dropout.validate(3),
            Err(SimError::NoSuchRobot { index: 5, .. })
        ));
    }
}
