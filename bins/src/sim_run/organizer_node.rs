//! One robot's organizer node: runs the `Organizer` plug-in on what tracking and the bus tell it,
//! negotiates the formation with the other organizers, plans the robot's path to its slot and
//! hands the robot its [`Assignment`].

use super::node_io::{AssignmentSink, TrackingSource};
use super::robot_node::channels;
use comms::{Bus, Message, Receiver, RobotId};
use control::robot::Mode;
use geometry::{FeasibleSet, Polygon, Pose2, Vec2, Vec3};
use hal::Time;
use organization::navigation::{NavConfig, Obstacles, plan_path, pre_contact_pose};
use organization::negotiation::{NegotiationConfig, Negotiator};
use organization::{
    Decision, FormationEvaluator, FormationParams, Organizer, RobotMode, RobotState,
};

/// A formation change the node adopted (for the run log).
#[derive(Debug, Clone)]
pub struct Adopted {
    /// Negotiation digest (formation id).
    pub digest: u64,
    /// Positions per slot.
    pub positions: Vec<f64>,
    /// This robot's slot.
    pub slot: usize,
    /// Navigation problem, if the path could not be planned.
    pub nav_error: Option<String>,
}

/// The organizer node of one robot.
pub struct OrganizerNode {
    index: usize,
    organizer: Box<dyn Organizer>,
    negotiator: Negotiator,
    neg_channel: String,
    bus: Box<dyn Bus>,
    rx_neg: Box<dyn Receiver>,
    rx_wrench: Box<dyn Receiver>,
    rx_status: Box<dyn Receiver>,
    set: FeasibleSet,
    shape: Polygon,
    tracking: Box<dyn TrackingSource>,
    robot: Box<dyn AssignmentSink>,
    nav: NavConfig,
    f_max: f64,
    f_d: Vec3,
    lookahead: Vec<Vec3>,
    modes: Vec<RobotMode>,
    infeasible_reports: u32,
    current: Option<Vec<f64>>,
    committed: Option<u64>,
    params: FormationParams,
    adopted_at: f64,
    min_hold: f64,
    /// An agreed assignment whose path could not be planned yet (retried on every plan tick).
    unplanned: Option<(u64, Vec<f64>, usize)>,
}

/// Construction parameters.
pub struct OrganizerNodeParts {
    /// Robot index.
    pub index: usize,
    /// Number of robots.
    pub n: usize,
    /// The plug-in.
    pub organizer: Box<dyn Organizer>,
    /// Negotiation settings.
    pub negotiation: NegotiationConfig,
    /// Bus endpoint (id = robot id).
    pub bus: Box<dyn Bus>,
    /// Feasible set of the object.
    pub set: FeasibleSet,
    /// Object footprint in S.
    pub shape: Polygon,
    /// Where the tracking frames come from.
    pub tracking: Box<dyn TrackingSource>,
    /// The robot this organizer serves.
    pub robot: Box<dyn AssignmentSink>,
    /// Navigation grid settings.
    pub nav: NavConfig,
    /// Force limit per robot, N.
    pub f_max: f64,
    /// Formation constraints, to judge whether the current formation still works.
    pub params: FormationParams,
    /// Least time a formation is kept before a merely better one replaces it, s.
    pub min_hold: f64,
}

fn mode_of(code: u8) -> RobotMode {
    match Mode::from_code(code) {
        Some(Mode::Navigate) => RobotMode::Navigate,
        Some(Mode::Approach) => RobotMode::Approach,
        Some(Mode::Contact) => RobotMode::Contact,
        Some(Mode::Push) => RobotMode::Push,
        Some(Mode::Reorganize) => RobotMode::Reorganize,
        Some(Mode::Standstill) => RobotMode::Standstill,
        _ => RobotMode::Idle,
    }
}

impl OrganizerNode {
    /// Builds the node.
    pub fn new(p: OrganizerNodeParts) -> anyhow::Result<Self> {
        let OrganizerNodeParts {
            index,
            n,
            organizer,
            negotiation,
            mut bus,
            set,
            shape,
            tracking,
            robot,
            nav,
            f_max,
            params,
            min_hold,
        } = p;
        let members: Vec<RobotId> = (0..n as RobotId).collect();
        let neg_channel = negotiation.channel.clone();
        let negotiator = Negotiator::new(negotiation, index as RobotId, &members)?;
        Ok(Self {
            index,
            organizer,
            negotiator,
            rx_neg: bus.subscribe(&neg_channel)?,
            rx_wrench: bus.subscribe(channels::WRENCH)?,
            rx_status: bus.subscribe(channels::STATUS)?,
            neg_channel,
            bus,
            set,
            shape,
            tracking,
            robot,
            nav,
            f_max,
            f_d: Vec3::zeros(),
            lookahead: Vec::new(),
            modes: vec![RobotMode::Idle; n],
            infeasible_reports: 0,
            current: None,
            committed: None,
            params,
            adopted_at: f64::NEG_INFINITY,
            min_hold,
            unplanned: None,
        })
    }

