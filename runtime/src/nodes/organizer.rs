//! One robot's organizer node: runs the `Organizer` plug-in on what tracking and the bus tell it,
//! negotiates the formation with the other organizers, plans the team's way to the places (one
//! team plan, the same on every organizer) and hands the robot its [`Assignment`].

use super::io::{AssignmentSink, TrackingSource};
use super::team_setup::{SetupProblem, TeamSetup, members_of};
use crate::channels;
use crate::search_backoff::{SearchBackoff, SearchProblem};
use comms::{Bus, Message, Receiver, RobotId};
use control::robot::{Mode, ModeConfig, reached_by_sliding};
use geometry::{FeasibleSet, Polygon, Pose2, Vec2, Vec3};
use hal::Time;
use organization::navigation::{NavConfig, pre_contact_pose};
use organization::negotiation::{NegotiationConfig, Negotiator};
use organization::{
    Decision, FormationEvaluator, FormationParams, KnownRobot, Organizer, Progress, RobotMode,
    SetupConfig,
};

/// How long the team waits for a robot that left and stands in the object's way to come back
/// (a healed partition, a restarted process) before it concludes the path is obstructed for
/// good, s. A robot cut off or restarting speaks again within seconds; a dead one never does.
pub const REJOIN_WINDOW_S: f64 = 10.0;

/// How long the formation may fail the live wrench while pushing before it is replaced, s.
const INFEASIBLE_GRACE: f64 = 2.0;

/// A formation that cannot exert the whole demand is replaced by one that cannot either only when
/// that one exerts at least this much more of it: a re-formation costs the team its push for
/// several seconds, worth it for a fifth more force, not for rounding.
const REACH_GAIN: f64 = 1.2;

/// The parts of an out-of-reach demand the plug-in is asked to search for when its best
/// formation for the whole demand reaches none of it.
const PARTS_SEARCHED: [f64; 2] = [0.5, 0.25];

/// How a set-up note saying that no formation of the plug-in can be set up begins (the runner
/// ends a run that never gets further with it).
pub const UNUSABLE_NOTE: &str = "set-up: no formation that can be set up:";

/// Which constraint of problem (3) a proposal breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unusable {
    /// (3c): two robots closer than `d_min`.
    TooClose,
    /// (3b): a wrench outside the formation's manipulation space.
    OutOfReach,
    /// The evaluator refused the problem.
    Unevaluable,
}

/// Why proposal `p` cannot be set up, in words: the closest pair against `d_min` (3c), else the
/// wrench out of reach (3b), with the figures.
fn unusable_cause(
    set: &FeasibleSet,
    params: &FormationParams,
    p: &organization::Proposal,
    f_d: Vec3,
    lookahead: &[Vec3],
) -> Result<(Unusable, String), organization::OrganizerError> {
    let mut ev = FormationEvaluator::new(set, params.clone())?;
    let e = ev.evaluate(&p.positions, f_d, lookahead);
    let r = set.params().robot_radius;
    let need = params.d_min - 2.0 * r;
    // A distance that is not a number counts as too close.
    let fits = e.min_free_distance >= need - 1e-9;
    Ok(if !fits {
        (
            Unusable::TooClose,
            format!(
                "puts robots {:.3} m apart (centres), closer than d_min = {:.3} m: {} robots do not fit on the edges it picks",
                e.min_free_distance + 2.0 * r,
                params.d_min,
                p.positions.len()
            ),
        )
    } else {
        (
            Unusable::OutOfReach,
            format!(
                "cannot exert the wrenches the path demands (zonotope margin {:.3} N, at least 0 needed)",
                e.margin
            ),
        )
    })
}

