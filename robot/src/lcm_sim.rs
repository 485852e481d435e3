//! `--hal lcm-sim`: the robot on a simulated robot in the world process over LCM, its plan run
//! by the executor on the monotonic clock.

use crate::inbox::AssignmentInbox;
use crate::setup::Setup;
use crate::{LCM_LOAD_CELL_MAX_AGE_S, OwnRobot, SILENT_PEER_TIMEOUT_S, log_report};
use anyhow::{Context, Result};
use comms::{Bus, Receiver};
use control::robot::TickReport;
use geometry::FeasibleSet;
use hal::{Clock, MonotonicClock, Motors};
use runtime::channels::{assignment_channel, robot_node_id as robot_id};
use runtime::executor::{Executor, ThreadSleeper};
use runtime::lcm::{LcmRobotHal, ProcessArgs, SharedBus, stop_requested};
use runtime::nodes::robot::{PeerOptions, RobotNode};
use runtime::nodes::robot_task::{RobotParts, TickHooks, always_live, bind_robot};
use std::cell::RefCell;
use std::sync::{Arc, Mutex};

/// What the robot process adds around a simulated robot's tick: the tick's log, the
/// authentication failures beside a standstill, and the organizer's assignments, taken after
/// each tick for the next.
struct LcmSimHooks {
    index: usize,
    endpoint: SharedBus,
    inbox: AssignmentInbox,
    rx_assign: Box<dyn Receiver>,
    set: FeasibleSet,
    clock: MonotonicClock,
}

impl TickHooks<LcmRobotHal> for LcmSimHooks {
    fn after(&mut self, node: &mut RobotNode<LcmRobotHal>, rep: &TickReport, _now: hal::Time) {
        log_report(self.index, rep);
        if rep.standstill.is_some() {
            // A key mismatch starves the robot of sensor data: say so beside the standstill.
            runtime::lcm::warn_auth_failures("standstill", &self.endpoint.auth_failures());
        }
        // Taken now, used from the next tick on.
        self.inbox
            .drain(self.rx_assign.as_mut(), &self.set, self.clock.now(), |a| {
                node.ctrl.assign(a)
            });
    }
}

/// `--hal lcm-sim`: the event-driven loop on a simulated robot over LCM.
pub(crate) fn run_lcm_sim(args: &ProcessArgs, index: usize, own: &OwnRobot) -> Result<()> {
    // The simulated load cell is a network hop away (world process → robot process); a busy
    // machine delays a packet by tens of ms now and then, which a load cell on the robot's own
    // bus never is. Its staleness limit covers that hop.
    let setup = Setup::new(args, index, LCM_LOAD_CELL_MAX_AGE_S, true, own)?;
    let n = setup.n;
    let plan = setup.team_plan();
    let clock = MonotonicClock::new();
    let stamp = move || clock.now().as_secs_f64();
    // One endpoint for the node and its hardware: every endpoint receives every packet of the
    // multicast group, so fewer endpoints is less work for the machine.
    let mut bus = SharedBus(Arc::new(Mutex::new(args.open(robot_id(index), stamp)?)));
    let hal = LcmRobotHal::new(index, n, Box::new(bus.clone()), clock)?;
    let rx_assign = bus.subscribe(&assignment_channel(index))?;
    let inbox = AssignmentInbox::new(index);
    let logic_node = RefCell::new(setup.logic_node(args, index, stamp)?);
    let set = setup.set;
    let endpoint = bus.clone();
    let mut node = RobotNode::new(index, n, setup.ctrl, hal, Box::new(bus))?;
    node.set_peer_options(PeerOptions {
        restamp_on_receipt: true,
        silent_peer_timeout: Some(SILENT_PEER_TIMEOUT_S),
    });
    let node = RefCell::new(node);
    // This process's slice of the team's plan, bound as on every front end: robot i's control
    // tick (its safe state stops the motors on every end of the plan), its approach MPC and its
    // replica of the control logic, on the monotonic clock.
    let mut exec = Executor::new(clock.now());
    bind_robot(
        &plan,
        RobotParts {
            index,
            node: &node,
            hooks: LcmSimHooks {
                index,
                endpoint: endpoint.clone(),
                inbox,
                rx_assign,
                set,
                clock,
            },
            logic: &logic_node,
            inbox: &node,
            approach: &setup.cfg.approach,
            live: always_live as fn() -> bool,
        },
    )?
    .register_all(&mut exec)?;
    tracing::info!(robot = index, "robot running");
    let end = exec.run_realtime(&clock, &mut ThreadSleeper::default(), |_| stop_requested());
    drop(exec);
    if !end.is_normal() {
        tracing::warn!(robot = index, ?end, "robot plan ended");
    }
    let mut node = node.into_inner();
    node.hal_mut().stop().context("stopping the motors")?;
    runtime::lcm::warn_auth_failures("robot", &endpoint.auth_failures());
    tracing::info!(robot = index, "robot stopped");
    Ok(())
}
