//! What a run log records as happening once: a typed kind per event, and its words written in
//! one place ([`EventKind`]'s `Display`), so that `run`, `launch`'s rebuild from the recorded
//! traffic and the hardware-in-the-loop account say the same thing the same way, and the report
//! and the metrics read the kind instead of parsing words.

use crate::RobotMode;
use control::robot::TransitionReason;
use control::robot::mpc_switch::ApproachEvent;
use runtime::nodes::organizer::SetupNote;
use runtime::view::ViewChange;
use serde::{Deserialize, Serialize};
use std::fmt;
use vocabulary::StandstillReason;

/// Something that happened once. log.json writes it flat (so no variant has a field named
/// `t`, `robot` or `text`): `t`, `robot`, `kind` (the variant's
/// snake_case name), the variant's fields, and `text`, its words ([`EventKind`]'s `Display`),
/// which reading ignores (the words follow from the fields).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "EventJson", from = "EventJson")]
pub struct Event {
    /// Time since the start, s.
    pub t: f64,
    /// Robot id, or `None` for team-level events.
    pub robot: Option<usize>,
    /// What happened.
    pub kind: EventKind,
}

impl Event {
    /// The event's words ([`EventKind`]'s `Display`).
    pub fn text(&self) -> String {
        self.kind.to_string()
    }
}

/// What happened, with what the words about it are made of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// A robot changed its mode: "from → to", and ": reason" when the producer knows why. Both
    /// front ends log it from the robot's statuses ([`crate::recorder::Recorder::status`]):
    /// `run` adds the reason (`control::robot::TransitionReason`'s words); a log rebuilt from
    /// the recorded LCM traffic sees only the statuses' modes, so its changes to a mode the
    /// robot reported have `None`. A change to lost carries what made it (the silence, or the
    /// fault that stopped the robot).
    Mode {
        /// The mode before, or `None` for the robot's first status ("start").
        from: Option<RobotMode>,
        /// The mode after.
        to: RobotMode,
        /// Why, when the producer knows it.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reason: Option<ModeCause>,
    },
    /// A node latched a standstill (the team stops).
    Safety {
        /// The node that latched it (a robot's id for a robot).
        source: u32,
        /// Why.
        reason: StandstillReason,
    },
    /// The team adopted a formation: at the first status that reports its digest or the first
    /// adoption an organizer reports, whichever comes first.
    Formation {
        /// The formation's digest.
        digest: u64,
        /// The robots' places on the outline, in robot order, when the producer knows them
        /// (`run`'s organizer); empty for a log rebuilt from the statuses, which carry only the
        /// digest.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        positions: Vec<f64>,
        /// The robot whose status first reported the digest, if that is all that is known of it
        /// (a rebuilt log).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reported_by: Option<usize>,
    },
    /// What drives a robot's approach changed (the approach MPC, its own path follower, the
    /// cautious approach, with the stretch the MPC drove: [`crate::approach_metrics`]).
    Approach {
        /// The change.
        change: ApproachEvent,
    },
    /// The team as a robot's organizer sees it changed.
    View {
        /// Who left, who rejoined, the quorum, the members now.
        change: ViewChange,
    },
    /// A robot that left the team is in the object's way; the team waits for it to rejoin.
    Obstruction {
        /// The standstill it would stop the team with (the robot in the way).
        reason: StandstillReason,
        /// How long the team waits for it, s.
        rejoin_window_s: f64,
    },
    /// What an organizer noted about the team's set-up.
    Setup {
        /// The note.
        note: SetupNote,
    },
    /// A part of the team reported an error that does not stop the run.
    Info {
        /// Which part.
        about: InfoSource,
        /// The error, in its own words.
        error: String,
    },
    /// An injected fault started (the scenario's fault, in its own words).
    Fault {
        /// The fault.
        fault: String,
    },
    /// The run stopped a robot (a `robot-loss` fault): controller, organizer and logic die.
    RobotLost {
        /// The robot (log.json's `robot` is the event's own field).
        id: usize,
    },
    /// A robot's process ended before the run did (`launch`): the team went on without it.
    ProcessEnded {
        /// The robot (log.json's `robot` is the event's own field).
        id: usize,
        /// How it ended (the exit status).
        status: String,
    },
    /// What the hardware-in-the-loop rig saw of an injected fault (`launch --hil`): the fault,
    /// the robot's loop exit, the zero wheel command.
    Hil {
        /// What was seen, in words.
        seen: String,
    },
}

