//! How a team sets up once it has adopted a formation: the whole team on one plan in space and
//! time ([`crate::team_plan`]) watched for progress ([`crate::progress_watch`]).
//! (Until 2026-12-18 `planner = "lone"` gave every robot a path of its own, held together by
//! give-way and stall rules in the robots; docs/design-notes.md says why it went.)

use crate::progress_watch::ProgressWatchError;
use crate::team_plan::{TeamPlanConfig, TeamPlanError};
use serde::{Deserialize, Serialize};

/// The `[setup]` settings of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SetupConfig {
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
        let c: SetupConfig = toml::from_str("stuck_window = 4.0\n").unwrap();
        assert_eq!(c.stuck_window, 4.0);
        // The lone planner is gone: a file that asks for it is refused, not silently re-read.
        assert!(toml::from_str::<SetupConfig>("planner = \"lone\"").is_err());
    }
}
