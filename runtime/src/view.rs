//! The team's membership view: which robots are still in the team, and how many have left (the
//! epoch). Every node (robot and organizer, in any process) computes it with the same pure rule
//! from the statuses it hears, so nodes that hear the same silence agree on the view without
//! exchanging it.
//!
//! The rule: a member other than the node's own robot whose newest status is older than the peer
//! timeout leaves, for good (no rejoin yet). A robot never heard from does not leave: at start-up
//! nobody has spoken yet. The epoch is the number of robots that have left, a function of the
//! member set alone, so two nodes that saw two robots leave in one tick or in two still agree.

use comms::RobotStatusMsg;

/// Members (robot indices, ascending) and epoch of the team as one node sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct View {
    members: Vec<usize>,
    team_size: usize,
}

impl View {
    /// The whole team of `n` robots, epoch 0.
    pub fn full(n: usize) -> Self {
        Self {
            members: (0..n).collect(),
            team_size: n,
        }
    }

    /// Robot indices still in the team, ascending: a robot's position in this list is its place
    /// in the negotiation (slot assignment), never its index.
    pub fn members(&self) -> &[usize] {
        &self.members
    }

    /// How many robots have left the team since the start.
    pub fn epoch(&self) -> u64 {
        (self.team_size - self.members.len()) as u64
    }

    /// Whether robot `i` is in the team.
    pub fn contains(&self, i: usize) -> bool {
        self.members.binary_search(&i).is_ok()
    }

    /// Applies the rule for node `me` at `now_s` to the statuses heard (`team`, index = robot):
    /// every other member heard from before and silent for longer than `timeout_s` leaves. A NaN
    /// stamp or timeout counts as silent (a broken clock never keeps a dead robot in). `None`:
    /// no timeout, nobody leaves. True when the view changed.
    pub fn update(
        &mut self,
        me: usize,
        team: &[Option<RobotStatusMsg>],
        now_s: f64,
        timeout_s: Option<f64>,
    ) -> bool {
        let Some(timeout_s) = timeout_s else {
            return false;
        };
        let before = self.members.len();
        self.members.retain(|&i| {
            let Some(Some(s)) = team.get(i) else {
                return true;
            };
            let heard_within = (now_s - s.stamp) <= timeout_s;
            i == me || heard_within
        });
        self.members.len() != before
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heard(stamp: f64) -> Option<RobotStatusMsg> {
        Some(RobotStatusMsg {
            robot: 0,
            stamp,
            mode: 0,
            formation: 0,
            in_contact: false,
            near_target: false,
            f_des: 0.0,
            f_meas: 0.0,
            pose: [0.0; 3],
            lateral_error: 0.0,
            orientation_error: 0.0,
            allocation_infeasible: false,
            standstill: "".into(),
        })
    }

    #[test]
    fn a_member_silent_past_the_timeout_leaves_for_good() {
        let mut v = View::full(4);
        // Robot 1 last heard at 9.0, the others at 9.95; robot 3 never heard.
        let mut team = vec![heard(9.95), heard(9.0), heard(9.95), None];
        assert!(
            !v.update(0, &team, 10.0, Some(1.0)),
            "1.0 s exactly is not past"
        );
        assert!(v.update(0, &team, 10.01, Some(1.0)));
        assert_eq!((v.members(), v.epoch()), (&[0, 2, 3][..], 1));
        assert!(!v.contains(1) && v.contains(3));
        // Robot 1 speaks again: it stays out (no rejoin).
        team[1] = heard(10.0);
        assert!(!v.update(0, &team, 10.02, Some(1.0)));
        assert_eq!(v.members(), &[0, 2, 3]);
        // No timeout: nobody leaves.
        assert!(!v.update(0, &team, 1e9, None));
    }

    #[test]
    fn the_own_robot_never_leaves_and_nan_counts_as_silent() {
        let mut v = View::full(3);
        let team = vec![heard(0.0), heard(f64::NAN), heard(5.0)];
        assert!(v.update(0, &team, 5.0, Some(1.0)));
        assert_eq!(v.members(), &[0, 2]);
        let mut w = View::full(3);
        assert!(w.update(2, &team, 5.0, Some(f64::NAN)));
        assert_eq!(w.members(), &[2], "a NaN timeout keeps nobody but oneself");
    }

    #[test]
    fn nodes_that_saw_departures_in_different_ticks_agree() {
        let team = vec![heard(10.0), heard(1.0), heard(1.5)];
        let mut at_once = View::full(3);
        at_once.update(0, &team, 10.0, Some(1.0));
        let mut one_by_one = View::full(3);
        one_by_one.update(0, &team, 2.2, Some(1.0));
        assert_eq!(one_by_one.epoch(), 1);
        one_by_one.update(0, &team, 10.0, Some(1.0));
        assert_eq!(at_once, one_by_one);
        assert_eq!(at_once.epoch(), 2);
    }
}
