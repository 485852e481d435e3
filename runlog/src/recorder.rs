//! The one builder of a run's log, whatever runs the team: `run` feeds it from the nodes in its
//! process ([`Recorder::status`] after every control tick, the organizers' adoptions, the
//! standstills), `launch` and `report LOGFILE` from the recorded LCM traffic
//! ([`crate::recording`]). The rules that turn what the robots say into samples and events —
//! a mode change is a status whose mode differs from the robot's last, a robot silent for
//! [`STATUS_SILENCE_S`] is lost until heard again, a formation is logged once per digest, a
//! sample holds each robot's newest status and the logic's newest output — are written here
//! once, so the same run gives the same samples and events on both front ends. What only one
//! front end can know (`run`'s transition reasons, the organizers' places and notes, the
//! approach events) it adds as the same typed [`Event`]s.

use crate::{
    Event, EventKind, ModeCause, RobotMode, RobotSample, RunHeader, RunLog, RunOutcome, Sample,
};
use comms::RobotStatusMsg;
use control::robot::TransitionReason;
use vocabulary::{Mode, StandstillReason};

/// A robot whose statuses (100 Hz) the recorder has not heard for this long is recorded as
/// lost ([`RobotMode::Lost`]) until it is heard again, s: its last status, held, would credit
/// a killed robot with pushing to the end of the run.
pub const STATUS_SILENCE_S: f64 = 1.0;

/// What the control logic last said, as a sample holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogicState {
    /// The carrot `[x, y, θ]`, when the producer knows it (the wire's wrench does not carry
    /// it: the sample's reference is then the object's pose).
    pub reference: Option<[f64; 3]>,
    /// The desired wrench, object frame S.
    pub wrench: [f64; 3],
    /// Path progress in [0, 1].
    pub progress: f64,
    /// The identified load `[friction force N, friction torque N·m, force σ N]`, when known.
    pub load_estimate: Option<[f64; 3]>,
}

impl From<&comms::DesiredWrenchMsg> for LogicState {
    fn from(w: &comms::DesiredWrenchMsg) -> Self {
        Self {
            reference: None,
            wrench: w.f_d,
            progress: w.progress,
            load_estimate: None,
        }
    }
}

/// A run log as it is built (see the module documentation).
#[derive(Debug, Clone)]
pub struct Recorder {
    header: RunHeader,
    eval_path: estimation::Path,
    status: Vec<Option<RobotStatusMsg>>,
    /// Time of each robot's last status.
    heard_at: Vec<Option<f64>>,
    /// Whether each robot is recorded as lost.
    lost: Vec<bool>,
    /// Where in `events` each formation digest was logged.
    formations: Vec<(u64, usize)>,
    logic: Option<LogicState>,
    samples: Vec<Sample>,
    events: Vec<Event>,
}

impl Recorder {
    /// A recorder of the run `header` describes, path errors measured against `eval_path`.
    pub fn new(header: RunHeader, eval_path: estimation::Path) -> Self {
        let n = header.robots;
        Self {
            header,
            eval_path,
            status: vec![None; n],
            heard_at: vec![None; n],
            lost: vec![false; n],
            formations: Vec::new(),
            logic: None,
            samples: Vec::new(),
            events: Vec::new(),
        }
    }

    /// The run's description.
    pub fn header(&self) -> &RunHeader {
        &self.header
    }

    /// The header, to amend (a rebuild's provenance).
    pub fn header_mut(&mut self) -> &mut RunHeader {
        &mut self.header
    }

