//! One simulated robot: its onboard controller on the sim HAL, wired to the bus (wrench in,
//! status out, standstill both ways).

use crate::channels;
use comms::{Bus, Message, Receiver, RobotStatusMsg, StandstillMsg};
use control::robot::{RobotController, TickReport};
use hal::{RobotHal, Time};
use safety::{ExternalSource, StandstillReason};

/// How a node treats its teammates' statuses when they come from other processes (over LCM);
/// the in-process run uses the defaults, which leave its behaviour unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeerOptions {
    /// Stamp a teammate's status with this node's clock on receipt instead of trusting the
    /// sender's stamp (other processes have other clocks).
    pub restamp_on_receipt: bool,
    /// A teammate heard from before that stays silent this long leaves the team's view, in
    /// every mode, s (`team::peer_timeout_s` derives it from the network); `None` = no watch
    /// (the team is fixed).
    pub silent_peer_timeout: Option<f64>,
}

/// True for a standstill whose cause is this robot's own and not the object's or the team's:
/// its drive refused a command or stopped answering (`External(Motors)`), its loop missed its
/// deadlines (`Overrun`), its load cell cannot be trusted (`LoadCellFault`), or its own tracked
/// pose is too old (`TrackingStale` of the robot). Such a robot cannot take part in the push,
/// but the others can: it is an obstacle at rest, as a dead robot is. A force over the limit,
/// the object's tracking, a path error or the workspace concern the object every robot
/// pushes, and stop the whole team.
pub fn is_own_fault(reason: &StandstillReason) -> bool {
    matches!(
        reason,
        StandstillReason::External(safety::ExternalSource::Motors)
            | StandstillReason::Overrun { .. }
            | StandstillReason::LoadCellFault { .. }
            | StandstillReason::TrackingStale {
                body: safety::Body::Robot,
                ..
            }
    )
}

/// Files a teammate's status in `team` (index = robot) by who sent it: a status about robot i
/// counts only from robot i's node ([`crate::channels`]), so another sender cannot keep a
/// dead robot "alive". `restamp` replaces the sender's stamp (receipt time, s). An older
/// status than the one filed is dropped. True when filed.
pub fn file_status(
    team: &mut [Option<RobotStatusMsg>],
    env: comms::Envelope,
    restamp: Option<f64>,
) -> bool {
    let Message::RobotStatus(mut s) = env.msg else {
        return false;
    };
    if !crate::channels::is_robot_node(env.sender, s.robot) {
        return false;
    }
    let Some(slot) = team.get_mut(s.robot as usize) else {
        return false;
    };
    if let Some(t) = restamp {
        s.stamp = t;
    }
    let newer = slot.as_ref().is_none_or(|old| old.stamp <= s.stamp);
    if newer {
        *slot = Some(s);
    }
    newer
}

/// A robot node.
pub struct RobotNode<H> {
    /// Index of the robot (slot in the world, position in the member list).
    pub index: usize,
    /// The onboard controller.
    pub ctrl: RobotController,
    hal: H,
    bus: Box<dyn Bus>,
    peers: PeerOptions,
    rx_wrench: Box<dyn Receiver>,
    rx_status: Box<dyn Receiver>,
    rx_stop: Box<dyn Receiver>,
    team: Vec<Option<RobotStatusMsg>>,
    announced_standstill: bool,
    leave_on_own_fault: bool,
    view: crate::view::View,
    /// The formation this robot held when the view last changed: it was made for robots that
    /// are gone, so the robot does not push in it (it holds until its organizer assigns it a
    /// place in a formation of the new view).
    stale_formation: Option<u64>,
}

