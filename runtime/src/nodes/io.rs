//! What the nodes read and hand on, independent of where they run: in one process on the
//! simulator (`cotransport run`) or as separate processes over LCM (`cotransport launch`).

use super::robot::RobotNode;
use comms::AssignmentMsg;
use control::robot::Assignment;
use geometry::FeasibleSet;
use geometry::{ContactPoint, Vec2, Vec3};
use hal::TrackingFrame;
use std::cell::RefCell;
use std::rc::Rc;

/// Where the motion-capture frames come from.
pub trait TrackingSource {
    /// The newest frame at `now` (sequence 0 before the first). `delivered` is when it reached
    /// this node, `stamp` when the cameras measured it, both on the node's clock.
    fn latest(&mut self, now: hal::Time) -> TrackingFrame;

    /// The world's (motion capture's) clock at `now` (the node's clock), s: the clock the
    /// organizers agree a team plan's time zero on. `None` while it is not known (no frame
    /// yet). In one process the cameras' clock is the node's.
    fn world_time(&self, now: hal::Time) -> Option<f64> {
        Some(now.as_secs_f64())
    }

    /// A moment of the world's clock (s) on the node's clock; `None` while the clocks' offset
    /// is not known, or when the moment is not a time (NaN, before the clock's zero).
    fn local_time(&self, world: f64) -> Option<hal::Time> {
        (world.is_finite() && world >= 0.0).then(|| hal::Time::from_secs_f64(world))
    }
}

/// Any closure from the time to the newest frame is a source (the simulator's world, a test's
/// scripted frames), on the node's clock.
impl<F: FnMut(hal::Time) -> TrackingFrame> TrackingSource for F {
    fn latest(&mut self, now: hal::Time) -> TrackingFrame {
        self(now)
    }
}

/// Where an organizer hands its robot the agreed slot and path.
pub trait AssignmentSink {
    /// Hands over robot's slot `slot` of formation `digest` (contact positions `positions`,
    /// grasp-map `columns`, force limits `f_max`, the slot's contact point `target`) and the
    /// navigation path `path` (world frame). Errors (as text) when the assignment is malformed.
    #[allow(clippy::too_many_arguments)]
    fn assign(
        &mut self,
        digest: u64,
        slot: usize,
        positions: &[f64],
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        path: &[Vec2],
    ) -> Result<(), String>;

    /// As [`assign`](Self::assign), with the way there a timed trajectory: `points` (W) to be
    /// reached at `start + times[k]` s (`start` on the organizer's clock). A sink that cannot
    /// carry times refuses (the organizer then drops the formation, as for a failed team plan):
    /// the points without their times are no plan — a team plan's robot may be meant to wait.
    #[allow(clippy::too_many_arguments)]
    fn assign_timed(
        &mut self,
        digest: u64,
        slot: usize,
        positions: &[f64],
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        points: &[Vec2],
        times: &[f64],
        start: hal::Time,
    ) -> Result<(), String> {
        let _ = (
            digest, slot, positions, columns, f_max, target, points, times, start,
        );
        Err("this sink cannot carry a timed trajectory".into())
    }

    /// Latches the robot's standstill for `reason` at `now` (too few robots left for the rest of
    /// the path). A sink that cannot reach the robot's controller says so; the organizer also
    /// announces the standstill on the bus, which stops every robot.
    fn stand_still(
        &mut self,
        reason: safety::StandstillReason,
        now: hal::Time,
    ) -> Result<(), String> {
        let _ = (reason, now);
        Err("this sink cannot latch the robot's standstill".into())
    }
}

impl<H: hal::RobotHal> AssignmentSink for Rc<RefCell<RobotNode<H>>> {
    fn assign(
        &mut self,
        digest: u64,
        slot: usize,
        _positions: &[f64],
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        path: &[Vec2],
    ) -> Result<(), String> {
        let a = Assignment::new(digest, slot, columns, f_max, target, path)?;
        self.borrow_mut().ctrl.assign(a);
        Ok(())
    }

    fn assign_timed(
        &mut self,
        digest: u64,
        slot: usize,
        _positions: &[f64],
        columns: &[Vec3],
        f_max: &[f64],
        target: ContactPoint,
        points: &[Vec2],
        times: &[f64],
        start: hal::Time,
    ) -> Result<(), String> {
        // One process, one clock: the organizer's time zero is the robot's.
        let a = Assignment::timed(digest, slot, columns, f_max, target, points, times, start)?;
        self.borrow_mut().ctrl.assign(a);
        Ok(())
    }

    fn stand_still(
        &mut self,
        reason: safety::StandstillReason,
        now: hal::Time,
    ) -> Result<(), String> {
        self.borrow_mut().stand_still(reason, now);
        Ok(())
    }
}

/// The controller's assignment from a message (columns and contact point from the feasible
/// set, which organizer and robot build from the same scenario). A timed trajectory's time zero
/// is the message's on the sender's clock; `start` is that moment on the robot's clock (the
/// caller moves it, as it moves the sender's stamps).
pub fn assignment_from(
    set: &FeasibleSet,
    m: &AssignmentMsg,
    start: hal::Time,
) -> Result<Assignment, String> {
    let w = *m
        .positions
        .get(m.slot)
        .ok_or_else(|| format!("slot {} of {} positions", m.slot, m.positions.len()))?;
    let columns: Vec<Vec3> = m.positions.iter().map(|p| set.generator(*p)).collect();
    let path: Vec<Vec2> = m.waypoints.iter().map(|p| Vec2::new(p[0], p[1])).collect();
    if m.times.is_empty() {
        return Assignment::new(m.formation, m.slot, &columns, &m.f_max, set.point(w), &path);
    }
    Assignment::timed(
        m.formation,
        m.slot,
        &columns,
        &m.f_max,
        set.point(w),
        &path,
        &m.times,
        start,
    )
}
