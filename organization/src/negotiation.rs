//! Agreement on one formation and on who goes where, as a pure per-robot state machine.
//!
//! Protocol (one round):
//! 1. Every member broadcasts a [`FormationProposal`]: its candidate (or an abstention with
//!    `feasible = false`) and its own position. Proposals are immutable within a round.
//! 2. Once a robot holds the proposals of all members it decides locally: the feasible proposal
//!    with the lowest cost wins (ties: lowest robot id), and the slots are assigned by minimum total
//!    travel (exact Hungarian method on robot-to-target distances, deterministic tie-breaking).
//!    Every robot computes this from the same data, so all reach the same conclusion; it
//!    broadcasts an [`Agreement`] carrying a digest of it and a [`PositionClaim`] for its slot.
//! 3. A robot commits when it holds matching agreements from all members.
//!
//! Loss: every message carries a `have` list (whose proposal/agreement the sender holds); a robot
//! re-sends its own message to anyone who lacks it, and re-broadcasts on a timer until committed.
//! A higher round number seen anywhere makes a robot join that round with its latest candidate.
//! No two robots claim one slot, because the assignment is a permutation computed identically
//! everywhere; [`Negotiator::conflicts`] counts violations seen on the wire (tests assert 0).

mod decision;

use crate::assignment::hungarian;
use crate::organizer::Proposal;
use comms::{Agreement, Envelope, FormationProposal, Message, PositionClaim, RobotId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// Negotiation parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NegotiationConfig {
    /// Re-broadcast period while not committed, s.
    pub rebroadcast_interval: f64,
    /// Bus channel the negotiation uses.
    pub channel: String,
    /// A round not committed after this long counts as stalled ([`Negotiator::timed_out`]), s.
    pub round_timeout: f64,
}

impl Default for NegotiationConfig {
    fn default() -> Self {
        Self {
            rebroadcast_interval: 0.1,
            channel: "ORG_NEGOTIATION".into(),
            round_timeout: 3.0,
        }
    }
}

/// Why a negotiator cannot be built or started.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NegotiationError {
    /// The robot is not among the members.
    #[error("robot {id} is not in the member list {members:?}")]
    NotAMember {
        /// This robot.
        id: RobotId,
        /// The members.
        members: Vec<RobotId>,
    },
    /// A member id appears twice.
    #[error("member {0} is listed twice")]
    DuplicateMember(RobotId),
    /// A candidate's slot count differs from the number of members.
    #[error("candidate has {slots} slots (targets {targets}) but there are {members} members")]
    SlotMismatch {
        /// Slots in the proposal.
        slots: usize,
        /// Targets given.
        targets: usize,
        /// Members.
        members: usize,
    },
    /// Bad configuration.
    #[error("rebroadcast_interval and round_timeout must be finite and > 0 s, got {0}")]
    BadInterval(f64),
}

impl NegotiationConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), NegotiationError> {
        for v in [self.rebroadcast_interval, self.round_timeout] {
            if !(v.is_finite() && v > 0.0) {
                return Err(NegotiationError::BadInterval(v));
            }
        }
        Ok(())
    }
}

/// `members` sorted, checked to be distinct and to include `id`.
fn checked_members(id: RobotId, members: &[RobotId]) -> Result<Vec<RobotId>, NegotiationError> {
    let mut sorted = members.to_vec();
    sorted.sort_unstable();
    for w in sorted.windows(2) {
        if w[0] == w[1] {
            return Err(NegotiationError::DuplicateMember(w[0]));
        }
    }
    if sorted.binary_search(&id).is_err() {
        return Err(NegotiationError::NotAMember {
            id,
            members: sorted,
        });
    }
    Ok(sorted)
}

/// The conclusion of a round.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Round.
    pub round: u32,
    /// Whose proposal won; `None` when no member had a feasible one.
    pub chosen: Option<RobotId>,
    /// The adopted positions `w` per slot (empty when nothing was feasible).
    pub positions: Vec<f64>,
    /// World targets per slot, m.
    pub targets: Vec<[f64; 2]>,
    /// `assignment[k]` = slot of the k-th member (members sorted by id).
    pub assignment: Vec<usize>,
    /// This robot's slot.
    pub my_slot: Option<usize>,
    /// Each member's position (members sorted by id) as it broadcast it with its proposal, W, m:
    /// the starts the assignment used, the same on every robot that agrees, so a team plan
    /// made from them (`team_plan::plan_team`) is the same on every robot too (empty when
    /// nothing was feasible).
    pub starts: Vec<[f64; 2]>,
    /// Digest of all the above (equal on every robot that agrees).
    pub digest: u64,
    /// The team plan's time zero, on the world's (motion capture's) clock, s: the latest
    /// decision time of the members' agreements. Known once committed — every member that
    /// commits holds every member's agreement, so all take the same moment, not each its own
    /// commit moment; `None` before, and when no member knew the world's time when it decided.
    /// Not in the digest (each member's decision time is its own).
    pub time_zero: Option<f64>,
}

