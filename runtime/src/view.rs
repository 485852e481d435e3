//! The team's membership view: which robots are in the team, and whether this node's side of
//! the network holds a majority of it. Every node (robot and organizer, in any process) computes
//! it with the same pure rule from the statuses it hears, so nodes that hear the same silence
//! agree on the view without exchanging it.
//!
//! The rule, applied on every tick to the statuses heard:
//! - A robot is *present* when its newest status is at most the peer timeout old. A member
//!   never heard from counts as present (at start-up nobody has spoken yet); the node's own robot
//!   always does. The *heard set* is the present robots, members or not.
//! - A heard set that differs from the view is a **pending change**: while one is pending the
//!   view is *unsettled* (the robot does not push). It is decided once the heard set has stayed
//!   the same for one more peer timeout — so robots that fall silent together (a partition, seen
//!   over a real network a few status periods apart) are judged together, not one by one.
//! - **Quorum**: if the present members are then more than half of the view, the heard set
//!   becomes the view (silent members leave; robots outside it heard again — restarted, or back
//!   from a healed partition — rejoin). Otherwise the view is kept and the node has no quorum:
//!   its robot stands still and its organizer does not organize, until enough of the view is
//!   heard again. Under a partition only the side holding a majority of the last view goes on (a
//!   tie stops both sides); a node that hears nobody (its own link down) stands still instead of
//!   carrying on alone. One robot lost at a time always leaves a majority (n − 1 > n/2 for
//!   n ≥ 3); half the team lost at once does not, and stops the rest.
//!
//! The view is a function of the member set and the heard statuses, so two nodes that saw two
//! robots leave in one tick or in two agree — as long as each step kept a majority.

use comms::RobotStatusMsg;
use serde::{Deserialize, Serialize};

/// Members (robot indices, ascending) of the team as one node sees it, and whether that node's
/// side of the network holds a majority of them. Two views are equal when their members and
/// quorum are (a pending change is not part of what a view says).
#[derive(Debug, Clone)]
pub struct View {
    members: Vec<usize>,
    team_size: usize,
    quorum: bool,
    /// The heard set (bit i: robot i) that differs from the view, and since when it has been
    /// the same, s. A bit set, so that a tick allocates nothing.
    pending: Option<(u64, f64)>,
}

impl PartialEq for View {
    fn eq(&self, other: &Self) -> bool {
        (&self.members, self.team_size, self.quorum)
            == (&other.members, other.team_size, other.quorum)
    }
}

impl Eq for View {}

/// What one [`View::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ViewUpdate {
    /// The member set changed (robots left or rejoined).
    pub changed: bool,
    /// The quorum was lost or regained.
    pub quorum_changed: bool,
}

impl View {
    /// The largest team a view holds (its heard sets are bit sets of a `u64`).
    pub const MAX_TEAM: usize = 64;

    /// The whole team of `n` robots. At most [`Self::MAX_TEAM`] (a scenario allows far fewer:
    /// robot counts are validated against the zonotope's generator limit); a larger `n` is cut.
    pub fn full(n: usize) -> Self {
        let n = n.min(Self::MAX_TEAM);
        Self {
            members: (0..n).collect(),
            team_size: n,
            quorum: true,
            pending: None,
        }
    }

    /// Robot indices in the team, ascending: a robot's position in this list is its place in
    /// the negotiation (slot assignment), never its index.
    pub fn members(&self) -> &[usize] {
        &self.members
    }

    /// How many of the team's robots are outside the view (a function of the member set, so
    /// nodes with the same view report the same number).
    pub fn epoch(&self) -> u64 {
        (self.team_size - self.members.len()) as u64
    }

    /// Whether robot `i` is in the team.
    pub fn contains(&self, i: usize) -> bool {
        self.members.binary_search(&i).is_ok()
    }

    /// Whether this node's side holds a majority of the view (else its robot stands still).
    pub fn has_quorum(&self) -> bool {
        self.quorum
    }

    /// Whether no change is pending: every member is heard and nobody else (a robot does not
    /// push while a teammate may be leaving or joining).
    pub fn is_settled(&self) -> bool {
        self.pending.is_none()
    }

