//! Scripted load cell.

use super::lock;
use crate::{Clock, Device, ForceSample, HalError, LoadCell, ManualClock, SampleStatus, Time};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// A load-cell fault to inject.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadCellFault {
    /// `read` returns this error.
    ReadError(HalError),
    /// The previous sample again, with status [`SampleStatus::Stale`] and its old stamp.
    Stale,
    /// A sample with status `Valid` but a NaN force (garbage that passed the status check).
    Nan,
    /// A sample with status [`SampleStatus::Fault`] (the sensor's diagnostic bits).
    StatusFault,
}

#[derive(Debug, Clone, PartialEq)]
enum Step {
    /// A force stamped with the clock's time at read.
    Force(f64),
    /// A fully given sample.
    Sample(ForceSample),
    Fault(LoadCellFault),
}

type Generator = Box<dyn FnMut(Time) -> f64 + Send>;

struct State {
    queue: VecDeque<Step>,
    constant: Option<f64>,
    generator: Option<Generator>,
    persistent: Option<LoadCellFault>,
    last: Option<ForceSample>,
    reads: u64,
}

/// Scripted load cell. Each `read` takes, in order of precedence: the persistent fault if set; the
/// next scripted step (force, sample or fault); the generator `f(now)`; the constant force; else
/// [`HalError::NotReady`].
#[derive(Clone)]
pub struct MockLoadCell {
    state: Arc<Mutex<State>>,
    clock: ManualClock,
}

impl std::fmt::Debug for MockLoadCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = lock(&self.state);
        f.debug_struct("MockLoadCell")
            .field("pending", &s.queue.len())
            .field("constant", &s.constant)
            .field("persistent", &s.persistent)
            .field("reads", &s.reads)
            .finish()
    }
}

impl MockLoadCell {
    /// A load cell stamping with `clock`, nothing scripted.
    pub fn new(clock: ManualClock) -> Self {
        Self {
            state: Arc::new(Mutex::new(State {
                queue: VecDeque::new(),
                constant: None,
                generator: None,
                persistent: None,
                last: None,
                reads: 0,
            })),
            clock,
        }
    }

    /// Queues a valid reading of `force_n` N, stamped when read.
    pub fn push_force(&self, force_n: f64) {
        lock(&self.state).queue.push_back(Step::Force(force_n));
    }

    /// Queues valid readings, stamped when read.
    pub fn push_forces(&self, forces: impl IntoIterator<Item = f64>) {
        lock(&self.state)
            .queue
            .extend(forces.into_iter().map(Step::Force));
    }

    /// Queues a sample exactly as given (stamp and status included).
    pub fn push_sample(&self, sample: ForceSample) {
        lock(&self.state).queue.push_back(Step::Sample(sample));
    }

    /// Queues a one-shot fault.
    pub fn push_fault(&self, fault: LoadCellFault) {
        lock(&self.state).queue.push_back(Step::Fault(fault));
    }

    /// While `Some`, every read yields this fault (the queue is not consumed).
    pub fn set_persistent_fault(&self, fault: Option<LoadCellFault>) {
        lock(&self.state).persistent = fault;
    }

    /// Force returned when the queue is empty and no generator is set; `None` = `NotReady`.
    pub fn set_constant(&self, force_n: Option<f64>) {
        lock(&self.state).constant = force_n;
    }

    /// Force as a function of the read time, used when the queue is empty.
    pub fn set_generator(&self, f: impl FnMut(Time) -> f64 + Send + 'static) {
        lock(&self.state).generator = Some(Box::new(f));
    }

    /// Removes the generator.
    pub fn clear_generator(&self) {
        lock(&self.state).generator = None;
    }

    /// Number of `read` calls so far.
    pub fn reads(&self) -> u64 {
        lock(&self.state).reads
    }

    /// Number of scripted steps not yet consumed.
    pub fn pending(&self) -> usize {
        lock(&self.state).queue.len()
    }
}

