//! Why a robot is at a standstill. Plain `Copy` data so tripping never allocates.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which tracked body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Body {
    /// This robot.
    Robot,
    /// The transported object.
    Object,
}

/// What is wrong with the load cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LoadCellFaultKind {
    /// Too many unusable samples in a row (NaN, stale, sensor fault …).
    Rejections {
        /// Consecutive rejected samples.
        consecutive: u32,
    },
    /// No usable sample for too long (or ever).
    Stale,
    /// The HAL reported an error reading it.
    ReadError,
    /// It repeated one reading exactly, sample after sample, for too long: a live cell is
    /// never that quiet.
    Stuck {
        /// How long the reading stayed unchanged.
        unchanged_for: std::time::Duration,
    },
}

/// Who asked for a standstill from outside this robot's own checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ExternalSource {
    /// An operator (CLI, emergency button).
    Operator,
    /// Another robot broadcast a standstill (the paper stops *all* agents).
    Peer {
        /// The other robot's id.
        robot: u32,
    },
    /// The organizer / control logic.
    Logic,
    /// Communication with the rest of the system failed.
    Comms,
    /// A motor command or encoder read failed.
    Motors,
}

/// How the robot's real-time loop failed (its safe state's reason when neither safety nor the
/// operator stopped it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LoopFailure {
    /// A task of the loop's plan returned an error.
    TaskError,
    /// A thread of the robot's loop (the loop itself, its side thread, its bridge pump)
    /// panicked.
    Panic,
}

/// The reason of a latched standstill.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum StandstillReason {
    /// A tracked pose is too old (or was never received).
    TrackingStale {
        /// Which body.
        body: Body,
        /// Its age, s (infinite when never received).
        age_s: f64,
    },
    /// The desired wrench / force command from the control logic is too old.
    WrenchStale {
        /// Its age, s (infinite when never received).
        age_s: f64,
    },
    /// The real-time loop missed its deadlines.
    Overrun {
        /// Consecutive late runs.
        consecutive: u32,
        /// Lateness of the latest run, s.
        lateness_s: f64,
    },
    /// The load cell cannot be trusted.
    LoadCellFault {
        /// What is wrong.
        kind: LoadCellFaultKind,
    },
    /// The measured contact force exceeds the limit.
    ForceLimit {
        /// Measured force, N.
        force_n: f64,
        /// Limit, N.
        limit_n: f64,
    },
    /// A body left the admissible workspace.
    Workspace {
        /// Which body.
        body: Body,
        /// Offending position x, m.
        x: f64,
        /// Offending position y, m.
        y: f64,
    },
    /// The object is too far from its path.
    PathError {
        /// Distance of the object's centre of mass to the path, m.
        error_m: f64,
        /// Limit, m.
        limit_m: f64,
    },
    /// Robots left the team and those left cannot exert what the rest of the path needs.
    TooFewRobots {
        /// Robots the remaining path needs.
        need: u32,
        /// Robots left in the team.
        have: u32,
    },
    /// The whole team (every robot in Push) pushed the object at the limit of its formation's
    /// reach and it did not advance along its path for `immovable_after_s`: this team cannot
    /// move it (control::logic, `immovable_after_s`, `immovable_advance_m`).
    ObjectTooHeavy {
        /// The largest net push the object withstood at rest, N: what it needs is more.
        withstood_n: f64,
        /// What the team's robots could push together at most (their force limits summed), N.
        team_limit_n: f64,
    },
    /// The whole team (every robot heard from in Push) pushed for `pushed_s` in all without the
    /// object advancing `min_advance_m` along its path (`safety::ProgressWatch`): the last
    /// word on a team that cannot move its object for a reason no other check names (a team
    /// re-forming between formations that each exert only part of the path's wrench), so that a
    /// run ends with a standstill rather than at its time limit.
    NoProgress {
        /// Whole-team pushing since the object last advanced `min_advance_m`, s.
        pushed_s: f64,
        /// How far it advanced in that time, m (arc parameter).
        advanced_m: f64,
        /// The advance that restarts the count, m.
        min_advance_m: f64,
    },
    /// A robot that left the team stands where the object's remaining path must pass: its body,
    /// braked where it stopped, is in the way, and the team cannot push through it.
    PathObstructed {
        /// The robot in the way.
        robot: u32,
        /// Where along the path the object would reach it (fraction of the path's length).
        progress: f64,
    },
    /// The formation search over the team's robots, of the whole demanded wrench and of its
    /// parts, found no formation that exerts any of it, search after search while the back-off
    /// ran its whole ramp (`runtime::unpushable`): no formation of these robots can push the
    /// object along its path from where it stands.
    CannotPush {
        /// Robots in the team.
        have: u32,
        /// A robot that left the team and stands where a formation that could push would put a
        /// robot: without it the same search finds one (`None`: none would, the robots left
        /// are too few or too weak for the wrench).
        place_taken_by: Option<u32>,
        /// How long the searches found nothing, s.
        searched_s: f64,
    },
    /// Requested from outside.
    External(ExternalSource),
    /// The robot's real-time loop ended on a failure of its own.
    LoopFailed {
        /// What failed.
        failure: LoopFailure,
    },
}