    /// The wrench to plan for. While the team is not pushing, the live desired wrench reflects
    /// whatever the robots did to the object while setting up (it swings as they touch it);
    /// the path's own demand there (the first look-ahead wrench) is what the formation must
    /// produce once they push.
    fn planning_wrench(&self) -> Vec3 {
        let pushing = self.modes.iter().all(|m| *m == RobotMode::Push);
        match self.lookahead.first() {
            Some(w) if !pushing => *w,
            _ => self.f_d,
        }
    }

    fn publish_all(&mut self, msgs: Vec<Message>) {
        for m in msgs {
            // A lost negotiation message is re-sent by the protocol.
            let _ = self.bus.publish(&self.neg_channel, m);
        }
    }

    /// Measured poses from the latest delivered tracking frame: object, robots.
    fn observe(&mut self, now: Time) -> Option<(Pose2, Vec<Option<Pose2>>)> {
        let f = self.tracking.latest(now);
        if f.delivered > now {
            return None;
        }
        Some((f.object?, f.robots))
    }

    /// Periodic re-planning: run the plug-in, and start a negotiation round with a proposal.
    pub fn plan_tick(&mut self, now: Time) -> anyhow::Result<()> {
        let t = now.as_secs_f64();
        if let Some((digest, positions, slot)) = self.unplanned.take() {
            self.hand_over(now, digest, &positions, slot);
        }
        let Some((object, robots)) = self.observe(now) else {
            return Ok(());
        };
        // Keep a formation that still produces the wrenches while the team is setting up, and
        // for a while after adopting it: a merely better formation is not worth a release and a
        // detour of every robot (the plug-in's hysteresis judges "better" only once pushing).
        if let Some(cur) = &self.current {
            let mut ev = FormationEvaluator::new(&self.set, self.params.clone())?;
            let e = ev.evaluate(cur, self.planning_wrench(), &self.lookahead);
            let pushing = self.modes.iter().all(|m| *m == RobotMode::Push);
            if e.feasible
                && self.infeasible_reports <= 20
                && (!pushing || t - self.adopted_at < self.min_hold)
            {
                return Ok(());
            }
            tracing::debug!(
                robot = self.index,
                feasible = e.feasible,
                margin = e.margin,
                free = e.min_free_distance,
                reports = self.infeasible_reports,
                pushing,
                "re-planning"
            );
        }
        let states: Vec<RobotState> = robots
            .iter()
            .enumerate()
            .map(|(i, p)| RobotState {
                id: i as RobotId,
                pose_w: p.unwrap_or_default(),
                mode: self.modes[i],
            })
            .collect();
        let input = organization::OrganizerInput {
            set: &self.set,
            object_pose_w: object,
            f_d: self.planning_wrench(),
            lookahead: &self.lookahead,
            robots: &states,
            // The allocation QP reported the formation cannot produce the wrench: treat it as
            // having no formation so the plug-in must find a new one.
            current: if self.infeasible_reports > 20 {
                None
            } else {
                self.current.as_deref()
            },
        };
        // A round in progress is left to finish (or time out) before proposing again.
        let busy = self.negotiator.round() > 0
            && !self.negotiator.committed()
            && !self.negotiator.timed_out(t);
        if busy {
            return Ok(());
        }
        let decision = self.organizer.organize(&input)?;
        tracing::debug!(robot = self.index, ?decision, f_d = ?self.f_d, "organizer decision");
        let my_pos = robots[self.index].map_or([0.0, 0.0], |p| [p.x, p.y]);
        if let Decision::Propose(p) = decision
            && p.feasible
        {
            let targets = p
                .positions
                .iter()
                .map(|w| {
                    let q = pre_contact_pose(&self.set, *w, object, self.nav.standoff);
                    [q.x, q.y]
                })
                .collect();
            self.negotiator.set_candidate(Some(p), targets, my_pos)?;
            let msgs = self.negotiator.start_round(now.as_secs_f64());
            self.publish_all(msgs);
            self.infeasible_reports = 0;
        } else {
            self.negotiator.set_candidate(None, Vec::new(), my_pos)?;
        }
        Ok(())
    }

    /// Fast tick: handle messages, advance the negotiation, hand over an agreed formation.
    pub fn comm_tick(&mut self, now: Time) -> Option<Adopted> {
        let t = now.as_secs_f64();
        while let Some(env) = self.rx_wrench.try_recv() {
            if let Message::DesiredWrench(w) = env.msg {
                self.f_d = Vec3::new(w.f_d[0], w.f_d[1], w.f_d[2]);
                self.lookahead = w
                    .lookahead
                    .iter()
                    .map(|v| Vec3::new(v[0], v[1], v[2]))
                    .collect();
            }
        }
        while let Some(env) = self.rx_status.try_recv() {
            if let Message::RobotStatus(s) = env.msg
                && let Some(m) = self.modes.get_mut(s.robot as usize)
            {
                *m = mode_of(s.mode);
                if s.robot as usize == self.index {
                    if s.allocation_infeasible {
                        self.infeasible_reports += 1;
                    } else {
                        self.infeasible_reports = 0;
                    }
                }
            }
        }
        let mut out = Vec::new();
        while let Some(env) = self.rx_neg.try_recv() {
            if env.sender != self.bus.id() {
                out.extend(self.negotiator.handle(t, &env));
            }
        }
        out.extend(self.negotiator.tick(t));
        self.publish_all(out);
        if !self.negotiator.committed() {
            return None;
        }
        let outcome = self.negotiator.outcome()?.clone();
        if self.committed == Some(outcome.digest) || outcome.positions.is_empty() {
            return None;
        }
        let slot = outcome.my_slot?;
        self.committed = Some(outcome.digest);
        self.current = Some(outcome.positions.clone());
        self.adopted_at = t;
        let nav_error = self.hand_over(now, outcome.digest, &outcome.positions, slot);
        Some(Adopted {
            digest: outcome.digest,
            positions: outcome.positions,
            slot,
            nav_error,
        })
    }

