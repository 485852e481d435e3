//! A round's conclusion, reached by every robot alone from the same proposals (step 2 of the
//! protocol in the parent module): the best feasible proposal, the slots assigned by least total
//! travel, and the digest that lets robots compare their conclusions.

use super::*;

impl Negotiator {
    pub(super) fn try_decide(&mut self) -> Vec<Message> {
        if self.members.iter().any(|m| !self.proposals.contains_key(m)) {
            return Vec::new();
        }
        let n = self.members.len();
        // Best feasible: lowest cost, then lowest id (BTreeMap iterates ids ascending).
        let mut chosen: Option<(RobotId, &FormationProposal)> = None;
        for (&id, p) in &self.proposals {
            let valid =
                p.feasible && p.cost.is_finite() && p.positions.len() == n && p.targets.len() == n;
            if valid && chosen.is_none_or(|(_, c)| p.cost < c.cost) {
                chosen = Some((id, p));
            }
        }
        let outcome = match chosen {
            None => Outcome {
                round: self.round,
                chosen: None,
                positions: Vec::new(),
                targets: Vec::new(),
                assignment: Vec::new(),
                my_slot: None,
                starts: Vec::new(),
                digest: digest(self.round, None, &[], &[], &[]),
                time_zero: None,
            },
            Some((cid, p)) => {
                let cost: Vec<Vec<f64>> = self
                    .members
                    .iter()
                    .map(|m| {
                        let from = self.proposals[m].robot_position;
                        p.targets
                            .iter()
                            .map(|t| {
                                let d =
                                    ((from[0] - t[0]).powi(2) + (from[1] - t[1]).powi(2)).sqrt();
                                if d.is_finite() { d } else { 1e9 }
                            })
                            .collect()
                    })
                    .collect();
                // Square and finite by construction, so the assignment cannot fail.
                let (assignment, _) = hungarian(&cost).expect("square finite cost matrix");
                let me = self.members.binary_search(&self.id).unwrap_or(0);
                let starts: Vec<[f64; 2]> = self
                    .members
                    .iter()
                    .map(|m| self.proposals[m].robot_position)
                    .collect();
                Outcome {
                    round: self.round,
                    chosen: Some(cid),
                    positions: p.positions.clone(),
                    targets: p.targets.clone(),
                    my_slot: Some(assignment[me]),
                    digest: digest(self.round, Some(cid), &p.positions, &assignment, &starts),
                    assignment,
                    starts,
                    time_zero: None,
                }
            }
        };
        tracing::info!(robot = self.id, round = self.round, chosen = ?outcome.chosen, slot = ?outcome.my_slot, "negotiation decided");
        let own = Agreement {
            round: self.round,
            chosen: outcome.chosen.unwrap_or(RobotId::MAX),
            digest: outcome.digest,
            assignment: outcome.assignment.clone(),
            have: Vec::new(),
            decided_at: self.world_time,
        };
        if let Some(slot) = outcome.my_slot {
            match self.claims.get(&slot) {
                Some(&holder) if holder != self.id => self.conflicts += 1,
                _ => {
                    self.claims.insert(slot, self.id);
                }
            }
        }
        self.agreements.insert(self.id, own);
        // Agreements that arrived before we decided may disagree.
        self.conflicts += self
            .agreements
            .values()
            .filter(|a| a.digest != outcome.digest)
            .count();
        self.outcome = Some(outcome);
        self.check_commit();
        self.agreement_messages()
    }
}

/// FNV-1a over the conclusion, so robots can compare conclusions cheaply.
fn digest(
    round: u32,
    chosen: Option<RobotId>,
    positions: &[f64],
    assignment: &[usize],
    starts: &[[f64; 2]],
) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    eat(round as u64);
    eat(chosen.map_or(u64::MAX, |c| c as u64));
    for p in positions {
        eat(p.to_bits());
    }
    for &a in assignment {
        eat(a as u64);
    }
    for s in starts {
        eat(s[0].to_bits());
        eat(s[1].to_bits());
    }
    // 0 is "no formation" in a robot's status on the wire (comms/src/wire/vocab.rs).
    h.max(1)
}