impl StandstillReason {
    /// The kind of reason, without its values (what a robot's status carries every tick: a
    /// `Copy` word that costs no formatting).
    pub fn kind(&self) -> StandstillKind {
        match self {
            Self::TrackingStale { .. } => StandstillKind::TrackingStale,
            Self::WrenchStale { .. } => StandstillKind::WrenchStale,
            Self::Overrun { .. } => StandstillKind::Overrun,
            Self::LoadCellFault { .. } => StandstillKind::LoadCellFault,
            Self::ForceLimit { .. } => StandstillKind::ForceLimit,
            Self::Workspace { .. } => StandstillKind::Workspace,
            Self::PathError { .. } => StandstillKind::PathError,
            Self::TooFewRobots { .. } => StandstillKind::TooFewRobots,
            Self::ObjectTooHeavy { .. } => StandstillKind::ObjectTooHeavy,
            Self::NoProgress { .. } => StandstillKind::NoProgress,
            Self::PathObstructed { .. } => StandstillKind::PathObstructed,
            Self::CannotPush { .. } => StandstillKind::CannotPush,
            Self::External(_) => StandstillKind::External,
            Self::LoopFailed { .. } => StandstillKind::LoopFailed,
        }
    }

    /// The kind's name ([`StandstillKind::name`]).
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
}

impl std::fmt::Display for StandstillReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::TrackingStale { body, age_s } => {
                write!(f, "tracking of {body:?} stale ({age_s:.3} s)")
            }
            Self::WrenchStale { age_s } => write!(f, "wrench command stale ({age_s:.3} s)"),
            Self::Overrun {
                consecutive,
                lateness_s,
            } => {
                write!(
                    f,
                    "loop overrun ({consecutive} in a row, {:.3} ms late)",
                    lateness_s * 1e3
                )
            }
            Self::LoadCellFault { kind } => write!(f, "load-cell fault ({kind:?})"),
            Self::ForceLimit { force_n, limit_n } => {
                write!(f, "force {force_n:.2} N above limit {limit_n:.2} N")
            }
            Self::Workspace { body, x, y } => {
                write!(f, "{body:?} at ({x:.3}, {y:.3}) m outside the workspace")
            }
            Self::PathError { error_m, limit_m } => {
                write!(
                    f,
                    "path error {:.1} mm above limit {:.1} mm",
                    error_m * 1e3,
                    limit_m * 1e3
                )
            }
            Self::ObjectTooHeavy {
                withstood_n,
                team_limit_n,
            } => write!(
                f,
                "object too heavy for the team: it withstood {withstood_n:.2} N, the hardest the team pushed it (its robots push {team_limit_n:.1} N together at most); moving it needs more"
            ),
            Self::NoProgress {
                pushed_s,
                advanced_m,
                min_advance_m,
            } => write!(
                f,
                "{}",
                NoProgress {
                    pushed_s: *pushed_s,
                    advanced_m: *advanced_m,
                    min_advance_m: *min_advance_m,
                }
            ),
            Self::TooFewRobots { need, have } => {
                write!(f, "too few robots: need {need}, have {have}")
            }
            Self::PathObstructed { robot, progress } => write!(
                f,
                "path obstructed: lost robot {robot} stands where the object must pass ({:.0} % along the path)",
                100.0 * progress
            ),
            Self::CannotPush {
                have,
                place_taken_by,
                searched_s,
            } => {
                write!(
                    f,
                    "cannot push: no formation of the {have} robots in the team exerts any of the wrench the path demands (searched {searched_s:.1} s)"
                )?;
                match place_taken_by {
                    Some(r) => write!(
                        f,
                        ": lost robot {r} stands where the robots would have to push from"
                    ),
                    None => Ok(()),
                }
            }
            Self::External(src) => write!(f, "external standstill ({src:?})"),
            Self::LoopFailed { failure } => write!(f, "real-time loop failed ({failure:?})"),
        }
    }
}

