//! The robot mode machine (docs/architecture.md §4 "Robot modes"), as pure logic: given what the
//! robot knows this tick, which mode it is in next and why. The controller that acts on the mode
//! lives in [`super::controller`]; keeping the decision separate makes every transition testable.

use safety::StandstillReason;
use serde::{Deserialize, Serialize};
use std::fmt;

pub use vocabulary::Mode;

/// Why a transition happened (the run log keeps it: `runlog::EventKind::Mode`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransitionReason {
    /// A position in a formation was assigned.
    AssignmentReceived,
    /// The assignment was withdrawn.
    AssignmentWithdrawn,
    /// The pre-contact pose was reached.
    PreContactReached,
    /// The load cell reports contact.
    ContactDetected,
    /// The load cell no longer reports contact.
    ContactLost,
    /// Every robot is in contact near its target.
    TeamReady,
    /// Some robot is no longer in contact near its target.
    TeamNotReady,
    /// This robot's position in the formation changed.
    FormationChanged,
    /// Far enough from the object after releasing it.
    BackedOff,
    /// Safety latched a standstill.
    Safety(StandstillReason),
    /// The standstill was cleared explicitly.
    Cleared,
}

impl fmt::Display for TransitionReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TransitionReason::AssignmentReceived => f.write_str("position assigned"),
            TransitionReason::AssignmentWithdrawn => f.write_str("assignment withdrawn"),
            TransitionReason::PreContactReached => f.write_str("pre-contact pose reached"),
            TransitionReason::ContactDetected => f.write_str("contact detected"),
            TransitionReason::ContactLost => f.write_str("contact lost"),
            TransitionReason::TeamReady => f.write_str("all robots in contact"),
            TransitionReason::TeamNotReady => f.write_str("a robot left its contact"),
            TransitionReason::FormationChanged => f.write_str("formation changed"),
            TransitionReason::BackedOff => f.write_str("backed off from the object"),
            // The team's verdict reads as a sentence; the robot's own checks keep their data.
            TransitionReason::Safety(
                r @ (StandstillReason::TooFewRobots { .. }
                | StandstillReason::PathObstructed { .. }
                | StandstillReason::CannotPush { .. }),
            ) => {
                write!(f, "safety: {r}")
            }
            TransitionReason::Safety(r) => write!(f, "safety: {r:?}"),
            TransitionReason::Cleared => f.write_str("standstill cleared"),
        }
    }
}

/// A mode change with its reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Mode before.
    pub from: Mode,
    /// Mode after.
    pub to: Mode,
    /// Why.
    pub reason: TransitionReason,
}

/// What the robot knows this tick, as booleans the controller computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModeInputs {
    /// A position is assigned.
    pub has_assignment: bool,
    /// The assigned position differs from the one the robot was going to / pushing at.
    pub assignment_changed: bool,
    /// Within tolerance of the pre-contact pose (position and heading).
    pub at_pre_contact: bool,
    /// Debounced contact detection.
    pub in_contact: bool,
    /// Within tolerance of the contact pose along the edge and in heading.
    pub near_target: bool,
    /// Every robot of the formation is in contact near its target.
    pub team_ready: bool,
    /// In Reorganize: far enough from the object to navigate.
    pub backed_off: bool,
    /// Safety's latched standstill, if any.
    pub standstill: Option<StandstillReason>,
}

/// The mode machine: current mode and the decision rule.
#[derive(Debug, Clone)]
pub struct ModeMachine {
    mode: Mode,
}

impl Default for ModeMachine {
    fn default() -> Self {
        Self::new()
    }
}

