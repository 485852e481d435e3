//! The negotiation step: this organizer's side of the rounds in which the team agrees on one
//! formation, and the formation the team adopted — its digest, places and this robot's slot —
//! which every later step works from.

use super::context::Context;
use comms::{Bus, Message, Receiver, RobotId};
use geometry::Pose2;
use organization::navigation::pre_contact_pose;
use organization::negotiation::{NegotiationConfig, Negotiator, Outcome};

/// The negotiator, its channel, and the formation agreed.
pub(super) struct Negotiation {
    negotiator: Negotiator,
    channel: String,
    rx: Box<dyn Receiver>,
    /// The digest of the formation adopted.
    committed: Option<u64>,
    /// The places the plug-in improves on (dropped to make it search afresh).
    current: Option<Vec<f64>>,
    /// The places of the formation last adopted (kept when `current` is dropped to re-plan).
    in_force: Option<Vec<f64>>,
    /// This robot's slot in the committed formation.
    slot: Option<usize>,
    /// When the formation in force was adopted, s.
    adopted_at: f64,
}

impl Negotiation {
    /// Robot `index`'s negotiation among `members` on the configured channel of `bus`.
    pub fn new(
        config: NegotiationConfig,
        index: usize,
        members: &[RobotId],
        bus: &mut dyn Bus,
    ) -> anyhow::Result<Self> {
        let channel = config.channel.clone();
        let negotiator = Negotiator::new(config, index as RobotId, members)?;
        Ok(Self {
            negotiator,
            rx: bus.subscribe(&channel)?,
            channel,
            committed: None,
            current: None,
            in_force: None,
            slot: None,
            adopted_at: f64::NEG_INFINITY,
        })
    }

    /// The team is now `members` (robot `index`'s view changed): the round and its conclusion
    /// are dropped, and so is the formation adopted, made for the old team (its places are
    /// kept in force until another is adopted).
    pub fn set_members(&mut self, index: usize, members: &[RobotId]) {
        if let Err(e) = self.negotiator.set_members(members) {
            // Unreachable: the own robot never leaves its view.
            tracing::error!(robot = index, error = %e, "cannot change the members");
        }
        self.current = None;
        self.committed = None;
        self.slot = None;
        self.adopted_at = f64::NEG_INFINITY;
    }

    /// The negotiation's members.
    pub fn members(&self) -> &[RobotId] {
        self.negotiator.members()
    }

    /// Drops what was received: stale once the node organizes again.
    pub fn drain(&mut self) {
        while self.rx.try_recv().is_some() {}
    }

    /// Sets the world's time now, s: agreements carry the moment they were made at.
    pub fn set_world_time(&mut self, world: f64) {
        self.negotiator.set_world_time(world);
    }

    /// Sets where the robot stands now, for a round it joins before it proposes.
    pub fn set_position(&mut self, position: [f64; 2]) {
        self.negotiator.set_position(position);
    }

    /// Handles the other organizers' messages received and advances the rounds at `t` (s),
    /// publishing what the protocol answers on `bus`.
    pub fn exchange(&mut self, t: f64, bus: &mut dyn Bus) {
        let mut out = Vec::new();
        while let Some(env) = self.rx.try_recv() {
            if env.sender != bus.id() {
                out.extend(self.negotiator.handle(t, &env));
            }
        }
        out.extend(self.negotiator.tick(t));
        self.publish_all(out, bus);
    }

    /// The formation the team has newly committed to, adopted at `t` (s), with this robot's
    /// slot; `None` while nothing new is agreed.
    pub fn adopt(&mut self, t: f64) -> Option<(Outcome, usize)> {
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
        self.slot = Some(slot);
        self.adopted_at = t;
        Some((outcome, slot))
    }

    /// The last conclusion of the negotiation.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.negotiator.outcome()
    }

    /// Whether a round is in progress at `t` (s), to be left to finish (or time out) before
    /// proposing again.
    pub fn busy(&self, t: f64) -> bool {
        self.negotiator.active() && !self.negotiator.timed_out(t)
    }

    /// Starts a round at `t` (s) on `proposal`, each slot's target its pre-contact pose at the
    /// object's pose `object`, the robot standing at `position`.
    pub fn propose(
        &mut self,
        ctx: &Context,
        proposal: organization::Proposal,
        object: Pose2,
        position: [f64; 2],
        t: f64,
        bus: &mut dyn Bus,
    ) -> anyhow::Result<()> {
        let targets = proposal
            .positions
            .iter()
            .map(|w| {
                let q = pre_contact_pose(&ctx.set, *w, object, ctx.nav.standoff);
                [q.x, q.y]
            })
            .collect();
        self.negotiator
            .set_candidate(Some(proposal), targets, position)?;
        let msgs = self.negotiator.start_round(t);
        self.publish_all(msgs, bus);
        Ok(())
    }

    /// This organizer has nothing to propose (the robot standing at `position`).
    pub fn withdraw(&mut self, position: [f64; 2]) -> anyhow::Result<()> {
        self.negotiator.set_candidate(None, Vec::new(), position)?;
        Ok(())
    }

    /// The formation has no team plan: the team looks for another, and may find the same
    /// places again.
    pub fn drop_places(&mut self) {
        self.current = None;
        self.in_force = None;
    }

    /// The digest of the formation adopted.
    pub fn committed(&self) -> Option<u64> {
        self.committed
    }

    /// The places the plug-in improves on.
    pub fn current(&self) -> Option<&[f64]> {
        self.current.as_deref()
    }

    /// The places of the formation last adopted.
    pub fn in_force(&self) -> Option<&[f64]> {
        self.in_force.as_deref()
    }

    /// This robot's slot in the committed formation.
    pub fn slot(&self) -> Option<usize> {
        self.slot
    }

    /// When the formation in force was adopted, s.
    pub fn adopted_at(&self) -> f64 {
        self.adopted_at
    }

    fn publish_all(&mut self, msgs: Vec<Message>, bus: &mut dyn Bus) {
        for m in msgs {
            // A lost negotiation message is re-sent by the protocol.
            let _ = bus.publish(&self.channel, m);
        }
    }
}
