//! What an organizer notes about the team's set-up as it goes (the run log's `setup` events, the
//! organizer process's log): a typed note, worded in its `Display`, so that a runner asks what
//! happened by the variant, never by the words.

use serde::{Deserialize, Serialize};
use std::fmt;

/// One note about the team's set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "note", rename_all = "snake_case")]
pub enum SetupNote {
    /// The team plan for the adopted formation was made.
    Planned {
        /// The robots' priority order.
        order: Vec<usize>,
        /// Which of the orders tried it is.
        order_index: usize,
        /// When the last robot arrives, s after the plan's time zero.
        last_arrival_s: f64,
    },
    /// No priority order plans the whole team at once: this robot waits where it stands until
    /// the others have arrived.
    HeldBack {
        /// The robot that waits.
        robot: usize,
    },
    /// No team plan for the adopted formation (the team cannot be set up as it stands).
    NoTeamPlan {
        /// Why.
        why: NoTeamPlan,
    },
    /// No tracking frame yet to plan the team with.
    NoTrackingYet,
    /// The plug-in's best formation can never be set up (robots that do not fit at `d_min`, a
    /// wrench out of reach); said once per cause. A run that gets no further ends with it.
    Unusable {
        /// The plug-in's name.
        organizer: String,
        /// What is wrong with its best formation, in the check's words.
        why: String,
    },
    /// The plug-in's formation would put two robots' bodies into each other.
    Overlapping {
        /// The formation's places on the outline.
        positions: Vec<f64>,
        /// The two slots.
        slots: [usize; 2],
        /// How far apart their centres would be, m.
        distance_m: f64,
    },
    /// Robots have not got on since this long into the plan: the team is re-planned.
    Stuck {
        /// The robots.
        robots: Vec<usize>,
        /// Since when, s into the plan.
        since_s: f64,
    },
    /// A robot is not tracked: the team is re-planned once it is.
    Untracked {
        /// The robot.
        robot: usize,
    },
}

/// Why there is no team plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "why", rename_all = "snake_case")]
pub enum NoTeamPlan {
    /// The team planner found none (its own words).
    Planner {
        /// The planner's error.
        error: String,
    },
    /// The adopted formation does not describe every member.
    Incomplete,
    /// The adopted formation has no time zero on this node's clock.
    NoTimeZero {
        /// Its time zero on the world's clock, if it has one.
        time_zero: Option<f64>,
    },
    /// A robot cannot take its trajectory of the plan.
    Trajectory {
        /// The robot.
        robot: usize,
        /// Why (the hand-over's words).
        error: String,
    },
}

impl SetupNote {
    /// Whether the note says the team cannot be set up as it stands: no team plan (or none
    /// yet, for want of a tracking frame), or no formation of the plug-in that can be set up (a
    /// run that ends setting up ends for it).
    pub fn is_failure(&self) -> bool {
        matches!(
            self,
            SetupNote::NoTeamPlan { .. } | SetupNote::NoTrackingYet | SetupNote::Unusable { .. }
        )
    }
}

impl fmt::Display for SetupNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("set-up: ")?;
        match self {
            SetupNote::Planned {
                order,
                order_index,
                last_arrival_s,
            } => write!(
                f,
                "team plan with priority order {order:?} (order {order_index}), last arrival at \
                 {last_arrival_s:.1} s"
            ),
            SetupNote::HeldBack { robot } => write!(
                f,
                "no priority order plans the team at once: robot {robot} waits where it stands \
                 until the others have arrived"
            ),
            SetupNote::NoTeamPlan { why } => write!(f, "no team plan: {why}"),
            SetupNote::NoTrackingYet => {
                f.write_str("no team plan yet: no tracking frame to plan the team with")
            }
            SetupNote::Unusable { organizer, why } => write!(
                f,
                "no formation that can be set up: the {organizer} organizer's best {why}"
            ),
            SetupNote::Overlapping {
                positions,
                slots: [a, b],
                distance_m,
            } => write!(
                f,
                "the plug-in's formation w = {positions:?} can never be set up: the robots at \
                 slots {a} and {b} would stand {distance_m:.3} m apart, closer than two radii"
            ),
            SetupNote::Stuck { robots, since_s } => write!(
                f,
                "robots {robots:?} have not got on since {since_s:.1} s into the plan: re-planning"
            ),
            SetupNote::Untracked { robot } => write!(
                f,
                "robot {robot} is not tracked: the team is re-planned once it is"
            ),
        }
    }
}

impl fmt::Display for NoTeamPlan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoTeamPlan::Planner { error } => f.write_str(error),
            NoTeamPlan::Incomplete => {
                f.write_str("the adopted formation does not describe every member")
            }
            NoTeamPlan::NoTimeZero { time_zero } => write!(
                f,
                "the adopted formation has no time zero on this node's clock ({time_zero:?} on \
                 the world's)"
            ),
            NoTeamPlan::Trajectory { robot, error } => {
                write!(f, "robot {robot} cannot take its trajectory ({error})")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The words runners and readers of older logs know, from the fields.
    #[test]
    fn notes_read_as_before_and_failures_are_told_by_the_variant() {
        let cases = [
            (
                SetupNote::Planned {
                    order: vec![2, 0, 1],
                    order_index: 1,
                    last_arrival_s: 7.25,
                },
                "set-up: team plan with priority order [2, 0, 1] (order 1), last arrival at 7.2 s",
                false,
            ),
            (
                SetupNote::NoTeamPlan {
                    why: NoTeamPlan::Planner {
                        error: "boxed in".into(),
                    },
                },
                "set-up: no team plan: boxed in",
                true,
            ),
            (
                SetupNote::Unusable {
                    organizer: "force".into(),
                    why: "formation: 3 robots do not fit".into(),
                },
                "set-up: no formation that can be set up: the force organizer's best formation: 3 robots do not fit",
                true,
            ),
            (
                SetupNote::NoTrackingYet,
                "set-up: no team plan yet: no tracking frame to plan the team with",
                true,
            ),
            (
                SetupNote::Overlapping {
                    positions: vec![0.5, 0.5],
                    slots: [0, 1],
                    distance_m: 0.0,
                },
                "set-up: the plug-in's formation w = [0.5, 0.5] can never be set up: the robots at slots 0 and 1 would stand 0.000 m apart, closer than two radii",
                false,
            ),
        ];
        for (note, words, failure) in cases {
            assert_eq!(note.to_string(), words);
            assert_eq!(note.is_failure(), failure, "{words}");
            let json = serde_json::to_string(&note).unwrap();
            assert_eq!(serde_json::from_str::<SetupNote>(&json).unwrap(), note);
        }
    }
}
