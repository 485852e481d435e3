//! A log is input: `report` takes it from a file that may be damaged, edited or forged. Beyond
//! its header's ranges ([`crate::RunHeader::validate`]) it must agree with itself: samples with
//! values a run records, events in time order about robots the run has, and an outcome that the
//! samples bear out. [`crate::RunLog::validate`] runs these checks; each error names the sample,
//! the event or the outcome field.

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

impl RunLog {
    /// Every sample's object pose finite, progress in [0, 1], path error finite and ≥ 0 (a
    /// robot's mode is checked as the log is read: [`crate::RobotMode`] holds no other).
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
                kind: e.kind.name().to_string(),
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
        // The typed end agrees with the success (a mismatch of success and completion time is
        // named below).
        if o.success == o.completion_time.is_some()
            && o.success != (o.end == crate::RunEnd::Completed)
        {
            return bad(format!(
                "success is {} but the run's end is {:?}",
                o.success, o.end
            ));
        }
        match (o.success, o.completion_time) {
            (true, None) => bad("success without a completion time".into()),
            (false, Some(t)) => bad(format!("a completion time ({t} s) but no success")),
            (false, None) => Ok(()),
            (true, Some(t)) => {
                if !(t.is_finite() && t >= 0.0) {
                    return bad(format!("completion_time {t} s is not a finite time ≥ 0"));
                }
                // A recording's completion is the truth frame the logic's `finished` came
                // after, up to a sample period past its last (thinned) sample.
                if t > o.end_time + self.header.sample_period + TIME_SLACK_S {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Event, RobotSample, RunHeader, RunOutcome, Sample};
    use proptest::prelude::*;

    const N: usize = 4;
    const DT: f64 = 0.1;
    const SAMPLES: usize = 101;

    /// A consistent log: the object goes from x = 0 to the path's end at x = 1 over 10 s and
    /// the run succeeds at the end; one event per robot.
    fn good() -> RunLog {
        let robot = RobotSample {
            pose: [0.0; 3],
            mode: crate::RobotMode::Mode(control::robot::Mode::Push),
            f_des: 1.0,
            f_meas: 1.0,
            orientation_error: 0.0,
            lateral_error: 0.0,
        };
        let samples = (0..SAMPLES)
            .map(|k| {
                let x = k as f64 / (SAMPLES - 1) as f64;
                Sample {
                    t: k as f64 * DT,
                    object: [x, 0.0, 0.0],
                    reference: [x, 0.0, 0.0],
                    path_error: 0.0,
                    progress: x,
                    wrench: [1.0, 0.0, 0.0],
                    robots: vec![robot; N],
                    load_estimate: None,
                }
            })
            .collect();
        let end = (SAMPLES - 1) as f64 * DT;
        RunLog {
            header: RunHeader {
                version: crate::RUNLOG_VERSION,
                scenario: "unit".into(),
                seed: 1,
                organizer: "force".into(),
                object_shape: vec![[-0.2, -0.1], [0.2, -0.1], [0.2, 0.1], [-0.2, 0.1]],
                path: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
                lab: [[-2.0, -2.0], [2.0, 2.0]],
                robot_radius: 0.135,
                sensor_length: 0.03,
                max_force: 5.0,
                robots: N,
                sample_period: DT,
                object_friction_force: None,
                provenance: None,
            },
            samples,
            events: (0..N)
                .map(|i| Event {
                    t: i as f64,
                    robot: Some(i),
                    kind: crate::EventKind::Mode {
                        from: Some(crate::RobotMode::Mode(control::robot::Mode::Idle)),
                        to: crate::RobotMode::Mode(control::robot::Mode::Push),
                        reason: None,
                    },
                })
                .collect(),
            outcome: RunOutcome {
                success: true,
                completion_time: Some(end),
                reason: "path completed".into(),
                end: crate::RunEnd::Completed,
                end_time: end,
                wall_time: 1.0,
            },
        }
    }

    fn error(change: impl Fn(&mut RunLog)) -> String {
        let mut log = good();
        change(&mut log);
        match log.validate() {
            Ok(()) => "accepted".into(),
            Err(e) => e.to_string(),
        }
    }

    /// Logs wrong in one way each (outcome, events, samples, header: forged or damaged values
    /// and their neighbours), each refused with the problem named.
    #[test]
    fn inconsistent_logs_are_refused_by_name() {
        good().validate().unwrap();
        type Change = Box<dyn Fn(&mut RunLog)>;
        let cases: Vec<(&str, Change)> = vec![
            (
                "completion_time -5",
                Box::new(|l| l.outcome.completion_time = Some(-5.0)),
            ),
            (
                "comes after end_time",
                Box::new(|l| l.outcome.completion_time = Some(11.0)),
            ),
            (
                "completion_time NaN",
                Box::new(|l| l.outcome.completion_time = Some(f64::NAN)),
            ),
            (
                "success without",
                Box::new(|l| l.outcome.completion_time = None),
            ),
            ("but no success", Box::new(|l| l.outcome.success = false)),
            (
                "from the path's end",
                Box::new(|l| l.outcome.completion_time = Some(2.0)),
            ),
            ("end_time", Box::new(|l| l.outcome.end_time = f64::INFINITY)),
            (
                "before the last sample",
                Box::new(|l| l.outcome.end_time = 5.0),
            ),
            ("wall_time", Box::new(|l| l.outcome.wall_time = -1.0)),
            (
                "the run's end is",
                Box::new(|l| l.outcome.end = crate::RunEnd::TimeLimit),
            ),
            ("robot 99", Box::new(|l| l.events[0].robot = Some(99))),
            ("time order", Box::new(|l| l.events[3].t = 0.5)),
            ("finite", Box::new(|l| l.events[1].t = f64::NAN)),
            ("after the run's end", Box::new(|l| l.events[3].t = 50.0)),
            ("progress", Box::new(|l| l.samples[3].progress = 1.5)),
            (
                "object pose",
                Box::new(|l| l.samples[3].object[1] = f64::NAN),
            ),
            ("path error", Box::new(|l| l.samples[3].path_error = -1.0)),
            // A bow tie: a self-intersecting outline.
            (
                "simple polygon",
                Box::new(|l| {
                    l.header.object_shape = vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]
                }),
            ),
        ];
        for (expect, change) in cases {
            let e = error(change);
            assert!(e.contains(expect), "{expect}: {e}");
        }
        // A lost robot is a mode a log may hold.
        let e = error(|l| l.samples[9].robots[1].mode = crate::RobotMode::Lost);
        assert_eq!(e, "accepted");
    }

    proptest! {
        /// Against the rule computed here on its own: an event about robot `r` at time `t`
        /// (appended last) is accepted exactly when the robot exists and the time is in
        /// [last event, end + a sample period]; a completion at `c` exactly when the object's
        /// last sample up to `c` (x = ⌊c / DT⌋ / 100 along the path) is within reach of the end.
        #[test]
        fn events_and_completions_are_accepted_exactly_when_consistent(
            r in 0usize..200, t in -5.0..20.0f64, c in -5.0..15.0f64,
        ) {
            let end = (SAMPLES - 1) as f64 * DT;
            let e = error(|l| l.events.push(Event {
                t, robot: Some(r), kind: crate::EventKind::Setup { note: runtime::nodes::organizer::SetupNote::NoTrackingYet },
            }));
            let ok = r < N && t >= (N - 1) as f64 && t <= end + DT + 1e-6;
            prop_assert_eq!(e == "accepted", ok, "robot {} at {} s: {}", r, t, e);

            let e = error(|l| l.outcome.completion_time = Some(c));
            let reached = c >= 0.0 && c <= end + DT + 1e-6 && {
                let k = ((c + 1e-6) / DT).floor().min((SAMPLES - 1) as f64);
                1.0 - k / (SAMPLES - 1) as f64 <= SUCCESS_REACH_M
            };
            prop_assert_eq!(e == "accepted", reached, "completion {} s: {}", c, e);
        }
    }
}