    /// The samples so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The events so far.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Robot `s.robot`'s status at `t`; `reason` is why its mode changed, when the producer
    /// knows it. A status of a robot outside the team is ignored (the rebuild counts those).
    pub fn status(&mut self, t: f64, s: &RobotStatusMsg, reason: Option<TransitionReason>) {
        let robot = s.robot as usize;
        let Some(slot) = self.status.get_mut(robot) else {
            return;
        };
        let before = if self.lost[robot] {
            Some(RobotMode::Lost)
        } else {
            slot.as_ref().map(|o| RobotMode::Mode(o.mode))
        };
        *slot = Some(s.clone());
        self.heard_at[robot] = Some(t);
        self.lost[robot] = false;
        if before != Some(RobotMode::Mode(s.mode)) {
            self.events.push(Event {
                t,
                robot: Some(robot),
                kind: EventKind::Mode {
                    from: before,
                    to: RobotMode::Mode(s.mode),
                    reason: reason.map(ModeCause::Transition),
                },
            });
        }
        if let Some(digest) = s.formation
            && !self.formations.iter().any(|&(d, _)| d == digest)
        {
            self.formations.push((digest, self.events.len()));
            self.events.push(Event {
                t,
                robot: None,
                kind: EventKind::Formation {
                    digest,
                    positions: Vec::new(),
                    reported_by: Some(robot),
                },
            });
        }
    }

    /// The team adopted formation `digest` with the robots at `positions` (robot order, on the
    /// outline) at `t`. A digest a status reported first gets its places added; a digest
    /// logged with places is not logged again.
    pub fn formation(&mut self, t: f64, digest: u64, positions: Vec<f64>) {
        if let Some(&(_, at)) = self.formations.iter().find(|&&(d, _)| d == digest) {
            if let EventKind::Formation {
                positions: known,
                reported_by,
                ..
            } = &mut self.events[at].kind
                && known.is_empty()
            {
                *known = positions;
                *reported_by = None;
            }
            return;
        }
        self.formations.push((digest, self.events.len()));
        self.events.push(Event {
            t,
            robot: None,
            kind: EventKind::Formation {
                digest,
                positions,
                reported_by: None,
            },
        });
    }

    /// Robot `robot` is gone at `t` (`why`: the fault that stopped it, or the silence):
    /// recorded lost until it is heard again.
    pub fn lost(&mut self, t: f64, robot: usize, why: ModeCause) {
        if robot >= self.lost.len() || self.lost[robot] {
            return;
        }
        self.lost[robot] = true;
        let last = self.status[robot].as_ref().map_or(Mode::Idle, |s| s.mode);
        self.events.push(Event {
            t,
            robot: Some(robot),
            kind: EventKind::Mode {
                from: Some(RobotMode::Mode(last)),
                to: RobotMode::Lost,
                reason: Some(why),
            },
        });
    }

    /// Node `source` latched a standstill at `t` (the team stops).
    pub fn standstill(&mut self, t: f64, source: u32, reason: StandstillReason) {
        let robot = (source as usize) < self.header.robots;
        self.events.push(Event {
            t,
            robot: robot.then_some(source as usize),
            kind: EventKind::Safety { source, reason },
        });
    }

    /// What the control logic last said.
    pub fn logic(&mut self, state: LogicState) {
        self.logic = Some(state);
    }

    /// Any other event.
    pub fn event(&mut self, e: Event) {
        self.events.push(e);
    }

    /// A sample at `t` of the object at `object` and robot `i` at `pose_of(i)` (NaN where the
    /// source did not see it), with every robot's newest status and the logic's newest
    /// output. Robots silent for [`STATUS_SILENCE_S`] are recorded lost first.
    pub fn sample(&mut self, t: f64, object: [f64; 3], pose_of: impl Fn(usize) -> [f64; 3]) {
        let n = self.header.robots;
        for i in 0..n {
            if self.heard_at[i].is_some_and(|h| t - h > STATUS_SILENCE_S) {
                self.lost(t, i, ModeCause::Silent(STATUS_SILENCE_S));
            }
        }
        let robots = (0..n)
            .map(|i| {
                let pose = pose_of(i);
                if self.lost[i] {
                    return RobotSample {
                        pose,
                        mode: RobotMode::Lost,
                        f_des: 0.0,
                        f_meas: 0.0,
                        orientation_error: 0.0,
                        lateral_error: 0.0,
                    };
                }
                let st = self.status[i].as_ref();
                RobotSample {
                    pose,
                    mode: RobotMode::Mode(st.map_or(Mode::Idle, |s| s.mode)),
                    f_des: st.map_or(0.0, |s| s.f_des),
                    f_meas: st.map_or(0.0, |s| s.f_meas),
                    orientation_error: st.map_or(0.0, |s| s.orientation_error),
                    lateral_error: st.map_or(0.0, |s| s.lateral_error),
                }
            })
            .collect();
        let logic = self.logic.unwrap_or(LogicState {
            reference: None,
            wrench: [0.0; 3],
            progress: 0.0,
            load_estimate: None,
        });
        self.samples.push(Sample {
            t,
            object,
            reference: logic.reference.unwrap_or(object),
            path_error: self
                .eval_path
                .closest_point(geometry::Vec2::new(object[0], object[1]))
                .distance,
            progress: logic.progress,
            wrench: logic.wrench,
            robots,
            load_estimate: logic.load_estimate,
        });
    }

