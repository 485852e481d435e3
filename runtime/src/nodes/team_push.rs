//! How hard the team pushes the object, from the robots' broadcast statuses: each robot's load
//! cell measures the normal force at its runner's tip, which touches the object `offset` in front
//! of the robot's centre along its heading (the robot faces the edge it pushes, paper §4), so
//! the net wrench on the object is the sum of `f_i (cos θ_i, sin θ_i)` at those points.
//!
//! A status is filed by who sent it (`super::robot::file_status`) and stamped on receipt, so a
//! sender's clock does not matter. What the sum may count:
//! - a robot heard within [`FRESH_S`]: its force (whether or not its debounced contact state
//!   says so yet: a cell that reads a force is touching something, and the logic's object is
//!   what the robots touch; a tared idle cell reads noise about zero);
//! - a robot silent for longer but last seen in contact: its force is not known — the period's
//!   push is unknown, and the load identification learns nothing from it;
//! - a robot silent for longer than [`GONE_S`] (lost, or never started): not counted — a robot
//!   that stopped while touching the object only leans on it passively, and the team's view
//!   takes it out of the formation.

use super::robot::file_status;
use comms::{Receiver, RobotStatusMsg};
use control::logic::TeamPush as Push;
use control::robot::Mode;
use geometry::{Pose2, Vec2, Vec3};

/// A status at most this old tells the robot's current force, s (ten control periods: a lost
/// packet or two is bridged, a dead robot is not).
pub const FRESH_S: f64 = 0.1;
/// A robot silent this long no longer counts, s.
pub const GONE_S: f64 = 1.0;

/// The statuses the logic reads and the push they add up to.
pub struct TeamPushReader {
    rx: Box<dyn Receiver>,
    team: Vec<Option<RobotStatusMsg>>,
    offset: f64,
}

impl TeamPushReader {
    /// Reads robot statuses from `rx` for a team of `n` whose runners touch `offset` (m) ahead
    /// of the robots' centres.
    pub fn new(rx: Box<dyn Receiver>, n: usize, offset: f64) -> Self {
        Self {
            rx,
            team: vec![None; n],
            offset,
        }
    }

    /// Files every status received since the last call, stamped `now_s`.
    pub fn receive(&mut self, now_s: f64) {
        while let Some(env) = self.rx.try_recv() {
            file_status(&mut self.team, env, Some(now_s));
        }
    }

    /// The net push `[f_x, f_y, τ]` (world frame, torque about `object`'s origin) at `now_s`, or
    /// `None` when a robot that may be touching the object has not been heard from recently;
    /// with whether every robot heard from is in Push, and whether one in Push (heard within
    /// [`FRESH_S`]) reports its formation short of the demand.
    pub fn net_push(&self, object: &Pose2, now_s: f64) -> Option<Push> {
        let wrench = net_push(&self.team, self.offset, object, now_s)?;
        let mut heard = self
            .team
            .iter()
            .flatten()
            .filter(|s| now_s - s.stamp <= GONE_S)
            .peekable();
        let any = heard.peek().is_some();
        let (mut all_pushing, mut at_reach) = (any, false);
        for s in heard {
            let pushing = s.mode == Mode::Push;
            all_pushing &= pushing;
            at_reach |= pushing && s.allocation_infeasible && now_s - s.stamp <= FRESH_S;
        }
        Some(Push {
            wrench,
            all_pushing,
            at_reach,
        })
    }

    /// The robots' force limits summed over those heard from within [`GONE_S`], N.
    pub fn team_limit(&self, now_s: f64, max_force: f64) -> f64 {
        self.team
            .iter()
            .flatten()
            .filter(|s| now_s - s.stamp <= GONE_S)
            .count() as f64
            * max_force
    }
}

