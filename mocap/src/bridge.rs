//! The bridge's logic, apart from its sockets: one NatNet datagram and the moment it arrived
//! in, at most one tracking message out. Frames are taken in order (an older or repeated frame
//! number is dropped; a big step back is Motive restarting), stamped on the bridge's clock
//! ([`crate::stamp`]), thinned to the configured rate, and each mapped rigid body becomes a
//! robot's or the object's pose. A mapped body that Motive did not track in the frame, or whose
//! pose is unusable ([`crate::planar`]), is left out — a dropout is passed on as a dropout, never
//! filled with an old pose. Everything dropped is counted ([`BridgeStats`]).

use crate::config::Checked;
use crate::natnet::{self, NatNetError};
use crate::planar::ground_pose;
use crate::stamp::MotiveClock;
use comms::{TrackedRobot, TrackingMsg};
use geometry::Pose2;
use std::collections::BTreeSet;

/// A step back in frame numbers larger than this is Motive restarting (or a new take), not an
/// old frame arriving late.
pub const RESTART_STEP: i32 = 1000;
/// Distinct unmapped rigid-body ids remembered for the log.
const MAX_UNMAPPED: usize = 64;

/// What the bridge counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BridgeStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Other NatNet messages (not frames of data).
    pub not_frames: u64,
    /// Datagrams that are not valid frames (truncated, bad counts or lengths, …).
    pub malformed: u64,
    /// Frames whose number was not newer than the last one's.
    pub stale: u64,
    /// Frames missing between consecutive frame numbers (lost on the network, or Motive's).
    pub missed: u64,
    /// Steps back that were taken as Motive restarting.
    pub restarts: u64,
    /// Frames without Motive's clock stamps, dropped (no assumed latency configured).
    pub no_clock_stamps: u64,
    /// Frames whose measured latency was negative or above the limit, dropped.
    pub implausible_latency: u64,
    /// Frames not passed on to keep to the configured rate.
    pub thinned: u64,
    /// Tracking messages produced.
    pub published: u64,
    /// Mapped bodies absent from a frame or not tracked in it (per body and frame).
    pub dropouts: u64,
    /// Mapped bodies whose pose was unusable (non-finite, not a rotation, tilted).
    pub bad_poses: u64,
    /// Sum and maximum of the published frames' latencies, s.
    pub latency_sum_s: f64,
    /// Largest latency of a published frame, s.
    pub latency_max_s: f64,
    /// Rigid-body ids seen that the configuration does not map (at most 64 remembered).
    pub unmapped: BTreeSet<i32>,
}

impl BridgeStats {
    /// Mean latency of the published frames, s (`None` before the first).
    pub fn latency_mean_s(&self) -> Option<f64> {
        (self.published > 0).then(|| self.latency_sum_s / self.published as f64)
    }
}

/// Why a datagram produced no message.
#[derive(Debug, Clone, PartialEq)]
pub enum Skip {
    /// Not a frame of data.
    NotAFrame,
    /// Malformed.
    Malformed(NatNetError),
    /// Older than the last frame.
    Stale,
    /// No usable stamp.
    NoStamp,
    /// Latency out of range, s.
    Latency(f64),
    /// Thinned to the rate.
    Thinned,
}

/// The bridge.
#[derive(Debug, Clone)]
pub struct Bridge {
    cfg: Checked,
    clock: MotiveClock,
    last_frame: Option<i32>,
    next_due: Option<f64>,
    stats: BridgeStats,
}

impl Bridge {
    /// A bridge for a checked configuration.
    pub fn new(cfg: Checked) -> Self {
        Self {
            clock: MotiveClock::new(cfg.file.natnet.clock_frequency_hz),
            cfg,
            last_frame: None,
            next_due: None,
            stats: BridgeStats::default(),
        }
    }

    /// What was counted so far.
    pub fn stats(&self) -> &BridgeStats {
        &self.stats
    }

