//! The approach task: the approach MPC as a periodic task of its own, at the MPC's step (10 Hz by
//! default), off the 100 Hz release. Each run reads the controller's latest snapshot through the
//! [`ApproachLink`], samples the remaining path at the MPC's step at the nominal speed (ending at
//! the live pre-contact pose, which moves with the object), solves, and publishes the first
//! step's command. It may allocate (the controller's side never does).
//!
//! Nothing a run can meet is fatal: without a fresh command the controller drives with its own
//! law, so a refused snapshot or a solver failure is reported and the robot goes on.

use super::corridor::{CorridorConfig, Start, corridor_boxes};
use super::{
    ApproachError, ApproachLink, ApproachMpc, ApproachMpcConfig, ApproachPath, Corridor, MpcState,
    PublishedCommand, reference::reference_with_arcs,
};
use geometry::{Pose2, Vec2};
use hal::Time;
use serde::{Deserialize, Serialize};
use std::time::Duration;
use thiserror::Error;

/// Configuration of the approach task (`[robot.approach]` in a scenario).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ApproachTaskConfig {
    /// Whether the MPC task runs and drives the last `handover_distance` of Navigate (the
    /// default); `false`: the controller's own path follower drives all of it (docs/control.md
    /// §4 has the two measured side by side).
    pub enabled: bool,
    /// The MPC; its `dt` is the task's period. Its speed and turn-rate limits may not exceed the
    /// navigation limits of `[robot.modes]` (checked by the controller).
    pub mpc: ApproachMpcConfig,
    /// Speed at which the reference advances along the remaining path, m/s.
    pub reference_speed: f64,
    /// Near the pre-contact pose the reference closes the remaining distance proportionally at
    /// this rate, 1/s (as the fallback law's final leg, `modes.navigate_gain`): the robot
    /// arrives slowly, five centimetres from the object, instead of braking at its limit.
    pub arrival_gain: f64,
    /// Closing on the pre-contact pose, the reference moves at least this fast, m/s, so that the
    /// robot reaches the stand-off at about the speed of the cautious approach that follows
    /// (`modes.approach_speed`) instead of creeping up on it and handing the cautious approach
    /// the last centimetre. 0: a purely proportional arrival.
    pub arrival_speed: f64,
    /// The reference passes waypoints at this speed, m/s (as the fallback law turns corners):
    /// the MPC does not cut the corners of the corridor the planner checked.
    pub corner_speed: f64,
    /// The MPC takes over from the path follower when the path left to the pre-contact pose is
    /// this short, m (and after the last waypoint in any case).
    pub handover_distance: f64,
    /// The corridor and stand-off constraints of every solve.
    pub corridor: CorridorConfig,
}

impl Default for ApproachTaskConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            mpc: ApproachMpcConfig::default(),
            // The navigation speed limit (`modes.navigate_max_speed`) and twice the fallback's
            // arrival gain: measured, 0.2 m/s and 2 /s set the team up a second later than the
            // path follower (long-bar, all-Push 9.6 s against 8.5 s).
            reference_speed: 0.25,
            arrival_gain: 4.0,
            arrival_speed: 0.015,
            corner_speed: 0.05,
            handover_distance: 0.4,
            corridor: CorridorConfig::default(),
        }
    }
}

impl ApproachTaskConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ApproachError> {
        self.mpc.validate()?;
        if !(self.reference_speed.is_finite()
            && self.reference_speed > 0.0
            && self.reference_speed <= self.mpc.max_speed)
        {
            return Err(ApproachError::InvalidConfig {
                name: "reference_speed",
                value: self.reference_speed,
                expected: "> 0 and ≤ mpc.max_speed",
            });
        }
        if !(self.arrival_gain.is_finite() && self.arrival_gain > 0.0) {
            return Err(ApproachError::InvalidConfig {
                name: "arrival_gain",
                value: self.arrival_gain,
                expected: "> 0",
            });
        }
        if !(self.arrival_speed.is_finite()
            && self.arrival_speed >= 0.0
            && self.arrival_speed <= self.reference_speed)
        {
            return Err(ApproachError::InvalidConfig {
                name: "arrival_speed",
                value: self.arrival_speed,
                expected: "≥ 0 and ≤ reference_speed",
            });
        }
        if !(self.corner_speed.is_finite()
            && self.corner_speed >= 0.0
            && self.corner_speed <= self.reference_speed)
        {
            return Err(ApproachError::InvalidConfig {
                name: "corner_speed",
                value: self.corner_speed,
                expected: "≥ 0 and ≤ reference_speed",
            });
        }
        if !(self.handover_distance.is_finite() && self.handover_distance >= 0.0) {
            return Err(ApproachError::InvalidConfig {
                name: "handover_distance",
                value: self.handover_distance,
                expected: "≥ 0",
            });
        }
        self.corridor.validate()
    }
}

/// Why a run published nothing although the controller wanted a command.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ApproachTaskError {
    /// The snapshot is older than two MPC steps: the controller is not ticking.
    #[error("the controller's snapshot is {age_s:.3} s old")]
    StaleSnapshot {
        /// Its age, s.
        age_s: f64,
    },
    /// The snapshot or the reference built from it was refused, or the solver failed.
    #[error(transparent)]
    Mpc(#[from] ApproachError),
}