/// Whether the robots left can finish the path: given how many are left, the object's
/// progress along the path (fraction of its length) and the control logic's current look-ahead
/// wrenches (which carry its estimate of the object's load), `Some(need)` when they are too few (the remaining
/// path needs `need`), `None` when they suffice. The binary builds it from the scenario's path
/// (organization's robots-needed search over the path's remaining wrenches).
pub type TeamSizeCheck = Box<dyn FnMut(usize, f64, &[Vec3]) -> Option<usize>>;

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
    min_hold: Option<f64>,
    /// An agreed assignment whose path could not be planned yet (retried on every plan tick).
    unplanned: Option<(u64, Vec<f64>, usize)>,
    /// The contact point last handed to the robot.
    handed: Option<geometry::ContactPoint>,
    /// The robot's mode settings: its slide tolerance, judged from here too.
    robot_modes: ModeConfig,
    /// This robot's slot in the committed formation.
    slot: Option<usize>,
    /// Since when the current formation has been unable to produce the live wrench, s.
    infeasible_since: Option<f64>,
    /// The places of the formation last adopted (kept when `current` is dropped to re-plan).
    in_force: Option<Vec<f64>>,
    /// The newest status of each robot (index = robot), for the view rule.
    team: Vec<Option<comms::RobotStatusMsg>>,
    /// The team as this node sees it ([`crate::view`]).
    view: crate::view::View,
    /// How teammates' statuses are treated: restamping, the peer timeout of the view rule.
    peers: super::robot::PeerOptions,
    /// The object's progress along the path (fraction of its length), from the control logic's
    /// wrench messages.
    progress: f64,
    /// Judges whether the robots left can finish the path; `None`: never judged.
    team_size_check: Option<TeamSizeCheck>,
    /// The object's path, to judge whether a robot that left stands in its way; `None`: never
    /// judged.
    obstruction_path: Option<estimation::Path>,
    /// How far along the path (arc length, m) the places of robots that left are kept free of
    /// the formation ([`Self::occupied_ahead`]).
    lost_sweep_ahead: f64,
    /// A robot that left stands in the object's way: the verdict, and since when (s). The node
    /// does not organize meanwhile, and latches the verdict after [`REJOIN_WINDOW_S`].
    obstructed: Option<(safety::StandstillReason, f64)>,
    /// Set once the team cannot finish (too few robots left, a path obstructed): the node stops
    /// organizing.
    too_few: bool,
    /// Where each robot was last tracked, W (a robot that left keeps its place taken).
    places: Vec<Option<Vec2>>,
    /// The newest tracked pose of the object and of every robot, with its capture time: a body
    /// missing from one frame (a dropout) is planned with its last pose while that is recent.
    last_seen: (Option<Seen>, Vec<Option<Seen>>),
    /// How the team sets up after adopting a formation.
    setup: SetupConfig,
    /// The team plan being executed, if the team sets up by one.
    team_setup: Option<TeamSetup>,
    /// Team plans shared with the other organizers of this process (see [`TeamPlanMemo`]).
    team_plan_memo: Option<std::sync::Arc<organization::TeamPlanMemo>>,
    /// When to search again after a search found no formation ([`crate::search_backoff`]).
    search_backoff: SearchBackoff,
    /// The searches that found nothing within reach, to conclude the team cannot push
    /// ([`crate::unpushable`]).
    fruitless: crate::unpushable::FruitlessSearches,
    /// Where this robot was last seen in any tracking frame (the fast tick's or the plan tick's).
    own_position: Option<Vec2>,
    /// Why the plug-in's last proposal cannot be set up, once said (said again only when it
    /// changes, or after a proposal that can).
    unusable: Option<Unusable>,
    /// What happened to the set-up since last asked (for the run log).
    notes: Vec<String>,
}

/// A tracked pose and its capture time.
type Seen = (Pose2, Time);

