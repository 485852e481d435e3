//! What a robot process builds from the scenario before it runs: the robot's configuration
//! (simulated or deployed), its controller, the team's plan and its replica of the control logic.

use crate::OwnRobot;
use anyhow::Result;
use comms::Bus;
use control::logic::ControlLogic;
use control::robot::RobotController;
use estimation::PoseFilter;
use geometry::FeasibleSet;
use runtime::channels::{TRACKING, logic_id};
use runtime::lcm::ProcessArgs;
use runtime::nodes::logic::LogicNode;
use runtime::plan::TaskPlan;
use std::time::Duration;

/// What every robot process builds from the scenario.
pub(crate) struct Setup {
    pub(crate) set: FeasibleSet,
    pub(crate) n: usize,
    pub(crate) cfg: control::robot::RobotConfig,
    pub(crate) ctrl: RobotController,
    scenario: scenario::Scenario,
}

impl Setup {
    /// Robot `index` of the scenario; `simulated` picks its configuration: the simulated
    /// robot's (`[sim]`'s geometry) for `--hal lcm-sim`, the deployed robot's own on hardware
    /// (its robot file's `[mecanum]` in `own`, else `[robot.mecanum]` as written), with a
    /// warning where it differs from what simulations model.
    pub(crate) fn new(
        args: &ProcessArgs,
        index: usize,
        min_load_cell_age_s: f64,
        simulated: bool,
        own: &OwnRobot,
    ) -> Result<Self> {
        let mut s = args.scenario()?;
        own.check_against(&s)?;
        if let (Some(m), false) = (&own.mecanum, simulated) {
            s.robot.mecanum = m.clone();
        }
        let object = s.object()?;
        let set = s.feasible_set()?;
        let n = s.robots.count;
        anyhow::ensure!(
            index < n,
            "robot index {index} but the scenario has {n} robots"
        );
        let mut cfg = if simulated {
            s.robot_config_for_sim()?
        } else {
            let own_base = if own.mecanum.is_some() {
                "its robot file's [mecanum]"
            } else {
                "[robot.mecanum]"
            };
            for m in s.model_mismatches()? {
                tracing::warn!(
                    robot = index,
                    "{m}: this robot drives by {own_base}, simulations of the scenario by [sim]"
                );
            }
            s.robot_config_deployed()?
        };
        cfg.safety.load_cell_max_age_s = cfg.safety.load_cell_max_age_s.max(min_load_cell_age_s);
        if !simulated && min_load_cell_age_s > 0.0 {
            // Samples that may be this old may also fail to renew for this long: the run of
            // repeated (stale) samples the 100 Hz loop then reads is no sensor fault.
            let repeats = (min_load_cell_age_s / 0.01).ceil() as u32;
            cfg.safety.load_cell_max_rejections = cfg.safety.load_cell_max_rejections.max(repeats);
        }
        let ctrl = RobotController::new(
            index as u32,
            cfg.clone(),
            &object.shape,
            s.robots.contact_params().offset(),
            s.logic_path()?,
        )?;
        Ok(Self {
            set,
            n,
            cfg,
            ctrl,
            scenario: s,
        })
    }

    /// The team's plan as the scenario sets it (the organizers' period, the approach MPC's).
    pub(crate) fn team_plan(&self) -> TaskPlan {
        let approach = &self.cfg.approach;
        TaskPlan::new(
            self.n,
            Duration::from_secs_f64(self.scenario.organizer_period),
            approach
                .enabled
                .then(|| Duration::from_secs_f64(approach.mpc.dt)),
        )
    }

    /// This robot's replica of the control logic, on its own endpoint.
    pub(crate) fn logic_node(
        &self,
        args: &ProcessArgs,
        index: usize,
        stamp: impl Fn() -> f64 + Send + 'static,
    ) -> Result<LogicNode> {
        let s = &self.scenario;
        let mut lbus = args.open(logic_id(index), stamp)?;
        let tracking = runtime::lcm::LcmTracking::new(lbus.subscribe(TRACKING)?, self.n);
        LogicNode::new(
            ControlLogic::new(
                s.logic.clone(),
                s.path_poses()?,
                &s.object()?.shape,
                s.prior_load()?,
            )?,
            PoseFilter::new(self.cfg.object_filter.clone())?,
            Box::new(tracking),
            Box::new(lbus),
            runtime::nodes::logic::TeamForces {
                robots: self.n,
                offset: s.robots.contact_params().offset(),
                max_force: s.robots.max_force,
            },
        )
    }
}