/// What one run did.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskOutcome {
    /// No snapshot yet, or the controller wants no command (not navigating).
    Idle,
    /// A command was published.
    Published(PublishedCommand),
    /// Nothing was published; the controller falls back to its own law.
    Skipped(ApproachTaskError),
}

/// Counters of the task's runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TaskCounters {
    /// Commands published.
    pub published: u64,
    /// Runs that published nothing although a command was wanted.
    pub skipped: u64,
}

/// The approach task.
#[derive(Debug)]
pub struct ApproachTask {
    config: ApproachTaskConfig,
    mpc: ApproachMpc,
    link: ApproachLink,
    reference: Vec<Pose2>,
    arcs: Vec<f64>,
    lower: Vec<Vec2>,
    upper: Vec<Vec2>,
    generation: Option<u64>,
    counters: TaskCounters,
}

impl ApproachTask {
    /// A task solving with `config` for the controller at the other end of `link`
    /// (`RobotController::approach_link`).
    pub fn new(config: &ApproachTaskConfig, link: ApproachLink) -> Result<Self, ApproachError> {
        config.validate()?;
        Ok(Self {
            mpc: ApproachMpc::new(config.mpc.clone())?,
            reference: vec![Pose2::identity(); config.mpc.horizon],
            arcs: vec![0.0; config.mpc.horizon],
            lower: vec![Vec2::zeros(); config.mpc.horizon],
            upper: vec![Vec2::zeros(); config.mpc.horizon],
            config: config.clone(),
            link,
            generation: None,
            counters: TaskCounters::default(),
        })
    }

    /// The period to run it at: the MPC's step.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(self.config.mpc.dt)
    }

    /// The configuration.
    pub fn config(&self) -> &ApproachTaskConfig {
        &self.config
    }

    /// Runs so far.
    pub fn counters(&self) -> TaskCounters {
        self.counters
    }

    /// The solver (e.g. for its predicted poses).
    pub fn mpc(&self) -> &ApproachMpc {
        &self.mpc
    }

    /// One run at `now`.
    pub fn run(&mut self, now: Time) -> TaskOutcome {
        let Some(snapshot) = self.link.snapshot() else {
            return TaskOutcome::Idle;
        };
        if !snapshot.wanted {
            return TaskOutcome::Idle;
        }
        let outcome = self.solve(now, &snapshot);
        match outcome {
            Ok(command) => {
                self.link.publish(&command);
                self.counters.published += 1;
                TaskOutcome::Published(command)
            }
            Err(e) => {
                self.counters.skipped += 1;
                TaskOutcome::Skipped(e)
            }
        }
    }

    fn solve(
        &mut self,
        now: Time,
        snapshot: &super::ApproachSnapshot,
    ) -> Result<PublishedCommand, ApproachTaskError> {
        let dt = self.config.mpc.dt;
        let age_s = now.secs_since(snapshot.stamp);
        if age_s > 2.0 * dt {
            return Err(ApproachTaskError::StaleSnapshot { age_s });
        }
        if self.generation != Some(snapshot.generation) {
            // A new path: the previous plan says nothing about this one.
            self.mpc.reset_warm_start();
            self.generation = Some(snapshot.generation);
        }
        let path = ApproachPath {
            waypoints: snapshot.points(),
            goal: snapshot.pre_contact_w,
            goal_velocity: snapshot.pre_contact_velocity_w,
            goal_omega: snapshot.object_omega,
        };
        let arcs = &mut self.arcs;
        let arc0 = reference_with_arcs(
            &path,
            snapshot.timing(),
            snapshot.pose_w.position(),
            self.config.reference_speed,
            self.config.arrival_gain,
            self.config.arrival_speed,
            self.config.corner_speed,
            dt,
            &mut self.reference,
            |k, s| arcs[k] = s,
        )?;
        let state = MpcState {
            pose_w: snapshot.pose_w,
            velocity_w: snapshot.commanded_velocity_w,
            omega: snapshot.commanded_omega,
        };
        let start = Start {
            position_w: snapshot.pose_w.position(),
            velocity_w: snapshot.commanded_velocity_w,
            arc: arc0,
        };
        let angle = corridor_boxes(
            &self.config.corridor,
            &path,
            &start,
            &self.arcs,
            snapshot.obstacles(),
            snapshot.outline(),
            self.config.mpc.max_accel,
            dt,
            &mut self.lower,
            &mut self.upper,
        )?;
        let corridor = Corridor {
            angle,
            lower: &self.lower,
            upper: &self.upper,
        };
        let cmd = self.mpc.track_in(&state, &self.reference, &corridor)?;
        Ok(PublishedCommand {
            stamp: snapshot.stamp,
            generation: snapshot.generation,
            dt,
            start_velocity_w: cmd.start_velocity_w,
            start_omega: cmd.start_omega,
            velocity_w: cmd.velocity_w,
            omega: cmd.omega,
        })
    }
}