/// Why a robot's mode changed, as far as the log's producer knows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeCause {
    /// The robot's own transition, for its controller's reason (`run` knows it).
    Transition(TransitionReason),
    /// No status was heard from the robot for this long, s (recorded lost).
    Silent(f64),
    /// A robot-loss fault stopped the robot (recorded lost).
    Stopped,
}

impl fmt::Display for ModeCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModeCause::Transition(r) => write!(f, "{r}"),
            ModeCause::Silent(s) => write!(f, "no status for {s} s"),
            ModeCause::Stopped => f.write_str("a robot-loss fault stopped it"),
        }
    }
}

/// The part of the team an [`EventKind::Info`] is from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InfoSource {
    /// The organizer's navigation to the formation.
    Navigation,
    /// The organizer's planning.
    Organizer,
}

impl EventKind {
    /// The kind's name as log.json writes it (`mode`, `safety`, `formation`, …).
    pub fn name(&self) -> &'static str {
        match self {
            EventKind::Mode { .. } => "mode",
            EventKind::Safety { .. } => "safety",
            EventKind::Formation { .. } => "formation",
            EventKind::Approach { .. } => "approach",
            EventKind::View { .. } => "view",
            EventKind::Obstruction { .. } => "obstruction",
            EventKind::Setup { .. } => "setup",
            EventKind::Info { .. } => "info",
            EventKind::Fault { .. } => "fault",
            EventKind::RobotLost { .. } => "robot_lost",
            EventKind::ProcessEnded { .. } => "process_ended",
            EventKind::Hil { .. } => "hil",
        }
    }

    /// The kind in the report's words ("mode change", "standstill", …).
    pub fn words(&self) -> &'static str {
        match self {
            EventKind::Mode { .. } => "mode change",
            EventKind::Safety { .. } => "standstill",
            EventKind::Formation { .. } => "formation adopted",
            EventKind::Approach { .. } => "approach driver",
            EventKind::View { .. } | EventKind::Obstruction { .. } => "team view",
            EventKind::Setup { .. } => "set-up",
            EventKind::Info { .. } => "note",
            EventKind::Fault { .. } => "injected fault",
            EventKind::RobotLost { .. } => "robot lost",
            EventKind::ProcessEnded { .. } => "process ended",
            EventKind::Hil { .. } => "hardware in the loop",
        }
    }

    /// A formation's places as its words give them (to the millimetre of the outline), or
    /// `None` when the event does not know them. Two adoptions with the same places re-adopt
    /// the same formation under a new digest.
    pub fn formation_places(&self) -> Option<Vec<f64>> {
        match self {
            EventKind::Formation { positions, .. } if !positions.is_empty() => Some(
                positions
                    .iter()
                    .map(|w| (w * 1000.0).round() / 1000.0)
                    .collect(),
            ),
            _ => None,
        }
    }
}

impl fmt::Display for InfoSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            InfoSource::Navigation => "navigation",
            InfoSource::Organizer => "organizer",
        })
    }
}

