//! The external tracking system: frames of all poses captured at a fixed rate (50 Hz), each with
//! Gaussian noise, a latency drawn uniformly from `[min, max]`, and per-body dropouts. Frames are
//! delivered in capture order (a frame never overtakes an earlier one). Scheduled
//! [`TrackingDropout`]s remove bodies from the frames captured in their windows.

use crate::SimParams;
use crate::faults::TrackingDropout;
use geometry::Pose2;
use hal::{Time, TrackingFrame};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// The tracking model. All buffers are allocated up front: capturing and delivering allocate
/// nothing.
#[derive(Debug, Clone)]
pub struct TrackingModel {
    period_ns: u64,
    next_capture_ns: u64,
    latency_min_s: f64,
    latency_max_s: f64,
    dropout: f64,
    pos_noise: Option<Normal<f64>>,
    angle_noise: Option<Normal<f64>>,
    /// Ring of frames in flight; `count` of them starting at `head` are pending.
    ring: Vec<TrackingFrame>,
    head: usize,
    count: usize,
    seq: u64,
    last_delivery: Time,
    latest: TrackingFrame,
    dropouts: Vec<TrackingDropout>,
}

impl TrackingModel {
    /// A tracking system for `robots` robots with the parameters' rate, noise, latency, dropouts.
    pub fn new(p: &SimParams, robots: usize) -> Self {
        let period_ns = (1e9 / p.tracking_rate_hz).round().max(1.0) as u64;
        // Frames in flight at once: latency / period, plus slack.
        let slots = (p.tracking_latency_max_s * 1e9 / period_ns as f64).ceil() as usize + 2;
        let empty = TrackingFrame {
            stamp: Time::ZERO,
            delivered: Time::ZERO,
            seq: 0,
            object: None,
            robots: vec![None; robots],
        };
        let normal = |s: f64| (s > 0.0).then(|| Normal::new(0.0, s).ok()).flatten();
        Self {
            period_ns,
            next_capture_ns: 0,
            latency_min_s: p.tracking_latency_min_s,
            latency_max_s: p.tracking_latency_max_s,
            dropout: p.tracking_dropout_prob,
            pos_noise: normal(p.tracking_pos_noise_m),
            angle_noise: normal(p.tracking_angle_noise_rad),
            ring: vec![empty.clone(); slots],
            head: 0,
            count: 0,
            seq: 0,
            last_delivery: Time::ZERO,
            latest: empty,
            dropouts: Vec::new(),
        }
    }

    /// Schedules dropouts (replacing earlier ones): frames captured inside a window carry no
    /// pose of its bodies.
    pub fn set_dropouts(&mut self, dropouts: Vec<TrackingDropout>) {
        self.dropouts = dropouts;
    }

    fn noisy<R: Rng>(&self, pose: Pose2, rng: &mut R) -> Option<Pose2> {
        if self.dropout > 0.0 && rng.random::<f64>() < self.dropout {
            return None;
        }
        let dp = |rng: &mut R| self.pos_noise.map_or(0.0, |n| n.sample(rng));
        let (dx, dy) = (dp(rng), dp(rng));
        let dth = self.angle_noise.map_or(0.0, |n| n.sample(rng));
        Some(Pose2::new(pose.x + dx, pose.y + dy, pose.theta + dth))
    }

    /// Called after every plant step: captures a frame when one is due (from the true poses) and
    /// delivers every frame whose latency has passed.
    pub fn update<R: Rng>(&mut self, now: Time, object: Pose2, robots: &[Pose2], rng: &mut R) {
        if now.as_nanos() >= self.next_capture_ns {
            while self.next_capture_ns <= now.as_nanos() {
                self.next_capture_ns += self.period_ns;
            }
            let latency = if self.latency_max_s > self.latency_min_s {
                rng.random_range(self.latency_min_s..=self.latency_max_s)
            } else {
                self.latency_min_s
            };
            let delivered =
                (now + hal::time::duration_from_secs_f64(latency)).max(self.last_delivery);
            self.last_delivery = delivered;
            self.seq += 1;
            if self.count == self.ring.len() {
                // Ring full (cannot happen with the sizing above): drop the oldest frame.
                self.head = (self.head + 1) % self.ring.len();
                self.count -= 1;
            }
            let slot = (self.head + self.count) % self.ring.len();
            // Noise is drawn for a body that drops out too: the random stream stays the same.
            let obj = self
                .noisy(object, rng)
                .filter(|_| !self.dropouts.iter().any(|d| d.removes(now, None)));
            let mut frame = std::mem::take(&mut self.ring[slot].robots);
            for (i, (dst, &src)) in frame.iter_mut().zip(robots).enumerate() {
                *dst = self
                    .noisy(src, rng)
                    .filter(|_| !self.dropouts.iter().any(|d| d.removes(now, Some(i))));
            }
            let f = &mut self.ring[slot];
            f.robots = frame;
            f.stamp = now;
            f.delivered = delivered;
            f.seq = self.seq;
            f.object = obj;
            self.count += 1;
        }
        while self.count > 0 && self.ring[self.head].delivered <= now {
            // Swap the delivered frame into `latest` (no allocation: buffers trade places).
            std::mem::swap(&mut self.latest, &mut self.ring[self.head]);
            self.head = (self.head + 1) % self.ring.len();
            self.count -= 1;
        }
    }

    /// The newest delivered frame (sequence 0 before the first delivery).
    pub fn latest(&self) -> &TrackingFrame {
        &self.latest
    }

    /// Time between captures.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }
}
