//! Scripted tracking feed with latency, dropouts and stale frames.

use super::lock;
use crate::{Clock, HalError, ManualClock, Time, Tracking, TrackingSample};
use geometry::Pose2;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

#[derive(Debug, Clone, PartialEq)]
enum Event {
    Sample(TrackingSample),
    Error(HalError),
}

type Generator = Box<dyn FnMut(Time) -> Option<TrackingSample> + Send>;

struct State {
    /// Sorted by availability time (stable for equal times).
    queue: VecDeque<(Time, Event)>,
    latency: Duration,
    generator: Option<Generator>,
    persistent_error: Option<HalError>,
    last: Option<TrackingSample>,
    polls: u64,
}

/// Scripted tracking. A pushed frame becomes available at `stamp + latency`; `poll` returns the
/// newest available frame and drops older available ones (as the [`Tracking`] contract says). An
/// error queued before a frame is returned first. When nothing is queued, the generator (if any)
/// is asked for a frame at `now`.
///
/// Faults: a dropout is a frame with `robot`/`object` = `None` ([`MockTracking::push_dropout`]);
/// "stale" is either no frames at all (just don't push) or a re-delivery of the previous frame with
/// its old stamp ([`MockTracking::push_stale_repeat`]); read errors via
/// [`MockTracking::push_error`] / [`MockTracking::set_persistent_error`].
#[derive(Clone)]
pub struct MockTracking {
    state: Arc<Mutex<State>>,
    clock: ManualClock,
}

impl std::fmt::Debug for MockTracking {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = lock(&self.state);
        f.debug_struct("MockTracking")
            .field("pending", &s.queue.len())
            .field("latency", &s.latency)
            .field("persistent_error", &s.persistent_error)
            .field("polls", &s.polls)
            .finish()
    }
}

impl MockTracking {
    /// A feed on `clock`, zero latency, nothing queued.
    pub fn new(clock: ManualClock) -> Self {
        Self {
            state: Arc::new(Mutex::new(State {
                queue: VecDeque::new(),
                latency: Duration::ZERO,
                generator: None,
                persistent_error: None,
                last: None,
                polls: 0,
            })),
            clock,
        }
    }

    /// Delay between a frame's measurement stamp and its availability (applies to later pushes).
    pub fn set_latency(&self, latency: Duration) {
        lock(&self.state).latency = latency;
    }

    fn enqueue(s: &mut State, at: Time, ev: Event) {
        let pos = s.queue.partition_point(|(t, _)| *t <= at);
        s.queue.insert(pos, (at, ev));
    }

    /// Queues a frame, available at `sample.stamp + latency`.
    pub fn push(&self, sample: TrackingSample) {
        let mut s = lock(&self.state);
        let at = sample.stamp + s.latency;
        Self::enqueue(&mut s, at, Event::Sample(sample));
    }

    /// Queues a frame with both poses seen.
    pub fn push_poses(&self, stamp: Time, robot: Pose2, object: Pose2) {
        self.push(TrackingSample {
            stamp,
            robot: Some(robot),
            object: Some(object),
        });
    }

    /// Queues a frame measured at `stamp` in which the robot's and/or the object's markers were
    /// lost (`true` = dropped); seen poses come from the previous frame.
    pub fn push_dropout(&self, stamp: Time, robot_lost: bool, object_lost: bool) {
        let last = self.last_pushed();
        self.push(TrackingSample {
            stamp,
            robot: if robot_lost {
                None
            } else {
                last.and_then(|l| l.robot)
            },
            object: if object_lost {
                None
            } else {
                last.and_then(|l| l.object)
            },
        });
    }

    /// Queues, available now, the previously returned frame again with its old stamp (a stuck
    /// relay); nothing when no frame was returned yet.
    pub fn push_stale_repeat(&self) {
        let now = self.clock.now();
        let mut s = lock(&self.state);
        if let Some(prev) = s.last {
            Self::enqueue(&mut s, now, Event::Sample(prev));
        }
    }

    /// Queues a read error, available now.
    pub fn push_error(&self, err: HalError) {
        let now = self.clock.now();
        Self::enqueue(&mut lock(&self.state), now, Event::Error(err));
    }

    /// While `Some`, every poll fails with this error.
    pub fn set_persistent_error(&self, err: Option<HalError>) {
        lock(&self.state).persistent_error = err;
    }