    /// Takes one datagram received at `receipt` (the bridge's clock, s): the tracking message
    /// to publish, or why there is none.
    pub fn on_datagram(&mut self, datagram: &[u8], receipt: f64) -> Result<TrackingMsg, Skip> {
        self.stats.datagrams += 1;
        let frame = match natnet::parse_frame(datagram, self.cfg.version) {
            Ok(f) => f,
            Err(NatNetError::NotAFrame(_)) => {
                self.stats.not_frames += 1;
                return Err(Skip::NotAFrame);
            }
            Err(e) => {
                self.stats.malformed += 1;
                return Err(Skip::Malformed(e));
            }
        };
        if let Some(last) = self.last_frame {
            let step = i64::from(frame.number) - i64::from(last);
            if step <= 0 && step > -i64::from(RESTART_STEP) {
                self.stats.stale += 1;
                return Err(Skip::Stale);
            }
            if step > 0 {
                self.stats.missed += (step - 1) as u64;
            } else {
                self.stats.restarts += 1;
                self.next_due = None;
            }
        }
        self.last_frame = Some(frame.number);
        let stamp = self.stamp(&frame.stamps, receipt)?;
        let period = 1.0 / self.cfg.file.output.max_rate_hz;
        // A frame is due from a millisecond before its slot, so Motive's jitter does not push
        // every other frame past it.
        if let Some(due) = self.next_due
            && stamp < due - 1e-3
        {
            self.stats.thinned += 1;
            return Err(Skip::Thinned);
        }
        self.next_due = Some(match self.next_due {
            Some(due) if stamp < due + period => due + period,
            _ => stamp + period,
        });
        let mut object = None;
        let mut robots = Vec::with_capacity(self.cfg.robots.len());
        let mut seen = 0usize;
        for b in &frame.rigid_bodies {
            let as_object = self.cfg.object.filter(|(id, _)| *id == b.id);
            let as_robot = self.cfg.robots.iter().find(|(_, id, _)| *id == b.id);
            let offset = match (as_object, as_robot) {
                (Some((_, off)), _) => off,
                (None, Some((_, _, off))) => *off,
                (None, None) => {
                    if self.stats.unmapped.len() < MAX_UNMAPPED {
                        self.stats.unmapped.insert(b.id);
                    }
                    continue;
                }
            };
            if !b.tracked {
                continue;
            }
            let pose = match ground_pose(b, self.cfg.file.ground.up_axis, self.cfg.min_cos_tilt) {
                Ok(p) => p,
                Err(_) => {
                    self.stats.bad_poses += 1;
                    seen += 1;
                    continue;
                }
            };
            let world: Pose2 = self.cfg.world_from_motive.compose(&pose).compose(&offset);
            let v = [world.x, world.y, world.theta];
            seen += 1;
            match as_robot {
                Some((robot, _, _)) if as_object.is_none() => {
                    if !robots.iter().any(|r: &TrackedRobot| r.robot == *robot) {
                        robots.push(TrackedRobot {
                            robot: *robot,
                            pose: v,
                        })
                    }
                }
                _ => object = object.or(Some(v)),
            }
        }
        let mapped = self.cfg.robots.len() + usize::from(self.cfg.object.is_some());
        self.stats.dropouts += mapped.saturating_sub(seen) as u64;
        robots.sort_by_key(|r| r.robot);
        let latency = receipt - stamp;
        self.stats.published += 1;
        self.stats.latency_sum_s += latency;
        self.stats.latency_max_s = self.stats.latency_max_s.max(latency);
        Ok(TrackingMsg {
            stamp,
            object,
            robots,
        })
    }

    /// The frame's exposure on the bridge's clock.
    fn stamp(&mut self, s: &natnet::FrameStamps, receipt: f64) -> Result<f64, Skip> {
        let exposure = if s.mid_exposure != 0 {
            s.mid_exposure
        } else {
            s.data_received
        };
        let stamp = if s.transmit != 0 && exposure != 0 {
            if exposure > s.transmit {
                // Exposed after it was sent: a damaged stamp.
                self.stats.implausible_latency += 1;
                return Err(Skip::Latency(
                    self.clock.secs(exposure) - self.clock.secs(s.transmit),
                ));
            }
            self.clock.observe(receipt, s.transmit);
            self.clock.local(exposure).unwrap_or(receipt)
        } else if let Some(l) = self.cfg.file.stamps.latency_without_clock_stamps_s {
            receipt - l
        } else {
            self.stats.no_clock_stamps += 1;
            return Err(Skip::NoStamp);
        };
        let latency = receipt - stamp;
        if !(latency >= 0.0 && latency <= self.cfg.file.stamps.max_latency_s) {
            self.stats.implausible_latency += 1;
            return Err(Skip::Latency(latency));
        }
        Ok(stamp)
    }
}
