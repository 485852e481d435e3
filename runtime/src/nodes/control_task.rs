//! A robot node's 100 Hz control tick as a task of the plan, with the robot's safe state: on any
//! end of the plan (a stop, another task's error, an overrun limit) the executor calls
//! [`Task::safe_state`], which stops the motors.

use super::robot::RobotNode;
use crate::executor::{Task, TaskError};
use control::robot::TickReport;
use hal::{RobotHal, Time};
use std::cell::RefCell;

/// Robot `node`'s tick; `on_tick` sees every tick's node and report (to take assignments before
/// the next tick, log transitions …). The node is shared (`RefCell`) so that other tasks of the
/// same plan (a recorder, the approach MPC) can read it between ticks.
pub struct ControlTask<'a, H: RobotHal, F> {
    node: &'a RefCell<RobotNode<H>>,
    on_tick: F,
}

impl<'a, H: RobotHal, F: FnMut(&mut RobotNode<H>, &TickReport)> ControlTask<'a, H, F> {
    /// The task of `node`.
    pub fn new(node: &'a RefCell<RobotNode<H>>, on_tick: F) -> Self {
        Self { node, on_tick }
    }
}

impl<H: RobotHal, F: FnMut(&mut RobotNode<H>, &TickReport)> Task for ControlTask<'_, H, F> {
    fn run(&mut self, now: Time) -> Result<(), TaskError> {
        let mut node = self.node.borrow_mut();
        let report = node.tick(now);
        (self.on_tick)(&mut node, &report);
        Ok(())
    }

    fn safe_state(&mut self) {
        if let Err(e) = self.node.borrow_mut().hal_mut().stop() {
            tracing::error!(error = %e, "safe state: the motors did not stop");
        }
    }
}