    /// Frames on demand when the queue has nothing available: `f(now)`.
    pub fn set_generator(&self, f: impl FnMut(Time) -> Option<TrackingSample> + Send + 'static) {
        lock(&self.state).generator = Some(Box::new(f));
    }

    /// Removes the generator.
    pub fn clear_generator(&self) {
        lock(&self.state).generator = None;
    }

    /// Number of polls so far.
    pub fn polls(&self) -> u64 {
        lock(&self.state).polls
    }

    /// Number of queued events (available or not).
    pub fn pending(&self) -> usize {
        lock(&self.state).queue.len()
    }

    fn last_pushed(&self) -> Option<TrackingSample> {
        let s = lock(&self.state);
        s.queue
            .iter()
            .rev()
            .find_map(|(_, e)| match e {
                Event::Sample(x) => Some(*x),
                Event::Error(_) => None,
            })
            .or(s.last)
    }
}

impl Tracking for MockTracking {
    fn poll(&mut self) -> Result<Option<TrackingSample>, HalError> {
        let now = self.clock.now();
        let mut s = lock(&self.state);
        s.polls += 1;
        if let Some(e) = &s.persistent_error {
            return Err(e.clone());
        }
        let mut newest = None;
        while s.queue.front().is_some_and(|(t, _)| *t <= now) {
            match s.queue.pop_front() {
                Some((_, Event::Sample(x))) => newest = Some(x),
                Some((_, Event::Error(e))) => {
                    if newest.is_none() {
                        return Err(e);
                    }
                    // Deliver the frames before the error first; the error comes next poll.
                    s.queue.push_front((now, Event::Error(e)));
                    break;
                }
                None => break,
            }
        }
        if newest.is_none()
            && s.queue.is_empty()
            && let Some(g) = s.generator.as_mut()
        {
            newest = g(now);
        }
        if newest.is_some() {
            s.last = newest;
        }
        Ok(newest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Device;

    fn pose(x: f64) -> Pose2 {
        Pose2::new(x, 0.0, 0.0)
    }

    #[test]
    fn latency_and_newest_only() {
        let clock = ManualClock::default();
        let mut tr = MockTracking::new(clock.clone());
        tr.set_latency(Duration::from_millis(15));
        for k in 0..3u64 {
            tr.push_poses(Time::from_millis(20 * k), pose(k as f64), pose(10.0));
        }
        assert_eq!(tr.poll(), Ok(None));
        clock.set(Time::from_millis(14));
        assert_eq!(tr.poll(), Ok(None));
        clock.set(Time::from_millis(35));
        let s = tr.poll().unwrap().unwrap();
        assert_eq!(s.stamp, Time::from_millis(20));
        assert_eq!(s.robot, Some(pose(1.0)));
        assert_eq!(tr.poll(), Ok(None));
        clock.set(Time::from_millis(100));
        assert_eq!(tr.poll().unwrap().unwrap().stamp, Time::from_millis(40));
        assert_eq!(tr.pending(), 0);
    }

    #[test]
    fn dropout_stale_repeat_and_errors() {
        let clock = ManualClock::default();
        let mut tr = MockTracking::new(clock.clone());
        tr.push_poses(Time::ZERO, pose(1.0), pose(2.0));
        tr.push_dropout(Time::ZERO, false, true);
        clock.set(Time::from_millis(1));
        let d = tr.poll().unwrap().unwrap();
        assert_eq!((d.robot, d.object), (Some(pose(1.0)), None));
        tr.push_stale_repeat();
        assert_eq!(tr.poll().unwrap().unwrap().stamp, Time::ZERO);
        let e = HalError::Timeout {
            device: Device::Tracking,
        };
        tr.push_poses(Time::from_millis(1), pose(3.0), pose(3.0));
        tr.push_error(e.clone());
        assert!(tr.poll().unwrap().is_some());
        assert_eq!(tr.poll(), Err(e.clone()));
        tr.set_persistent_error(Some(e.clone()));
        assert_eq!(tr.poll(), Err(e));
        tr.set_persistent_error(None);
        tr.set_generator(|t| {
            Some(TrackingSample {
                stamp: t,
                robot: None,
                object: None,
            })
        });
        clock.set(Time::from_millis(9));
        assert_eq!(tr.poll().unwrap().unwrap().stamp, Time::from_millis(9));
    }
}
