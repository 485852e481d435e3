//! One robot's organizer node: runs the `Organizer` plug-in on what tracking and the bus tell it,
//! negotiates the formation with the other organizers, plans the team's way to the places (one
//! team plan, the same on every organizer) and hands the robot its [`Assignment`].
//!
//! A reorganization runs through steps, each a type of its own holding its own state, which the
//! node calls in a fixed order on its two ticks:
//!
//! - the team's view (`view`: statuses, modes, membership, where robots were last tracked) and
//!   the verdicts on the robots that left (`lost`: too few left, one in the object's way);
//! - the proposal (`proposal`: whether the formation in force still does, what the plug-in
//!   proposes instead);
//! - the negotiation (`negotiation`: the rounds, and the formation the team adopted);
//! - the set-up (`setup`: the team plan and the watch over it);
//! - the hand-over (`handover`: the robot's slot and trajectory).
//!
//! What several read — the fixed facts (`context`), the control logic's demand (`demand`) and
//! the tracking (`sight`) — sits in modules of its own below them. A step uses those and the
//! view, never a step that needs it back: the node passes each step what it needs from the
//! others, so a step can be read, and changed, on its own.
//!
//! [`Assignment`]: control::robot::Assignment

mod context;
mod demand;
mod handover;
mod lost;
mod negotiation;
mod note;
mod proposal;
mod setup;
mod sight;
mod view;

pub use lost::{REJOIN_WINDOW_S, TeamSizeCheck};
pub use note::{NoTeamPlan, SetupNote};

