//! Network faults scheduled on the in-process network's simulated time, on top of its steady
//! [`crate::FaultConfig`]: partitions (copies between the two sides are dropped) and loss bursts
//! (the loss probability rises for a while). Both are decided when a message is published.

use crate::bus::RobotId;
use std::collections::BTreeSet;
use thiserror::Error;

/// A span of the network's simulated time, s: `from_s` included, `until_s` excluded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetworkWindow {
    /// First instant inside, s.
    pub from_s: f64,
    /// First instant after it, s.
    pub until_s: f64,
}

impl NetworkWindow {
    /// Whether time `t` (s) lies inside.
    pub fn contains(&self, t: f64) -> bool {
        self.from_s <= t && t < self.until_s
    }
}

/// The participants in `side` and everyone else cannot hear each other during `window`.
#[derive(Debug, Clone, PartialEq)]
pub struct Partition {
    /// The participants on one side; every other participant is on the other.
    pub side: BTreeSet<RobotId>,
    /// When.
    pub window: NetworkWindow,
}

/// During `window` every copy is lost with `loss` more probability than the steady loss (the sum
/// capped at 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossBurst {
    /// Added loss probability, in `[0, 1]`.
    pub loss: f64,
    /// When.
    pub window: NetworkWindow,
}

/// Every scheduled network fault of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaultSchedule {
    /// Partitions; overlapping ones all apply.
    pub partitions: Vec<Partition>,
    /// Loss bursts; overlapping ones add up.
    pub loss_bursts: Vec<LossBurst>,
}

/// What is wrong with a [`FaultSchedule`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FaultScheduleError {
    /// A window's times are not finite, negative, or it ends before it starts.
    #[error("{what} {index}: window [{from_s}, {until_s}) s must be finite, ≥ 0 and not reversed")]
    BadWindow {
        /// "partition" or "loss burst".
        what: &'static str,
        /// Its index in the schedule.
        index: usize,
        /// Its start, s.
        from_s: f64,
        /// Its end, s.
        until_s: f64,
    },
    /// A burst's loss is not a probability.
    #[error("loss burst {index}: loss {loss} must be a probability in [0, 1]")]
    BadLoss {
        /// Its index in the schedule.
        index: usize,
        /// The value.
        loss: f64,
    },
    /// A partition with nobody on one side separates nothing.
    #[error("partition {index}: its side names no participant")]
    EmptySide {
        /// Its index in the schedule.
        index: usize,
    },
}

impl FaultSchedule {
    /// Checks every window and probability.
    pub fn validate(&self) -> Result<(), FaultScheduleError> {
        let window = |what, index, w: &NetworkWindow| {
            let ok = w.from_s.is_finite()
                && w.until_s.is_finite()
                && w.from_s >= 0.0
                && w.until_s >= w.from_s;
            if ok {
                Ok(())
            } else {
                Err(FaultScheduleError::BadWindow {
                    what,
                    index,
                    from_s: w.from_s,
                    until_s: w.until_s,
                })
            }
        };
        for (index, p) in self.partitions.iter().enumerate() {
            window("partition", index, &p.window)?;
            if p.side.is_empty() {
                return Err(FaultScheduleError::EmptySide { index });
            }
        }
        for (index, b) in self.loss_bursts.iter().enumerate() {
            window("loss burst", index, &b.window)?;
            if !(0.0..=1.0).contains(&b.loss) {
                return Err(FaultScheduleError::BadLoss {
                    index,
                    loss: b.loss,
                });
            }
        }
        Ok(())
    }

    /// Whether a copy from `sender` to `receiver` published at `now` crosses a partition.
    pub fn separates(&self, now: f64, sender: RobotId, receiver: RobotId) -> bool {
        self.partitions.iter().any(|p| {
            p.window.contains(now) && p.side.contains(&sender) != p.side.contains(&receiver)
        })
    }

    /// The loss probability added at `now` (the sum of the bursts in progress).
    pub fn extra_loss(&self, now: f64) -> f64 {
        self.loss_bursts
            .iter()
            .filter(|b| b.window.contains(now))
            .map(|b| b.loss)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(from_s: f64, until_s: f64) -> NetworkWindow {
        NetworkWindow { from_s, until_s }
    }

    #[test]
    fn only_copies_across_a_partition_in_its_window_are_cut() {
        let s = FaultSchedule {
            partitions: vec![Partition {
                side: [1, 2].into(),
                window: window(1.0, 2.0),
            }],
            ..Default::default()
        };
        assert!(s.separates(1.0, 1, 3) && s.separates(1.5, 3, 2));
        assert!(!s.separates(1.5, 1, 2) && !s.separates(1.5, 3, 4));
        assert!(!s.separates(0.99, 1, 3) && !s.separates(2.0, 1, 3));
    }

    #[test]
    fn overlapping_bursts_add_up() {
        let s = FaultSchedule {
            loss_bursts: vec![
                LossBurst {
                    loss: 0.2,
                    window: window(0.0, 2.0),
                },
                LossBurst {
                    loss: 0.3,
                    window: window(1.0, 3.0),
                },
            ],
            ..Default::default()
        };
        assert_eq!(s.extra_loss(0.5), 0.2);
        assert_eq!(s.extra_loss(1.5), 0.5);
        assert_eq!(s.extra_loss(3.0), 0.0);
    }

    #[test]
    fn bad_schedules_name_the_entry() {
        let bad_burst = FaultSchedule {
            loss_bursts: vec![
                LossBurst {
                    loss: 0.1,
                    window: window(0.0, 1.0),
                },
                LossBurst {
                    loss: f64::NAN,
                    window: window(0.0, 1.0),
                },
            ],
            ..Default::default()
        };
        assert!(matches!(
            bad_burst.validate(),
            Err(FaultScheduleError::BadLoss { index: 1, .. })
        ));
        let reversed = FaultSchedule {
            partitions: vec![Partition {
                side: [0].into(),
                window: window(2.0, 1.0),
            }],
            ..Default::default()
        };
        assert!(matches!(
            reversed.validate(),
            Err(FaultScheduleError::BadWindow {
                what: "partition",
                index: 0,
                ..
            })
        ));
        let nan = FaultSchedule {
            partitions: vec![Partition {
                side: [0].into(),
                window: window(f64::NAN, 1.0),
            }],
            ..Default::default()
        };
        assert!(nan.validate().is_err());
        let empty = FaultSchedule {
            partitions: vec![Partition {
                side: BTreeSet::new(),
                window: window(0.0, 1.0),
            }],
            ..Default::default()
        };
        assert_eq!(
            empty.validate(),
            Err(FaultScheduleError::EmptySide { index: 0 })
        );
    }
}