/// [`TeamPushReader::net_push`] on filed statuses (receipt-stamped).
pub fn net_push(
    team: &[Option<RobotStatusMsg>],
    offset: f64,
    object: &Pose2,
    now_s: f64,
) -> Option<Vec3> {
    let mut total = Vec3::zeros();
    for s in team.iter().flatten() {
        let age = now_s - s.stamp;
        // NaN ages count as unknown, not as fresh.
        let fresh = age <= FRESH_S;
        let gone = age > GONE_S;
        if gone {
            continue;
        }
        if !fresh {
            if s.in_contact {
                return None;
            }
            continue;
        }
        if !s.f_meas.is_finite() {
            return None;
        }
        // A load cell only pushes; a negative reading is its offset.
        let f = s.f_meas.max(0.0);
        if f == 0.0 && !s.in_contact {
            continue;
        }
        let [x, y, theta] = s.pose;
        if !(x.is_finite() && y.is_finite() && theta.is_finite() && f.is_finite()) {
            return None;
        }
        let heading = Vec2::new(theta.cos(), theta.sin());
        let force = heading * f;
        let arm = Vec2::new(x, y) + heading * offset - object.position();
        total += Vec3::new(force.x, force.y, arm.x * force.y - arm.y * force.x);
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(robot: u32, stamp: f64, pose: [f64; 3], f: f64, contact: bool) -> RobotStatusMsg {
        RobotStatusMsg {
            robot,
            stamp,
            mode: Mode::Push,
            formation: Some(1),
            in_contact: contact,
            near_target: true,
            f_des: f,
            f_meas: f,
            pose,
            lateral_error: 0.0,
            orientation_error: 0.0,
            allocation_infeasible: false,
            standstill: None,
        }
    }

    #[test]
    fn two_robots_on_opposite_corners_make_a_pure_torque() {
        // A 0.4 × 0.2 box at (1, 1); robots 0.15 m off its long edges, facing them, at x = ±0.1.
        let object = Pose2::new(1.0, 1.0, 0.0);
        let d = std::f64::consts::FRAC_PI_2;
        let team = vec![
            Some(status(0, 10.0, [1.1, 1.0 - 0.25, d], 2.0, true)),
            Some(status(1, 10.0, [0.9, 1.0 + 0.25, -d], 2.0, true)),
        ];
        let w = net_push(&team, 0.15, &object, 10.05).unwrap();
        assert!(w.x.abs() < 1e-12 && w.y.abs() < 1e-12, "{w:?}");
        // Each: 2 N at lever arm 0.1 m, both counter-clockwise.
        assert!((w.z - 0.4).abs() < 1e-12, "{w:?}");
    }

    #[test]
    fn silent_robots_in_contact_make_the_push_unknown_and_lost_ones_do_not_count() {
        let object = Pose2::identity();
        let mut team = vec![
            Some(status(0, 10.0, [-0.3, 0.0, 0.0], 1.0, true)),
            Some(status(1, 9.8, [0.0, -0.3, 1.57], 1.0, true)),
            None,
        ];
        assert_eq!(
            net_push(&team, 0.15, &object, 10.0),
            None,
            "robot 1 is 0.2 s old"
        );
        team[1].as_mut().unwrap().in_contact = false;
        let w = net_push(&team, 0.15, &object, 10.0).unwrap();
        assert!((w.x - 1.0).abs() < 1e-12 && w.z.abs() < 1e-12, "{w:?}");
        team[1] = Some(status(1, 8.0, [0.0, -0.3, 1.57], 3.0, true));
        let w = net_push(&team, 0.15, &object, 10.0).unwrap();
        assert!(
            (w.x - 1.0).abs() < 1e-12,
            "a robot silent for 2 s is gone: {w:?}"
        );
        team[0].as_mut().unwrap().f_meas = f64::NAN;
        assert_eq!(net_push(&team, 0.15, &object, 10.0), None);
        team[0].as_mut().unwrap().f_meas = -0.2;
        assert_eq!(
            net_push(&team, 0.15, &object, 10.0),
            Some(Vec3::zeros()),
            "an offset is no pull"
        );
    }
}
