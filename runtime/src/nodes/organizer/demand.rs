//! What the control logic asks of the team, from its wrench messages: the wrench now, the
//! look-ahead wrenches of the path ahead and the object's progress along the path. The proposal
//! plans for it, and the verdicts on robots that left judge the path still ahead by it.

use comms::{Message, Receiver};
use geometry::Vec3;

/// The control logic's newest demand.
pub(super) struct Demand {
    rx: Box<dyn Receiver>,
    /// The live desired wrench.
    pub f_d: Vec3,
    /// The wrenches the path demands next (the first: where the object is now).
    pub lookahead: Vec<Vec3>,
    /// The object's progress along the path (fraction of its length).
    pub progress: f64,
}

impl Demand {
    /// Nothing demanded yet, listening on `rx` (the wrench channel).
    pub fn new(rx: Box<dyn Receiver>) -> Self {
        Self {
            rx,
            f_d: Vec3::zeros(),
            lookahead: Vec::new(),
            progress: 0.0,
        }
    }

    /// Takes in every wrench message received since the last call from robot `index`'s logic.
    pub fn receive(&mut self, index: usize) {
        while let Some(env) = self.rx.try_recv() {
            if let Message::DesiredWrench(w) = env.msg
                && env.sender == crate::channels::logic_id(index)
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
    }

    /// The wrench to plan for. While the team is not `pushing`, the live desired wrench reflects
    /// whatever the robots did to the object while setting up (it swings as they touch it);
    /// the path's own demand there (the first look-ahead wrench) is what the formation must
    /// produce once they push.
    pub fn planning_wrench(&self, pushing: bool) -> Vec3 {
        match self.lookahead.first() {
            Some(w) if !pushing => *w,
            _ => self.f_d,
        }
    }
}
