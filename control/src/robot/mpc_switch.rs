//! The switch between the approach MPC and the controller's own navigation law (paper §4): in
//! Navigate the controller drives with the approach task's latest command while it is fresh
//! (computed for the current path, at most two MPC steps old, finite) and with its own law
//! otherwise; within the pre-contact neighbourhood the mode machine switches to Approach, and the
//! cautious approach runs until contact. What happened is reported as [`ApproachEvent`]s and
//! counted in [`MpcUsage`].

use crate::approach::PublishedCommand;
use geometry::Vec2;
use hal::Time;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A command is fresh for this many MPC steps after its snapshot.
pub const FRESH_STEPS: f64 = 2.0;

/// After the MPC was dropped on an approach (its command stale, refused or for another path),
/// it drives again only once this many consecutive fresh commands have arrived: one late
/// solve does not flip the robot between the two laws every tick.
pub const REENGAGE_COMMANDS: u32 = 3;

/// A change in what drives the robot towards its pre-contact pose (the run log keeps it:
/// `runlog::EventKind::Approach`; its words are its `Display`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "change", rename_all = "snake_case")]
pub enum ApproachEvent {
    /// The MPC's commands drive the robot (first fresh command after none or a stale one).
    MpcEngaged,
    /// The MPC drove, and its latest command is no longer usable: the controller's own law
    /// drives until a fresh one arrives.
    MpcStale {
        /// Why the command is not used.
        reason: Unusable,
    },
    /// Within the pre-contact neighbourhood: the MPC is off, the cautious approach runs.
    SwitchedToCautious {
        /// Distance to the pre-contact pose at the switch, m.
        distance: f64,
        /// Heading error against the contact frame at the switch, rad.
        heading: f64,
        /// Path length the MPC drove without a break up to the switch, m (commanded speed
        /// integrated over the ticks it drove; 0 if the fallback law drove the last tick).
        mpc_distance: f64,
        /// Time the MPC drove without a break up to the switch, s.
        mpc_time: f64,
        /// Path length driven in this Navigate in all, by either law, m: what the MPC's
        /// stretch is measured against.
        navigated: f64,
    },
}

/// Why the approach task's latest command is not used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "why", rename_all = "snake_case")]
pub enum Unusable {
    /// No task is linked, or it has published nothing yet.
    Missing,
    /// It was computed for another path (before a new assignment or re-plan).
    OtherPath,
    /// Older than [`FRESH_STEPS`] MPC steps, s.
    Stale {
        /// Its age, s.
        age_s: f64,
    },
    /// A number in it is NaN or infinite.
    NonFinite,
    /// The robot is still on the grid path, farther from the pre-contact pose than
    /// `approach.handover_distance`: the path follower holds the corridor the planner checked,
    /// and the MPC takes over for the last stretch (paper §4).
    OnGridPath,
    /// Fresh again after the MPC was dropped, but fewer than [`REENGAGE_COMMANDS`] fresh
    /// commands in a row so far.
    Settling {
        /// Fresh commands in a row.
        streak: u32,
    },
}

impl fmt::Display for Unusable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unusable::Missing => f.write_str("it has sent no command"),
            Unusable::OtherPath => f.write_str("its command is for another path"),
            Unusable::Stale { age_s } => write!(f, "its command is {age_s:.2} s old"),
            Unusable::NonFinite => f.write_str("its command holds a non-finite number"),
            Unusable::OnGridPath => f.write_str("the robot is still on the grid path"),
            Unusable::Settling { streak } => {
                write!(
                    f,
                    "only {streak} fresh commands in a row since it was dropped"
                )
            }
        }
    }
}

impl fmt::Display for ApproachEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ApproachEvent::MpcEngaged => f.write_str("the approach MPC drives"),
            ApproachEvent::MpcStale { reason } => {
                write!(f, "the robot's own path follower drives: {reason}")
            }
            ApproachEvent::SwitchedToCautious {
                distance,
                heading,
                mpc_distance,
                mpc_time,
                navigated,
            } => write!(
                f,
                "cautious approach from {:.1} cm and {:.1}° off the pre-contact pose; the MPC \
                 drove the last {:.1} cm in {mpc_time:.2} s of {:.1} cm navigated",
                distance * 100.0,
                heading.to_degrees(),
                mpc_distance * 100.0,
                navigated * 100.0
            ),
        }
    }
}

/// How the robot was driven in Navigate so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MpcUsage {
    /// The MPC drives this tick.
    pub driving: bool,
    /// Navigate ticks driven by the MPC.
    pub mpc_ticks: u64,
    /// Navigate ticks driven by the fallback law (no fresh MPC command).
    pub fallback_ticks: u64,
    /// Path length driven by the MPC in all, m (commanded speed × tick).
    pub mpc_distance_m: f64,
    /// Path length the MPC has driven without a break up to now, m (0 while the fallback
    /// drives).
    pub stretch_m: f64,
    /// Time the MPC has driven without a break up to now, s.
    pub stretch_s: f64,
    /// Path length driven on the current path so far, by either law, m.
    pub navigated_m: f64,
}

/// The velocity (world) and angular velocity to command `now` from `command`, if it is usable
/// for the path of `generation`.
pub fn usable_command(
    command: Option<PublishedCommand>,
    generation: u64,
    now: Time,
) -> Result<(Vec2, f64), Unusable> {
    let c = command.ok_or(Unusable::Missing)?;
    if c.generation != generation {
        return Err(Unusable::OtherPath);
    }
    if !c.is_finite() {
        return Err(Unusable::NonFinite);
    }
    let age_s = now.secs_since(c.stamp);
    // NaN-proof: only a finite age within the limit is fresh.
    let fresh = age_s.is_finite() && age_s <= FRESH_STEPS * c.dt;
    if !fresh {
        return Err(Unusable::Stale { age_s });
    }
    Ok(c.at(age_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command() -> PublishedCommand {
        PublishedCommand {
            stamp: Time::from_millis(1000),
            generation: 3,
            dt: 0.1,
            start_velocity_w: Vec2::new(0.1, 0.0),
            start_omega: 0.0,
            velocity_w: Vec2::new(0.15, 0.0),
            omega: 0.1,
        }
    }

    #[test]
    fn fresh_for_two_steps_then_stale() {
        let c = Some(command());
        let (v, w) = usable_command(c, 3, Time::from_millis(1050)).unwrap();
        assert!((v.x - 0.125).abs() < 1e-12 && (w - 0.05).abs() < 1e-12);
        assert_eq!(
            usable_command(c, 3, Time::from_millis(1200)).unwrap(),
            (Vec2::new(0.15, 0.0), 0.1)
        );
        assert!(matches!(
            usable_command(c, 3, Time::from_millis(1201)),
            Err(Unusable::Stale { .. })
        ));
    }

    #[test]
    fn other_path_missing_and_nan_are_refused() {
        assert_eq!(
            usable_command(Some(command()), 4, Time::from_millis(1000)),
            Err(Unusable::OtherPath)
        );
        assert_eq!(
            usable_command(None, 3, Time::from_millis(1000)),
            Err(Unusable::Missing)
        );
        let mut c = command();
        c.velocity_w.y = f64::NAN;
        assert_eq!(
            usable_command(Some(c), 3, Time::from_millis(1000)),
            Err(Unusable::NonFinite)
        );
        let mut c = command();
        c.dt = f64::NAN;
        assert_eq!(
            usable_command(Some(c), 3, Time::from_millis(1000)),
            Err(Unusable::NonFinite)
        );
    }
}
