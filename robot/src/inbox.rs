//! The organizer's assignments as a robot takes them: only its own organizer's, each new one once,
//! a team plan's time zero moved from the organizer's clock onto the robot's.

use comms::{AssignmentMsg, Message, Receiver};
use control::robot::Assignment;
use geometry::FeasibleSet;
use runtime::lcm::ClockOffset;
use runtime::nodes::io::assignment_from;

/// Assignments from the organizer, handed on when new.
pub(crate) struct AssignmentInbox {
    index: usize,
    last: Option<AssignmentMsg>,
    /// The organizer's clock on ours, from its assignment packets (re-sent every plan period):
    /// a team plan's time zero comes on the organizer's clock.
    organizer_clock: ClockOffset,
}

impl AssignmentInbox {
    pub(crate) fn new(index: usize) -> Self {
        Self {
            index,
            last: None,
            organizer_clock: ClockOffset::default(),
        }
    }

    /// Reads every waiting message and hands each new assignment for this robot to `deliver`
    /// (built on `set`, a timed trajectory's time zero moved onto this robot's clock, whose
    /// time is `now`; a message that does not fit is logged and dropped).
    pub(crate) fn drain(
        &mut self,
        rx: &mut dyn Receiver,
        set: &FeasibleSet,
        now: hal::Time,
        mut deliver: impl FnMut(Assignment),
    ) {
        while let Some(env) = rx.try_recv() {
            let Message::Assignment(m) = env.msg else {
                continue;
            };
            if m.robot as usize != self.index
                || env.sender != runtime::channels::organizer_id(self.index)
            {
                continue;
            }
            self.organizer_clock.observe(now, env.sent_at);
            if self.last.as_ref() == Some(&m) {
                continue;
            }
            let start = if m.times.is_empty() {
                hal::Time::ZERO
            } else {
                self.organizer_clock
                    .local_at(m.time_zero)
                    .unwrap_or_else(|| {
                        // Only a plan made before this process started (a restart) lies
                        // before its clock's zero: the robot starts it where it stands.
                        tracing::warn!(
                            robot = self.index,
                            time_zero = m.time_zero,
                            "the team plan began before this process: its time zero is taken as this clock's zero"
                        );
                        hal::Time::ZERO
                    })
            };
            match assignment_from(set, &m, start) {
                Ok(a) => {
                    if !m.times.is_empty() {
                        tracing::info!(
                            robot = self.index,
                            points = m.times.len(),
                            plan_time = now.secs_since(start),
                            "timed trajectory of the team plan taken"
                        );
                    }
                    deliver(a)
                }
                Err(e) => tracing::warn!(robot = self.index, error = %e, "assignment refused"),
            }
            self.last = Some(m);
        }
    }
}
