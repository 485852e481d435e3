//! The organization plug-in interface: given the object, the wrenches it must receive and the
//! robots, propose where the robots should stand — or keep the current formation.
//!
//! The robot runtime holds a `Box<dyn Organizer>`; [`crate::force_based::ForceBasedOrganizer`] is
//! the default and [`crate::geometric::GeometricOrganizer`] the baseline. docs/organization.md
//! shows how to write another one.

use comms::{Mode, RobotId};
use geometry::{FeasibleSet, Pose2, Vec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One robot as the organizer sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KnownRobot {
    /// The robot's id.
    pub id: RobotId,
    /// Pose in the world frame W (m, rad).
    pub pose_w: Pose2,
    /// What it is doing.
    pub mode: Mode,
}

/// Everything an organizer may use for one decision. Wrenches are `[f_x, f_y, τ]` in the object
/// frame S (N, N, N·m).
#[derive(Debug, Clone, Copy)]
pub struct OrganizerInput<'a> {
    /// The object's feasible contact set (holds its polygon in S and the robot geometry).
    pub set: &'a FeasibleSet,
    /// Object pose in W.
    pub object_pose_w: Pose2,
    /// Current desired wrench.
    pub f_d: Vec3,
    /// Wrenches the path will need next (may be empty).
    pub lookahead: &'a [Vec3],
    /// The robots; the formation has one slot per robot.
    pub robots: &'a [KnownRobot],
    /// Current formation (`w_i ∈ I_e` per slot), if there is one.
    pub current: Option<&'a [f64]>,
    /// Centres (object frame S) of robots outside the team standing by the object (robots that
    /// left the team): no slot may be closer to them than to a teammate (3c). Plug-ins that do
    /// not search places may ignore it.
    pub occupied: &'a [geometry::Vec2],
}

/// A proposed formation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    /// `w_i ∈ I_e` per robot slot, m of arc length (wrapped into `[0, total_length)`).
    pub positions: Vec<f64>,
    /// Cost (3a), lower is better (dimensionless).
    pub cost: f64,
    /// Whether (3b) holds for every wrench considered and (3c) for every pair.
    pub feasible: bool,
    /// Smallest zonotope margin over the wrenches considered (wrench units; ≥ 0 ⇔ reachable).
    pub margin: f64,
}

/// An organizer's answer.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// The current formation stays.
    Keep,
    /// Move to this formation.
    Propose(Proposal),
}

/// Why an organizer could not decide.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OrganizerError {
    /// No robots to place.
    #[error("no robots to organize")]
    NoRobots,
    /// More robots than the zonotope supports.
    #[error("{0} robots given, at most {max} supported", max = geometry::MAX_GENERATORS)]
    TooManyRobots(usize),
    /// The current formation has a different number of slots than there are robots.
    #[error("current formation has {slots} slots but there are {robots} robots")]
    SlotMismatch {
        /// Slots in the current formation.
        slots: usize,
        /// Robots.
        robots: usize,
    },
    /// A wrench has a non-finite component.
    #[error("wrench {index} ({which}) is not finite: {value:?}")]
    BadWrench {
        /// Index (0 for f_d, k+1 for lookahead k).
        index: usize,
        /// "f_d" or "lookahead".
        which: &'static str,
        /// The wrench.
        value: [f64; 3],
    },
    /// A configuration parameter is out of range.
    #[error("organizer parameter `{field}` = {value} is invalid ({expected})")]
    BadParameter {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The solver configuration is invalid.
    #[error("invalid solver configuration: {0}")]
    Solver(#[from] crate::alpso::AlpsoError),
}

/// The plug-in interface. Object-safe: the runtime holds a `Box<dyn Organizer>`.
///
/// ```
/// use organization::organizer::validate_input;
/// use organization::{Decision, FormationEvaluator, FormationParams, Organizer, OrganizerError,
///                    OrganizerInput, Proposal};
///
/// /// Puts all robots evenly around I_e, whatever the wrench.
/// struct EvenlySpaced;
///
/// impl Organizer for EvenlySpaced {
///     fn name(&self) -> &str { "evenly-spaced" }
///     fn organize(&mut self, input: &OrganizerInput<'_>) -> Result<Decision, OrganizerError> {
///         validate_input(input)?;
///         if input.current.is_some() {
///             return Ok(Decision::Keep);
///         }
///         let n = input.robots.len();
///         let l = input.set.total_length();
///         let positions: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) * l / n as f64).collect();
///         let mut ev = FormationEvaluator::new(input.set, FormationParams::default())
///             ?;
///         let e = ev.evaluate(&positions, input.f_d, input.lookahead);
///         Ok(Decision::Propose(Proposal { positions, cost: e.cost, feasible: e.feasible,
///                                         margin: e.margin }))
///     }
/// }
/// let organizer: Box<dyn Organizer> = Box::new(EvenlySpaced);
/// assert_eq!(organizer.name(), "evenly-spaced");
/// ```
pub trait Organizer: Send {
    /// Short name for logs and reports ("force", "geometric", …).
    fn name(&self) -> &str;
    /// Decides on a formation for the situation in `input`.
    fn organize(&mut self, input: &OrganizerInput<'_>) -> Result<Decision, OrganizerError>;
}

/// Checks the parts of an input every organizer relies on.
pub fn validate_input(input: &OrganizerInput<'_>) -> Result<(), OrganizerError> {
    let n = input.robots.len();
    if n == 0 {
        return Err(OrganizerError::NoRobots);
    }
    if n > geometry::MAX_GENERATORS {
        return Err(OrganizerError::TooManyRobots(n));
    }
    if let Some(cur) = input.current
        && cur.len() != n
    {
        return Err(OrganizerError::SlotMismatch {
            slots: cur.len(),
            robots: n,
        });
    }
    let all = std::iter::once(("f_d", input.f_d))
        .chain(input.lookahead.iter().map(|w| ("lookahead", *w)));
    for (index, (which, w)) in all.enumerate() {
        if !(w.x.is_finite() && w.y.is_finite() && w.z.is_finite()) {
            return Err(OrganizerError::BadWrench {
                index,
                which,
                value: [w.x, w.y, w.z],
            });
        }
    }
    Ok(())
}

/// The distributed adoption rule: the feasible proposal with the lowest cost wins, ties (costs
/// within 1e-12) go to the lowest robot id. `None` when no proposal is feasible.
pub fn adopt_best(proposals: &[(RobotId, Proposal)]) -> Option<&(RobotId, Proposal)> {
    proposals
        .iter()
        .filter(|(_, p)| p.feasible && p.cost.is_finite())
        .min_by(|(ia, a), (ib, b)| {
            if (a.cost - b.cost).abs() <= 1e-12 {
                ia.cmp(ib)
            } else {
                a.cost.total_cmp(&b.cost)
            }
        })
}