/// A body missing from the newest frame is planned with its last tracked pose up to this old, s:
/// at the navigation speed (0.25 m/s) a robot moves 5 cm in it, well inside the planner's margin,
/// and one dropped frame no longer holds back a hand-over for a whole planning period.
const LAST_POSE_MAX_AGE_S: f64 = 0.2;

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
    /// Least time a formation is kept before a merely better one replaces it, s; `None`: a
    /// working formation is never replaced for a cheaper one.
    pub min_hold: Option<f64>,
    /// The robot's mode settings (`[robot.modes]`): a place within its slide tolerance on the
    /// same edge is handed over without a path.
    pub robot_modes: ModeConfig,
    /// How the team sets up after adopting a formation (`[setup]`).
    pub setup: SetupConfig,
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
            robot_modes,
            setup,
        } = p;
        setup.validate()?;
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
            handed: None,
            robot_modes,
            slot: None,
            infeasible_since: None,
            in_force: None,
            team: vec![None; n],
            view: crate::view::View::full(n),
            peers: super::robot::PeerOptions::default(),
            progress: 0.0,
            team_size_check: None,
            obstruction_path: None,
            lost_sweep_ahead: 0.0,
            obstructed: None,
            too_few: false,
            places: vec![None; n],
            last_seen: (None, vec![None; n]),
            setup,
            team_setup: None,
            team_plan_memo: None,
            search_backoff: SearchBackoff::default(),
            fruitless: Default::default(),
            unusable: None,
            own_position: None,
            notes: Vec::new(),
        })
    }

    /// Sets how teammates' statuses are treated: with a peer timeout, a silent robot leaves
    /// this node's view and the team re-forms without it (see [`super::robot::PeerOptions`]).
    pub fn set_peer_options(&mut self, peers: super::robot::PeerOptions) {
        self.peers = peers;
    }

    /// Sets the check of whether the robots left after a robot leaves can finish the path.
    pub fn set_team_size_check(&mut self, check: TeamSizeCheck) {
        self.team_size_check = Some(check);
    }

    /// Shares team plans with the other organizers of this process: they solve the same
    /// problem, so one of them plans and the others look the plan up (the outcome is the same).
    pub fn share_team_plans(&mut self, memo: std::sync::Arc<organization::TeamPlanMemo>) {
        self.team_plan_memo = Some(memo);
    }

    /// Sets the object's path, so that when robots leave the node judges whether one of them
    /// stands where the object must pass ([`crate::obstruction`]), and where a robot that left
    /// will be next to the object while it moves on by `ahead` (arc length, m: the control
    /// logic's look-ahead, `lookahead_count × lookahead_spacing`).
    pub fn set_obstruction_path(&mut self, path: estimation::Path, ahead: f64) {
        self.obstruction_path = Some(path);
        self.lost_sweep_ahead = if ahead.is_finite() {
            ahead.max(0.0)
        } else {
            0.0
        };
    }

    /// The places robots that left (`lost`: index, centre in S at the object's pose `object`)
    /// take next to the object, in S: where they stand now, and where they will stand relative
    /// to it while it moves along the path's next `lost_sweep_ahead` — a teammate moves with
    /// the object and keeps its place in S, a braked robot does not, and a pusher on the edge
    /// it stands by would run into it (rect-square, robot 2 lost below the bottom edge: robot 1
    /// pushed along that edge into it and the object stood for a minute). The formation must keep
    /// (3c) from all of them over the stretch it must exert the look-ahead wrenches for.
    fn occupied_ahead(&self, object: Pose2, lost: &[(usize, Vec2)]) -> Vec<Vec2> {
        let mut occupied: Vec<Vec2> = lost.iter().map(|(_, c)| *c).collect();
        let Some(path) = self.obstruction_path.as_ref().filter(|_| !lost.is_empty()) else {
            return occupied;
        };
        let length = path.length();
        let from = if self.progress.is_finite() {
            self.progress.clamp(0.0, 1.0) * length
        } else {
            0.0
        };
        let until = (from + self.lost_sweep_ahead).min(length);
        let steps = ((until - from) / crate::obstruction::SWEEP_STEP_M).ceil() as usize;
        for k in 1..=steps {
            let pose =
                path.pose_at((from + k as f64 * crate::obstruction::SWEEP_STEP_M).min(until));
            for (_, c) in lost {
                // Its place in W, from where it is seen now, then in S at the pose ahead.
                occupied.push(pose.inverse_transform_point(object.transform_point(*c)));
            }
        }
        occupied
    }

    /// A robot that left stands in the object's way and the node waits for it to rejoin (up to
    /// [`REJOIN_WINDOW_S`]): why it would stop the team.
    pub fn obstructed(&self) -> Option<safety::StandstillReason> {
        self.obstructed.map(|(reason, _)| reason)
    }

    /// The team as this node sees it.
    pub fn view(&self) -> &crate::view::View {
        &self.view
    }

    /// What happened to the team's set-up since the last call (plans made, re-planned, failed).
    pub fn take_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }

    /// Plans the whole team's set-up for the adopted `outcome`, from the outcome's time zero; a
    /// team plan that cannot be made is noted (the hand-over then drops the formation).
    fn plan_team_setup(&mut self, now: Time, outcome: &organization::negotiation::Outcome) {
        self.team_setup = None;
        let ids: Vec<usize> = self
            .negotiator
            .members()
            .iter()
            .map(|&id| id as usize)
            .collect();
        let Some((robots, members)) = members_of(outcome, &ids) else {
            self.notes.push(
                "set-up: no team plan: the adopted formation does not describe every member".into(),
            );
            return;
        };
        let Some((object, _)) = self.observe(now) else {
            self.notes
                .push("set-up: no team plan yet: no tracking frame to plan the team with".into());
            return;
        };
        // Time zero is the team's, not this organizer's commit moment: organizers commit
        // ticks apart, and trajectories kept apart in time are only apart on one clock.
        let Some(start) = outcome.time_zero.and_then(|z| self.tracking.local_time(z)) else {
            self.notes.push(format!(
                "set-up: no team plan: the adopted formation has no time zero on this node's clock ({:?} on the world's)",
                outcome.time_zero
            ));
            return;
        };
        self.team_setup = self.team_plan(start, object, robots, &members, &[], 0);
    }

    /// A team plan for `members` (robot indices `robots`) from time zero `start`, noted either
    /// way.
    fn team_plan(
        &mut self,
        start: Time,
        object: Pose2,
        robots: Vec<usize>,
        members: &[organization::TeamMember],
        staying: &[Vec2],
        first_order: usize,
    ) -> Option<TeamSetup> {
        // The robots that left the team stay where they stopped: obstacles, not members; so do
        // the robots already on the object when a plan is re-made (`staying`).
        let parked: Vec<Vec2> = self
            .places
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.view.contains(*i))
            .filter_map(|(_, p)| *p)
            .chain(staying.iter().copied())
            .collect();
        let problem = SetupProblem {
            nav: &self.nav,
            config: &self.setup,
            shape: &self.shape,
            object,
            parked: &parked,
            memo: self.team_plan_memo.as_deref(),
        };
        match TeamSetup::plan(&problem, robots, members, first_order, start) {
            Ok(s) => {
                self.notes.push(format!(
                    "set-up: team plan with priority order {:?} (order {}), last arrival at {:.1} s",
                    s.plan.order,
                    s.plan.order_index,
                    s.plan.end_time(),
                ));
                if let Some(r) = s.held {
                    self.notes.push(format!(
                        "set-up: no priority order plans the team at once: robot {r} waits where it stands until the others have arrived"
                    ));
                }
                Some(s)
            }
            Err(e) => {
                self.notes.push(format!("set-up: no team plan: {e}"));
                None
            }
        }
    }

    /// Watches the team plan in force: dropped once every robot is there; re-planned from
    /// where the robots stand, with the next priority order, when no robot gets on.
    fn watch_team_setup(&mut self, now: Time) {
        let Some(mut setup) = self.team_setup.take() else {
            return;
        };
        let Some((object, robots)) = self.observe(now) else {
            self.team_setup = Some(setup);
            return;
        };
        let positions: Vec<Option<Vec2>> = robots.iter().map(|p| p.map(|p| p.position())).collect();
        let modes = self.modes.clone();
        // On the object *in this formation*: its status names the formation being set up. A
        // status from before the robot took the plan (the robot still pushing in the old one, its
        // newer statuses lost) made every robot look arrived, and the watch ended at once: that
        // organizer never re-planned its robot, which stood in front of a teammate for good
        // (rect-square with 50 % loss, seed 1).
        let committed = self.committed;
        let formations: Vec<Option<u64>> = self
            .team
            .iter()
            .map(|st| st.as_ref().map(|s| s.formation))
            .collect();
        let on_object = |i: usize| {
            matches!(
                modes.get(i),
                Some(RobotMode::Approach | RobotMode::Contact | RobotMode::Push)
            ) && committed.is_some()
                && formations.get(i).copied().flatten() == committed
        };
        match setup.observe(now, &positions, on_object) {
            Progress::Arrived => {}
            Progress::Moving => self.team_setup = Some(setup),
            Progress::Stuck {
                since,
                robots: stuck,
            } => {
                self.notes.push(format!(
                    "set-up: robots {:?} have not got on since {:.1} s into the plan: re-planning",
                    stuck.iter().map(|&k| setup.robots[k]).collect::<Vec<_>>(),
                    since
                ));
                // The robots on the object now are at their places: obstacles where they stand
                // (as members they would be thought at their pre-contact places, a standoff
                // off); the rest move on from where they are.
                let (mut robots_moving, mut members, mut staying) =
                    (Vec::new(), Vec::new(), Vec::new());
                for (&i, tr) in setup.robots.iter().zip(&setup.plan.trajectories) {
                    // A robot on the object does not move: out of this frame, it stands where
                    // it was last tracked.
                    let seen = positions.get(i).copied().flatten();
                    let last = || self.places.get(i).copied().flatten();
                    match seen.or_else(|| on_object(i).then(last).flatten()) {
                        Some(p) if on_object(i) => staying.push(p),
                        Some(p) => {
                            robots_moving.push(i);
                            members.push(organization::TeamMember {
                                start: p,
                                goal: tr.goal(),
                            });
                        }
                        None => {
                            // Kept and re-judged on the next plan tick: dropped, its robot would
                            // keep a trajectory nobody watches any more.
                            self.notes.push(format!(
                                "set-up: robot {i} is not tracked: the team is re-planned once it is"
                            ));
                            self.team_setup = Some(setup);
                            return;
                        }
                    }
                }
                // The view's robots the plan does not move (on the object since an earlier
                // re-plan, or keeping their places) stand where they are: obstacles too. Left
                // out, a second re-plan sent a robot through a teammate in contact.
                for &i in self.view.members() {
                    if setup.robots.contains(&i) {
                        continue;
                    }
                    let last = || self.places.get(i).copied().flatten();
                    if let Some(p) = positions.get(i).copied().flatten().or_else(last) {
                        staying.push(p);
                    }
                }
                let next = setup.plan.order_index + 1;
                self.team_setup =
                    self.team_plan(now, object, robots_moving, &members, &staying, next);
                // Re-planned or not (then the formation is dropped), the robot's organizer acts.
                if let (Some(digest), Some(positions), Some(slot)) =
                    (self.committed, self.current.clone(), self.slot)
                {
                    self.hand_over(now, digest, &positions, slot);
                }
            }
        }
    }

    /// Whether every member of the view is pushing.
    fn pushing(&self) -> bool {
        self.view
            .members()
            .iter()
            .all(|&i| self.modes.get(i) == Some(&RobotMode::Push))
    }

    /// The view changed (robots left or rejoined): negotiate among the members, drop the formation (it was
    /// made for the old count, and gives the gone robot a slot), and stop the team for good
    /// when the robots left cannot finish the path.
    fn on_view_change(&mut self, now: Time) {
        let members: Vec<RobotId> = self.view.members().iter().map(|&i| i as RobotId).collect();
        tracing::warn!(
            robot = self.index,
            ?members,
            epoch = self.view.epoch(),
            "team view changed"
        );
        if let Err(e) = self.negotiator.set_members(&members) {
            // Unreachable: the own robot never leaves its view.
            tracing::error!(robot = self.index, error = %e, "cannot change the members");
        }
        self.current = None;
        self.committed = None;
        self.slot = None;
        self.team_setup = None;
        self.unplanned = None;
        self.infeasible_reports = 0;
        self.infeasible_since = None;
        self.adopted_at = f64::NEG_INFINITY;
        self.fruitless.reset();
        let have = members.len();
        if let Some(need) = self
            .team_size_check
            .as_mut()
            .and_then(|check| check(have, self.progress, &self.lookahead))
        {
            let reason = safety::StandstillReason::TooFewRobots {
                need: need as u32,
                have: have as u32,
            };
            self.stop_team(reason, now);
            return;
        }
        self.obstructed = self.obstruction().map(|reason| {
            tracing::warn!(
                robot = self.index,
                %reason,
                "waiting up to {REJOIN_WINDOW_S} s for the robot in the way to rejoin"
            );
            (reason, now.as_secs_f64())
        });
    }

    /// A robot that left standing where the object must pass on the rest of its path.
    fn obstruction(&self) -> Option<safety::StandstillReason> {
        let path = self.obstruction_path.as_ref()?;
        let left: Vec<(usize, Vec2)> = self
            .places
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.view.contains(*i))
            .filter_map(|(i, p)| p.map(|p| (i, p)))
            .collect();
        let o = crate::obstruction::first_obstruction(
            path,
            &self.shape,
            self.nav.robot_radius,
            self.progress,
            &left,
        )?;
        Some(safety::StandstillReason::PathObstructed {
            robot: o.body as u32,
            progress: o.progress,
        })
    }

    /// Latches this robot's standstill for a verdict of the team's organization and announces
    /// it, so that every agent stops whoever noticed first; the node stops organizing.
    fn stop_team(&mut self, reason: safety::StandstillReason, now: Time) {
        self.too_few = true;
        tracing::warn!(robot = self.index, %reason, "the team cannot finish: standstill");
        if let Err(e) = self.robot.stand_still(reason, now) {
            tracing::warn!(robot = self.index, error = %e, "standstill not handed to the robot");
        }
        let _ = self.bus.publish(
            channels::STANDSTILL,
            Message::Standstill(comms::StandstillMsg {
                source: self.bus.id(),
                reason: reason.to_string(),
            }),
        );
    }

    /// The wrench to plan for. While the team is not pushing, the live desired wrench reflects
    /// whatever the robots did to the object while setting up (it swings as they touch it);
    /// the path's own demand there (the first look-ahead wrench) is what the formation must
    /// produce once they push.
    fn planning_wrench(&self) -> Vec3 {
        let pushing = self.pushing();
        match self.lookahead.first() {
            Some(w) if !pushing => *w,
            _ => self.f_d,
        }
    }

    /// Says at once, as a set-up note, why the plug-in's proposal cannot be set up (`why`,
    /// `None` for one that can): robots that would stand closer than `d_min` on the edges it
    /// picks, or a wrench the formation cannot exert. Said again only when the cause changes.
    /// A run that never gets further ends with it (the runner's set-up cause).
    fn note_unusable(&mut self, why: Option<(Unusable, String)>) {
        let Some((kind, why)) = why else {
            self.unusable = None;
            return;
        };
        if self.unusable == Some(kind) {
            return;
        }
        self.notes.push(format!(
            "{UNUSABLE_NOTE} the {} organizer's best {why}",
            self.organizer.name()
        ));
        self.unusable = Some(kind);
    }

    fn publish_all(&mut self, msgs: Vec<Message>) {
        for m in msgs {
            // A lost negotiation message is re-sent by the protocol.
            let _ = self.bus.publish(&self.neg_channel, m);
        }
    }

    /// Measured poses from the latest delivered tracking frame: object, robots — a body the
    /// frame lacks with its last pose if that is at most [`LAST_POSE_MAX_AGE_S`] old.
    fn observe(&mut self, now: Time) -> Option<(Pose2, Vec<Option<Pose2>>)> {
        let f = self.tracking.latest(now);
        if f.delivered > now {
            return None;
        }
        let recent = |seen: &Option<Seen>| {
            seen.and_then(|(p, at)| (now.secs_since(at) <= LAST_POSE_MAX_AGE_S).then_some(p))
        };
        if let Some(o) = f.object {
            self.last_seen.0 = Some((o, f.stamp));
        }
        let object = f.object.or_else(|| recent(&self.last_seen.0))?;
        let robots = f
            .robots
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let seen = self.last_seen.1.get_mut(i)?;
                if let Some(p) = p {
                    *seen = Some((*p, f.stamp));
                }
                p.or_else(|| recent(seen))
            })
            .collect();
        Some((object, robots))
    }

    /// Periodic re-planning: run the plug-in, and start a negotiation round with a proposal.
    pub fn plan_tick(&mut self, now: Time) -> anyhow::Result<()> {
        if self.too_few {
            return Ok(());
        }
        let t = now.as_secs_f64();
        self.watch_team_setup(now);
        if let Some((digest, positions, slot)) = self.unplanned.take() {
            // Kept back for want of a tracking frame: the team plan may be waiting for one too.
            if self.team_setup.is_none()
                && let Some(outcome) = self.negotiator.outcome().cloned()
                && outcome.digest == digest
            {
                self.plan_team_setup(now, &outcome);
            }
            self.hand_over(now, digest, &positions, slot);
        }
        let Some((object, robots)) = self.observe(now) else {
            return Ok(());
        };
        if let Some(p) = robots[self.index] {
            self.own_position = Some(p.position());
        }
        // Out of this frame (a dropout), the robot is where it was last seen, by either tick; never
        // seen, it has nowhere to be planned from yet. The origin in its place made the
        // assignment and the team plan start it there: big-object-16 seed 2, a robot out of the
        // plan tick's first frame was planned from (0, 0) across the object, which it pushed
        // 15 cm off its path.
        let Some(my_pos) = self.own_position.map(|p| [p.x, p.y]) else {
            return Ok(());
        };
        for (seen, p) in self.places.iter_mut().zip(&robots) {
            if let Some(p) = p {
                *seen = Some(p.position());
            }
        }
        // Keep a formation that still produces the wrenches while the team is setting up, and
        // for a while after adopting it: a merely better formation is not worth a release and a
        // detour of every robot (the plug-in's hysteresis judges "better" only once pushing).
        // A robot that left stays where it stopped, often on the object: its place is taken.
        let lost: Vec<(usize, Vec2)> = self
            .places
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.view.contains(*i))
            .filter_map(|(i, p)| p.map(|p| (i, object.inverse_transform_point(p))))
            .collect();
        let occupied = self.occupied_ahead(object, &lost);
        // How much of the demand the formation in force can exert (1: all of it).
        let mut reach_in_force = 0.0;
        if let Some(cur) = &self.current {
            let mut ev =
                FormationEvaluator::new(&self.set, self.params.clone())?.with_occupied(&occupied);
            let e = ev.evaluate(cur, self.planning_wrench(), &self.lookahead);
            reach_in_force = if e.feasible {
                1.0
            } else {
                ev.reach(cur, self.planning_wrench(), &self.lookahead)
            };
            let pushing = self.pushing();
            // When the team starts to push, the live wrench still carries what the set-up did to
            // the object (a turn, an offset) and may briefly leave the formation's reach; only
            // an infeasibility that lasts is worth a reorganization. The team plan does not
            // change that (the contacts' transients remain): without this grace every l-circle
            // seed of 20 re-formed 47-71 times and hit the time limit (docs/design-notes.md).
            let passing = match (e.feasible, pushing) {
                (false, true) => {
                    let since = *self.infeasible_since.get_or_insert(t);
                    t - since < INFEASIBLE_GRACE
                }
                _ => {
                    self.infeasible_since = None;
                    e.feasible
                }
            };
            if (e.feasible || passing)
                && self.infeasible_reports <= 20
                && (!pushing
                    || self.min_hold.is_none_or(|h| t - self.adopted_at < h)
                    || !e.feasible)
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
        // Only the view's robots are organized: a robot that left gets no slot.
        let states: Vec<KnownRobot> = robots
            .iter()
            .enumerate()
            .filter(|(i, _)| self.view.contains(*i))
            .map(|(i, p)| KnownRobot {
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
            occupied: &occupied,
        };
        // A round in progress is left to finish (or time out) before proposing again.
        let busy = self.negotiator.active() && !self.negotiator.timed_out(t);
        if busy {
            return Ok(());
        }
        // The same problem that found nothing a moment ago is searched again less and less often.
        let problem = SearchProblem::new(
            object,
            super::team_setup::POSE_QUANTUM,
            self.view.members(),
            self.committed,
        );
        if !self.search_backoff.should_search(t, &problem) {
            return Ok(());
        }
        let mut decision = self.organizer.organize(&input)?;
        // A demand out of every formation's reach (one the team cannot meet whole: a prior that
        // overstates the load, a floor rougher than thought) is not refused: the best proposal
        // is set up when it reaches a part of the demand, and further than the formation in
        // force, and the robots exert that part (control's allocation::reach) — the object is
        // moved slowly, the load estimate learns from it, and an object that withstands the
        // most this team can exert is named too heavy by the control logic.
        // The plug-in searched for the whole demand; when its best reaches none of it (the
        // robots crowd onto the edges that could give the most and stop fitting), it searches
        // again for a half and a quarter of it, and the proposal is judged by what it reaches of
        // the whole.
        let mut ev =
            FormationEvaluator::new(&self.set, self.params.clone())?.with_occupied(&occupied);
        let mut scaled = Vec::new();
        for part in PARTS_SEARCHED {
            let Decision::Propose(p) = &decision else {
                break;
            };
            if p.feasible || ev.reach(&p.positions, input.f_d, input.lookahead) > 0.0 {
                break;
            }
            scaled.clear();
            scaled.extend(input.lookahead.iter().map(|w| w * part));
            let smaller = organization::OrganizerInput {
                f_d: input.f_d * part,
                lookahead: &scaled,
                ..input
            };
            if let Decision::Propose(mut q) = self.organizer.organize(&smaller)? {
                q.feasible = false;
                decision = Decision::Propose(q);
            }
        }
        if let Decision::Propose(p) = &mut decision
            && !p.feasible
        {
            let reach = ev.reach(&p.positions, input.f_d, input.lookahead);
            if reach > 0.0 && reach > REACH_GAIN * reach_in_force {
                p.feasible = true;
                tracing::debug!(
                    robot = self.index,
                    reach,
                    reach_in_force,
                    "softened proposal"
                );
            } else if reach_in_force > 0.0 {
                // No formation reaches further than the one pushing: it keeps pushing.
                decision = Decision::Keep;
            }
        }
        let found = match &decision {
            Decision::Propose(p) => p.feasible,
            Decision::Keep => reach_in_force >= 1.0,
        };
        self.search_backoff.searched(t, problem, found);
        // Whether anything of the demand is within reach: the formation in force, or a proposal
        // the softening let through whose robots' bodies do not overlap.
        let reached = reach_in_force > 0.0
            || matches!(&decision, Decision::Propose(p) if p.feasible
                && overlapping_places(&self.set, &p.positions, self.nav.robot_radius).is_none());
        let progress_m = match &self.obstruction_path {
            Some(path) if self.progress.is_finite() => self.progress * path.length(),
            _ => f64::NAN,
        };
        self.fruitless.searched(t, reached, progress_m);
        if let Some(searched_s) = self.fruitless.verdict(t) {
            let place_taken_by = place_taken_by(
                self.organizer.as_mut(),
                &self.set,
                &self.params,
                &input,
                &lost,
            )?;
            let reason = safety::StandstillReason::CannotPush {
                have: states.len() as u32,
                place_taken_by: place_taken_by.map(|r| r as u32),
                searched_s,
            };
            self.stop_team(reason, now);
            return Ok(());
        }
        if let Decision::Propose(p) = &decision {
            let why = (!p.feasible).then(|| {
                unusable_cause(&self.set, &self.params, p, input.f_d, input.lookahead)
                    .unwrap_or_else(|e| {
                        (Unusable::Unevaluable, format!("cannot be evaluated ({e})"))
                    })
            });
            self.note_unusable(why);
        }
        tracing::debug!(robot = self.index, ?decision, f_d = ?self.f_d, "organizer decision");
        // The plug-in may "improve" on the formation with the same places (its hysteresis judges
        // the cost, not the places): re-negotiating them would only shuffle the robots.
        // Compared with the formation in force, not `current` (which is dropped to make the
        // plug-in search afresh): re-adopting the same places changes nothing but a new digest,
        // which drops the whole team out of Push to re-form in place (rect-square seed 7 did
        // that 70 times in 20 s while its formation could not quite produce the wrench).
        let same_places = |p: &organization::Proposal| {
            self.in_force
                .as_deref()
                .is_some_and(|cur| same_positions(cur, &p.positions))
        };
        // A formation whose robots' bodies would overlap at their places can never be set up:
        // say so at once, and bring it to no round.
        let overlap = match &decision {
            Decision::Propose(p) if p.feasible => {
                overlapping_places(&self.set, &p.positions, self.nav.robot_radius)
            }
            _ => None,
        };
        if let (Some((a, b, d)), Decision::Propose(p)) = (overlap, &decision) {
            self.notes.push(format!(
                "set-up: the plug-in's formation w = {:?} can never be set up: the robots at slots {a} and {b} would stand {d:.3} m apart, closer than two radii",
                p.positions
            ));
        }
        if let Decision::Propose(p) = decision
            && p.feasible
            && overlap.is_none()
            && !same_places(&p)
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
            if let Message::DesiredWrench(w) = env.msg
                && env.sender == crate::channels::logic_id(self.index)
            {
                self.f_d = Vec3::new(w.f_d[0], w.f_d[1], w.f_d[2]);
                if w.progress.is_finite() {
                    self.progress = w.progress;
                }
                self.lookahead = w
                    .lookahead
                    .iter()
                    .map(|v| Vec3::new(v[0], v[1], v[2]))
                    .collect();
            }
        }
        let restamp = self.peers.restamp_on_receipt.then_some(t);
        while let Some(env) = self.rx_status.try_recv() {
            super::robot::file_status(&mut self.team, env.clone(), restamp);
            if let Message::RobotStatus(s) = env.msg
                && crate::channels::is_robot_node(env.sender, s.robot)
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
        if self.too_few {
            return None;
        }
        let update = self
            .view
            .update(self.index, &self.team, t, self.peers.silent_peer_timeout);
        if update.changed {
            self.on_view_change(now);
            if self.too_few {
                return None;
            }
        }
        if let Some((reason, since)) = self.obstructed {
            // Not organizing round a body in the way; for good once it has not come back.
            if t - since >= REJOIN_WINDOW_S {
                self.stop_team(reason, now);
            }
            while self.rx_neg.try_recv().is_some() {}
            return None;
        }
        if !self.view.has_quorum() {
            // This side holds no majority of the view: it does not organize (its robot holds)
            // until enough of the team is heard again; what it hears meanwhile is stale then.
            while self.rx_neg.try_recv().is_some() {}
            return None;
        }
        // Agreements carry the world's time they were made at: the team's time zero.
        if let Some(w) = self.tracking.world_time(now) {
            self.negotiator.set_world_time(w);
        }
        // Where the robot stands now, for a round it joins before it proposes.
        let tracked = self.tracking.latest(now);
        if tracked.delivered <= now
            && let Some(Some(p)) = tracked.robots.get(self.index)
        {
            self.own_position = Some(p.position());
            self.negotiator.set_position([p.x, p.y]);
        }
        // Never seen yet: a round joined now would carry a made-up position, and the assignment
        // and the team plan would start the robot there. The rounds' messages wait, as on a
        // slow link.
        self.own_position?;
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
        self.in_force = Some(outcome.positions.clone());
        self.fruitless.reset();
        self.infeasible_since = None;
        self.slot = Some(slot);
        self.adopted_at = t;
        // An older formation still waiting for its path must not overwrite this one.
        self.unplanned = None;
        self.plan_team_setup(now, &outcome);
        let nav_error = self.hand_over(now, outcome.digest, &outcome.positions, slot);
        Some(Adopted {
            digest: outcome.digest,
            positions: outcome.positions,
            slot,
            nav_error,
        })
    }

    /// Whether the robot, on the object now, takes `target` by sliding along the edge it
    /// pushes on (the controller's rule, `RobotController::slides_to`, judged from here).
    fn slides_to(&self, target: &geometry::ContactPoint) -> bool {
        let on_object = matches!(
            self.modes[self.index],
            RobotMode::Approach | RobotMode::Contact | RobotMode::Push
        );
        on_object
            && self.handed.as_ref().is_some_and(|cur| {
                reached_by_sliding(cur, target, self.robot_modes.slide_tolerance)
            })
    }

    /// Hands the robot its slot and its trajectory of the team plan (or, for a place on the
    /// edge it pushes on, the slide there). Without a tracking frame the assignment is kept back
    /// and retried on the next plan tick; without a team plan the formation is dropped and the
    /// team looks for another. What went wrong is returned for the log.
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
        if robots[self.index].is_none() {
            self.unplanned = Some((digest, positions.to_vec(), slot));
            return Some("own pose not tracked".into());
        }
        let goal = pre_contact_pose(&self.set, positions[slot], object, self.nav.standoff);
        // A place on the edge the robot pushes on now is reached by sliding: no path needed
        // (and none may exist from a start deep in the grid's grown object).
        if self.slides_to(&target) {
            let r = self.robot.assign(
                digest,
                slot,
                positions,
                &columns,
                &f_max,
                target,
                &[goal.position()],
            );
            if r.is_ok() {
                self.handed = Some(target);
            }
            return r.err();
        }
        // On a team plan: the robot's own trajectory of it, timed from the plan's time zero.
        let timed = self.team_setup.as_ref().and_then(|s| {
            let tr = s.trajectory_of(self.index)?;
            let (points, times): (Vec<Vec2>, Vec<f64>) = tr.points().iter().copied().unzip();
            Some((points, times, s.start))
        });
        if let Some((points, times, start)) = timed {
            let r = self.robot.assign_timed(
                digest, slot, positions, &columns, &f_max, target, &points, &times, start,
            );
            match r {
                Ok(()) => {
                    self.handed = Some(target);
                    return None;
                }
                Err(e) => {
                    self.notes.push(format!(
                        "set-up: no team plan: robot {} cannot take its trajectory ({e})",
                        self.index
                    ));
                    self.team_setup = None;
                }
            }
        }
        // No trajectory of a team plan: the planner said why (a `setup` note). Every organizer
        // made the same plan from the same outcome, so every one drops the formation here, and
        // the team looks for another from where the robots stand now — the same places too.
        self.current = None;
        self.in_force = None;
        Some("no team plan for this formation: looking for another".into())
    }
}