    /// The log, ended with `outcome`; events in time order (stable: simultaneous events keep
    /// the order they were recorded in).
    pub fn finish(mut self, outcome: RunOutcome) -> RunLog {
        self.events.sort_by(|a, b| a.t.total_cmp(&b.t));
        RunLog {
            header: self.header,
            samples: self.samples,
            events: self.events,
            outcome,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(n: usize) -> RunHeader {
        RunHeader {
            version: crate::RUNLOG_VERSION,
            scenario: "t".into(),
            seed: 1,
            organizer: "force".into(),
            object_shape: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            path: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
            lab: [[-1.0, -1.0], [2.0, 2.0]],
            robot_radius: 0.05,
            sensor_length: 0.01,
            max_force: 5.0,
            robots: n,
            sample_period: 0.1,
            object_friction_force: None,
            provenance: None,
        }
    }

    fn recorder(n: usize) -> Recorder {
        let path = estimation::Path::new(
            vec![
                geometry::Pose2::new(0.0, 0.0, 0.0),
                geometry::Pose2::new(1.0, 0.0, 0.0),
            ],
            0.3,
        )
        .unwrap();
        Recorder::new(header(n), path)
    }

    fn status(robot: u32, mode: Mode, formation: Option<u64>) -> RobotStatusMsg {
        RobotStatusMsg {
            robot,
            stamp: 0.0,
            mode,
            formation,
            in_contact: false,
            near_target: false,
            f_des: 1.5,
            f_meas: 1.25,
            pose: [0.0; 3],
            lateral_error: 0.0,
            orientation_error: 0.0,
            allocation_infeasible: false,
            standstill: None,
        }
    }

    fn modes(r: &Recorder) -> Vec<(f64, Option<RobotMode>, RobotMode)> {
        r.events()
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Mode { from, to, .. } => Some((e.t, *from, *to)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_mode_change_is_logged_once_with_its_reason() {
        let mut r = recorder(1);
        r.status(0.01, &status(0, Mode::Idle, None), None);
        r.status(0.02, &status(0, Mode::Idle, None), None);
        r.status(
            0.03,
            &status(0, Mode::Push, None),
            Some(TransitionReason::ContactDetected),
        );
        let m = modes(&r);
        assert_eq!(
            m,
            vec![
                (0.01, None, RobotMode::Mode(Mode::Idle)),
                (
                    0.03,
                    Some(RobotMode::Mode(Mode::Idle)),
                    RobotMode::Mode(Mode::Push)
                ),
            ]
        );
        assert!(matches!(
            &r.events()[1].kind,
            EventKind::Mode {
                reason: Some(ModeCause::Transition(TransitionReason::ContactDetected)),
                ..
            }
        ));
    }

    #[test]
    fn a_silent_robot_is_lost_until_heard_again() {
        let mut r = recorder(2);
        r.status(0.0, &status(0, Mode::Push, None), None);
        r.status(0.0, &status(1, Mode::Push, None), None);
        r.status(1.5, &status(1, Mode::Push, None), None);
        r.sample(1.5, [0.5, 0.0, 0.0], |_| [0.0; 3]);
        let s = &r.samples()[0];
        assert_eq!(s.robots[0].mode, RobotMode::Lost);
        assert_eq!(s.robots[0].f_des, 0.0);
        assert_eq!(s.robots[1].mode, RobotMode::Mode(Mode::Push));
        assert_eq!(s.robots[1].f_des, 1.5);
        r.status(1.6, &status(0, Mode::Push, None), None);
        assert_eq!(
            modes(&r)[2..],
            [
                (1.5, Some(RobotMode::Mode(Mode::Push)), RobotMode::Lost),
                (1.6, Some(RobotMode::Lost), RobotMode::Mode(Mode::Push)),
            ]
        );
        // Lost once, however often sampled silent.
        r.lost(1.7, 1, ModeCause::Stopped);
        r.lost(1.8, 1, ModeCause::Stopped);
        r.sample(3.0, [0.5, 0.0, 0.0], |_| [0.0; 3]);
        let lost_events = modes(&r).iter().filter(|m| m.2 == RobotMode::Lost).count();
        assert_eq!(lost_events, 3, "{:?}", modes(&r));
    }

    #[test]
    fn a_formation_is_logged_once_and_gains_its_places() {
        let mut r = recorder(2);
        r.status(1.0, &status(1, Mode::Navigate, Some(7)), None);
        r.formation(1.1, 7, vec![0.1, 0.2]);
        r.formation(1.2, 7, vec![0.3, 0.4]);
        r.status(1.3, &status(0, Mode::Navigate, Some(7)), None);
        r.formation(2.0, 9, vec![0.5, 0.6]);
        r.status(2.1, &status(0, Mode::Navigate, Some(9)), None);
        let f: Vec<_> = r
            .events()
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Formation {
                    digest,
                    positions,
                    reported_by,
                } => Some((e.t, *digest, positions.clone(), *reported_by)),
                _ => None,
            })
            .collect();
        assert_eq!(
            f,
            vec![
                (1.0, 7, vec![0.1, 0.2], None),
                (2.0, 9, vec![0.5, 0.6], None)
            ]
        );
    }

    #[test]
    fn a_sample_holds_the_logic_output_or_the_object_as_reference() {
        let mut r = recorder(1);
        r.sample(0.1, [0.5, 0.25, 0.0], |_| [f64::NAN; 3]);
        r.logic(LogicState {
            reference: Some([0.6, 0.0, 0.0]),
            wrench: [1.0, 2.0, 3.0],
            progress: 0.5,
            load_estimate: Some([1.0, 0.1, 0.2]),
        });
        r.sample(0.2, [0.5, 0.25, 0.0], |_| [f64::NAN; 3]);
        let [a, b] = r.samples() else { panic!() };
        assert_eq!(a.reference, [0.5, 0.25, 0.0]);
        assert_eq!(a.wrench, [0.0; 3]);
        assert!((a.path_error - 0.25).abs() < 1e-12);
        assert_eq!(a.robots[0].mode, RobotMode::Mode(Mode::Idle));
        assert!(a.robots[0].pose[0].is_nan());
        assert_eq!(b.reference, [0.6, 0.0, 0.0]);
        assert_eq!(b.progress, 0.5);
        assert_eq!(b.load_estimate, Some([1.0, 0.1, 0.2]));
    }

    #[test]
    fn events_end_in_time_order_and_strangers_are_ignored() {
        let mut r = recorder(1);
        r.event(Event {
            t: 2.0,
            robot: None,
            kind: EventKind::Fault { fault: "f".into() },
        });
        r.status(1.0, &status(0, Mode::Idle, None), None);
        r.status(1.0, &status(5, Mode::Idle, None), None);
        r.standstill(1.5, 0, StandstillReason::WrenchStale { age_s: 1.0 });
        let log = r.finish(RunOutcome {
            success: false,
            completion_time: None,
            reason: "x".into(),
            end: crate::RunEnd::Other,
            end_time: 2.0,
            wall_time: 0.0,
        });
        let t: Vec<f64> = log.events.iter().map(|e| e.t).collect();
        assert_eq!(t, vec![1.0, 1.5, 2.0]);
    }
}
