//! The tick's safety step: what safety watches, handed to it once a tick.

use super::RobotController;
use super::sense::{Sensed, TickClock};
use crate::robot::mode::Mode;
use safety::{ExternalSource, LoadCellHealth, SafetyInputs, Stamp, StandstillEvent};

impl RobotController {
    /// Runs safety's checks on what was sensed; returns its event (the latched one on every
    /// tick while latched).
    pub(super) fn check(&mut self, clock: &TickClock, sensed: &Sensed) -> Option<StandstillEvent> {
        let now = clock.now;
        let mode = self.modes.mode();
        let object = &sensed.object;
        if let Some(o) = object {
            self.object_points_w.clear();
            for v in &self.object_shape_s {
                self.object_points_w.push(o.pose.transform_point(*v));
            }
        }
        let watch_tracking = !clock.in_grace;
        let inputs = SafetyInputs {
            now,
            robot_tracking: if watch_tracking {
                Stamp::watched(self.tracking.robot_measured_at())
            } else {
                Stamp::Off
            },
            object_tracking: if watch_tracking {
                Stamp::watched(self.tracking.object_measured_at())
            } else {
                Stamp::Off
            },
            wrench: if mode == Mode::Push {
                Stamp::watched(self.wrench.map(|w| w.1))
            } else {
                Stamp::Off
            },
            loop_timing: self.loop_timing,
            load_cell: (self.force.is_tared() || !clock.in_grace).then(|| LoadCellHealth {
                last_usable: Stamp::watched(self.force.last_usable_stamp()),
                consecutive_rejections: self.force.consecutive_rejections(),
                read_error: self.read_error,
                unchanged_for: self.force.unchanged_for(),
            }),
            force_n: sensed.estimate.map(|e| e.tared_n),
            robot_position: sensed.robot.map(|r| r.pose.position()),
            object_points: if object.is_some() {
                &self.object_points_w
            } else {
                &[]
            },
            // Allocation-free: one pass over the path's segments.
            path_error_m: object
                .as_ref()
                .map(|o| self.path.distance_to_point(o.pose.position())),
        };
        let event = self.safety.check(&inputs);
        if sensed.tracking_error && !clock.in_grace {
            self.safety.request(ExternalSource::Comms, now);
        }
        event
    }
}
