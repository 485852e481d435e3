//! Safety limits.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A safety limit is out of its admissible range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{config}.{field} = {value}: must be {expected}")]
pub struct SafetyConfigError {
    /// Which config struct.
    pub config: &'static str,
    /// Which field.
    pub field: &'static str,
    /// The offending value.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

fn check(
    ok: bool,
    config: &'static str,
    field: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<(), SafetyConfigError> {
    if ok {
        Ok(())
    } else {
        Err(SafetyConfigError {
            config,
            field,
            value,
            expected,
        })
    }
}

/// The stuck-load-cell threshold a scenario's robots use unless their `[robot.safety]` sets one,
/// s: 50 identical conversions at 100 Hz. A live cell with the simulator's default noise
/// (0.02 N) repeats a reading about once in 10¹⁴ conversions, twice in a row never.
pub const LOAD_CELL_STUCK_AFTER_S: f64 = 0.5;

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// The admissible workspace: an axis-aligned rectangle in the world frame (the lab: 4 m × 3 m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkspaceConfig {
    /// Lower x bound, m.
    pub x_min_m: f64,
    /// Lower y bound, m.
    pub y_min_m: f64,
    /// Upper x bound, m.
    pub x_max_m: f64,
    /// Upper y bound, m.
    pub y_max_m: f64,
    /// Distance every checked point must keep from the boundary, m (beyond a robot's radius).
    pub margin_m: f64,
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        Self {
            x_min_m: 0.0,
            y_min_m: 0.0,
            x_max_m: 4.0,
            y_max_m: 3.0,
            margin_m: 0.05,
        }
    }
}

impl WorkspaceConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        const C: &str = "WorkspaceConfig";
        let fin = |x: f64| x.is_finite();
        check(fin(self.x_min_m), C, "x_min_m", self.x_min_m, "finite")?;
        check(fin(self.y_min_m), C, "y_min_m", self.y_min_m, "finite")?;
        check(
            fin(self.margin_m) && self.margin_m >= 0.0,
            C,
            "margin_m",
            self.margin_m,
            "finite and ≥ 0 m",
        )?;
        check(
            fin(self.x_max_m) && self.x_max_m - self.x_min_m > 2.0 * self.margin_m,
            C,
            "x_max_m",
            self.x_max_m,
            "finite and > x_min_m + 2·margin_m",
        )?;
        check(
            fin(self.y_max_m) && self.y_max_m - self.y_min_m > 2.0 * self.margin_m,
            C,
            "y_max_m",
            self.y_max_m,
            "finite and > y_min_m + 2·margin_m",
        )
    }
}

/// All limits the safety monitor enforces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// Largest age of the robot's and the object's tracked pose, s. The robot already holds
    /// still once its tracking is `modes.tracking_hold_s` (0.15 s) old; this limit latches the
    /// standstill for a dropout too long to wait out (1 s: 50 lost frames at 50 Hz).
    pub tracking_max_age_s: f64,
    /// Largest age of the wrench / force command from the 10 Hz logic, s.
    pub wrench_max_age_s: f64,
    /// Largest age of the newest usable load-cell sample, s.
    pub load_cell_max_age_s: f64,
    /// Consecutive rejected load-cell samples that count as a fault, count.
    pub load_cell_max_rejections: u32,
    /// Longest time the load cell may repeat one reading exactly (over samples with advancing
    /// stamps) before it counts as stuck, s. A live strain-gauge ADC always shows noise. `None`
    /// (this struct's default) does not watch it: test rigs feed exact, repeated forces. A
    /// scenario's robots watch it with [`LOAD_CELL_STUCK_AFTER_S`] unless `[robot.safety]` sets
    /// another value (docs/faults.md).
    pub load_cell_stuck_after_s: Option<f64>,
    /// Consecutive late runs of the real-time loop that trip the standstill, count.
    pub max_consecutive_overruns: u32,
    /// Lateness of a single run that trips the standstill on its own, s.
    pub max_lateness_s: f64,
    /// Largest admissible measured contact force, N (f̄ = 5 N plus a margin).
    pub force_limit_n: f64,
    /// Largest admissible distance of the object's centre of mass to its path, m. Not read from
    /// a `[robot.safety]` table: a scenario has one path-error limit, its top-level
    /// `path_error_limit`, which the scenario copies here (see docs/safety.md).
    #[serde(skip)]
    pub path_error_limit_m: f64,
    /// Robot radius used for the workspace check, m.
    pub robot_radius_m: f64,
    /// The admissible workspace.
    pub workspace: WorkspaceConfig,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            tracking_max_age_s: 1.0,
            wrench_max_age_s: 0.5,
            load_cell_max_age_s: 0.05,
            load_cell_max_rejections: 5,
            load_cell_stuck_after_s: None,
            max_consecutive_overruns: 3,
            max_lateness_s: 0.05,
            force_limit_n: 8.0,
            path_error_limit_m: 0.15,
            robot_radius_m: 0.135,
            workspace: WorkspaceConfig::default(),
        }
    }
}

