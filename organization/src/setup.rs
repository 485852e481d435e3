//! How a team sets up once it has adopted a formation: every robot on a path of its own (the
//! older way, held together by give-way and stall rules in the robots), or the whole team on one
//! plan in space and time ([`crate::team_plan`]) watched for progress ([`crate::progress_watch`]).

use crate::progress_watch::ProgressWatchError;
use crate::team_plan::{TeamPlanConfig, TeamPlanError};
use serde::{Deserialize, Serialize};

/// Who plans the robots' ways to their pre-contact places.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SetupPlanner {
    /// Every organizer plans its robot's path alone, on a snapshot of the others.
    Lone,
    /// Every organizer computes the same team plan from the adopted formation and hands its
    /// robot its own timed trajectory.
    #[default]
    Team,
}

/// The `[setup]` settings of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SetupConfig {
    /// Who plans.
    pub planner: SetupPlanner,
    /// The team planner's settings.
    pub team_plan: TeamPlanConfig,
    /// A team plan is stuck when no robot still on its way has advanced `stuck_min_advance`
    /// along its trajectory for this long although asked to, s; then it is re-planned with the
    /// next priority order.
    pub stuck_window: f64,
    /// See `stuck_window`, m.
    pub stuck_min_advance: f64,
    /// A robot this close to its trajectory's end has arrived, m.
    pub arrived_within: f64,
}

impl Default for SetupConfig {
    fn default() -> Self {
        Self {
            planner: SetupPlanner::default(),
            team_plan: TeamPlanConfig::default(),
            stuck_window: 3.0,
            stuck_min_advance: 0.02,
            arrived_within: 0.05,
        }
    }
}

impl SetupConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), SetupConfigError> {
        self.team_plan.validate()?;
        for (field, value) in [
            ("stuck_window", self.stuck_window),
            ("stuck_min_advance", self.stuck_min_advance),
            ("arrived_within", self.arrived_within),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SetupConfigError::Watch(ProgressWatchError { field, value }));
            }
        }
        Ok(())
    }
}

/// A `[setup]` setting is out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupConfigError {
    /// In `team_plan`.
    #[error("setup.team_plan: {0}")]
    TeamPlan(#[from] TeamPlanError),
    /// In the progress watch's settings.
    #[error("setup: {0}")]
    Watch(ProgressWatchError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert_eq!(SetupConfig::default().validate(), Ok(()));
        let bad = SetupConfig {
            stuck_window: 0.0,
            ..Default::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("stuck_window"), "{e}");
        let toml_text = "planner = \"lone\"\nstuck_window = 4.0\n";
        let c: SetupConfig = toml::from_str(toml_text).unwrap();
        assert_eq!((c.planner, c.stuck_window), (SetupPlanner::Lone, 4.0));
        assert!(toml::from_str::<SetupConfig>("planer = \"team\"").is_err());
    }
}