/// Which robot that left the team (`lost`: index, centre in S) takes the place a formation that
/// could push needs: the plug-in searches `input`'s problem as if no robot had left (the whole
/// demand, then the parts the organizer node searches), and of its first proposal that exerts a
/// part of the demand, the lost robot closest to one of its robots, if closer than `d_min`.
/// `None` when even then nothing is within reach (the robots are too few or too weak) or no
/// robot left.
fn place_taken_by(
    organizer: &mut dyn Organizer,
    set: &FeasibleSet,
    params: &FormationParams,
    input: &organization::OrganizerInput<'_>,
    lost: &[(usize, Vec2)],
) -> anyhow::Result<Option<usize>> {
    if lost.is_empty() {
        return Ok(None);
    }
    let mut ev = FormationEvaluator::new(set, params.clone())?;
    let mut scaled = Vec::new();
    for part in std::iter::once(1.0).chain(PARTS_SEARCHED) {
        scaled.clear();
        scaled.extend(input.lookahead.iter().map(|w| w * part));
        let free = organization::OrganizerInput {
            f_d: input.f_d * part,
            lookahead: &scaled,
            current: None,
            occupied: &[],
            ..*input
        };
        let Decision::Propose(p) = organizer.organize(&free)? else {
            continue;
        };
        if ev.reach(&p.positions, input.f_d, input.lookahead) <= 0.0 {
            continue;
        }
        let nearest = lost
            .iter()
            .flat_map(|&(i, c)| {
                p.positions
                    .iter()
                    .map(move |&w| (i, (set.point(w).robot_center - c).norm()))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        return Ok(nearest.and_then(|(i, d)| (d < params.d_min).then_some(i)));
    }
    Ok(None)
}

/// The first two slots of a formation (`positions` on `set`) whose robots would stand closer
/// than two radii (`radius`, m) at their contact places, and that distance: around a concave
/// corner places `d_min` apart along the contact set can put two bodies into each other.
fn overlapping_places(
    set: &FeasibleSet,
    positions: &[f64],
    radius: f64,
) -> Option<(usize, usize, f64)> {
    let centres: Vec<Vec2> = positions
        .iter()
        .map(|w| set.point(*w).robot_center)
        .collect();
    (0..centres.len())
        .flat_map(|a| (a + 1..centres.len()).map(move |b| (a, b)))
        .map(|(a, b)| (a, b, (centres[a] - centres[b]).norm()))
        .find(|(_, _, d)| *d < 2.0 * radius)
}

/// Two formations with the same contact places (in any slot order), within 1 cm of arc length
/// (a robot slides that far along its edge without a re-formation).
fn same_positions(a: &[f64], b: &[f64]) -> bool {
    let sorted = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v
    };
    a.len() == b.len()
        && sorted(a)
            .iter()
            .zip(sorted(b))
            .all(|(x, y)| (x - y).abs() < 0.01)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::ContactParams;

    /// An L: the lower arm 2 m × 1 m, the upper 1 m × 1 m; the concave corner at (1, 1).
    fn l_set() -> FeasibleSet {
        let l = Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 2.0),
            Vec2::new(0.0, 2.0),
        ])
        .unwrap();
        FeasibleSet::new(&l, &ContactParams::default()).unwrap()
    }

    #[test]
    fn two_robots_in_a_concave_corner_cannot_both_stand_there() {
        let set = l_set();
        let r = ContactParams::default().robot_radius;
        // The feasible places closest to the corner on its two edges: outside the L, next to it.
        let near = |p: Vec2| set.closest(p).unwrap().w;
        let (a, b) = (near(Vec2::new(1.1, 1.2)), near(Vec2::new(1.2, 1.1)));
        let (_, _, d) = overlapping_places(&set, &[0.3, a, b], r).expect("bodies overlap");
        assert!(d < 2.0 * r);
        // Far apart on the outer edges, they fit.
        let (c, e) = (near(Vec2::new(1.0, -0.2)), near(Vec2::new(-0.2, 1.0)));
        assert_eq!(overlapping_places(&set, &[c, e, a], r), None);
    }
}
