//! The team as the organizer node sees it: the robots' newest statuses and modes, the view of
//! who is a member (the one rule of [`crate::view`]) and where every robot was last tracked — a
//! robot that left is still a body on the floor, and its place stays taken.

use crate::nodes::robot::{PeerOptions, file_status};
use crate::view::View;
use comms::{Message, Receiver, RobotId, RobotStatusMsg};
use control::robot::Mode;
use geometry::{Pose2, Vec2};
use organization::KnownRobot;

/// The organizer's picture of its team.
pub(super) struct TeamView {
    rx: Box<dyn Receiver>,
    /// The newest status of each robot (index = robot), for the view rule.
    statuses: Vec<Option<RobotStatusMsg>>,
    /// The mode each robot last reported.
    modes: Vec<Mode>,
    /// The team as this node sees it.
    view: View,
    /// How teammates' statuses are treated: restamping, the peer timeout of the view rule.
    peers: PeerOptions,
    /// Where each robot was last tracked, W (a robot that left keeps its place taken).
    places: Vec<Option<Vec2>>,
}

impl TeamView {
    /// A team of `n`, all members, nobody heard yet, statuses read from `rx`.
    pub fn new(rx: Box<dyn Receiver>, n: usize) -> Self {
        Self {
            rx,
            statuses: vec![None; n],
            modes: vec![Mode::Idle; n],
            view: View::full(n),
            peers: PeerOptions::default(),
            places: vec![None; n],
        }
    }

    /// Sets how teammates' statuses are treated.
    pub fn set_peers(&mut self, peers: PeerOptions) {
        self.peers = peers;
    }

    /// Files every status received since the last call (at `t`, s); what robot `index` itself
    /// says of its allocation (whether the formation fails the wrench) goes to `own_report`.
    pub fn receive(&mut self, index: usize, t: f64, mut own_report: impl FnMut(bool)) {
        let restamp = self.peers.restamp_on_receipt.then_some(t);
        while let Some(env) = self.rx.try_recv() {
            file_status(&mut self.statuses, env.clone(), restamp);
            if let Message::RobotStatus(s) = env.msg
                && crate::channels::is_robot_node(env.sender, s.robot)
                && let Some(m) = self.modes.get_mut(s.robot as usize)
            {
                *m = s.mode;
                if s.robot as usize == index {
                    own_report(s.allocation_infeasible);
                }
            }
        }
    }

    /// Applies the view rule at `t` (s) for robot `index`'s node: whether the view changed.
    pub fn update(&mut self, index: usize, t: f64) -> bool {
        self.view
            .update(index, &self.statuses, t, self.peers.silent_peer_timeout)
            .changed
    }

    /// The view of the team.
    pub fn view(&self) -> &View {
        &self.view
    }

    /// The mode robot `i` last reported (panics for a robot outside the team).
    pub fn mode(&self, i: usize) -> Mode {
        self.modes[i]
    }

    /// The mode each robot last reported (index = robot).
    pub fn modes(&self) -> &[Mode] {
        &self.modes
    }

    /// Whether every member of the view is pushing.
    pub fn pushing(&self) -> bool {
        self.view
            .members()
            .iter()
            .all(|&i| self.modes.get(i) == Some(&Mode::Push))
    }

    /// The formation each robot's newest status names (`None`: never heard, or none).
    pub fn formations(&self) -> Vec<Option<u64>> {
        self.statuses
            .iter()
            .map(|st| st.as_ref().and_then(|s| s.formation))
            .collect()
    }

    /// Remembers where the robots of a frame (by index, `None`: not in it) are.
    pub fn record_places(&mut self, robots: &[Option<Pose2>]) {
        for (seen, p) in self.places.iter_mut().zip(robots) {
            if let Some(p) = p {
                *seen = Some(p.position());
            }
        }
    }

    /// Where robot `i` was last tracked, W.
    pub fn place(&self, i: usize) -> Option<Vec2> {
        self.places.get(i).copied().flatten()
    }

    /// The robots outside the view that were ever tracked, and where they were last, W.
    pub fn left(&self) -> impl Iterator<Item = (usize, Vec2)> + '_ {
        self.places
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.view.contains(*i))
            .filter_map(|(i, p)| p.map(|p| (i, p)))
    }

    /// The view's robots as the plug-in sees them, at their poses in `robots` (by index): a
    /// robot that left gets no slot.
    pub fn known_robots(&self, robots: &[Option<Pose2>]) -> Vec<KnownRobot> {
        robots
            .iter()
            .enumerate()
            .filter(|(i, _)| self.view.contains(*i))
            .map(|(i, p)| KnownRobot {
                id: i as RobotId,
                pose_w: p.unwrap_or_default(),
                mode: self.modes[i],
            })
            .collect()
    }
}
