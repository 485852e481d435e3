//! Recording motors with scripted encoder feedback.

use super::lock;
use crate::{Clock, HalError, ManualClock, Motors, Time, WheelReading, check_wheel_command};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// What a recorded command was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotorCommandKind {
    /// `set_wheel_speeds` (accepted).
    Set,
    /// `stop`, or the stop the mock performs after rejecting a non-finite command.
    Stop,
}

/// One recorded motor command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorCommand {
    /// Clock time of the call.
    pub stamp: Time,
    /// Commanded speeds, rad/s, `[FL, FR, RL, RR]` (zeros for a stop).
    pub rad_s: [f64; 4],
    /// Set or stop.
    pub kind: MotorCommandKind,
}

#[derive(Debug)]
struct State {
    recording: bool,
    commands: Vec<MotorCommand>,
    last: Option<MotorCommand>,
    stops: u64,
    command_errors: VecDeque<HalError>,
    persistent_error: Option<HalError>,
    feedback: VecDeque<Result<WheelReading, HalError>>,
}

/// Motors that record every command. Feedback is the next scripted reading if any, else ideal
/// motors: the last commanded speeds, stamped now. A non-finite command is rejected with
/// [`HalError::InvalidCommand`] and the wheels are stopped, as the [`Motors`] contract asks.
#[derive(Debug, Clone)]
pub struct MockMotors {
    state: Arc<Mutex<State>>,
    clock: ManualClock,
}

impl MockMotors {
    /// Motors stamping with `clock`, recording on.
    pub fn new(clock: ManualClock) -> Self {
        Self {
            state: Arc::new(Mutex::new(State {
                recording: true,
                commands: Vec::new(),
                last: None,
                stops: 0,
                command_errors: VecDeque::new(),
                persistent_error: None,
                feedback: VecDeque::new(),
            })),
            clock,
        }
    }

    /// Turns the command log on or off (the last command is always kept).
    pub fn set_recording(&self, on: bool) {
        lock(&self.state).recording = on;
    }

    /// Pre-allocates room for `n` more recorded commands (for allocation-counting tests).
    pub fn reserve(&self, n: usize) {
        lock(&self.state).commands.reserve(n);
    }

    /// A copy of the command log.
    pub fn commands(&self) -> Vec<MotorCommand> {
        lock(&self.state).commands.clone()
    }

    /// Clears the command log.
    pub fn clear_commands(&self) {
        lock(&self.state).commands.clear();
    }

    /// The speeds of the last accepted command or stop.
    pub fn last_command(&self) -> Option<[f64; 4]> {
        lock(&self.state).last.map(|c| c.rad_s)
    }

    /// The last accepted command or stop, with time and kind.
    pub fn last(&self) -> Option<MotorCommand> {
        lock(&self.state).last
    }

    /// True when the last command was a stop or all-zero speeds (or nothing was commanded yet).
    pub fn is_stopped(&self) -> bool {
        lock(&self.state)
            .last
            .is_none_or(|c| c.rad_s.iter().all(|&w| w == 0.0))
    }

    /// Number of stops so far (explicit and after a rejected command).
    pub fn stop_count(&self) -> u64 {
        lock(&self.state).stops
    }

    /// The next `set_wheel_speeds` fails with `err` (one-shot, queued).
    pub fn push_command_error(&self, err: HalError) {
        lock(&self.state).command_errors.push_back(err);
    }

    /// While `Some`, every call (set, feedback, stop) fails with this error.
    pub fn set_persistent_error(&self, err: Option<HalError>) {
        lock(&self.state).persistent_error = err;
    }

    /// Queues an encoder reading.
    pub fn push_feedback(&self, reading: WheelReading) {
        lock(&self.state).feedback.push_back(Ok(reading));
    }

    /// Queues an encoder read error.
    pub fn push_feedback_error(&self, err: HalError) {
        lock(&self.state).feedback.push_back(Err(err));
    }
}

fn record(s: &mut State, cmd: MotorCommand) {
    if cmd.kind == MotorCommandKind::Stop {
        s.stops += 1;
    }
    s.last = Some(cmd);
    if s.recording {
        s.commands.push(cmd);
    }
}