fn apply_fault(
    fault: &LoadCellFault,
    last: Option<ForceSample>,
    now: Time,
) -> Result<ForceSample, HalError> {
    match fault {
        LoadCellFault::ReadError(e) => Err(e.clone()),
        LoadCellFault::Stale => match last {
            Some(prev) => Ok(ForceSample {
                status: SampleStatus::Stale,
                ..prev
            }),
            None => Err(HalError::NotReady {
                device: Device::LoadCell,
            }),
        },
        LoadCellFault::Nan => Ok(ForceSample::valid(now, f64::NAN)),
        LoadCellFault::StatusFault => Ok(ForceSample {
            stamp: now,
            force_n: last.map_or(0.0, |s| s.force_n),
            status: SampleStatus::Fault,
        }),
    }
}

impl LoadCell for MockLoadCell {
    fn read(&mut self) -> Result<ForceSample, HalError> {
        let now = self.clock.now();
        let mut s = lock(&self.state);
        s.reads += 1;
        let result = if let Some(fault) = &s.persistent {
            apply_fault(fault, s.last, now)
        } else if let Some(step) = s.queue.pop_front() {
            match step {
                Step::Force(f) => Ok(ForceSample::valid(now, f)),
                Step::Sample(sample) => Ok(sample),
                Step::Fault(fault) => apply_fault(&fault, s.last, now),
            }
        } else if let Some(g) = s.generator.as_mut() {
            Ok(ForceSample::valid(now, g(now)))
        } else if let Some(c) = s.constant {
            Ok(ForceSample::valid(now, c))
        } else {
            Err(HalError::NotReady {
                device: Device::LoadCell,
            })
        };
        if let Ok(sample) = result {
            s.last = Some(sample);
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn scripted_then_generator_then_constant() {
        let clock = ManualClock::new(Time::ZERO);
        let mut lc = MockLoadCell::new(clock.clone());
        assert_eq!(
            lc.read(),
            Err(HalError::NotReady {
                device: Device::LoadCell
            })
        );
        lc.push_forces([1.0, 2.0]);
        clock.advance(Duration::from_millis(10));
        let a = lc.read().unwrap();
        assert_eq!(
            (a.force_n, a.stamp, a.status),
            (1.0, Time::from_millis(10), SampleStatus::Valid)
        );
        assert_eq!(lc.read().unwrap().force_n, 2.0);
        lc.set_constant(Some(0.25));
        assert_eq!(lc.read().unwrap().force_n, 0.25);
        lc.set_generator(|t| t.as_secs_f64() * 10.0);
        assert!((lc.read().unwrap().force_n - 0.1).abs() < 1e-12);
        lc.clear_generator();
        assert_eq!(lc.read().unwrap().force_n, 0.25);
        assert_eq!(lc.reads(), 6);
    }

    #[test]
    fn injected_faults() {
        let clock = ManualClock::new(Time::ZERO);
        let mut lc = MockLoadCell::new(clock.clone());
        lc.push_force(1.0);
        lc.push_fault(LoadCellFault::Stale);
        lc.push_fault(LoadCellFault::Nan);
        lc.push_fault(LoadCellFault::StatusFault);
        lc.push_fault(LoadCellFault::ReadError(HalError::Timeout {
            device: Device::LoadCell,
        }));
        lc.push_force(4.0);
        let first = lc.read().unwrap();
        clock.advance(Duration::from_millis(10));
        let stale = lc.read().unwrap();
        assert_eq!(stale.status, SampleStatus::Stale);
        assert_eq!(stale.stamp, first.stamp);
        let nan = lc.read().unwrap();
        assert!(nan.force_n.is_nan() && !nan.is_usable());
        assert_eq!(lc.read().unwrap().status, SampleStatus::Fault);
        assert!(matches!(lc.read(), Err(HalError::Timeout { .. })));
        assert_eq!(lc.read().unwrap().force_n, 4.0);
        lc.set_persistent_fault(Some(LoadCellFault::Nan));
        lc.push_force(5.0);
        assert!(lc.read().unwrap().force_n.is_nan());
        assert_eq!(lc.pending(), 1);
        lc.set_persistent_fault(None);
        assert_eq!(lc.read().unwrap().force_n, 5.0);
    }
}
