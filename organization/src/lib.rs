#![warn(missing_docs)]
//! Organization plug-in: where the robots stand and how they get there.
//!
//! - [`organizer`]: the `Organizer` trait (object-safe plug-in interface) and its data.
//! - [`registry`]: every organizer by name, its builder and its section of `[organization]`.
//! - [`force_based`]: the default organizer, problem (3) solved by [`alpso`].
//! - [`geometric`]: a baseline without force reasoning.
//! - [`problem`]: evaluation of a formation (cost, zonotope margin, free distances).
//! - [`robots_needed`]: the least number of robots for a path's wrenches.
//! - [`assignment`]: exact minimum-cost assignment (Hungarian method).
//! - [`negotiation`]: per-robot state machine agreeing on one formation and one assignment.
//! - [`navigation`]: A* on an occupancy grid to the pre-contact poses.
//! - [`grid`]: the occupancy grid and obstacles navigation and [`escape`] plan on.
//! - [`escape`]: leaving a start inside an obstacle's grown margin along increasing clearance.
//! - [`team_plan`]: the whole team's set-up in space and time (prioritized planning).
//! - [`trajectory`]: time-parameterised paths, sampled and compared in time.
//! - [`progress_watch`]: tells when no robot of a team plan makes progress (re-plan or report).
//!
//! Layering: depends on `geometry` and `comms` (the lower layer); see docs/organization.md.

pub mod alpso;
pub mod assignment;
pub mod escape;
pub mod grid;
pub mod navigation;
pub mod negotiation;
pub mod organizer;
pub mod problem;
pub mod progress_watch;
pub mod registry;
pub mod robots_needed;
pub mod setup;
pub mod team_plan;
pub mod team_plan_memo;
pub mod trajectory;

// The organizers: a new one is its file and one line here (`module => Type`), which declares
// the module and registers the type (the first is the default).
registry::organizers! {
    force_based => ForceBasedOrganizer,
    geometric => GeometricOrganizer,
}

pub use force_based::{ForceBasedConfig, ForceBasedOrganizer, synthesize, synthesize_around};
pub use geometric::GeometricOrganizer;
pub use organizer::{
    Decision, KnownRobot, Organizer, OrganizerError, OrganizerInput, Proposal, adopt_best,
};
pub use problem::{Evaluation, FormationEvaluator, FormationParams};
pub use progress_watch::{Progress, ProgressWatch};
pub use registry::{OrganizationConfig, Registered, Registration};
pub use robots_needed::{
    FormationSegment, RobotsNeeded, RobotsNeededError, RobotsNeededInput, robots_needed,
};
pub use setup::SetupConfig;
pub use team_plan::{TeamMember, TeamPlan, TeamPlanConfig, TeamPlanError, plan_team};
pub use team_plan_memo::TeamPlanMemo;
pub use trajectory::Trajectory;