#[derive(Debug, Clone)]
struct Candidate {
    proposal: Option<Proposal>,
    targets: Vec<[f64; 2]>,
    position: [f64; 2],
}

/// One robot's negotiation state machine. Feed it every envelope from the negotiation channel
/// ([`handle`](Self::handle)) and call [`tick`](Self::tick) periodically — after the envelopes
/// at hand, because the re-sends they call for go out with the tick, once; publish what they
/// return on [`NegotiationConfig::channel`].
#[derive(Debug, Clone)]
pub struct Negotiator {
    config: NegotiationConfig,
    id: RobotId,
    members: Vec<RobotId>,
    round: u32,
    started: bool,
    candidate: Candidate,
    proposals: BTreeMap<RobotId, FormationProposal>,
    agreements: BTreeMap<RobotId, Agreement>,
    claims: BTreeMap<usize, RobotId>,
    outcome: Option<Outcome>,
    committed: bool,
    last_broadcast: f64,
    /// A member lacks our proposal / agreement: re-sent once by the next [`tick`](Self::tick),
    /// however many messages showed it. Answering each at once made every broadcast of N
    /// robots draw up to N − 1 answers from each, all broadcasts too (a flood at N = 16).
    owe_proposal: bool,
    owe_agreement: bool,
    round_started_at: f64,
    conflicts: usize,
    /// Rounds up to this one belonged to an earlier member list: their messages are ignored.
    closed: u32,
    /// The world's (motion capture's) clock now, s, as the caller last said
    /// ([`set_world_time`](Self::set_world_time)); `-∞` while it does not know it.
    world_time: f64,
}

impl Negotiator {
    /// A negotiator for robot `id` among `members` (which must include `id`).
    pub fn new(
        config: NegotiationConfig,
        id: RobotId,
        members: &[RobotId],
    ) -> Result<Self, NegotiationError> {
        config.validate()?;
        let sorted = checked_members(id, members)?;
        Ok(Self {
            config,
            id,
            members: sorted,
            round: 0,
            started: false,
            candidate: Candidate {
                proposal: None,
                targets: Vec::new(),
                position: [0.0, 0.0],
            },
            proposals: BTreeMap::new(),
            agreements: BTreeMap::new(),
            claims: BTreeMap::new(),
            outcome: None,
            committed: false,
            last_broadcast: f64::NEG_INFINITY,
            owe_proposal: false,
            owe_agreement: false,
            round_started_at: 0.0,
            conflicts: 0,
            closed: 0,
            world_time: f64::NEG_INFINITY,
        })
    }

    /// Replaces the members (a robot left the team): the round in progress and its conclusion
    /// are dropped, and every round so far is closed (messages of those rounds, proposals made
    /// for the old member count, are ignored). The next round started or joined is a new one
    /// among `members`, which must include this robot; the candidate is cleared (its slot count
    /// was for the old members).
    pub fn set_members(&mut self, members: &[RobotId]) -> Result<(), NegotiationError> {
        let sorted = checked_members(self.id, members)?;
        self.members = sorted;
        self.closed = self.round;
        self.started = false;
        self.proposals.clear();
        self.agreements.clear();
        self.claims.clear();
        self.outcome = None;
        self.committed = false;
        self.candidate.proposal = None;
        self.candidate.targets.clear();
        Ok(())
    }

    /// The members, sorted by id: a member's position in this list is its index in
    /// [`Outcome::assignment`].
    pub fn members(&self) -> &[RobotId] {
        &self.members
    }

    /// Whether a round is under way and not committed.
    pub fn active(&self) -> bool {
        self.started && !self.committed
    }