impl fmt::Display for EventKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EventKind::Mode { from, to, reason } => {
                write!(f, "{} → {to}", from.map_or("start", RobotMode::name))?;
                if let Some(reason) = reason {
                    write!(f, ": {reason}")?;
                }
                Ok(())
            }
            EventKind::Safety { source, reason } => {
                write!(f, "standstill from {source}: {reason}")
            }
            EventKind::Formation {
                digest,
                reported_by,
                ..
            } => {
                write!(f, "formation {digest:016x} adopted")?;
                if let Some(places) = self.formation_places() {
                    write!(f, ": w = {places:?}")?;
                }
                if let Some(r) = reported_by {
                    write!(f, " (robot {r})")?;
                }
                Ok(())
            }
            EventKind::Approach { change } => write!(f, "{change}"),
            EventKind::Hil { seen } => f.write_str(seen),
            EventKind::View { change } => write!(f, "{change}"),
            EventKind::Obstruction {
                reason,
                rejoin_window_s,
            } => write!(
                f,
                "a robot that left is in the object's way ({reason}): waiting up to \
                 {rejoin_window_s} s for it to rejoin"
            ),
            EventKind::Setup { note } => write!(f, "{note}"),
            EventKind::Info { about, error } => write!(f, "{about}: {error}"),
            EventKind::Fault { fault } => f.write_str(fault),
            EventKind::RobotLost { id } => write!(f, "robot-loss: robot {id} lost"),
            EventKind::ProcessEnded { id, status } => write!(
                f,
                "robot {id}'s process ended ({status}): the team went on without it"
            ),
        }
    }
}

/// How log.json writes an [`Event`]: flat, with its words beside the fields.
#[derive(Serialize, Deserialize)]
struct EventJson {
    t: f64,
    robot: Option<usize>,
    #[serde(flatten)]
    kind: EventKind,
    #[serde(default)]
    text: String,
}

impl From<Event> for EventJson {
    fn from(e: Event) -> Self {
        EventJson {
            text: e.kind.to_string(),
            t: e.t,
            robot: e.robot,
            kind: e.kind,
        }
    }
}

impl From<EventJson> for Event {
    fn from(e: EventJson) -> Self {
        Event {
            t: e.t,
            robot: e.robot,
            kind: e.kind,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use control::robot::Mode;

    #[test]
    fn an_event_round_trips_through_json_with_its_words() {
        let events = [
            EventKind::Mode {
                from: Some(RobotMode::Mode(Mode::Push)),
                to: RobotMode::Mode(Mode::Standstill),
                reason: Some(ModeCause::Transition(TransitionReason::ContactLost)),
            },
            EventKind::Mode {
                from: None,
                to: RobotMode::Lost,
                reason: None,
            },
            EventKind::Formation {
                digest: u64::MAX,
                positions: vec![0.12345, 1.5],
                reported_by: None,
            },
            EventKind::Info {
                about: InfoSource::Navigation,
                error: "no path".into(),
            },
            EventKind::RobotLost { id: 2 },
            EventKind::Approach {
                change: ApproachEvent::MpcEngaged,
            },
        ];
        for kind in events {
            let e = Event {
                t: 1.5,
                robot: Some(2),
                kind,
            };
            let json = serde_json::to_value(&e).unwrap();
            assert_eq!(json["kind"], e.kind.name());
            assert_eq!(json["text"], e.text());
            let back: Event = serde_json::from_value(json).unwrap();
            assert_eq!(back, e);
        }
    }

    #[test]
    fn a_mode_change_reads_from_to_and_the_reason_when_known() {
        let from = Some(RobotMode::Mode(Mode::Push));
        let to = RobotMode::Mode(Mode::Standstill);
        let with = EventKind::Mode {
            from,
            to,
            reason: Some(ModeCause::Transition(TransitionReason::ContactLost)),
        };
        let without = EventKind::Mode {
            from,
            to,
            reason: None,
        };
        assert_eq!(
            with.to_string(),
            format!("{} → {}: contact lost", Mode::Push, Mode::Standstill)
        );
        assert_eq!(
            without.to_string(),
            format!("{} → {}", Mode::Push, Mode::Standstill)
        );
    }

    #[test]
    fn an_unknown_kind_fails_the_reading() {
        let json = r#"{"t": 0.0, "robot": null, "kind": "gossip", "text": "x"}"#;
        assert!(serde_json::from_str::<Event>(json).is_err());
    }
}