    /// How many members of the view this node hears (present, itself included), for the
    /// standstill's reason.
    pub fn present_count(
        &self,
        me: usize,
        team: &[Option<RobotStatusMsg>],
        now_s: f64,
        timeout_s: f64,
    ) -> usize {
        self.members
            .iter()
            .filter(|&&i| i == me || present(team.get(i), now_s, timeout_s, true))
            .count()
    }

    /// Applies the rule (module docs) for node `me` at `now_s` to the statuses heard (`team`,
    /// index = robot). A NaN stamp or timeout counts as silent: a broken clock never keeps a
    /// dead robot in. `None`: no timeout, the view never changes.
    pub fn update(
        &mut self,
        me: usize,
        team: &[Option<RobotStatusMsg>],
        now_s: f64,
        timeout_s: Option<f64>,
    ) -> ViewUpdate {
        let Some(timeout_s) = timeout_s else {
            return ViewUpdate::default();
        };
        let heard = (0..self.team_size)
            .filter(|&i| i == me || present(team.get(i), now_s, timeout_s, self.contains(i)))
            .fold(0u64, |m, i| m | 1 << i);
        let members = self.members.iter().fold(0u64, |m, &i| m | 1 << i);
        if heard == members {
            self.pending = None;
            let quorum_changed = !self.quorum;
            self.quorum = true;
            return ViewUpdate {
                changed: false,
                quorum_changed,
            };
        }
        let since = match self.pending {
            Some((set, since)) if set == heard => since,
            _ => now_s,
        };
        // A NaN clock never decides a change (the view holds as it is, unsettled).
        let decided = now_s - since >= timeout_s;
        self.pending = Some((heard, since));
        if !decided {
            return ViewUpdate::default();
        }
        let present = (heard & members).count_ones() as usize;
        let quorum = 2 * present > self.members.len();
        let quorum_changed = quorum != self.quorum;
        self.quorum = quorum;
        if !quorum {
            return ViewUpdate {
                changed: false,
                quorum_changed,
            };
        }
        // In place: the list keeps the capacity of the whole team (no allocation on a change).
        self.members.clear();
        self.members
            .extend((0..self.team_size).filter(|&i| heard & (1 << i) != 0));
        self.pending = None;
        ViewUpdate {
            changed: true,
            quorum_changed,
        }
    }
}

/// A view change from `old` to `new`, for logs and reports: who left, who rejoined, whether
/// the quorum was lost or regained, and who the members are now; its words are its `Display`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ViewChange {
    /// Members of the old view that the new one lacks.
    pub left: Vec<usize>,
    /// Members of the new view that the old one lacked.
    pub joined: Vec<usize>,
    /// `Some(false)` when the quorum was lost, `Some(true)` when regained, `None` unchanged.
    pub quorum: Option<bool>,
    /// The new view's members.
    pub members: Vec<usize>,
}

impl ViewChange {
    /// The change from `old` to `new`.
    pub fn between(old: &View, new: &View) -> Self {
        let apart = |a: &View, b: &View| -> Vec<usize> {
            a.members()
                .iter()
                .copied()
                .filter(|&i| !b.contains(i))
                .collect()
        };
        Self {
            left: apart(old, new),
            joined: apart(new, old),
            quorum: match (old.has_quorum(), new.has_quorum()) {
                (true, false) => Some(false),
                (false, true) => Some(true),
                _ => None,
            },
            members: new.members().to_vec(),
        }
    }
}

impl std::fmt::Display for ViewChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if !self.left.is_empty() {
            parts.push(format!("robots {:?} left", self.left));
        }
        if !self.joined.is_empty() {
            parts.push(format!("robots {:?} rejoined", self.joined));
        }
        match self.quorum {
            Some(false) => parts.push("no majority of the view heard: holding".into()),
            Some(true) => parts.push("a majority heard again: resuming".into()),
            None => {}
        }
        write!(f, "{}; members {:?}", parts.join(", "), self.members)
    }
}