impl<H: RobotHal> RobotNode<H> {
    /// A node for robot `index` of `n`.
    pub fn new(
        index: usize,
        n: usize,
        ctrl: RobotController,
        hal: H,
        mut bus: Box<dyn Bus>,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            index,
            ctrl,
            hal,
            peers: PeerOptions::default(),
            rx_wrench: bus.subscribe(channels::WRENCH)?,
            rx_status: bus.subscribe(channels::STATUS)?,
            rx_stop: bus.subscribe(channels::STANDSTILL)?,
            bus,
            team: vec![None; n],
            announced_standstill: false,
            leave_on_own_fault: false,
            view: crate::view::View::full(n),
            stale_formation: None,
        })
    }

    /// On: a standstill for the robot's own fault ([`is_own_fault`]: a lost drive, a late
    /// loop, an untrustworthy load cell, its own tracking lost) is not announced on
    /// `STANDSTILL` (which would stop the whole team): the robot's loop leaves the team
    /// instead, its last status naming the reason, as a robot whose loop ended (the hardware
    /// loop, `robot::RtHooks`). A robot that cannot push is an obstacle at rest, the same as a
    /// dead one, and the others can re-form without it. Off (default; the in-process
    /// simulation): announced, as every standstill.
    pub fn set_leave_on_own_fault(&mut self, on: bool) {
        self.leave_on_own_fault = on;
    }

    /// Whether its own fault makes this robot leave the team ([`Self::set_leave_on_own_fault`]).
    pub fn leaves_on_own_fault(&self) -> bool {
        self.leave_on_own_fault
    }

    /// Sets how teammates' statuses are treated (see [`PeerOptions`]).
    pub fn set_peer_options(&mut self, peers: PeerOptions) {
        self.peers = peers;
    }

    /// The robot's hardware.
    pub fn hal_mut(&mut self) -> &mut H {
        &mut self.hal
    }

    /// The team as this node sees it.
    pub fn view(&self) -> &crate::view::View {
        &self.view
    }

    /// Latches a standstill for `reason` decided by the team's organization (too few robots
    /// left, say) and announces it, so every agent stops.
    pub fn stand_still(&mut self, reason: StandstillReason, now: Time) {
        self.ctrl.trip_standstill(reason, now);
        if !self.announced_standstill {
            self.announced_standstill = true;
            let _ = self.bus.publish(
                channels::STANDSTILL,
                Message::Standstill(StandstillMsg {
                    source: self.bus.id(),
                    reason,
                }),
            );
        }
    }

    /// One 100 Hz tick at `now`.
    pub fn tick(&mut self, now: Time) -> TickReport {
        while let Some(env) = self.rx_wrench.try_recv() {
            if let Message::DesiredWrench(w) = env.msg
                && env.sender == crate::channels::logic_id(self.index)
            {
                self.ctrl
                    .set_wrench(geometry::Vec3::new(w.f_d[0], w.f_d[1], w.f_d[2]), now);
            }
        }
        while let Some(env) = self.rx_stop.try_recv() {
            if env.sender != self.bus.id() {
                self.ctrl
                    .request_standstill(ExternalSource::Peer { robot: env.sender }, now);
            }
        }
        let restamp = self.peers.restamp_on_receipt.then(|| now.as_secs_f64());
        while let Some(env) = self.rx_status.try_recv() {
            file_status(&mut self.team, env, restamp);
        }
        // A teammate silent past the timeout leaves the team (every mode: a robot that dies
        // while the team navigates leaves as well), one heard again rejoins; the others re-form.
        // Without a majority of the view on this side of the network the robot holds.
        let update = self.view.update(
            self.index,
            &self.team,
            now.as_secs_f64(),
            self.peers.silent_peer_timeout,
        );
        if update.changed {
            tracing::warn!(
                robot = self.index,
                members = ?self.view.members(),
                "team view changed: teammates left or rejoined"
            );
            self.stale_formation = self.ctrl.status().formation_id;
        }
        if update.quorum_changed {
            if self.view.has_quorum() {
                tracing::warn!(
                    robot = self.index,
                    "majority of the view heard again: resuming"
                );
            } else {
                tracing::warn!(
                    robot = self.index,
                    members = ?self.view.members(),
                    "no majority of the view heard: holding"
                );
            }
        }
        self.ctrl.set_hold(!self.view.has_quorum());
        let fresh = self
            .stale_formation
            .is_none_or(|f| self.ctrl.status().formation_id != Some(f));
        let ready = fresh
            && self.view.has_quorum()
            && self.view.is_settled()
            && crate::team::team_ready(
                self.index,
                self.ctrl.status(),
                &self.team,
                self.view.members(),
                now.as_secs_f64(),
            );
        self.ctrl.set_team_ready(ready);
        let mut standing = [geometry::Vec2::zeros(); control::allocation::MAX_ROBOTS];
        let mut navigating = [geometry::Vec2::zeros(); control::allocation::MAX_ROBOTS];
        let (m, k) = crate::team::teammates(self.index, &self.team, &mut standing, &mut navigating);
        self.ctrl.set_standing_teammates(&standing[..m]);
        self.ctrl.set_navigating_teammates(&navigating[..k]);
        let report = self.ctrl.tick(&mut self.hal);
        let msg = self.status_msg(now);
        // A failed publish only loses one status; the next tick sends a fresh one.
        let _ = self
            .bus
            .publish(channels::STATUS, Message::RobotStatus(msg));
        if let Some(ev) = &report.standstill
            && !self.announced_standstill
            && !(self.leave_on_own_fault && is_own_fault(&ev.reason))
        {
            self.announced_standstill = true;
            let _ = self.bus.publish(
                channels::STANDSTILL,
                Message::Standstill(StandstillMsg {
                    source: self.bus.id(),
                    reason: ev.reason,
                }),
            );
        }
        report
    }

    /// The controller's status as the team hears it, stamped `now`.
    pub fn status_msg(&self, now: Time) -> RobotStatusMsg {
        let st = *self.ctrl.status();
        let pose = st.pose.map_or([f64::NAN; 3], |p| [p.x, p.y, p.theta]);
        RobotStatusMsg {
            robot: self.index as u32,
            stamp: now.as_secs_f64(),
            mode: st.mode,
            formation: st.formation_id,
            in_contact: st.in_contact,
            near_target: st.near_target,
            f_des: st.f_des,
            f_meas: st.f_meas,
            pose,
            lateral_error: st.lateral_error,
            orientation_error: st.orientation_error,
            allocation_infeasible: st.allocation_infeasible,
            standstill: st.standstill.map(|r| r.kind()),
        }
    }

    /// The robot's safe state when its loop ends (docs/runtime.md, "Ways out of the hardware
    /// loop"): the wheels are commanded to zero first, then `reason` is latched and one last
    /// status — mode standstill, `reason`'s name — goes to the team. The robot then falls
    /// silent, so its teammates drop it from their view after the peer timeout and re-form
    /// without it, as for any lost robot; it does not announce on `STANDSTILL`, which would stop
    /// the whole team. Touches nothing but the HAL, the latch and the bus, so that it can run
    /// while a panic unwinds. Idempotent but for the status it re-sends. Returns the motors'
    /// error, if the zero command could not be sent.
    pub fn enter_safe_state(
        &mut self,
        reason: StandstillReason,
        now: Time,
    ) -> Result<(), hal::HalError> {
        let stopped = hal::Motors::stop(&mut self.hal);
        self.ctrl.trip_standstill(reason, now);
        let mut msg = self.status_msg(now);
        msg.mode = control::robot::Mode::Standstill;
        // A standstill latched before (safety's own) keeps its reason in the status.
        if msg.standstill.is_none() {
            msg.standstill = Some(reason.kind());
        }
        let _ = self
            .bus
            .publish(channels::STATUS, Message::RobotStatus(msg));
        stopped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::robot_node_id;

    fn env(sender: u32, robot: u32, stamp: f64) -> comms::Envelope {
        comms::Envelope {
            sender,
            seq: 0,
            channel: channels::STATUS.into(),
            sent_at: 0.0,
            msg: Message::RobotStatus(RobotStatusMsg {
                robot,
                stamp,
                mode: control::robot::Mode::Push,
                formation: None,
                in_contact: true,
                near_target: true,
                f_des: 0.0,
                f_meas: 0.0,
                pose: [0.0; 3],
                lateral_error: 0.0,
                orientation_error: 0.0,
                allocation_infeasible: false,
                standstill: None,
            }),
        }
    }

    /// Robot 1's status re-published under another sender once kept a killed robot 1 "alive"
    /// for 70 s. Only robot 1's node files statuses about robot 1.
    #[test]
    fn a_status_counts_only_from_its_robots_node() {
        let mut team = vec![None; 3];
        assert!(file_status(&mut team, env(robot_node_id(1), 1, 1.0), None));
        // Robot 1 dies; robot 0's node, an organizer and a stranger re-publish its status.
        for sender in [robot_node_id(0), 1, 4343] {
            assert!(!file_status(&mut team, env(sender, 1, 5.0), Some(5.0)));
        }
        assert_eq!(
            team[1].as_ref().map(|s| s.stamp),
            Some(1.0),
            "robot 1 stays silent"
        );
        // Receipt stamps replace the sender's; an older one is not filed over a newer one.
        assert!(file_status(
            &mut team,
            env(robot_node_id(2), 2, 99.0),
            Some(6.0)
        ));
        assert_eq!(team[2].as_ref().map(|s| s.stamp), Some(6.0));
        assert!(!file_status(&mut team, env(robot_node_id(2), 2, 3.0), None));
        assert!(
            !file_status(&mut team, env(robot_node_id(7), 7, 1.0), None),
            "no robot 7"
        );
    }
}