    /// Plans the robot's path to its slot and hands it the assignment. When no path can be
    /// planned the assignment is kept back and retried on the next plan tick (driving straight
    /// could cross the object); the error is returned for the log.
    fn hand_over(
        &mut self,
        now: Time,
        digest: u64,
        positions: &[f64],
        slot: usize,
    ) -> Option<String> {
        let Some((object, robots)) = self.observe(now) else {
            self.unplanned = Some((digest, positions.to_vec(), slot));
            return Some("no tracking frame to plan with".into());
        };
        let columns: Vec<Vec3> = positions.iter().map(|w| self.set.generator(*w)).collect();
        let f_max = vec![self.f_max; columns.len()];
        let target = self.set.point(positions[slot]);
        let Some(me_pose) = robots[self.index] else {
            self.unplanned = Some((digest, positions.to_vec(), slot));
            return Some("own pose not tracked".into());
        };
        let goal = pre_contact_pose(&self.set, positions[slot], object, self.nav.standoff);
        let others: Vec<Vec2> = robots
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != self.index)
            .filter_map(|(_, p)| p.map(|p| p.position()))
            .collect();
        let object_w: Vec<Vec2> = self
            .shape
            .vertices()
            .iter()
            .map(|v| object.transform_point(*v))
            .collect();
        // A robot on or near the object starts inside the grown obstacle: plan from the closest
        // free point straight out from the object, which it reaches by backing off.
        let mut start = me_pose.position();
        let mut lead_in = None;
        if let Ok(obs) = Obstacles::new(Some(&self.shape), object, &[])
            && obs.clearance(&self.nav, start) < 0.0
        {
            let away = outward(&object_w, start);
            for k in 1..=40 {
                let p = start + away * (0.005 * k as f64);
                if obs.clearance(&self.nav, p) > 0.005 {
                    lead_in = Some(p);
                    start = p;
                    break;
                }
            }
        }
        // Near a concave corner the pre-contact pose can lie inside the grid's grown object
        // (the grid keeps a margin beyond the robot radius; the feasible set does not): plan to
        // the closest free point, and let the robot's final leg drive the rest.
        let mut plan_goal = goal.position();
        if let Ok(obs) = Obstacles::new(Some(&self.shape), object, &[])
            && obs.clearance(&self.nav, plan_goal) < 0.0
        {
            // Closest free point around the goal: rings of growing radius, 16 directions each.
            if let Some(p) = (1..=20)
                .flat_map(|k| {
                    (0..16).map(move |j| {
                        let a = std::f64::consts::TAU * j as f64 / 16.0;
                        Vec2::new(a.cos(), a.sin()) * (0.01 * k as f64)
                    })
                })
                .map(|d| goal.position() + d)
                .find(|p| obs.clearance(&self.nav, *p) > 0.005)
            {
                plan_goal = p;
            }
        }
        // Other robots are obstacles; if one stands at the start or the goal right now (it is
        // about to leave), plan around the object alone.
        let plan = |robots: &[Vec2]| {
            Obstacles::new(Some(&self.shape), object, robots)
                .and_then(|obs| plan_path(&self.nav, &obs, start, plan_goal))
        };
        match plan(&others).or_else(|_| plan(&[])) {
            Ok(mut path) => {
                if let Some(p) = lead_in {
                    path.insert(0, p);
                }
                tracing::debug!(robot = self.index, ?path, "planned path");
                self.robot
                    .assign(digest, slot, positions, &columns, &f_max, target, &path)
                    .err()
            }
            Err(e) => {
                self.unplanned = Some((digest, positions.to_vec(), slot));
                Some(e.to_string())
            }
        }
    }
}

/// Unit vector from the closest point of the polygon's boundary towards `p`.
fn outward(polygon_w: &[Vec2], p: Vec2) -> Vec2 {
    let n = polygon_w.len();
    let mut best = (f64::INFINITY, Vec2::new(1.0, 0.0));
    for i in 0..n {
        let q =
            geometry::polygon::closest_point_on_segment(p, polygon_w[i], polygon_w[(i + 1) % n]);
        let d = (p - q).norm();
        if d < best.0 && d > 1e-9 {
            best = (d, (p - q) / d);
        }
    }
    best.1
}