impl ModeMachine {
    /// Starts in [`Mode::Idle`].
    pub fn new() -> Self {
        Self { mode: Mode::Idle }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Leaves a latched standstill (to Idle). Returns the transition, or `None` if not standing still.
    pub fn clear_standstill(&mut self) -> Option<Transition> {
        (self.mode == Mode::Standstill).then(|| self.go(Mode::Idle, TransitionReason::Cleared))
    }

    /// Decides this tick's mode. At most one transition per tick, so every change is seen and logged.
    pub fn step(&mut self, i: &ModeInputs) -> Option<Transition> {
        use Mode::*;
        use TransitionReason as R;
        if self.mode == Standstill {
            return None;
        }
        if let Some(reason) = i.standstill {
            return Some(self.go(Standstill, R::Safety(reason)));
        }
        let next = match self.mode {
            Idle if i.has_assignment => Some((Navigate, R::AssignmentReceived)),
            Idle => None,
            _ if !i.has_assignment && self.mode != Reorganize => {
                if self.mode.is_in_contact_mode() || self.mode == Approach {
                    Some((Reorganize, R::AssignmentWithdrawn))
                } else {
                    Some((Idle, R::AssignmentWithdrawn))
                }
            }
            Navigate if i.at_pre_contact && !i.assignment_changed => {
                Some((Approach, R::PreContactReached))
            }
            Navigate => None,
            Approach | Contact | Push if i.assignment_changed => {
                Some((Reorganize, R::FormationChanged))
            }
            Approach if i.in_contact => Some((Contact, R::ContactDetected)),
            Approach => None,
            Contact | Push if !i.in_contact => Some((Approach, R::ContactLost)),
            Contact if i.team_ready && i.near_target => Some((Push, R::TeamReady)),
            Contact => None,
            Push if !i.team_ready => Some((Contact, R::TeamNotReady)),
            Push => None,
            Reorganize if i.backed_off => {
                if i.has_assignment {
                    Some((Navigate, R::BackedOff))
                } else {
                    Some((Idle, R::BackedOff))
                }
            }
            Reorganize => None,
            Standstill => None,
        };
        next.map(|(to, reason)| self.go(to, reason))
    }

    fn go(&mut self, to: Mode, reason: TransitionReason) -> Transition {
        let t = Transition {
            from: self.mode,
            to,
            reason,
        };
        tracing::info!(from = %t.from, to = %t.to, reason = %t.reason, "mode transition");
        self.mode = to;
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assigned() -> ModeInputs {
        ModeInputs {
            has_assignment: true,
            ..Default::default()
        }
    }

    #[test]
    fn full_cycle_with_reorganization() {
        let mut m = ModeMachine::new();
        let mut i = ModeInputs::default();
        assert_eq!(m.step(&i), None);
        i.has_assignment = true;
        assert_eq!(m.step(&i).unwrap().to, Mode::Navigate);
        assert_eq!(m.step(&i), None);
        i.at_pre_contact = true;
        assert_eq!(
            m.step(&i).unwrap().reason,
            TransitionReason::PreContactReached
        );
        i.in_contact = true;
        assert_eq!(m.step(&i).unwrap().to, Mode::Contact);
        i.near_target = true;
        assert_eq!(m.step(&i), None, "waits for the team");
        i.team_ready = true;
        assert_eq!(m.step(&i).unwrap().to, Mode::Push);
        i.team_ready = false;
        assert_eq!(m.step(&i).unwrap().reason, TransitionReason::TeamNotReady);
        i.team_ready = true;
        assert_eq!(m.step(&i).unwrap().to, Mode::Push);
        i.assignment_changed = true;
        assert_eq!(m.step(&i).unwrap().to, Mode::Reorganize);
        i.assignment_changed = false;
        i.in_contact = false;
        assert_eq!(m.step(&i), None, "backs off first");
        i.backed_off = true;
        i.at_pre_contact = false;
        assert_eq!(m.step(&i).unwrap().to, Mode::Navigate);
    }

    #[test]
    fn contact_lost_returns_to_approach() {
        let mut m = ModeMachine::new();
        let mut i = assigned();
        m.step(&i);
        i.at_pre_contact = true;
        m.step(&i);
        i.in_contact = true;
        i.near_target = true;
        i.team_ready = true;
        m.step(&i);
        m.step(&i);
        assert_eq!(m.mode(), Mode::Push);
        i.in_contact = false;
        let t = m.step(&i).unwrap();
        assert_eq!(
            (t.from, t.to, t.reason),
            (Mode::Push, Mode::Approach, TransitionReason::ContactLost)
        );
    }

    #[test]
    fn standstill_from_every_mode_is_latched() {
        for steps in 0..5 {
            let mut m = ModeMachine::new();
            let mut i = assigned();
            i.at_pre_contact = true;
            i.in_contact = true;
            i.near_target = true;
            i.team_ready = true;
            for _ in 0..steps {
                m.step(&i);
            }
            let before = m.mode();
            i.standstill = Some(StandstillReason::TrackingStale {
                body: safety::Body::Robot,
                age_s: 0.5,
            });
            let t = m.step(&i).unwrap();
            assert_eq!((t.from, t.to), (before, Mode::Standstill));
            i.standstill = None;
            assert_eq!(m.step(&i), None, "latched even when the cause is gone");
            assert_eq!(m.mode(), Mode::Standstill);
            assert_eq!(m.clear_standstill().unwrap().to, Mode::Idle);
        }
    }
}
