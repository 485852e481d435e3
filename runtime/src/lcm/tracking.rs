//! Motion capture over LCM: the `TRACKING` frames of the world process (or a motion-capture
//! bridge) on the local clock, as the nodes' tracking source and as a robot's [`hal::Tracking`].

use crate::channels::WORLD_ID;
use crate::nodes::io::TrackingSource;
use comms::{Message, Receiver};
use geometry::Pose2;
use hal::{Clock, MonotonicClock, Time, Tracking, TrackingFrame, TrackingSample};

/// Moves a sender's stamps onto the local clock without synchronised clocks: the offset
/// `local receipt − sender's send time` is smallest for the packet that travelled fastest, so
/// the running minimum estimates the clocks' offset plus the least network delay (well under a
/// millisecond on one machine or a wired LAN). It creeps up by 10 µs per second so that clock
/// drift is followed. Stamps converted with it keep their order and spacing, unlike "now minus
/// age", which inherits the jitter of when a packet happened to be read.
#[derive(Debug, Clone, Copy, Default)]
pub struct ClockOffset {
    best: Option<(f64, Time)>,
}

impl ClockOffset {
    /// Updates the estimate with a packet the sender sent at `sent_at` (its clock, s) and that
    /// was read at `now` (ours).
    pub fn observe(&mut self, now: Time, sent_at: f64) {
        let off = now.as_secs_f64() - sent_at;
        self.best = Some(match self.best {
            Some((b, at)) => {
                let crept = b + 1e-5 * now.secs_since(at).max(0.0);
                if off < crept {
                    (off, now)
                } else {
                    (crept, now)
                }
            }
            None => (off, now),
        });
    }

    /// `local` (our clock) on the sender's clock, s; `None` before the first packet.
    pub fn sender_time(&self, local: Time) -> Option<f64> {
        self.best.map(|(off, _)| local.as_secs_f64() - off)
    }

    /// `stamp` (sender's clock, s) on our clock, in the future too; `None` before the first
    /// packet, or when `stamp` is not finite or falls before our clock's zero.
    pub fn local_at(&self, stamp: f64) -> Option<Time> {
        let (off, _) = self.best?;
        let t = stamp + off;
        (t.is_finite() && t >= 0.0).then(|| Time::from_secs_f64(t))
    }

    /// `stamp` (sender's clock, s) on our clock; never after `now`.
    pub fn local(&self, now: Time, stamp: f64) -> Time {
        let Some((off, _)) = self.best else {
            return now;
        };
        let t = stamp + off;
        if !t.is_finite() || t <= 0.0 {
            return Time::ZERO;
        }
        Time::from_secs_f64(t).min(now)
    }
}

/// Tracking frames from the `TRACKING` channel, as the in-process nodes see them.
pub struct LcmTracking {
    rx: Box<dyn Receiver>,
    frame: TrackingFrame,
    offset: ClockOffset,
}

impl LcmTracking {
    /// Frames of `n` robots from a subscription to [`TRACKING`].
    pub fn new(rx: Box<dyn Receiver>, n: usize) -> Self {
        Self {
            rx,
            offset: ClockOffset::default(),
            frame: TrackingFrame {
                stamp: Time::ZERO,
                delivered: Time::ZERO,
                seq: 0,
                object: None,
                robots: vec![None; n],
            },
        }
    }
}

/// Converts a tracking message into a frame of `n` robots (robot id = index).
pub fn frame_from(m: &comms::TrackingMsg, robots: &mut [Option<Pose2>]) -> Option<Pose2> {
    robots.iter_mut().for_each(|r| *r = None);
    for r in &m.robots {
        if let Some(slot) = robots.get_mut(r.robot as usize) {
            *slot = Some(Pose2::new(r.pose[0], r.pose[1], r.pose[2]));
        }
    }
    m.object.map(|o| Pose2::new(o[0], o[1], o[2]))
}

impl LcmTracking {
    /// Reads every frame that arrived; true when a new one was taken (the newest).
    fn drain(&mut self, now: Time) -> bool {
        let mut newest = None;
        while let Some(env) = self.rx.try_recv() {
            if let Message::Tracking(m) = env.msg
                && env.sender == WORLD_ID
            {
                self.offset.observe(now, env.sent_at);
                newest = Some(m);
            }
        }
        let Some(m) = newest else {
            return false;
        };
        let f = &mut self.frame;
        f.object = frame_from(&m, &mut f.robots);
        f.stamp = self.offset.local(now, m.stamp);
        f.delivered = now;
        f.seq += 1;
        true
    }

    /// The newest frame not yet returned, as robot `index` sees it (`None` when no new frame
    /// arrived): the [`hal::Tracking`] view, without copying the whole frame.
    pub fn poll_robot(&mut self, now: Time, index: usize) -> Option<TrackingSample> {
        if !self.drain(now) {
            return None;
        }
        let f = &self.frame;
        Some(TrackingSample {
            stamp: f.stamp,
            robot: f.robots.get(index).copied().flatten(),
            object: f.object,
        })
    }
}

impl TrackingSource for LcmTracking {
    fn latest(&mut self, now: Time) -> TrackingFrame {
        self.drain(now);
        self.frame.clone()
    }

    /// The world process's clock (the one its frames are sent and stamped on).
    fn world_time(&self, now: Time) -> Option<f64> {
        self.offset.sender_time(now)
    }

    fn local_time(&self, world: f64) -> Option<Time> {
        self.offset.local_at(world)
    }
}

/// Motion capture over LCM as one robot's [`hal::Tracking`]: the `TRACKING` frames, this
/// robot's pose and the object's, stamped on `clock`. The tracking part of
/// [`super::hal::LcmRobotHal`], and the tracking of a hardware robot (`--hal can|rpi`).
pub struct LcmRobotTracking {
    inner: LcmTracking,
    index: usize,
    clock: MonotonicClock,
}

impl LcmRobotTracking {
    /// Robot `index` of `n`, frames from a subscription to [`TRACKING`].
    pub fn new(rx: Box<dyn Receiver>, index: usize, n: usize, clock: MonotonicClock) -> Self {
        Self {
            inner: LcmTracking::new(rx, n),
            index,
            clock,
        }
    }
}

impl Tracking for LcmRobotTracking {
    fn poll(&mut self) -> Result<Option<TrackingSample>, hal::HalError> {
        Ok(self.inner.poll_robot(self.clock.now(), self.index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_senders_clock_goes_both_ways_through_the_fastest_packets_offset() {
        let mut off = ClockOffset::default();
        let at = Time::from_secs_f64;
        assert_eq!(off.sender_time(at(5.0)), None);
        assert_eq!(off.local_at(1.0), None);
        // The sender's clock runs 100 s behind ours; packets take 2 ms, then 0.5 ms.
        off.observe(at(110.002), 10.0);
        off.observe(at(111.0005), 11.0);
        let w = off.sender_time(at(120.0)).unwrap();
        assert!((w - 19.9995).abs() < 1e-9, "{w}");
        // Back again, also for a moment after now (a stamp is clamped, a time zero is not).
        assert!((off.local_at(w).unwrap().as_secs_f64() - 120.0).abs() < 1e-9);
        assert!((off.local_at(30.0).unwrap().as_secs_f64() - 130.0005).abs() < 1e-9);
        assert_eq!(off.local_at(f64::NAN), None);
        assert_eq!(off.local_at(-200.0), None);
    }
}
