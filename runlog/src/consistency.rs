//! A log is input: `report` takes it from a file that may be damaged, edited or forged. Beyond
//! its header's ranges ([`crate::RunHeader::validate`]) it must agree with itself: samples with
//! values a run records, events in time order about robots the run has, and an outcome that the
//! samples bear out. [`crate::RunLog::validate`] runs these checks; each error names the sample,
//! the event or the outcome field.

use crate::metrics::MODE_LOST;
use crate::{LogError, RunLog};

/// How far the object may end from the path's last pose in a log that claims success, m. A run
/// completes when the control logic, on the tracked object, is within its finish tolerance
/// (`LogicConfig::finish_tolerance`, 5 cm by default) of the end; the recorded true pose may lie
/// beyond it by the tracking error and the motion since the last sample. A quarter metre is far
/// beyond every tolerance a scenario uses and far short of any path.
pub const SUCCESS_REACH_M: f64 = 0.25;

/// Slack on time comparisons between the outcome and the samples, s (rounding of times written
/// as decimals).
const TIME_SLACK_S: f64 = 1e-6;

fn known_mode(code: u8) -> bool {
    code == MODE_LOST || control::robot::Mode::from_code(code).is_some()
}

impl RunLog {
    /// Every sample's object pose finite, progress in [0, 1], path error finite and ≥ 0, and
    /// every robot's mode a known code.
    pub(crate) fn check_sample_values(&self) -> Result<(), LogError> {
        for (index, s) in self.samples.iter().enumerate() {
            let bad = |problem: String| LogError::Sample {
                index,
                t: s.t,
                problem,
            };
            if !s.object.iter().all(|v| v.is_finite()) {
                return Err(bad(format!("object pose {:?} is not finite", s.object)));
            }
            if !(0.0..=1.0).contains(&s.progress) {
                return Err(bad(format!("progress {} is not in [0, 1]", s.progress)));
            }
            if !(s.path_error.is_finite() && s.path_error >= 0.0) {
                return Err(bad(format!(
                    "path error {} is not a finite distance ≥ 0",
                    s.path_error
                )));
            }
            if let Some((i, r)) = s.robots.iter().enumerate().find(|(_, r)| !known_mode(r.mode)) {
                return Err(bad(format!("robot {i} has mode code {}, no mode", r.mode)));
            }
        }
        Ok(())
    }

    /// Events at finite times ≥ 0, in time order, not after the run's end (plus a sample
    /// period: a recording's events come between its thinned samples), and about robots the
    /// header has.
    pub(crate) fn check_events(&self) -> Result<(), LogError> {
        let latest = self.outcome.end_time + self.header.sample_period + TIME_SLACK_S;
        let mut previous = 0.0;
        for (index, e) in self.events.iter().enumerate() {
            let bad = |problem: String| LogError::Event {
                index,
                kind: e.kind.clone(),
                t: e.t,
                problem,
            };
            if !(e.t.is_finite() && e.t >= 0.0) {
                return Err(bad("its time is not a finite number ≥ 0".into()));
            }
            if e.t < previous {
                return Err(bad(format!(
                    "comes before the previous event at {previous} s: events are in time order"
                )));
            }
            if e.t > latest {
                return Err(bad(format!(
                    "comes after the run's end at {} s",
                    self.outcome.end_time
                )));
            }
            if let Some(r) = e.robot
                && r >= self.header.robots
            {
                return Err(bad(format!(
                    "is about robot {r}; the run has {} robots (0 to {})",
                    self.header.robots,
                    self.header.robots.saturating_sub(1)
                )));
            }
            previous = e.t;
        }
        Ok(())
    }

    /// The outcome's times finite and ≥ 0; success exactly when there is a completion time; the
    /// run's end not before its last sample; a completion within the samples' span, with the
    /// object then within [`SUCCESS_REACH_M`] of the path's end.
    pub(crate) fn check_outcome(&self) -> Result<(), LogError> {
        let o = &self.outcome;
        let bad = |problem: String| Err(LogError::Outcome(problem));
        if !(o.end_time.is_finite() && o.end_time >= 0.0) {
            return bad(format!(
                "end_time {} s is not a finite time ≥ 0",
                o.end_time
            ));
        }
        if !(o.wall_time.is_finite() && o.wall_time >= 0.0) {
            return bad(format!(
                "wall_time {} s is not a finite time ≥ 0",
                o.wall_time
            ));
        }
        if let Some(last) = self.samples.last()
            && last.t > o.end_time + TIME_SLACK_S
        {
            return bad(format!(
                "end_time {} s comes before the last sample at {} s",
                o.end_time, last.t
            ));
        }
        match (o.success, o.completion_time) {
            (true, None) => bad("success without a completion time".into()),
            (false, Some(t)) => bad(format!("a completion time ({t} s) but no success")),
            (false, None) => Ok(()),
            (true, Some(t)) => {
                if !(t.is_finite() && t >= 0.0) {
                    return bad(format!(
                        "completion_time {t} s is not a finite time ≥ 0"
                    ));
                }
                if t > o.end_time + TIME_SLACK_S {
                    return bad(format!(
                        "completion_time {t} s comes after end_time {} s",
                        o.end_time
                    ));
                }
                // The object when the run completed: the last sample up to then.
                let Some(at) = self
                    .samples
                    .iter()
                    .take_while(|s| s.t <= t + TIME_SLACK_S)
                    .last()
                else {
                    return bad(format!(
                        "completion at {t} s, before the first sample: no sample shows it"
                    ));
                };
                let Some(end) = self.header.path.last() else {
                    return bad("success on an empty path".into());
                };
                let d = (at.object[0] - end[0]).hypot(at.object[1] - end[1]);
                if d > SUCCESS_REACH_M {
                    return bad(format!(
                        "success at {t} s, but the object (sample at {} s) is {d:.3} m from the path's end, beyond {SUCCESS_REACH_M} m",
                        at.t
                    ));
                }
                Ok(())
            }
        }
    }
}
