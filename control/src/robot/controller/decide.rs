//! The tick's mode step: what the mode machine is told, and what a transition sets off.

use super::sense::{Sensed, TickClock};
use super::{RobotController, TickReport};
use crate::robot::mode::{Mode, ModeInputs, TransitionReason};
use crate::robot::mpc_switch::ApproachEvent;

/// What the mode step found, reported in the status.
#[derive(Debug, Clone, Copy)]
pub(super) struct Decided {
    /// Debounced contact state.
    pub(super) in_contact: bool,
    /// Within tolerance of the contact pose along the edge and in heading.
    pub(super) near_target: bool,
}

impl RobotController {
    /// Steps the mode machine; a transition goes into `report` (with the approach event of a
    /// hand-over to the cautious approach).
    pub(super) fn decide(
        &mut self,
        clock: &TickClock,
        sensed: &Sensed,
        report: &mut TickReport,
    ) -> Decided {
        let now = clock.now;
        let mode = self.modes.mode();
        let targets = self.targets(sensed);
        let robot = &sensed.robot;
        let in_contact = self.contact.in_contact();
        let mut mi = ModeInputs {
            has_assignment: self.current.is_some(),
            assignment_changed: self.pending.is_some(),
            in_contact,
            team_ready: self.team_ready,
            standstill: self.safety.event().map(|e| e.reason),
            ..Default::default()
        };
        if let (Some(t), Some(r)) = (&targets, robot) {
            let m = &self.cfg.modes;
            let final_leg = self.current.is_some_and(|a| self.waypoint >= a.n_waypoints);
            mi.at_pre_contact = final_leg
                && t.pre_contact_distance(r.pose.position()) < m.pre_contact_tolerance
                && t.heading_error.abs() < m.pre_contact_heading_tolerance;
            mi.near_target = t.rel.y.abs() < m.near_target_lateral
                && t.heading_error.abs() < m.near_target_heading;
            // Backed off far enough — or for long enough: a robot blocked from behind must not
            // wait forever; its path is planned from outside the object anyway.
            mi.backed_off = -t.rel.x - self.offset >= 0.8 * m.standoff
                || (mode == Mode::Reorganize
                    && now.secs_since(self.mode_since) > m.backoff_timeout);
        }
        report.transition = self.modes.step(&mi);
        if let Some(tr) = report.transition {
            self.mode_since = now;
            self.on_transition(tr);
            if tr.reason == TransitionReason::PreContactReached
                && let (Some(t), Some(r)) = (&targets, robot)
            {
                report.approach = Some(ApproachEvent::SwitchedToCautious {
                    distance: t.pre_contact_distance(r.pose.position()),
                    heading: t.heading_error,
                    mpc_distance: self.mpc_usage.stretch_m,
                    mpc_time: self.mpc_usage.stretch_s,
                    navigated: self.mpc_usage.navigated_m,
                });
            }
        }
        Decided {
            in_contact,
            near_target: mi.near_target,
        }
    }
}