/// The kind of a [`StandstillReason`] without its values: `Copy` and fieldless, so a robot
/// tells it in every status without allocating (the values come once, in the standstill
/// message).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StandstillKind {
    /// A tracked pose is too old.
    TrackingStale,
    /// The desired wrench is too old.
    WrenchStale,
    /// The real-time loop missed its deadlines.
    Overrun,
    /// The load cell cannot be trusted.
    LoadCellFault,
    /// The contact force exceeds the limit.
    ForceLimit,
    /// A body left the workspace.
    Workspace,
    /// The object is too far from its path.
    PathError,
    /// Too few robots are left for the path.
    TooFewRobots,
    /// The team cannot move the object.
    ObjectTooHeavy,
    /// The team pushed without the object advancing.
    NoProgress,
    /// A lost robot stands in the object's way.
    PathObstructed,
    /// No formation of the team can push.
    CannotPush,
    /// Requested from outside.
    External,
    /// The real-time loop failed.
    LoopFailed,
}

impl StandstillKind {
    /// Every kind, in code order.
    pub const ALL: [StandstillKind; 14] = [
        StandstillKind::TrackingStale,
        StandstillKind::WrenchStale,
        StandstillKind::Overrun,
        StandstillKind::LoadCellFault,
        StandstillKind::ForceLimit,
        StandstillKind::Workspace,
        StandstillKind::PathError,
        StandstillKind::TooFewRobots,
        StandstillKind::ObjectTooHeavy,
        StandstillKind::NoProgress,
        StandstillKind::PathObstructed,
        StandstillKind::CannotPush,
        StandstillKind::External,
        StandstillKind::LoopFailed,
    ];

