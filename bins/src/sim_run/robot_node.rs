//! One simulated robot: its onboard controller on the sim HAL, wired to the bus (wrench in,
//! status out, standstill both ways).

use comms::{Bus, InProcessBus, Message, Receiver, RobotStatusMsg, StandstillMsg};
use control::robot::{Mode, RobotController, TickReport};
use hal::Time;
use safety::ExternalSource;
use sim::SimRobot;

/// Channels of the running system.
pub mod channels {
    /// Robot status broadcasts.
    pub const STATUS: &str = "ROBOT_STATUS";
    /// Desired wrench from the control logic.
    pub const WRENCH: &str = "DESIRED_WRENCH";
    /// System-wide standstill.
    pub const STANDSTILL: &str = "STANDSTILL";
}

/// A robot node.
pub struct RobotNode {
    /// Index of the robot (slot in the world, position in the member list).
    pub index: usize,
    /// The onboard controller.
    pub ctrl: RobotController,
    hal: SimRobot,
    bus: InProcessBus,
    rx_wrench: Box<dyn Receiver>,
    rx_status: Box<dyn Receiver>,
    rx_stop: Box<dyn Receiver>,
    team: Vec<Option<RobotStatusMsg>>,
    announced_standstill: bool,
}

impl RobotNode {
    /// A node for robot `index` of `n`.
    pub fn new(
        index: usize,
        n: usize,
        ctrl: RobotController,
        hal: SimRobot,
        mut bus: InProcessBus,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            index,
            ctrl,
            hal,
            rx_wrench: bus.subscribe(channels::WRENCH)?,
            rx_status: bus.subscribe(channels::STATUS)?,
            rx_stop: bus.subscribe(channels::STANDSTILL)?,
            bus,
            team: vec![None; n],
            announced_standstill: false,
        })
    }

    /// One 100 Hz tick at `now`.
    pub fn tick(&mut self, now: Time) -> TickReport {
        while let Some(env) = self.rx_wrench.try_recv() {
            if let Message::DesiredWrench(w) = env.msg {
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
        while let Some(env) = self.rx_status.try_recv() {
            if let Message::RobotStatus(s) = env.msg
                && let Some(slot) = self.team.get_mut(s.robot as usize)
            {
                let newer = slot.as_ref().is_none_or(|old| old.stamp <= s.stamp);
                if newer {
                    *slot = Some(s);
                }
            }
        }
        let me = self.ctrl.status();
        let ready = me.formation_id.is_some_and(|f| {
            self.team.iter().enumerate().all(|(i, s)| {
                if i == self.index {
                    return true;
                }
                s.as_ref().is_some_and(|s| {
                    s.formation == f
                        && (s.mode == Mode::Contact.code() || s.mode == Mode::Push.code())
                        && s.near_target
                        && now.as_secs_f64() - s.stamp < 0.2
                })
            }) && me.near_target
                && me.in_contact
        });
        self.ctrl.set_team_ready(ready);
        // Give way to moving robots with a lower index (a fixed priority cannot deadlock).
        let mut give_way = [geometry::Vec2::zeros(); control::allocation::MAX_ROBOTS];
        let mut k = 0;
        for (i, st) in self.team.iter().enumerate().take(self.index) {
            if let Some(st) = st
                && st.mode == Mode::Navigate.code()
                && st.pose[0].is_finite()
                && k < give_way.len()
            {
                let _ = i;
                give_way[k] = geometry::Vec2::new(st.pose[0], st.pose[1]);
                k += 1;
            }
        }
        self.ctrl.set_give_way(&give_way[..k]);
        let report = self.ctrl.tick(&mut self.hal);
        let st = *self.ctrl.status();
        let pose = st.pose.map_or([f64::NAN; 3], |p| [p.x, p.y, p.theta]);
        let msg = RobotStatusMsg {
            robot: self.index as u32,
            stamp: now.as_secs_f64(),
            mode: st.mode.code(),
            formation: st.formation_id.unwrap_or(0),
            in_contact: st.in_contact,
            near_target: st.near_target,
            f_des: st.f_des,
            f_meas: st.f_meas,
            pose,
            lateral_error: st.lateral_error,
            orientation_error: st.orientation_error,
            allocation_infeasible: st.allocation_infeasible,
            standstill: st.standstill.map(|r| format!("{r:?}")).unwrap_or_default(),
        };
        // A failed publish only loses one status; the next tick sends a fresh one.
        let _ = self
            .bus
            .publish(channels::STATUS, Message::RobotStatus(msg));
        if let Some(ev) = &report.standstill
            && !self.announced_standstill
        {
            self.announced_standstill = true;
            let _ = self.bus.publish(
                channels::STANDSTILL,
                Message::Standstill(StandstillMsg {
                    source: self.bus.id(),
                    reason: format!("{:?}", ev.reason),
                }),
            );
        }
        report
    }
}