    /// Sets the candidate this robot brings to the next round it starts or joins: a proposal with
    /// the world target of each slot, or `None` to abstain; and the robot's position (world, m).
    pub fn set_candidate(
        &mut self,
        proposal: Option<Proposal>,
        targets: Vec<[f64; 2]>,
        position: [f64; 2],
    ) -> Result<(), NegotiationError> {
        if let Some(p) = &proposal
            && (p.positions.len() != self.members.len() || targets.len() != self.members.len())
        {
            return Err(NegotiationError::SlotMismatch {
                slots: p.positions.len(),
                targets: targets.len(),
                members: self.members.len(),
            });
        }
        self.candidate = Candidate {
            proposal,
            targets,
            position,
        };
        Ok(())
    }

    /// Updates the robot's position (world, m) the candidate brings, keeping its proposal: a
    /// robot that joins a round before it has a proposal of its own still says where it stands
    /// (the assignment's travel and the team plan's starts are made from these positions).
    pub fn set_position(&mut self, position: [f64; 2]) {
        if position.iter().all(|v| v.is_finite()) {
            self.candidate.position = position;
        }
    }

    /// Tells the negotiator the world's (motion capture's) clock now, s: an agreement this robot
    /// makes carries it as its decision time, and the team's time zero is the latest of them
    /// ([`Outcome::time_zero`]). A value that is not finite is ignored.
    pub fn set_world_time(&mut self, t: f64) {
        if t.is_finite() {
            self.world_time = t;
        }
    }

    /// Starts a new round (the highest seen + 1) with the current candidate.
    pub fn start_round(&mut self, now: f64) -> Vec<Message> {
        let next = if self.started {
            self.round + 1
        } else {
            self.round.max(1)
        }
        .max(self.closed + 1);
        self.enter_round(next, now);
        self.broadcast(now)
    }

    /// Current round (0 before any).
    pub fn round(&self) -> u32 {
        self.round
    }

    /// The round's conclusion, once this robot has all proposals.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Whether all members have confirmed the same conclusion.
    pub fn committed(&self) -> bool {
        self.committed
    }

    /// Slot claims seen on the wire for two robots at once (must stay 0).
    pub fn conflicts(&self) -> usize {
        self.conflicts
    }

    /// Whether the round has run longer than `round_timeout` without committing (a member may be
    /// down: see [`missing`](Self::missing)); the caller decides what to do, e.g. start a round
    /// among the remaining members.
    pub fn timed_out(&self, now: f64) -> bool {
        self.started && !self.committed && now - self.round_started_at > self.config.round_timeout
    }

    /// Members this robot is still waiting for: their proposal before deciding, their matching
    /// agreement after.
    pub fn missing(&self) -> Vec<RobotId> {
        self.members
            .iter()
            .copied()
            .filter(|m| match &self.outcome {
                None => !self.proposals.contains_key(m),
                Some(o) => self.agreements.get(m).is_none_or(|a| a.digest != o.digest),
            })
            .collect()
    }

    fn enter_round(&mut self, round: u32, now: f64) {
        self.round = round;
        self.round_started_at = now;
        self.started = true;
        self.proposals.clear();
        self.agreements.clear();
        self.claims.clear();
        self.outcome = None;
        self.committed = false;
        let own = self.own_proposal();
        self.proposals.insert(self.id, own);
    }

    fn own_proposal(&self) -> FormationProposal {
        let c = &self.candidate;
        let (positions, targets, cost, feasible, margin) = match &c.proposal {
            Some(p) => (
                p.positions.clone(),
                c.targets.clone(),
                p.cost,
                p.feasible,
                p.margin,
            ),
            None => (
                Vec::new(),
                Vec::new(),
                f64::INFINITY,
                false,
                f64::NEG_INFINITY,
            ),
        };
        FormationProposal {
            round: self.round,
            positions,
            targets,
            cost,
            feasible,
            margin,
            robot_position: c.position,
            have: Vec::new(),
        }
    }

    /// Processes one received envelope; returns messages to publish.
    pub fn handle(&mut self, now: f64, env: &Envelope) -> Vec<Message> {
        if env.sender == self.id || self.members.binary_search(&env.sender).is_err() {
            return Vec::new();
        }
        let round = match &env.msg {
            Message::FormationProposal(p) => p.round,
            Message::Agreement(a) => a.round,
            Message::PositionClaim(c) => c.round,
            _ => return Vec::new(),
        };
        if round <= self.closed {
            // A round of an earlier member list.
            return Vec::new();
        }
        if round > self.round || !self.started {
            tracing::debug!(robot = self.id, round, "joining negotiation round");
            self.enter_round(round, now);
            let mut out = self.handle_current(env);
            out.extend(self.broadcast(now));
            return out;
        }
        if round < self.round {
            // A laggard: show it the current round.
            return self.state_messages();
        }
        self.handle_current(env)
    }