impl Motors for MockMotors {
    fn set_wheel_speeds(&mut self, rad_s: [f64; 4]) -> Result<(), HalError> {
        let stamp = self.clock.now();
        let mut s = lock(&self.state);
        if let Some(e) = &s.persistent_error {
            return Err(e.clone());
        }
        if let Some(e) = s.command_errors.pop_front() {
            return Err(e);
        }
        if let Err(e) = check_wheel_command(&rad_s) {
            let stop = MotorCommand {
                stamp,
                rad_s: [0.0; 4],
                kind: MotorCommandKind::Stop,
            };
            record(&mut s, stop);
            return Err(e);
        }
        record(
            &mut s,
            MotorCommand {
                stamp,
                rad_s,
                kind: MotorCommandKind::Set,
            },
        );
        Ok(())
    }

    fn wheel_speeds(&mut self) -> Result<WheelReading, HalError> {
        let stamp = self.clock.now();
        let mut s = lock(&self.state);
        if let Some(e) = &s.persistent_error {
            return Err(e.clone());
        }
        if let Some(r) = s.feedback.pop_front() {
            return r;
        }
        Ok(WheelReading {
            stamp,
            rad_s: s.last.map_or([0.0; 4], |c| c.rad_s),
        })
    }

    fn stop(&mut self) -> Result<(), HalError> {
        let stamp = self.clock.now();
        let mut s = lock(&self.state);
        if let Some(e) = &s.persistent_error {
            return Err(e.clone());
        }
        record(
            &mut s,
            MotorCommand {
                stamp,
                rad_s: [0.0; 4],
                kind: MotorCommandKind::Stop,
            },
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Device;
    use std::time::Duration;

    #[test]
    fn records_commands_and_ideal_feedback() {
        let clock = ManualClock::new(Time::ZERO);
        let mut m = MockMotors::new(clock.clone());
        assert!(m.is_stopped());
        m.set_wheel_speeds([1.0, 2.0, 3.0, 4.0]).unwrap();
        clock.advance(Duration::from_millis(10));
        let fb = m.wheel_speeds().unwrap();
        assert_eq!(fb.rad_s, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(fb.stamp, Time::from_millis(10));
        m.stop().unwrap();
        assert!(m.is_stopped());
        let log = m.commands();
        assert_eq!(log.len(), 2);
        assert_eq!(log[0].kind, MotorCommandKind::Set);
        assert_eq!(log[1].kind, MotorCommandKind::Stop);
        assert_eq!(log[1].stamp, Time::from_millis(10));
        m.set_recording(false);
        m.set_wheel_speeds([0.5; 4]).unwrap();
        assert_eq!(m.commands().len(), 2);
        assert_eq!(m.last_command(), Some([0.5; 4]));
    }

    #[test]
    fn non_finite_command_is_rejected_and_stops() {
        let mut m = MockMotors::new(ManualClock::default());
        m.set_wheel_speeds([1.0; 4]).unwrap();
        let err = m.set_wheel_speeds([0.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(matches!(err, HalError::InvalidCommand { index: 1, .. }));
        assert!(m.is_stopped());
        assert_eq!(m.stop_count(), 1);
    }

    #[test]
    fn injected_errors_and_scripted_feedback() {
        let mut m = MockMotors::new(ManualClock::default());
        let bus = HalError::Bus {
            device: Device::Motors,
            message: "bus off".into(),
        };
        m.push_command_error(bus.clone());
        assert_eq!(m.set_wheel_speeds([1.0; 4]), Err(bus.clone()));
        assert!(m.set_wheel_speeds([1.0; 4]).is_ok());
        m.push_feedback(WheelReading {
            stamp: Time::from_millis(3),
            rad_s: [9.0; 4],
        });
        m.push_feedback_error(bus.clone());
        assert_eq!(m.wheel_speeds().unwrap().rad_s, [9.0; 4]);
        assert_eq!(m.wheel_speeds(), Err(bus.clone()));
        m.set_persistent_error(Some(bus.clone()));
        assert_eq!(m.stop(), Err(bus.clone()));
        m.set_persistent_error(None);
        assert!(m.stop().is_ok());
    }
}
