//! The control logic replica as a task of the plan, and the way its output (the wrench, the
//! identified friction, a verdict) reaches its own robot: the node itself on one thread, a
//! lock-free queue into the real-time loop on another.

use super::*;

/// Where the control logic replica's output reaches its own robot (no network between a robot
/// and its logic).
pub trait RobotInbox {
    /// The desired wrench in the object frame, computed at `now`.
    fn wrench(&mut self, w: Vec3, now: Time);
    /// The object's sliding force as the logic identifies it, N (the controller scales its
    /// force settings to it: `RobotController::set_object_friction`).
    fn object_friction(&mut self, friction_n: f64);
    /// The logic's verdict that the team cannot move the object, at `now`.
    fn verdict(&mut self, reason: StandstillReason, now: Time);
}

impl<H: RobotHal> RobotInbox for &RefCell<RobotNode<H>> {
    fn wrench(&mut self, w: Vec3, now: Time) {
        self.borrow_mut().ctrl.set_wrench(w, now);
    }

    fn object_friction(&mut self, friction_n: f64) {
        self.borrow_mut().ctrl.set_object_friction(friction_n);
    }

    fn verdict(&mut self, reason: StandstillReason, now: Time) {
        self.borrow_mut().stand_still(reason, now);
    }
}

/// What the logic hands its robot across threads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LogicCommand {
    /// [`RobotInbox::wrench`].
    Wrench(Vec3, Time),
    /// [`RobotInbox::object_friction`].
    ObjectFriction(f64),
    /// [`RobotInbox::verdict`].
    Verdict(StandstillReason, Time),
}

/// The logic's output queued for a robot whose tick runs on another thread (the real-time
/// loop): lock-free and allocation-free on both ends; when full the oldest command goes (the
/// newest wrench is the one that counts).
#[derive(Debug)]
pub struct LogicQueue(ArrayQueue<LogicCommand>);

impl LogicQueue {
    /// Room for a few logic periods between two control ticks.
    pub fn new() -> Self {
        Self(ArrayQueue::new(8))
    }

    /// Hands every queued command to `node`, oldest first (from the loop's thread).
    pub fn apply<H: RobotHal>(&self, node: &mut RobotNode<H>) {
        while let Some(c) = self.0.pop() {
            match c {
                LogicCommand::Wrench(w, t) => node.ctrl.set_wrench(w, t),
                LogicCommand::ObjectFriction(f) => node.ctrl.set_object_friction(f),
                LogicCommand::Verdict(r, t) => node.stand_still(r, t),
            }
        }
    }
}

impl Default for LogicQueue {
    fn default() -> Self {
        Self::new()
    }
}

impl RobotInbox for &LogicQueue {
    fn wrench(&mut self, w: Vec3, now: Time) {
        let _ = self.0.force_push(LogicCommand::Wrench(w, now));
    }

    fn object_friction(&mut self, friction_n: f64) {
        let _ = self.0.force_push(LogicCommand::ObjectFriction(friction_n));
    }

    fn verdict(&mut self, reason: StandstillReason, now: Time) {
        let _ = self.0.force_push(LogicCommand::Verdict(reason, now));
    }
}

/// What the plan's `Logic(i)` task steps: robot i's replica of the control logic.
pub trait LogicReplica {
    /// One 10 Hz step at `now`.
    fn tick(&mut self, now: Time);
    /// The latest desired wrench in the object frame, for its own robot.
    fn wrench(&self) -> Option<Vec3>;
    /// The team cannot move the object: the standstill its robot latches.
    fn verdict(&self) -> Option<StandstillReason>;
    /// The object's sliding force as identified so far, N (`None`: nothing known, or a
    /// replica that does not identify it).
    fn object_friction(&self) -> Option<f64> {
        None
    }
}

impl LogicReplica for LogicNode {
    fn tick(&mut self, now: Time) {
        LogicNode::tick(self, now);
    }

    fn wrench(&self) -> Option<Vec3> {
        LogicNode::wrench(self)
    }

    fn verdict(&self) -> Option<StandstillReason> {
        LogicNode::verdict(self)
    }

    fn object_friction(&self) -> Option<f64> {
        LogicNode::object_friction(self)
    }
}

/// Any `FnMut(Time)` is a replica that hands its robot nothing directly (what it computes, if
/// anything, goes over the bus: a scripted logic).
impl<F: FnMut(Time)> LogicReplica for F {
    fn tick(&mut self, now: Time) {
        self(now)
    }

    fn wrench(&self) -> Option<Vec3> {
        None
    }

    fn verdict(&self) -> Option<StandstillReason> {
        None
    }
}

/// Robot i's replica of the control logic as the plan's `Logic(i)` task.
pub struct LogicSlot<'a, O, G> {
    pub(super) logic: &'a RefCell<dyn LogicReplica + 'a>,
    pub(super) inbox: O,
    pub(super) live: G,
}

impl<O: RobotInbox, G: Live> Task for LogicSlot<'_, O, G> {
    fn run(&mut self, now: Time) -> Result<(), TaskError> {
        if !self.live.live() {
            return Ok(());
        }
        let mut logic = self.logic.borrow_mut();
        logic.tick(now);
        // Before the wrench: the allocation that meets it is scaled to the load.
        if let Some(f) = logic.object_friction() {
            self.inbox.object_friction(f);
        }
        if let Some(w) = logic.wrench() {
            self.inbox.wrench(w, now);
        }
        if let Some(reason) = logic.verdict() {
            self.inbox.verdict(reason, now);
        }
        Ok(())
    }
}