    fn handle_current(&mut self, env: &Envelope) -> Vec<Message> {
        let mut out = Vec::new();
        match &env.msg {
            Message::FormationProposal(p) => {
                self.proposals
                    .entry(env.sender)
                    .or_insert_with(|| p.clone());
                if !p.have.contains(&self.id) {
                    self.owe_proposal = true;
                }
                if self.outcome.is_none() {
                    out.extend(self.try_decide());
                }
            }
            Message::Agreement(a) => {
                if let Some(o) = &self.outcome
                    && a.digest != o.digest
                {
                    tracing::error!(
                        robot = self.id,
                        from = env.sender,
                        "agreement digest differs"
                    );
                    self.conflicts += 1;
                }
                self.agreements
                    .entry(env.sender)
                    .or_insert_with(|| a.clone());
                if self.outcome.is_some() && !a.have.contains(&self.id) {
                    self.owe_agreement = true;
                }
                self.check_commit();
            }
            Message::PositionClaim(c) => match self.claims.get(&c.slot) {
                Some(&holder) if holder != env.sender => {
                    tracing::error!(
                        slot = c.slot,
                        holder,
                        other = env.sender,
                        "slot claimed twice"
                    );
                    self.conflicts += 1;
                }
                _ => {
                    self.claims.insert(c.slot, env.sender);
                }
            },
            _ => {}
        }
        out
    }

    fn stamped_proposal(&self) -> FormationProposal {
        let mut p = self
            .proposals
            .get(&self.id)
            .cloned()
            .unwrap_or_else(|| self.own_proposal());
        p.have = self.proposals.keys().copied().collect();
        p
    }

    fn agreement_messages(&self) -> Vec<Message> {
        let (Some(o), Some(own)) = (&self.outcome, self.agreements.get(&self.id)) else {
            return Vec::new();
        };
        let mut a = own.clone();
        a.have = self
            .agreements
            .iter()
            .filter(|(_, x)| x.digest == o.digest)
            .map(|(&id, _)| id)
            .collect();
        let mut out = vec![Message::Agreement(a)];
        if let Some(slot) = o.my_slot {
            out.push(Message::PositionClaim(PositionClaim {
                round: self.round,
                slot,
                position: o.positions[slot],
            }));
        }
        out
    }

    fn check_commit(&mut self) {
        if let Some(o) = &mut self.outcome
            && !self.committed
            && self
                .members
                .iter()
                .all(|m| self.agreements.get(m).is_some_and(|a| a.digest == o.digest))
        {
            tracing::info!(robot = self.id, round = self.round, "negotiation committed");
            self.committed = true;
            let latest = self
                .members
                .iter()
                .filter_map(|m| self.agreements.get(m))
                .map(|a| a.decided_at)
                .fold(f64::NEG_INFINITY, f64::max);
            o.time_zero = latest.is_finite().then_some(latest);
            // A proposal is for one round: once adopted it is in force, not a candidate. Kept,
            // a robot that has not planned since would enter every later round with the
            // formation already in force, win it again (its cost is as low as before) and make
            // the team re-form in place under a new digest.
            self.candidate.proposal = None;
        }
    }

    fn state_messages(&self) -> Vec<Message> {
        let mut out = vec![Message::FormationProposal(self.stamped_proposal())];
        out.extend(self.agreement_messages());
        out
    }

    fn broadcast(&mut self, now: f64) -> Vec<Message> {
        self.last_broadcast = now;
        if self.outcome.is_some() {
            // Others may still lack our proposal; it is cheap to include.
            self.state_messages()
        } else {
            vec![Message::FormationProposal(self.stamped_proposal())]
        }
    }

    /// Periodic work: the re-sends owed since the last tick, and a re-broadcast while not
    /// committed. Returns messages to publish.
    pub fn tick(&mut self, now: f64) -> Vec<Message> {
        let (owe_proposal, owe_agreement) = (self.owe_proposal, self.owe_agreement);
        self.owe_proposal = false;
        self.owe_agreement = false;
        if self.started
            && !self.committed
            && now - self.last_broadcast >= self.config.rebroadcast_interval
        {
            // The broadcast carries the proposal, and the agreement once there is one.
            return self.broadcast(now);
        }
        let mut out = Vec::new();
        if owe_proposal {
            out.push(Message::FormationProposal(self.stamped_proposal()));
        }
        if owe_agreement {
            out.extend(self.agreement_messages());
        }
        out
    }
}
