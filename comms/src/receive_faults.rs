//! The scheduled network faults ([`crate::FaultSchedule`]) applied where no simulated network
//! exists: on receipt, by each endpoint of a real one (LCM between processes). A copy from one
//! side of a partition to the other is dropped; during a loss burst a copy is lost with the
//! burst's probability. The schedule's times are the run's (the simulated world's) clock, which
//! every endpoint learns from the world's own packets: their `sent_at` is world time, so world
//! time now is at least `sent_at + (now − received)` — the running maximum of
//! `sent_at − received` over the world's packets estimates the offset to within the least
//! network delay (well under a millisecond on one machine).
//!
//! The world's packets (tracking, sensors: cables and cameras, not the robots' radio) are never
//! dropped, and before the first of them arrives nothing is.

use crate::bus::RobotId;
use crate::schedule::FaultSchedule;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One endpoint's receive-side faults.
#[derive(Debug, Clone)]
pub struct ReceiveFaults {
    schedule: FaultSchedule,
    me: RobotId,
    time_source: RobotId,
    /// World time minus local time, s (the running maximum; see the module docs).
    offset: Option<f64>,
    rng: ChaCha8Rng,
}

impl ReceiveFaults {
    /// Faults for the endpoint `me`, on the clock of `time_source`'s packets (the world), with
    /// loss draws from `seed` (give each endpoint its own).
    pub fn new(schedule: FaultSchedule, me: RobotId, time_source: RobotId, seed: u64) -> Self {
        Self {
            schedule,
            me,
            time_source,
            offset: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The run's time at local time `local_s`, once the world has been heard.
    pub fn run_time(&self, local_s: f64) -> Option<f64> {
        self.offset.map(|o| local_s + o)
    }

    /// Whether a copy from `sender`, sent at `sent_at` (its clock) and received at local time
    /// `local_s`, is dropped. A packet of the time source is never dropped and sets the clock.
    pub fn drops(&mut self, sender: RobotId, sent_at: f64, local_s: f64) -> bool {
        if sender == self.time_source {
            let o = sent_at - local_s;
            if o.is_finite() {
                self.offset = Some(self.offset.map_or(o, |b| b.max(o)));
            }
            return false;
        }
        let Some(t) = self.run_time(local_s) else {
            return false;
        };
        if self.schedule.separates(t, sender, self.me) {
            return true;
        }
        let p = self.schedule.extra_loss(t).min(1.0);
        // One draw per copy only while a burst is on, so a run without bursts draws nothing.
        p > 0.0 && self.rng.random::<f64>() < p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::{LossBurst, NetworkWindow, Partition};

    const WORLD: RobotId = 2000;

    fn schedule() -> FaultSchedule {
        FaultSchedule {
            partitions: vec![Partition {
                side: [1, 101].into(),
                window: NetworkWindow {
                    from_s: 40.0,
                    until_s: 42.0,
                },
            }],
            loss_bursts: vec![LossBurst {
                loss: 0.5,
                window: NetworkWindow {
                    from_s: 50.0,
                    until_s: 60.0,
                },
            }],
        }
    }

    #[test]
    fn a_partition_cuts_on_the_worlds_clock_not_the_local_one() {
        // This process started 3.2 s after the world: local 36.8 s is world 40.0 s.
        let mut f = ReceiveFaults::new(schedule(), 0, WORLD, 1);
        assert!(
            !f.drops(1, 39.0, 35.0),
            "world time unknown: nothing dropped"
        );
        assert!(!f.drops(WORLD, 30.0, 26.8005), "the world is never dropped");
        // A packet that took longer does not pull the estimate back.
        assert!(!f.drops(WORLD, 31.0, 27.9));
        assert!((f.run_time(36.8).unwrap() - 39.9995).abs() < 1e-9);
        assert!(!f.drops(1, 0.0, 36.79), "before the window");
        assert!(
            f.drops(1, 0.0, 36.81) && f.drops(101, 0.0, 38.0),
            "across, inside"
        );
        assert!(!f.drops(2, 0.0, 37.0), "same side");
        assert!(!f.drops(1, 0.0, 38.81), "after the window");
        assert!(!f.drops(WORLD, 40.5, 37.3), "the world is never cut off");
    }

    #[test]
    fn a_burst_loses_its_share_and_nothing_outside_it() {
        let mut f = ReceiveFaults::new(schedule(), 0, WORLD, 7);
        f.drops(WORLD, 10.0, 10.0);
        let lost = (0..10_000)
            .filter(|k| f.drops(3, 0.0, 50.0 + *k as f64 * 1e-3))
            .count();
        // Binomial(10 000, 0.5): 5 000 ± 4σ (σ = 50).
        assert!((4_800..=5_200).contains(&lost), "{lost}");
        assert!((0..1000).all(|k| !f.drops(3, 0.0, 60.0 + k as f64 * 1e-3)));
    }
}