impl SafetyConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        const C: &str = "SafetyConfig";
        check(
            positive(self.tracking_max_age_s),
            C,
            "tracking_max_age_s",
            self.tracking_max_age_s,
            "finite and > 0 s",
        )?;
        check(
            positive(self.wrench_max_age_s),
            C,
            "wrench_max_age_s",
            self.wrench_max_age_s,
            "finite and > 0 s",
        )?;
        check(
            positive(self.load_cell_max_age_s),
            C,
            "load_cell_max_age_s",
            self.load_cell_max_age_s,
            "finite and > 0 s",
        )?;
        check(
            self.load_cell_max_rejections >= 1,
            C,
            "load_cell_max_rejections",
            self.load_cell_max_rejections as f64,
            "≥ 1",
        )?;
        if let Some(t) = self.load_cell_stuck_after_s {
            check(
                positive(t),
                C,
                "load_cell_stuck_after_s",
                t,
                "finite and > 0 s",
            )?;
        }
        check(
            self.max_consecutive_overruns >= 1,
            C,
            "max_consecutive_overruns",
            self.max_consecutive_overruns as f64,
            "≥ 1",
        )?;
        check(
            positive(self.max_lateness_s),
            C,
            "max_lateness_s",
            self.max_lateness_s,
            "finite and > 0 s",
        )?;
        check(
            positive(self.force_limit_n),
            C,
            "force_limit_n",
            self.force_limit_n,
            "finite and > 0 N",
        )?;
        check(
            positive(self.path_error_limit_m),
            C,
            "path_error_limit_m",
            self.path_error_limit_m,
            "finite and > 0 m",
        )?;
        check(
            self.robot_radius_m.is_finite() && self.robot_radius_m >= 0.0,
            C,
            "robot_radius_m",
            self.robot_radius_m,
            "finite and ≥ 0 m",
        )?;
        self.workspace.validate()?;
        let w = &self.workspace;
        check(
            (w.x_max_m - w.x_min_m).min(w.y_max_m - w.y_min_m)
                > 2.0 * (w.margin_m + self.robot_radius_m),
            C,
            "robot_radius_m",
            self.robot_radius_m,
            "small enough that a robot fits in the workspace",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stuck_threshold_is_off_by_default_and_read_from_toml() {
        assert_eq!(SafetyConfig::default().load_cell_stuck_after_s, None);
        let c: SafetyConfig = toml::from_str("load_cell_stuck_after_s = 0.8").unwrap();
        assert_eq!(c.load_cell_stuck_after_s, Some(0.8));
        assert!(c.validate().is_ok());
    }

    #[test]
    fn defaults_validate_and_toml_is_strict() {
        assert!(SafetyConfig::default().validate().is_ok());
        let c: SafetyConfig =
            toml::from_str("force_limit_n = 6.0\n[workspace]\nx_max_m = 5.0\n").unwrap();
        assert_eq!(
            (c.force_limit_n, c.workspace.x_max_m, c.workspace.y_max_m),
            (6.0, 5.0, 3.0)
        );
        assert!(toml::from_str::<SafetyConfig>("force_limit = 6.0").is_err());
        // The path-error limit has one source, the scenario's `path_error_limit`: a second
        // one here is refused, and the field keeps its default when not given.
        assert!(toml::from_str::<SafetyConfig>("path_error_limit_m = 0.1").is_err());
        assert_eq!(
            c.path_error_limit_m,
            SafetyConfig::default().path_error_limit_m
        );
        let bad = SafetyConfig {
            path_error_limit_m: f64::NAN,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "path_error_limit_m");
        let bad = SafetyConfig {
            tracking_max_age_s: -1.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "tracking_max_age_s");
        for v in [f64::NAN, 0.0, -0.5, f64::INFINITY] {
            let bad = SafetyConfig {
                load_cell_stuck_after_s: Some(v),
                ..Default::default()
            };
            assert_eq!(
                bad.validate().unwrap_err().field,
                "load_cell_stuck_after_s",
                "{v}"
            );
        }
        let bad = SafetyConfig {
            workspace: WorkspaceConfig {
                x_max_m: -1.0,
                ..Default::default()
            },
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "x_max_m");
    }
}