use super::io::{AssignmentSink, TrackingSource};
use crate::channels;
use comms::{Bus, Message, RobotId};
use context::Context;
use control::robot::ModeConfig;
use demand::Demand;
use geometry::{FeasibleSet, Polygon, Vec2};
use hal::Time;
use handover::{HandOver, Handover};
use lost::LostRobots;
use negotiation::Negotiation;
use organization::navigation::NavConfig;
use organization::negotiation::{NegotiationConfig, Outcome};
use organization::{FormationParams, Organizer, SetupConfig};
use proposal::{Proposer, Searched};
use setup::Setup;
use sight::Sight;
use view::TeamView;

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
    ctx: Context,
    bus: Box<dyn Bus>,
    demand: Demand,
    sight: Sight,
    team: TeamView,
    lost: LostRobots,
    proposer: Proposer,
    negotiation: Negotiation,
    setup: Setup,
    handover: Handover,
    /// Set once the team cannot finish (too few robots left, a path obstructed, no formation
    /// can push): the node stops organizing.
    stopped: bool,
    /// What happened to the set-up since last asked (for the run log).
    notes: Vec<SetupNote>,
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
    /// Least time a formation is kept before a merely better one replaces it, s; `None`: a
    /// working formation is never replaced for a cheaper one.
    pub min_hold: Option<f64>,
    /// The robot's mode settings (`[robot.modes]`): a place within its slide tolerance on the
    /// same edge is handed over without a path.
    pub robot_modes: ModeConfig,
    /// How the team sets up after adopting a formation (`[setup]`).
    pub setup: SetupConfig,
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
        let setup = Setup::new(setup)?;
        let members: Vec<RobotId> = (0..n as RobotId).collect();
        let negotiation = Negotiation::new(negotiation, index, &members, bus.as_mut())?;
        let demand = Demand::new(bus.subscribe(channels::WRENCH)?);
        let team = TeamView::new(bus.subscribe(channels::STATUS)?, n);
        Ok(Self {
            ctx: Context {
                index,
                set,
                shape,
                nav,
            },
            bus,
            demand,
            sight: Sight::new(tracking, n),
            team,
            lost: LostRobots::default(),
            proposer: Proposer::new(organizer, params, min_hold),
            negotiation,
            setup,
            handover: Handover::new(robot, f_max, robot_modes),
            stopped: false,
            notes: Vec::new(),
        })
    }

    /// Sets how teammates' statuses are treated: with a peer timeout, a silent robot leaves
    /// this node's view and the team re-forms without it (see [`super::robot::PeerOptions`]).
    pub fn set_peer_options(&mut self, peers: super::robot::PeerOptions) {
        self.team.set_peers(peers);
    }

    /// Sets the check of whether the robots left after a robot leaves can finish the path.
    pub fn set_team_size_check(&mut self, check: TeamSizeCheck) {
        self.lost.set_team_size_check(check);
    }

    /// Shares team plans with the other organizers of this process: they solve the same
    /// problem, so one of them plans and the others look the plan up (the outcome is the same).
    pub fn share_team_plans(&mut self, memo: std::sync::Arc<organization::TeamPlanMemo>) {
        self.setup.share(memo);
    }

    /// Sets the object's path, so that when robots leave the node judges whether one of them
    /// stands where the object must pass ([`crate::obstruction`]), and where a robot that left
    /// will be next to the object while it moves on by `ahead` (arc length, m: the control
    /// logic's look-ahead, `lookahead_count × lookahead_spacing`).
    pub fn set_obstruction_path(&mut self, path: estimation::Path, ahead: f64) {
        self.lost.set_path(path, ahead);
    }

    /// A robot that left stands in the object's way and the node waits for it to rejoin (up to
    /// [`REJOIN_WINDOW_S`]): why it would stop the team.
    pub fn obstructed(&self) -> Option<safety::StandstillReason> {
        self.lost.obstructed().map(|(reason, _)| reason)
    }

    /// The team as this node sees it.
    pub fn view(&self) -> &crate::view::View {
        self.team.view()
    }

    /// What happened to the team's set-up since the last call (plans made, re-planned, failed).
    pub fn take_notes(&mut self) -> Vec<SetupNote> {
        std::mem::take(&mut self.notes)
    }

    /// Periodic re-planning: run the plug-in, and start a negotiation round with a proposal.
    pub fn plan_tick(&mut self, now: Time) -> anyhow::Result<()> {
        if self.stopped {
            return Ok(());
        }
        let t = now.as_secs_f64();
        self.watch_team_setup(now);
        if let Some((digest, positions, slot)) = self.handover.take_unplanned() {
            // Kept back for want of a tracking frame: the team plan may be waiting for one too.
            if !self.setup.planned()
                && let Some(outcome) = self.negotiation.outcome().cloned()
                && outcome.digest == digest
            {
                self.plan_team_setup(now, &outcome);
            }
            self.hand_over(now, digest, &positions, slot);
        }
        let Some((object, robots)) = self.sight.observe(now) else {
            return Ok(());
        };
        if let Some(p) = robots[self.ctx.index] {
            self.sight.see_own(p);
        }
        // Out of this frame (a dropout), the robot is where it was last seen, by either tick; never
        // seen, it has nowhere to be planned from yet. The origin in its place made the
        // assignment and the team plan start it there: big-object-16 seed 2, a robot out of the
        // plan tick's first frame was planned from (0, 0) across the object, which it pushed
        // 15 cm off its path.
        let Some(my_pos) = self.sight.own_position().map(|p| [p.x, p.y]) else {
            return Ok(());
        };
        self.team.record_places(&robots);
        // Keep a formation that still produces the wrenches while the team is setting up, and
        // for a while after adopting it: a merely better formation is not worth a release and a
        // detour of every robot (the plug-in's hysteresis judges "better" only once pushing).
        // A robot that left stays where it stopped, often on the object: its place is taken.
        let lost: Vec<(usize, Vec2)> = self
            .team
            .left()
            .map(|(i, p)| (i, object.inverse_transform_point(p)))
            .collect();
        let occupied = self
            .lost
            .occupied_ahead(object, &lost, self.demand.progress);
        let pushing = self.team.pushing();
        let Some(reach_in_force) = self.proposer.judge_in_force(
            &self.ctx,
            t,
            self.negotiation.current(),
            self.negotiation.adopted_at(),
            &occupied,
            &self.demand,
            pushing,
        )?
        else {
            return Ok(());
        };
        let states = self.team.known_robots(&robots);
        let input = organization::OrganizerInput {
            set: &self.ctx.set,
            object_pose_w: object,
            f_d: self.demand.planning_wrench(pushing),
            lookahead: &self.demand.lookahead,
            robots: &states,
            // The allocation QP reported the formation cannot produce the wrench: treat it as
            // having no formation so the plug-in must find a new one.
            current: self.proposer.current_for_search(self.negotiation.current()),
            occupied: &occupied,
        };
        // A round in progress is left to finish (or time out) before proposing again.
        if self.negotiation.busy(t) {
            return Ok(());
        }
        let searched = self.proposer.search(
            &self.ctx,
            t,
            &input,
            reach_in_force,
            self.team.view().members(),
            self.negotiation.committed(),
            &lost,
            self.lost.progress_m(self.demand.progress),
            &self.demand,
            &mut self.notes,
        )?;
        let decision = match searched {
            Searched::Skipped => return Ok(()),
            Searched::CannotPush(reason) => {
                self.stop_team(reason, now);
                return Ok(());
            }
            Searched::Decided(decision) => decision,
        };
        let in_force = self.negotiation.in_force();
        match proposal::to_negotiate(&self.ctx, decision, in_force, &mut self.notes) {
            Some(p) => {
                self.negotiation
                    .propose(&self.ctx, p, object, my_pos, t, self.bus.as_mut())?;
                self.proposer.proposed();
            }
            None => self.negotiation.withdraw(my_pos)?,
        }
        Ok(())
    }

    /// Fast tick: handle messages, advance the negotiation, hand over an agreed formation.
    pub fn comm_tick(&mut self, now: Time) -> Option<Adopted> {
        let t = now.as_secs_f64();
        self.demand.receive(self.ctx.index);
        let proposer = &mut self.proposer;
        self.team.receive(self.ctx.index, t, |infeasible| {
            proposer.allocation_report(infeasible)
        });
        if self.stopped {
            return None;
        }
        if self.team.update(self.ctx.index, t) {
            self.on_view_change(now);
            if self.stopped {
                return None;
            }
        }
        if let Some((reason, since)) = self.lost.obstructed() {
            // Not organizing round a body in the way; for good once it has not come back.
            if t - since >= REJOIN_WINDOW_S {
                self.stop_team(reason, now);
            }
            self.negotiation.drain();
            return None;
        }
        if !self.team.view().has_quorum() {
            // This side holds no majority of the view: it does not organize (its robot holds)
            // until enough of the team is heard again; what it hears meanwhile is stale then.
            self.negotiation.drain();
            return None;
        }
        // Agreements carry the world's time they were made at: the team's time zero.
        if let Some(w) = self.sight.world_time(now) {
            self.negotiation.set_world_time(w);
        }
        // Where the robot stands now, for a round it joins before it proposes.
        if let Some(p) = self.sight.track_own(now, self.ctx.index) {
            self.negotiation.set_position([p.x, p.y]);
        }
        // Never seen yet: a round joined now would carry a made-up position, and the assignment
        // and the team plan would start the robot there. The rounds' messages wait, as on a
        // slow link.
        self.sight.own_position()?;
        self.negotiation.exchange(t, self.bus.as_mut());
        let (outcome, slot) = self.negotiation.adopt(t)?;
        self.proposer.adopted();
        // An older formation still waiting for its path must not overwrite this one.
        self.handover.forget_unplanned();
        self.plan_team_setup(now, &outcome);
        let nav_error = self.hand_over(now, outcome.digest, &outcome.positions, slot);
        Some(Adopted {
            digest: outcome.digest,
            positions: outcome.positions,
            slot,
            nav_error,
        })
    }

    /// The view changed (robots left or rejoined): negotiate among the members, drop the
    /// formation (it was made for the old count, and gives the gone robot a slot), and stop the
    /// team for good when the robots left cannot finish the path.
    fn on_view_change(&mut self, now: Time) {
        let view = self.team.view();
        let members: Vec<RobotId> = view.members().iter().map(|&i| i as RobotId).collect();
        tracing::warn!(
            robot = self.ctx.index,
            ?members,
            epoch = view.epoch(),
            "team view changed"
        );
        self.negotiation.set_members(self.ctx.index, &members);
        self.setup.drop_plan();
        self.handover.forget_unplanned();
        self.proposer.team_changed();
        if let Some(reason) = self.lost.judge(&self.ctx, &self.team, &self.demand, now) {
            self.stop_team(reason, now);
        }
    }

    /// Plans the whole team's set-up for the adopted `outcome`.
    fn plan_team_setup(&mut self, now: Time, outcome: &Outcome) {
        let ids: Vec<usize> = self
            .negotiation
            .members()
            .iter()
            .map(|&id| id as usize)
            .collect();
        self.setup.plan_for(
            &self.ctx,
            &mut self.sight,
            &self.team,
            now,
            outcome,
            &ids,
            &mut self.notes,
        );
    }

    /// Watches the team plan in force; hands the robot its part again when it was re-planned.
    fn watch_team_setup(&mut self, now: Time) {
        let committed = self.negotiation.committed();
        let replanned = self.setup.watch(
            &self.ctx,
            &mut self.sight,
            &self.team,
            committed,
            now,
            &mut self.notes,
        );
        if replanned
            && let (Some(digest), Some(positions), Some(slot)) = (
                self.negotiation.committed(),
                self.negotiation.current().map(<[f64]>::to_vec),
                self.negotiation.slot(),
            )
        {
            self.hand_over(now, digest, &positions, slot);
        }
    }

    /// Hands the robot its slot and its trajectory of the team plan; without a team plan the
    /// formation is dropped and the team looks for another. What went wrong is returned for the
    /// log.
    fn hand_over(
        &mut self,
        now: Time,
        digest: u64,
        positions: &[f64],
        slot: usize,
    ) -> Option<String> {
        let mode = self.team.mode(self.ctx.index);
        let r = self.handover.hand_over(
            &self.ctx,
            &mut self.sight,
            mode,
            self.setup.plan_mut(),
            now,
            digest,
            positions,
            slot,
            &mut self.notes,
        );
        if let HandOver::NoTeamPlan(_) = r {
            self.negotiation.drop_places();
        }
        r.nav_error()
    }

    /// Latches this robot's standstill for a verdict of the team's organization and announces
    /// it, so that every agent stops whoever noticed first; the node stops organizing.
    fn stop_team(&mut self, reason: safety::StandstillReason, now: Time) {
        self.stopped = true;
        tracing::warn!(robot = self.ctx.index, %reason, "the team cannot finish: standstill");
        if let Err(e) = self.handover.stand_still(reason, now) {
            tracing::warn!(robot = self.ctx.index, error = %e, "standstill not handed to the robot");
        }
        let _ = self.bus.publish(
            channels::STANDSTILL,
            Message::Standstill(comms::StandstillMsg {
                source: self.bus.id(),
                reason,
            }),
        );
    }
}