    /// The kind's name, as the variant is spelled (stable: the robot status's wire format).
    pub fn name(self) -> &'static str {
        match self {
            StandstillKind::TrackingStale => "TrackingStale",
            StandstillKind::WrenchStale => "WrenchStale",
            StandstillKind::Overrun => "Overrun",
            StandstillKind::LoadCellFault => "LoadCellFault",
            StandstillKind::ForceLimit => "ForceLimit",
            StandstillKind::Workspace => "Workspace",
            StandstillKind::PathError => "PathError",
            StandstillKind::TooFewRobots => "TooFewRobots",
            StandstillKind::ObjectTooHeavy => "ObjectTooHeavy",
            StandstillKind::NoProgress => "NoProgress",
            StandstillKind::PathObstructed => "PathObstructed",
            StandstillKind::CannotPush => "CannotPush",
            StandstillKind::External => "External",
            StandstillKind::LoopFailed => "LoopFailed",
        }
    }

    /// Inverse of [`StandstillKind::name`]; `None` for a name no kind has.
    pub fn from_name(name: &str) -> Option<StandstillKind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Small integer for the wire (stable: the standstill message's format).
    pub fn code(self) -> u8 {
        match self {
            StandstillKind::TrackingStale => 0,
            StandstillKind::WrenchStale => 1,
            StandstillKind::Overrun => 2,
            StandstillKind::LoadCellFault => 3,
            StandstillKind::ForceLimit => 4,
            StandstillKind::Workspace => 5,
            StandstillKind::PathError => 6,
            StandstillKind::TooFewRobots => 7,
            StandstillKind::ObjectTooHeavy => 8,
            StandstillKind::NoProgress => 9,
            StandstillKind::PathObstructed => 10,
            StandstillKind::CannotPush => 11,
            StandstillKind::External => 12,
            StandstillKind::LoopFailed => 13,
        }
    }

    /// Inverse of [`StandstillKind::code`]; `None` for a code no kind has.
    pub fn from_code(c: u8) -> Option<StandstillKind> {
        Some(match c {
            0 => StandstillKind::TrackingStale,
            1 => StandstillKind::WrenchStale,
            2 => StandstillKind::Overrun,
            3 => StandstillKind::LoadCellFault,
            4 => StandstillKind::ForceLimit,
            5 => StandstillKind::Workspace,
            6 => StandstillKind::PathError,
            7 => StandstillKind::TooFewRobots,
            8 => StandstillKind::ObjectTooHeavy,
            9 => StandstillKind::NoProgress,
            10 => StandstillKind::PathObstructed,
            11 => StandstillKind::CannotPush,
            12 => StandstillKind::External,
            13 => StandstillKind::LoopFailed,
            _ => return None,
        })
    }
}

impl std::fmt::Display for StandstillKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What the team-level progress watch (`safety::ProgressWatch`) reports when it trips; its
/// words are also those of [`StandstillReason::NoProgress`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error(
    "no progress: the whole team pushed for {pushed_s:.1} s and the object advanced {advanced_m:.3} m along its path (less than {min_advance_m:.3} m)"
)]
pub struct NoProgress {
    /// Time the whole team pushed since the progress last grew by `min_advance_m`, s.
    pub pushed_s: f64,
    /// How far the object advanced in that time, m of arc parameter.
    pub advanced_m: f64,
    /// The advance that would have restarted the count, m.
    pub min_advance_m: f64,
}

impl From<NoProgress> for StandstillReason {
    fn from(n: NoProgress) -> Self {
        Self::NoProgress {
            pushed_s: n.pushed_s,
            advanced_m: n.advanced_m,
            min_advance_m: n.min_advance_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_codes_and_names_round_trip() {
        for (i, k) in StandstillKind::ALL.into_iter().enumerate() {
            assert_eq!(usize::from(k.code()), i);
            assert_eq!(StandstillKind::from_code(k.code()), Some(k));
            assert_eq!(StandstillKind::from_name(k.name()), Some(k));
        }
        assert_eq!(
            StandstillKind::from_code(StandstillKind::ALL.len() as u8),
            None
        );
        assert_eq!(StandstillKind::from_name("watchdog"), None);
        assert_eq!(StandstillKind::from_name(""), None);
    }

    #[test]
    fn a_reason_names_its_kind_and_no_progress_reads_as_the_watch_does() {
        let n = NoProgress {
            pushed_s: 60.0,
            advanced_m: 0.004,
            min_advance_m: 0.01,
        };
        let r = StandstillReason::NoProgress {
            pushed_s: n.pushed_s,
            advanced_m: n.advanced_m,
            min_advance_m: n.min_advance_m,
        };
        assert_eq!(r.kind(), StandstillKind::NoProgress);
        assert_eq!(r.name(), "NoProgress");
        assert_eq!(r.to_string(), n.to_string());
        let e = StandstillReason::External(ExternalSource::Peer { robot: 3 });
        assert_eq!(e.kind(), StandstillKind::External);
    }
}