/// Whether a robot whose newest status is `status` counts as present at `now_s`. A robot never
/// heard from counts as `unheard` says (present while it is a member at start-up; absent when
/// it is outside the view).
fn present(
    status: Option<&Option<RobotStatusMsg>>,
    now_s: f64,
    timeout_s: f64,
    unheard: bool,
) -> bool {
    match status {
        Some(Some(s)) => (now_s - s.stamp) <= timeout_s,
        _ => unheard,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heard(stamp: f64) -> Option<RobotStatusMsg> {
        Some(RobotStatusMsg {
            robot: 0,
            stamp,
            mode: control::robot::Mode::Idle,
            formation: None,
            in_contact: false,
            near_target: false,
            f_des: 0.0,
            f_meas: 0.0,
            pose: [0.0; 3],
            lateral_error: 0.0,
            orientation_error: 0.0,
            allocation_infeasible: false,
            standstill: None,
        })
    }

    #[test]
    fn a_member_silent_past_the_timeout_leaves_and_rejoins_when_heard_again() {
        let mut v = View::full(4);
        // Robot 1 last heard at 9.0, the others at 9.95; robot 3 never heard.
        let mut team = vec![heard(9.95), heard(9.0), heard(9.95), None];
        assert_eq!(
            v.update(0, &team, 10.0, Some(1.0)),
            ViewUpdate::default(),
            "1.0 s exactly is not past"
        );
        assert!(v.is_settled());
        // Silent: a pending change (no push), decided one more timeout later.
        assert!(!v.update(0, &team, 10.01, Some(1.0)).changed);
        assert!(!v.is_settled() && v.members() == [0, 1, 2, 3]);
        for t in [10.02, 10.03] {
            team[0] = heard(t);
            team[2] = heard(t);
            assert!(!v.update(0, &team, 10.5, Some(1.0)).changed);
        }
        assert!(v.update(0, &team, 11.01, Some(1.0)).changed);
        assert_eq!((v.members(), v.epoch()), (&[0, 2, 3][..], 1));
        assert!(!v.contains(1) && v.contains(3) && v.has_quorum() && v.is_settled());
        // Robot 1 speaks again (it restarted): it rejoins one timeout later.
        team[1] = heard(11.5);
        team[0] = heard(11.5);
        team[2] = heard(11.5);
        assert!(!v.update(0, &team, 11.5, Some(1.0)).changed && !v.is_settled());
        team[1] = heard(12.4);
        team[0] = heard(12.4);
        team[2] = heard(12.4);
        assert!(v.update(0, &team, 12.5, Some(1.0)).changed);
        assert_eq!((v.members(), v.epoch()), (&[0, 1, 2, 3][..], 0));
        // No timeout: the view never changes.
        assert_eq!(v.update(0, &team, 1e9, None), ViewUpdate::default());
        assert_eq!(v.members(), &[0, 1, 2, 3]);
    }

    #[test]
    fn only_the_side_with_a_majority_of_the_last_view_goes_on() {
        // Five robots split {0, 1} | {2, 3, 4} at t = 10 (statuses across stop at 10.0).
        let now = 12.5;
        let near = |me: usize, i: usize| (me < 2) == (i < 2);
        for me in 0..5 {
            let team: Vec<_> = (0..5)
                .map(|i| heard(if near(me, i) { now } else { 10.0 }))
                .collect();
            let mut v = View::full(5);
            v.update(me, &team, 11.1, Some(1.0));
            let u = v.update(me, &team, now, Some(1.0));
            if me < 2 {
                assert_eq!(v.members(), &[0, 1, 2, 3, 4], "the minority keeps its view");
                assert!(!v.has_quorum() && u.quorum_changed && !u.changed);
                assert_eq!(v.present_count(me, &team, now, 1.0), 2);
            } else {
                assert_eq!(v.members(), &[2, 3, 4], "the majority goes on without 0, 1");
                assert!(v.has_quorum() && u.changed && !u.quorum_changed);
            }
        }
        // A tie (2 | 2 of 4) stops both sides; healing gives the quorum back, same view.
        let mut v = View::full(4);
        let mut team = vec![heard(now), heard(now), heard(10.0), heard(10.0)];
        v.update(0, &team, 11.1, Some(1.0));
        v.update(0, &team, now, Some(1.0));
        assert!(!v.has_quorum());
        team[2] = heard(now + 0.1);
        team[3] = heard(now + 0.1);
        let u = v.update(0, &team, now + 0.1, Some(1.0));
        assert!(v.has_quorum() && u.quorum_changed && !u.changed && v.is_settled());
        assert_eq!(v.members(), &[0, 1, 2, 3]);
    }

    /// Over a real network two robots cut off together fall silent a few status periods apart:
    /// judged one by one, each step would keep a majority (4 → 3 → 2) and the minority would
    /// go on. The pending change waits for the heard set to stay the same.
    #[test]
    fn robots_silenced_a_moment_apart_are_judged_together() {
        let mut v = View::full(4);
        let mut team = vec![heard(10.0), heard(10.0), heard(10.0), heard(10.02)];
        let mut t = 10.0;
        while t < 12.0 {
            team[0] = heard(t);
            team[1] = heard(t);
            v.update(0, &team, t, Some(0.15));
            t += 0.01;
        }
        assert_eq!(v.members(), &[0, 1, 2, 3]);
        assert!(!v.has_quorum(), "2 of 4 heard: no majority");
    }

    #[test]
    fn the_own_robot_is_always_present_and_nan_counts_as_silent() {
        let mut v = View::full(4);
        let team = vec![heard(0.0), heard(f64::NAN), heard(5.0), heard(5.0)];
        v.update(0, &team, 5.0, Some(1.0));
        assert!(v.update(0, &team, 6.0, Some(1.0)).changed);
        assert_eq!(v.members(), &[0, 2, 3]);
        let mut w = View::full(3);
        w.update(2, &team, 5.0, Some(f64::NAN));
        w.update(2, &team, 9.0, Some(f64::NAN));
        assert!(
            !w.is_settled() && w.members() == [0, 1, 2],
            "a NaN timeout hears nobody but oneself and decides nothing: no push"
        );
        let mut x = View::full(3);
        x.update(2, &team, f64::NAN, Some(1.0));
        x.update(2, &team, f64::NAN, Some(1.0));
        assert!(!x.is_settled(), "a NaN clock decides nothing");
    }

    #[test]
    fn nodes_that_saw_departures_in_different_ticks_agree() {
        let team = vec![
            heard(10.0),
            heard(1.0),
            heard(3.5),
            heard(10.0),
            heard(10.0),
        ];
        let mut at_once = View::full(5);
        at_once.update(0, &team, 9.0, Some(1.0));
        at_once.update(0, &team, 10.0, Some(1.0));
        let mut one_by_one = View::full(5);
        let early = vec![heard(3.2), heard(1.0), heard(3.2), heard(3.2), heard(3.2)];
        one_by_one.update(0, &early, 2.1, Some(1.0));
        one_by_one.update(0, &early, 3.2, Some(1.0));
        assert_eq!(one_by_one.epoch(), 1);
        one_by_one.update(0, &team, 9.0, Some(1.0));
        one_by_one.update(0, &team, 10.0, Some(1.0));
        assert_eq!(at_once, one_by_one);
        assert_eq!(at_once.epoch(), 2);
    }

    #[test]
    fn a_change_reads_as_a_sentence() {
        let full = View::full(4);
        let mut v = View::full(4);
        let team = vec![heard(5.0), heard(1.0), heard(5.0), heard(5.0)];
        v.update(0, &team, 5.0, Some(1.0));
        v.update(0, &team, 6.0, Some(1.0));
        assert_eq!(
            ViewChange::between(&full, &v).to_string(),
            "robots [1] left; members [0, 2, 3]"
        );
        assert_eq!(
            ViewChange::between(&v, &full).to_string(),
            "robots [1] rejoined; members [0, 1, 2, 3]"
        );
        let mut held = View::full(4);
        let alone = vec![heard(5.0), heard(1.0), heard(1.0), heard(1.0)];
        held.update(0, &alone, 5.0, Some(1.0));
        held.update(0, &alone, 6.0, Some(1.0));
        assert_eq!(
            ViewChange::between(&full, &held).to_string(),
            "no majority of the view heard: holding; members [0, 1, 2, 3]"
        );
    }
}
