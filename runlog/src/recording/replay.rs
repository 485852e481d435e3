//! A run log rebuilt from a recording's events: the header found and trusted, then every
//! event checked (authenticated, of this run, from the sender allowed to send it, not a
//! duplicate) and handed to the run's [`Recorder`].

use super::header::{HeaderProblem, header_from};
use super::{
    FUTURE_SLACK_S, LogEvent, RUN_HEADER, RecordedHeader, RecordingError, WORLD_TRUTH, headerless,
    read_log,
};
use crate::recorder::{LogicState, Recorder};
use crate::{Event, RunEnd, RunHeader, RunLog, RunOutcome, Sample};
use comms::Message;
use comms::auth::Authenticator;
use comms::wire::decode_message;
use runtime::channels;
use runtime::channels::{WORLD_ID, is_logic, is_robot_node};
use std::path::Path;

/// How a recording is read back.
#[derive(Debug, Clone, Copy, Default)]
pub struct RebuildOptions<'a> {
    /// The run key: only events whose tag verifies count ([`comms::auth`]).
    pub key: Option<&'a comms::auth::RunKey>,
    /// Take the run header with this run id (the launcher rebuilding its own run); `None`:
    /// the first header.
    pub run_id: Option<u32>,
    /// The roster to verify a signed recording against (a keystore's); `None`: the roster the
    /// recording's header carries, which proves who sent what relative to that roster only.
    pub roster: Option<&'a comms::roster::Roster>,
    /// The run's description for a recording without a run header (a run no launcher started,
    /// e.g. on hardware: [`crate::hardware::header_from_scenario`]); its samples then come from
    /// the tracking stream (`TRACKING`) and the log says so ([`crate::Provenance`]).
    pub without_header: Option<&'a RecordedHeader>,
    /// The run's id, to verify a signed recording without a run header against `roster`.
    pub run: Option<comms::signed::RunId>,
    /// The launcher's private key (of `roster`'s keystore, or the run's `keys/`): what reads
    /// a recording made with pair MACs, whose events carry a tag for the launcher and for no
    /// third party.
    pub launcher_key: Option<&'a comms::roster::SigningKey>,
}

/// A run log rebuilt from a recording, with what the reader should be told.
#[derive(Debug, Clone)]
pub struct Rebuilt {
    /// The run log.
    pub log: RunLog,
    /// Problems found on the way (corrupt, unauthenticated, misfiled events …): print them.
    pub warnings: Vec<String>,
    /// The events that failed authentication, per claimed sender.
    pub auth_failures: comms::auth::AuthFailures,
    /// How the events were authenticated and how many verified (`None`: not at all).
    pub auth_note: Option<String>,
}

/// Rebuilds a [`RunLog`] from a recording's events (see the module documentation).
pub fn run_log_from_events(
    events: &[LogEvent],
    path: &str,
    opts: RebuildOptions<'_>,
) -> Result<Rebuilt, RecordingError> {
    let mut auth = comms::auth::AuthFailures::default();
    let mut found = None;
    let mut first_problem = None;
    let mut other_headers = 0u64;
    for e in events {
        let Some(prefix) = e.channel.strip_suffix(RUN_HEADER) else {
            continue;
        };
        match header_from(e, opts.key, opts.roster, opts.launcher_key) {
            Ok((h, _)) if opts.run_id.is_some() && h.run_id != opts.run_id => other_headers += 1,
            Ok((h, a)) => {
                if found.is_none() {
                    found = Some((prefix.to_owned(), h, a));
                } else if found
                    .as_ref()
                    .is_some_and(|(_, f, _)| f.run_id != h.run_id || f.run != h.run)
                {
                    other_headers += 1;
                }
            }
            Err(p) => {
                if matches!(p, HeaderProblem::Unauthentic) {
                    auth.record(&e.data);
                }
                first_problem.get_or_insert(p);
            }
        }
    }
    let hardware = found.is_none() && first_problem.is_none() && opts.without_header.is_some();
    if hardware && let Some(without) = opts.without_header {
        found = Some(headerless::adopt(events, path, without, &opts)?);
    }
    let Some((prefix, rec, authenticator)) = found else {
        return Err(match first_problem {
            None => RecordingError::NoHeader {
                path: path.to_owned(),
            },
            Some(HeaderProblem::Unauthentic) => RecordingError::Unauthentic {
                path: path.to_owned(),
            },
            Some(HeaderProblem::OtherRoster) => RecordingError::OtherRoster {
                path: path.to_owned(),
            },
            Some(HeaderProblem::Tagged) => RecordingError::KeyNeeded {
                path: path.to_owned(),
            },
            Some(HeaderProblem::Json(reason)) => RecordingError::BadHeader {
                path: path.to_owned(),
                reason,
            },
            Some(HeaderProblem::Pair(reason)) => RecordingError::PairKeys {
                path: path.to_owned(),
                reason,
            },
        });
    };
    let mut replay = Replay::new(prefix, rec, authenticator, hardware, path, auth)?;
    for e in events {
        replay.push(e);
    }
    let wall_time = match (events.first(), events.last()) {
        (Some(a), Some(z)) => (z.utime.saturating_sub(a.utime)) as f64 * 1e-6,
        _ => 0.0,
    };
    replay.finish(
        path,
        events.len(),
        wall_time,
        other_headers,
        opts.roster.is_some(),
    )
}

/// The rebuild's pass over a recording once its header is known, fed one event at a time: the
/// whole recording ([`run_log_from_events`]) and a launch as it goes on ([`crate::follow`])
/// are built by the same code, so the live view shows what the report will.
pub(crate) struct Replay {
    prefix: String,
    rec: RecordedHeader,
    authenticator: Option<Authenticator>,
    hardware: bool,
    b: Recorder,
    /// When the logic said `finished` with the object at the path's end.
    finished_at: Option<f64>,
    /// The first standstill (the run's end).
    standstill: Option<(u32, vocabulary::StandstillReason)>,
    /// The world time of the newest truth frame (the recording's clock).
    last_truth: f64,
    last_object: Option<[f64; 3]>,
    /// Samples come from the simulator's truth, or on hardware from the tracking stream,
    /// whose stamps (the bridge's clock) are counted from its first frame.
    sample_channel: &'static str,
    time_zero: Option<f64>,
    next_sample: f64,
    count: Counts,
    /// Duplicated and reordered packets are judged as the bus judges them.
    filter: comms::sequence::SequenceFilter,
    auth: comms::auth::AuthFailures,
}

impl Replay {
    /// A replay of the run `rec` describes, its events on channels under `prefix`; `auth`
    /// holds the failures found while looking for the header.
    pub(crate) fn new(
        prefix: String,
        rec: RecordedHeader,
        authenticator: Option<Authenticator>,
        hardware: bool,
        path: &str,
        auth: comms::auth::AuthFailures,
    ) -> Result<Self, RecordingError> {
        rec.validate().map_err(|e| RecordingError::BadHeader {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        let poses: Vec<geometry::Pose2> = rec
            .header
            .path
            .iter()
            .map(|p| geometry::Pose2::new(p[0], p[1], p[2]))
            .collect();
        let eval_path = estimation::Path::new(poses, rec.characteristic_radius).map_err(|e| {
            RecordingError::BadPath {
                path: path.to_owned(),
                reason: e.to_string(),
            }
        })?;
        // The log is written in this program's version, whichever the recording's header has.
        let header = RunHeader {
            version: crate::RUNLOG_VERSION,
            ..rec.header.clone()
        };
        let b = Recorder::new(header, eval_path);
        Ok(Self {
            prefix,
            rec,
            authenticator,
            hardware,
            b,
            finished_at: None,
            standstill: None,
            last_truth: 0.0,
            last_object: None,
            sample_channel: if hardware {
                channels::TRACKING
            } else {
                WORLD_TRUTH
            },
            time_zero: None,
            next_sample: f64::NEG_INFINITY,
            count: Counts::default(),
            filter: comms::sequence::SequenceFilter::new(),
            auth,
        })
    }

    /// The run's description.
    pub(crate) fn header(&self) -> &RunHeader {
        self.b.header()
    }

    /// The samples so far.
    pub(crate) fn samples(&self) -> &[Sample] {
        self.b.samples()
    }

    /// The events so far.
    pub(crate) fn events(&self) -> &[Event] {
        self.b.events()
    }

    /// Takes one event.
    pub(crate) fn push(&mut self, e: &LogEvent) {
        let Some(ch) = e.channel.strip_prefix(self.prefix.as_str()) else {
            return;
        };
        if ch == RUN_HEADER {
            return;
        }
        let (count, b, rec) = (&mut self.count, &mut self.b, &self.rec);
        let data = match &self.authenticator {
            Some(a) => match a.open(&e.channel, &e.data) {
                Some(d) => {
                    count.verified += 1;
                    d
                }
                None => {
                    self.auth.record(&e.data);
                    return;
                }
            },
            None => &e.data[..],
        };
        let (h, msg) = match decode_message(data) {
            Ok(v) => v,
            Err(comms::wire::DecodeError::TrailingBytes(n, _))
                if self.authenticator.is_none() && comms::auth::looks_like_trailer(n) =>
            {
                count.tagged += 1;
                return;
            }
            Err(_) => {
                count.corrupt += 1;
                return;
            }
        };
        if rec
            .run_id
            .is_some_and(|r| comms::sequence::run_id_of(h.session) != r)
        {
            count.other_run += 1;
            return;
        }
        let v = self.filter.check(
            h.sender,
            h.session,
            ch,
            h.seq,
            msg.is_state(),
            self.authenticator.is_some(),
        );
        if v != comms::sequence::Verdict::Deliver {
            return;
        }
        let n = rec.header.robots;
        let sample_channel = self.sample_channel;
        match (ch, msg) {
            (c, Message::Tracking(mut truth)) if c == sample_channel && h.sender == WORLD_ID => {
                if self.hardware {
                    // The tracker reports the robots it sees: any subset of the team.
                    if truth.robots.iter().any(|r| r.robot as usize >= n) {
                        count.misfiled += 1;
                        return;
                    }
                    let t0 = *self.time_zero.get_or_insert(truth.stamp);
                    truth.stamp -= t0;
                    if !(truth.stamp > self.last_truth || count.truth == 0) {
                        count.backwards += 1;
                        return;
                    }
                } else if truth.robots.len() != n {
                    // One odd frame is ignored; a header that disagrees with every frame is
                    // refused at the end.
                    count.odd_truth.get_or_insert(truth.robots.len());
                    count.misfiled += 1;
                    return;
                }
                // A stamp ahead of the receive clock since the previous frame is refused:
                // obeyed, it would end the run early (time limit) or jump the samples.
                if let Some(t0) = rec.world_started_utime
                    && truth.stamp > e.utime.saturating_sub(t0) as f64 * 1e-6 + FUTURE_SLACK_S
                {
                    count.future += 1;
                    return;
                }
                count.truth += 1;
                self.last_truth = truth.stamp;
                self.last_object = truth.object.or(self.last_object);
                let Some(object) = truth.object else {
                    // A frame that did not see the object gives no sample (the tracker's
                    // dropout; the simulator always sees it).
                    count.unseen += 1;
                    return;
                };
                // Thin to the header's period (the world may publish faster); tracking frames
                // jitter, so on hardware a frame a quarter period early still fills the slot.
                let early = if self.hardware {
                    0.25 * rec.header.sample_period
                } else {
                    1e-9
                };
                if truth.stamp + early < self.next_sample {
                    return;
                }
                self.next_sample = truth.stamp + rec.header.sample_period;
                let pose_of = |i: usize| {
                    truth
                        .robots
                        .iter()
                        .find(|r| r.robot as usize == i)
                        .map_or([f64::NAN; 3], |r| r.pose)
                };
                b.sample(truth.stamp, object, pose_of);
            }
            (channels::STATUS, Message::RobotStatus(s))
                if is_robot_node(h.sender, s.robot) && (s.robot as usize) < n =>
            {
                b.status(self.last_truth, &s, None)
            }
            (channels::WRENCH, Message::DesiredWrench(w)) if is_logic(h.sender) => {
                if w.finished && self.finished_at.is_none() {
                    if self.last_object.is_some_and(|o| rec.at_path_end(o)) {
                        self.finished_at = Some(self.last_truth);
                    } else {
                        count.early_finish += 1;
                    }
                }
                b.logic(LogicState::from(&w));
            }
            (channels::STANDSTILL, Message::Standstill(s)) if s.source == h.sender => {
                if self.standstill.is_none() {
                    self.standstill = Some((s.source, s.reason));
                }
                b.standstill(self.last_truth, s.source, s.reason);
            }
            (c, _)
                if c == sample_channel
                    || matches!(
                        c,
                        channels::STATUS | channels::WRENCH | channels::STANDSTILL
                    ) =>
            {
                count.misfiled += 1
            }
            _ => {}
        }
    }

    /// The run log of the events taken, with what the reader should be told: `total` events
    /// in the recording over `wall_time` s, `other_headers` headers of other runs, a keystore's
    /// roster given or not.
    fn finish(
        self,
        path: &str,
        total: usize,
        wall_time: f64,
        other_headers: u64,
        roster_given: bool,
    ) -> Result<Rebuilt, RecordingError> {
        let Self {
            rec,
            authenticator,
            hardware,
            mut b,
            count,
            auth,
            finished_at,
            standstill,
            ..
        } = self;
        let n = rec.header.robots;
        if b.samples().is_empty() && !auth.is_empty() {
            // A key mismatch with the world: name it, not the missing samples it causes.
            return Err(RecordingError::NoAuthenticSamples {
                path: path.to_owned(),
                failures: auth.summary(),
            });
        }
        if let (0, Some(truth)) = (count.truth, count.odd_truth) {
            return Err(RecordingError::RobotCount {
                path: path.to_owned(),
                header: n,
                truth,
            });
        }
        let mut warnings = count.warnings(total);
        if hardware {
            let lacks = headerless::lacks(count.truth, count.unseen);
            warnings.push(format!(
                "no {RUN_HEADER}: the run's description is the scenario's given; poses come from {} (the tracker's word, not a simulator's truth); the recording lacks: {}",
                channels::TRACKING,
                lacks.join("; ")
            ));
            b.header_mut().provenance = Some(crate::Provenance {
                poses_from: channels::TRACKING.into(),
                lacks,
            });
        }
        if other_headers > 0 {
            warnings.push(format!(
                "the recording holds {other_headers} run header(s) of other runs on the same channels: their packets were left out"
            ));
        }
        if rec.finish_tolerance.is_none() {
            warnings.push(
                "the recording has no finish tolerance (made before the end-of-path check): `finished` was taken as sent".into(),
            );
        }
        let roster = authenticator
            .as_ref()
            .and_then(|a| a.verifier())
            .map(|v| v.roster());
        warnings.extend(match roster {
            Some(r) => auth.lines_named(|id| r.name_of(id).map(String::from)),
            None => auth.lines(),
        });
        let auth_note = authenticator.as_ref().map(|a| match a {
            Authenticator::Signed { verifier, .. } => format!(
                "{} of {total} events verified: each signed by the participant its sender id belongs to ({} participants; roster {}), for run {}",
                count.verified,
                verifier.roster().file().participants.len(),
                if roster_given {
                    "of the keystore given"
                } else {
                    "recorded in the run header, not checked against a keystore (give --keys)"
                },
                verifier.run()
            ),
            Authenticator::PairMac { verifier, .. } => format!(
                "{} of {total} events verified with the launcher's pair keys: each from the participant its sender id belongs to, as the launcher received it ({} participants; roster {}), for run {}",
                count.verified,
                verifier.roster().file().participants.len(),
                if roster_given {
                    "of the keystore given"
                } else {
                    "recorded in the run header"
                },
                verifier.run()
            ),
            Authenticator::Shared(_) => format!(
                "{} of {total} events verified with the shared run key (any key holder could have sent them)",
                count.verified,
            ),
        });
        for w in &warnings {
            tracing::warn!(path, "{w}");
        }
        let end_time = b.samples().last().map_or(0.0, |s| s.t);
        let (end, mut reason) = match (&finished_at, standstill) {
            (Some(_), _) => (RunEnd::Completed, "path completed".to_string()),
            (None, Some((source, reason))) => (
                RunEnd::Standstill { source, reason },
                format!("standstill from {source}: {reason}"),
            ),
            (None, None) if end_time >= rec.time_limit => (
                RunEnd::TimeLimit,
                format!("time limit of {} s reached", rec.time_limit),
            ),
            (None, None) => (
                RunEnd::Other,
                "recording ended before the path was completed".into(),
            ),
        };
        let success = end == RunEnd::Completed;
        if !success && !auth.is_empty() {
            reason = format!("{reason} ({})", auth.summary());
        }
        Ok(Rebuilt {
            log: b.finish(RunOutcome {
                success,
                completion_time: finished_at,
                reason,
                end,
                end_time,
                wall_time,
            }),
            warnings,
            auth_failures: auth,
            auth_note,
        })
    }
}

/// Events a rebuild left out, by why.
#[derive(Debug, Default)]
struct Counts {
    /// World truth frames used.
    truth: u64,
    /// The robot count of the first truth frame that disagreed with the header.
    odd_truth: Option<usize>,
    corrupt: u64,
    tagged: u64,
    other_run: u64,
    misfiled: u64,
    early_finish: u64,
    /// Events whose signature or tag verified.
    verified: u64,
    /// Truth frames stamped ahead of the receive clock.
    future: u64,
    /// Sampled frames that did not see the object.
    unseen: u64,
    /// Tracking frames stamped before the previous one (a restarted bridge's new clock).
    backwards: u64,
}

impl Counts {
    fn warnings(&self, total: usize) -> Vec<String> {
        let mut out = Vec::new();
        if self.corrupt > 0 {
            out.push(format!(
                "{} of {total} events are corrupt (do not decode): skipped",
                self.corrupt
            ));
        }
        if self.tagged > 0 {
            out.push(format!(
                "{} events carry an authentication tag: the run had a key; give it with --key-file to use them",
                self.tagged
            ));
        }
        if self.other_run > 0 {
            out.push(format!(
                "{} events belong to another run on the same channels: left out",
                self.other_run
            ));
        }
        if self.misfiled > 0 {
            out.push(format!(
                "{} events came from a sender that may not send them (e.g. a status about robot i not from robot i's node): ignored",
                self.misfiled
            ));
        }
        if self.future > 0 {
            out.push(format!(
                "{} world truth frames were stamped more than {FUTURE_SLACK_S} s after the time since the world was started: refused",
                self.future
            ));
        }
        if self.backwards > 0 {
            out.push(format!(
                "{} tracking frames were stamped before the one before them (a restarted bridge?): left out",
                self.backwards
            ));
        }
        if self.early_finish > 0 {
            out.push(format!(
                "{} `finished` wrenches came while the object was not at the path's end: ignored",
                self.early_finish
            ));
        }
        out
    }
}

/// Reads a recording and rebuilds its run log; the file's damage is among the warnings.
pub fn read_recording(path: &Path, opts: RebuildOptions<'_>) -> Result<Rebuilt, RecordingError> {
    let read = read_log(path)?;
    let mut rebuilt = run_log_from_events(&read.events, &path.display().to_string(), opts)?;
    let mut notes = read.notes();
    notes.append(&mut rebuilt.warnings);
    rebuilt.warnings = notes;
    Ok(rebuilt)
}

/// Recordings made in memory, as the launcher would record them, to rebuild from.
#[cfg(test)]
pub(crate) mod rebuild_tests {
    use super::*;
    use crate::recording::{LogWriter, STATUS_SILENCE_S, parse_events};
    use crate::{EventKind, RobotMode};
    use comms::auth::RunKey;
    use comms::wire::{Header, encode_message};
    use comms::{DesiredWrenchMsg, Mode, RobotStatusMsg, TrackedRobot, TrackingMsg};
    use runtime::channels::{LOGIC_ID, robot_node_id};
    use std::collections::BTreeMap;

    const PREFIX: &str = "R/";
    const N: usize = 2;

    fn recorded(run_id: Option<u32>) -> RecordedHeader {
        RecordedHeader {
            header: RunHeader {
                version: crate::RUNLOG_VERSION,
                scenario: "unit".into(),
                seed: 1,
                organizer: "force".into(),
                object_shape: vec![[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]],
                path: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
                lab: [[-2.0, -2.0], [3.0, 2.0]],
                robot_radius: 0.1,
                sensor_length: 0.05,
                max_force: 5.0,
                robots: N,
                sample_period: 0.01,
                object_friction_force: None,
                provenance: None,
            },
            characteristic_radius: 0.5,
            time_limit: 100.0,
            finish_tolerance: Some(0.05),
            run_id,
            run: None,
            auth: None,
            world_started_utime: None,
        }
    }

    pub(crate) fn header_for_tests() -> RecordedHeader {
        recorded(None)
    }

    /// Writes events as the run's processes would send them.
    struct Rec {
        w: LogWriter<Vec<u8>>,
        key: Option<RunKey>,
        seq: BTreeMap<(u32, u64), u64>,
        run_id: Option<u32>,
        utime: i64,
    }

    impl Rec {
        fn new(key: Option<RunKey>, run_id: Option<u32>) -> Self {
            let mut r = Self {
                w: LogWriter::new(Vec::new()),
                key,
                seq: BTreeMap::new(),
                run_id,
                utime: 0,
            };
            r.header(&recorded(run_id));
            r
        }

        /// A recorder that writes no run header (a hardware run's `lcm-logger`).
        fn bare() -> Self {
            Self {
                w: LogWriter::new(Vec::new()),
                key: None,
                seq: BTreeMap::new(),
                run_id: None,
                utime: 0,
            }
        }

        /// A motion-capture frame from `sender` on `TRACKING`: the object at `(x, y)` if seen,
        /// the robots `seen` at `(x − 0.3, robot)`.
        fn tracking(&mut self, sender: u32, t: f64, object: Option<[f64; 2]>, seen: &[u32]) {
            let x = object.map_or(0.0, |o| o[0]);
            let m = Message::Tracking(TrackingMsg {
                stamp: t,
                object: object.map(|o| [o[0], o[1], 0.0]),
                robots: seen
                    .iter()
                    .map(|&robot| TrackedRobot {
                        robot,
                        pose: [x - 0.3, f64::from(robot), 0.0],
                    })
                    .collect(),
            });
            self.send(sender, 1, None, channels::TRACKING, m);
        }

        fn raw(&mut self, channel: &str, mut data: Vec<u8>, sign: bool) {
            let wire = format!("{PREFIX}{channel}");
            if let (Some(k), true) = (&self.key, sign) {
                k.sign(&wire, &mut data);
            }
            self.utime += 1000;
            self.w.write(self.utime, &wire, &data).unwrap();
        }

        fn header(&mut self, h: &RecordedHeader) {
            self.raw(RUN_HEADER, serde_json::to_vec(h).unwrap(), true);
        }

        /// `msg` from `sender`'s session `session` with the next number (or `seq`).
        fn send(&mut self, sender: u32, session: u64, seq: Option<u64>, ch: &str, msg: Message) {
            let session = comms::sequence::session_for(self.run_id, session);
            let next = self.seq.entry((sender, session)).or_default();
            let seq = seq.unwrap_or_else(|| {
                *next += 1;
                *next - 1
            });
            let h = Header {
                sender,
                session,
                seq,
                sent_at: 0.0,
            };
            self.raw(ch, encode_message(&h, &msg).unwrap(), true);
        }

        fn truth(&mut self, t: f64, x: f64) {
            let robots = (0..N as u32)
                .map(|robot| TrackedRobot {
                    robot,
                    pose: [x - 0.3, f64::from(robot), 0.0],
                })
                .collect();
            let m = Message::Tracking(TrackingMsg {
                stamp: t,
                object: Some([x, 0.0, 0.0]),
                robots,
            });
            self.send(WORLD_ID, 1, None, WORLD_TRUTH, m);
        }

        fn status(&mut self, sender: u32, robot: u32, mode: u8) {
            self.status_in(sender, robot, mode, None);
        }

        /// A status of a robot working in `formation`.
        fn status_in(&mut self, sender: u32, robot: u32, mode: u8, formation: Option<u64>) {
            let m = Message::RobotStatus(RobotStatusMsg {
                robot,
                stamp: 0.0,
                mode: Mode::from_code(mode).expect("a mode's code"),
                formation,
                in_contact: false,
                near_target: false,
                f_des: 0.0,
                f_meas: 0.0,
                pose: [0.0; 3],
                lateral_error: 0.0,
                orientation_error: 0.0,
                allocation_infeasible: false,
                standstill: None,
            });
            self.send(sender, 1, None, channels::STATUS, m);
        }

        fn wrench(&mut self, sender: u32, finished: bool) {
            let m = Message::DesiredWrench(DesiredWrenchMsg {
                stamp: 0.0,
                f_d: [1.0, 0.0, 0.0],
                lookahead: Vec::new(),
                progress: 0.5,
                finished,
            });
            self.send(sender, 1, None, channels::WRENCH, m);
        }

        fn events(self) -> Vec<LogEvent> {
            parse_events(&self.w.finish().unwrap(), "mem").unwrap()
        }
    }

    fn rebuild(ev: &[LogEvent], key: Option<&RunKey>) -> Result<Rebuilt, RecordingError> {
        run_log_from_events(
            ev,
            "mem",
            RebuildOptions {
                key,
                run_id: None,
                roster: None,
                ..Default::default()
            },
        )
    }

    proptest::proptest! {
        /// `run` feeds the run's recorder from its nodes, a launch's rebuild from the recorded
        /// traffic: the same statuses (modes, formations, silences), wrenches and truth frames
        /// give the same samples and the same events either way.
        #[test]
        fn the_rebuild_and_a_direct_feed_give_the_same_log(
            steps in proptest::collection::vec((0u8..7, 0u8..7, 0u8..3), 1..200),
            quiet_from in 0usize..150,
            quiet_steps in 0usize..120,
        ) {
            let h = recorded(None);
            let poses = h
                .header
                .path
                .iter()
                .map(|p| geometry::Pose2::new(p[0], p[1], p[2]))
                .collect();
            let eval = estimation::Path::new(poses, h.characteristic_radius).unwrap();
            let mut direct = Recorder::new(h.header.clone(), eval);
            let mut r = Rec::new(None, None);
            let mut last_truth = 0.0;
            for (k, &(m0, m1, formation)) in steps.iter().enumerate() {
                let t = 0.02 * k as f64;
                let x = k as f64 / steps.len() as f64;
                // Robot 1 falls silent for a stretch (past the silence rule's second when long).
                let quiet = (quiet_from..quiet_from + quiet_steps).contains(&k);
                let statuses = [(0u32, m0, true), (1, m1, !quiet)];
                for (robot, mode, heard) in statuses {
                    if !heard {
                        continue;
                    }
                    let f = (formation > 0).then_some(u64::from(formation));
                    r.status_in(robot_node_id(robot as usize), robot, mode, f);
                    let msg = RobotStatusMsg {
                        robot,
                        stamp: 0.0,
                        mode: Mode::from_code(mode).unwrap(),
                        formation: f,
                        in_contact: false,
                        near_target: false,
                        f_des: 0.0,
                        f_meas: 0.0,
                        pose: [0.0; 3],
                        lateral_error: 0.0,
                        orientation_error: 0.0,
                        allocation_infeasible: false,
                        standstill: None,
                    };
                    direct.status(last_truth, &msg, None);
                }
                if k % 3 == 0 {
                    r.wrench(LOGIC_ID, false);
                    direct.logic(LogicState::from(&DesiredWrenchMsg {
                        stamp: 0.0,
                        f_d: [1.0, 0.0, 0.0],
                        lookahead: Vec::new(),
                        progress: 0.5,
                        finished: false,
                    }));
                }
                r.truth(t, x);
                direct.sample(t, [x, 0.0, 0.0], |i| [x - 0.3, i as f64, 0.0]);
                last_truth = t;
            }
            let rebuilt = rebuild(&r.events(), None).unwrap().log;
            let fed = direct.finish(rebuilt.outcome.clone());
            proptest::prop_assert_eq!(&rebuilt.samples, &fed.samples);
            proptest::prop_assert_eq!(&rebuilt.events, &fed.events);
        }

        /// The live view's rebuild ([`crate::follow`]): fed one event at a time, it holds at
        /// every event a prefix of the whole recording's rebuild, and at the end all of it:
        /// with or without a key, wherever the run header came, with mode changes, repeated
        /// packets, a `finished` wrench and a standstill among the events.
        #[test]
        fn the_follower_holds_a_prefix_of_the_whole_rebuild_at_every_event(
            steps in proptest::collection::vec((1u8..6, 1u8..6, 0u8..8), 1..60),
            header_at in 0usize..400,
            keyed in proptest::prelude::any::<bool>(),
        ) {
            let key = keyed.then(|| RunKey::new(&[9; 32]).unwrap());
            let mut r = Rec::new(key.clone(), None);
            let n_steps = steps.len();
            for (k, &(m0, m1, extra)) in steps.iter().enumerate() {
                let x = k as f64 / n_steps as f64;
                r.truth(0.01 * k as f64, x);
                r.status(robot_node_id(0), 0, m0);
                r.status(robot_node_id(1), 1, m1);
                match extra {
                    // The same status again (the bus's duplicate): dropped by the filter.
                    0 => r.send(robot_node_id(1), 1, Some(0), channels::STATUS, Message::RobotStatus(RobotStatusMsg {
                        robot: 1, stamp: 0.0, mode: Mode::from_code(m0).unwrap(), formation: None, in_contact: false,
                        near_target: false, f_des: 0.0, f_meas: 0.0, pose: [0.0; 3],
                        lateral_error: 0.0, orientation_error: 0.0,
                        allocation_infeasible: false, standstill: None,
                    })),
                    1 => r.wrench(LOGIC_ID, k + 1 == n_steps),
                    2 => r.send(robot_node_id(0), 1, None, channels::STANDSTILL,
                        Message::Standstill(comms::StandstillMsg {
                            source: robot_node_id(0),
                            reason: comms::StandstillReason::External(
                                comms::ExternalSource::Operator,
                            ),
                        })),
                    _ => {}
                }
            }
            let mut ev = r.events();
            // Rec writes the header first: move it.
            let h = ev.remove(0);
            ev.insert(header_at.min(ev.len()), h);
            let whole = rebuild(&ev, key.as_ref()).unwrap().log;
            proptest::prop_assert!(!whole.samples.is_empty());
            let mut f = crate::follow::Follower::new("mem", crate::follow::FollowOptions {
                key: key.clone(),
                ..Default::default()
            });
            for e in ev {
                f.push(e).unwrap();
                let (s, e) = (f.samples(), f.events());
                proptest::prop_assert!(s.len() <= whole.samples.len());
                proptest::prop_assert_eq!(s, &whole.samples[..s.len()]);
                proptest::prop_assert!(e.len() <= whole.events.len());
                proptest::prop_assert_eq!(e, &whole.events[..e.len()]);
            }
            proptest::prop_assert_eq!(f.header(), Some(&whole.header));
            proptest::prop_assert_eq!(f.samples(), &whole.samples[..]);
            proptest::prop_assert_eq!(f.events(), &whole.events[..]);
        }
    }

    /// Without its key the follower builds nothing (as the whole rebuild refuses the run).
    #[test]
    fn the_follower_without_the_key_builds_nothing() {
        let key = RunKey::new(&[9; 32]).unwrap();
        let mut r = Rec::new(Some(key), None);
        for k in 0..10 {
            r.truth(0.01 * k as f64, 0.0);
            r.status(robot_node_id(0), 0, 2);
        }
        let mut f = crate::follow::Follower::new("mem", Default::default());
        for e in r.events() {
            f.push(e).unwrap();
        }
        assert!(f.header().is_none() && f.samples().is_empty() && f.events().is_empty());
    }

    /// A hardware run: no run header, no world truth; the tracking stream (stamped on the
    /// bridge's clock, from 1000 s) with dropouts, the robots' statuses and the logic's
    /// wrench. The description is the scenario's; the path runs along x, so the tracked
    /// object's path error is its |y|.
    #[test]
    fn a_hardware_recording_reports_from_the_tracking_stream() {
        let mut r = Rec::bare();
        let t0 = 1000.0;
        // 2 s at 50 Hz: the object moves along x at 0.5 m/s, 1 cm off the path, unseen in
        // every fifth frame; robot 1 unseen in every third.
        for k in 0..100 {
            let t = t0 + 0.02 * k as f64;
            r.status(robot_node_id(0), 0, 4);
            r.status(robot_node_id(1), 1, 4);
            let object = (k % 5 != 4).then_some([0.005 * k as f64, 0.01]);
            let seen: &[u32] = if k % 3 == 2 { &[0] } else { &[0, 1] };
            r.tracking(WORLD_ID, t, object, seen);
        }
        // A frame from someone else than the world (the bridge's id) is refused, as is the
        // simulator's truth channel, which has no say on hardware.
        r.tracking(robot_node_id(0), t0 + 5.0, Some([0.0, 0.5]), &[0]);
        r.truth(7.0, 0.0);
        // At the path's end, the logic says finished.
        r.tracking(WORLD_ID, t0 + 2.0, Some([0.99, 0.01]), &[0, 1]);
        r.wrench(LOGIC_ID, true);
        let ev = r.events();
        let mut description = recorded(None);
        description.header.sample_period = crate::hardware::HARDWARE_SAMPLE_PERIOD_S;
        let out = run_log_from_events(
            &ev,
            "mem",
            RebuildOptions {
                without_header: Some(&description),
                ..Default::default()
            },
        )
        .unwrap();
        let log = &out.log;
        log.validate().unwrap();
        // One sample per frame that saw the object: 80 of the 100, and the last.
        assert_eq!(log.samples.len(), 81);
        assert_eq!(log.samples[0].t, 0.0);
        for s in &log.samples {
            assert!(
                (s.path_error - 0.01).abs() < 1e-9,
                "{}: {}",
                s.t,
                s.path_error
            );
            let k = (s.t / 0.02).round() as usize;
            assert_eq!(
                s.robots[1].pose[0].is_nan(),
                k % 3 == 2 && k < 100,
                "t = {}",
                s.t
            );
            assert_eq!(s.robots[0].mode, RobotMode::Mode(Mode::Push));
        }
        assert!(log.outcome.success, "{:?}", log.outcome);
        assert!((log.outcome.completion_time.unwrap() - 2.0).abs() < 1e-9);
        let p = log.header.provenance.as_ref().expect("provenance");
        assert_eq!(p.poses_from, "TRACKING");
        assert!(
            p.lacks
                .iter()
                .any(|l| l.contains("20 of 101 tracking frames did not see"))
        );
        assert!(out.warnings.iter().any(|w| w.contains("no RUN_HEADER")));
        assert!(out.warnings.iter().any(|w| w.contains("may not send them")));
        let m = crate::metrics::Metrics::from_log(log).unwrap();
        assert!((m.path_error_max_m - 0.01).abs() < 1e-9);
        assert_eq!(m.provenance.as_ref(), Some(p));

        // Without the scenario's description the error says what to give.
        let e = run_log_from_events(&ev, "mem", RebuildOptions::default()).unwrap_err();
        assert!(e.to_string().contains("report --scenario"), "{e}");
        // A keystore without the run's id cannot verify anything: said so.
        let roster = comms::roster::Roster::from_keys(vec![(
            "world".into(),
            vec![WORLD_ID],
            comms::roster::new_key().unwrap().verifying_key(),
        )])
        .unwrap();
        let e = run_log_from_events(
            &ev,
            "mem",
            RebuildOptions {
                without_header: Some(&description),
                roster: Some(&roster),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(matches!(e, RecordingError::RunIdNeeded { .. }), "{e}");
        // Nothing on TRACKING: nothing to sample.
        let mut r = Rec::bare();
        r.status(robot_node_id(0), 0, 4);
        let e = run_log_from_events(
            &r.events(),
            "mem",
            RebuildOptions {
                without_header: Some(&description),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(matches!(e, RecordingError::NoTracking { .. }), "{e}");
    }

    /// A recording with a run header is read as before, its tracking stream ignored, even when
    /// a scenario is given.
    #[test]
    fn a_run_header_wins_over_the_scenario() {
        let mut r = Rec::new(None, None);
        r.truth(0.0, 0.0);
        r.tracking(WORLD_ID, 0.0, Some([0.0, 0.3]), &[0, 1]);
        r.truth(0.01, 0.0);
        let description = recorded(None);
        let out = run_log_from_events(
            &r.events(),
            "mem",
            RebuildOptions {
                without_header: Some(&description),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(out.log.samples.len(), 2);
        assert!(out.log.samples.iter().all(|s| s.path_error == 0.0));
        assert_eq!(out.log.header.provenance, None);
    }

    /// One forged `finished` at 12 s once ended a run as a success, though the object never
    /// moved. Only the logic's `finished` with the object at the end counts.
    #[test]
    fn finished_counts_only_from_the_logic_at_the_path_end() {
        let mut r = Rec::new(None, None);
        r.truth(0.0, 0.0);
        r.wrench(robot_node_id(0), true); // not the logic
        r.wrench(LOGIC_ID, true); // the logic, object at the start
        r.truth(0.01, 0.0);
        let out = rebuild(&r.events(), None).unwrap();
        assert!(!out.log.outcome.success, "{:?}", out.log.outcome);
        assert!(
            out.warnings
                .iter()
                .any(|w| w.contains("not at the path's end"))
        );
        assert!(out.warnings.iter().any(|w| w.contains("may not send them")));
        let mut r = Rec::new(None, None);
        r.truth(0.0, 0.0);
        r.truth(5.0, 0.99);
        r.wrench(LOGIC_ID, true);
        let out = rebuild(&r.events(), None).unwrap();
        assert!(out.log.outcome.success, "{:?}", out.log.outcome);
        assert_eq!(out.log.outcome.completion_time, Some(5.0));
    }

    /// After `--kill-robot 1@push` robot 1's last status (Push) was once held to the end,
    /// 146.8 s of push time for a robot lost at 12.5 s. A robot not heard for
    /// [`STATUS_SILENCE_S`] is recorded as lost until it is heard again, whatever the silence.
    #[test]
    fn a_silent_robot_is_recorded_lost_and_its_push_time_stops() {
        for silence in [1.5, 3.0, 20.0] {
            let mut r = Rec::new(None, None);
            let dt = 0.01;
            let quiet_from = 2.0;
            let steps = ((quiet_from + silence + 1.0) / dt) as usize;
            for k in 0..steps {
                let t = k as f64 * dt;
                r.status(robot_node_id(0), 0, 4);
                // Robot 1 pushes, falls silent at 2 s for `silence`, then is heard again.
                if t < quiet_from || t >= quiet_from + silence {
                    r.status(robot_node_id(1), 1, 4);
                }
                r.truth(t, 0.0);
            }
            let out = rebuild(&r.events(), None).unwrap();
            let log = &out.log;
            let lost = |s: &crate::Sample| s.robots[1].mode.is_lost();
            // Lost from a second into the silence to its end (to a sample or two: a status
            // is heard at the truth frame before it).
            let (from, to) = (quiet_from + STATUS_SILENCE_S, quiet_from + silence);
            for s in &log.samples {
                if (s.t - from).abs() > 2.5 * dt && (s.t - to).abs() > 2.5 * dt {
                    let expect = s.t > from && s.t < to;
                    assert_eq!(lost(s), expect, "silence {silence}: t = {}", s.t);
                }
            }
            let m = crate::metrics::Metrics::from_log(log).unwrap();
            let heard = log.samples.len() as f64 * dt - (silence - STATUS_SILENCE_S);
            assert!(
                (m.robots[1].push_time_s - heard).abs() < 3.0 * dt,
                "silence {silence}: push time {} s, heard {heard} s",
                m.robots[1].push_time_s
            );
            // The team was pushing all along: robot 0 and the team figures see no gap.
            assert_eq!(m.outside_push_share, Some(0.0));
            assert!(log.events.iter().any(|e| e.robot == Some(1)
                && matches!(
                    e.kind,
                    EventKind::Mode {
                        to: RobotMode::Lost,
                        ..
                    }
                )));
            log.validate().unwrap();
        }
    }

    /// A status re-published under another sender once kept a dead robot "alive". A status
    /// about robot i counts only from robot i's node.
    #[test]
    fn statuses_are_filed_by_their_sender() {
        let mut r = Rec::new(None, None);
        r.status(robot_node_id(0), 0, 4);
        r.status(robot_node_id(0), 1, 4); // robot 0's node speaking for robot 1
        r.truth(0.0, 0.0);
        let out = rebuild(&r.events(), None).unwrap();
        let s = &out.log.samples[0];
        assert_eq!(
            (s.robots[0].mode, s.robots[1].mode),
            (RobotMode::Mode(Mode::Push), RobotMode::Mode(Mode::Idle))
        );
    }

    /// One packet with the world's id and a new session, or sequence number 2^62, once made
    /// the recorder drop every genuine world packet after it.
    #[test]
    fn a_stray_world_packet_does_not_end_the_samples() {
        let mut r = Rec::new(None, None);
        r.truth(0.0, 0.0);
        let stray = Message::Tracking(TrackingMsg {
            stamp: 0.005,
            object: Some([0.0; 3]),
            robots: Vec::new(),
        });
        r.send(WORLD_ID, 99, None, WORLD_TRUTH, stray.clone());
        r.send(WORLD_ID, 1, Some(1 << 62), WORLD_TRUTH, stray);
        for k in 1..50 {
            r.truth(0.01 * f64::from(k), 0.0);
        }
        let out = rebuild(&r.events(), None);
        // A stray frame listing no robots is ignored.
        let out = out.unwrap();
        assert_eq!(out.log.samples.len(), 50, "genuine samples all kept");
        assert!(out.warnings.iter().any(|w| w.contains("may not send them")));
        let mut r = Rec::new(None, None);
        r.truth(0.0, 0.0);
        let stray = Message::Tracking(TrackingMsg {
            stamp: 0.005,
            object: Some([0.0; 3]),
            robots: (0..N as u32)
                .map(|robot| TrackedRobot {
                    robot,
                    pose: [0.0; 3],
                })
                .collect(),
        });
        r.send(WORLD_ID, 99, None, WORLD_TRUTH, stray.clone());
        r.send(WORLD_ID, 1, Some(1 << 62), WORLD_TRUTH, stray);
        for k in 1..50 {
            r.truth(0.01 * f64::from(k), 0.0);
        }
        let out = rebuild(&r.events(), None).unwrap();
        assert_eq!(out.log.samples.len(), 50, "genuine samples all kept");
    }

    /// A header of `robots = 10^18` once panicked (capacity overflow); 0, a count that
    /// disagrees with the messages, or an unknown version were accepted silently.
    #[test]
    fn header_fields_are_bounded_and_checked() {
        let bad = |change: &dyn Fn(&mut RecordedHeader)| {
            let mut h = recorded(None);
            change(&mut h);
            let mut r = Rec {
                w: LogWriter::new(Vec::new()),
                key: None,
                seq: BTreeMap::new(),
                run_id: None,
                utime: 0,
            };
            r.header(&h);
            r.truth(0.0, 0.0);
            rebuild(&r.events(), None).unwrap_err().to_string()
        };
        let e = bad(&|h| h.header.robots = 1_000_000_000_000_000_000);
        assert!(e.contains("`robots`"), "{e}");
        let e = bad(&|h| h.header.robots = 0);
        assert!(e.contains("`robots`"), "{e}");
        let e = bad(&|h| h.header.robots = 3);
        assert!(e.contains("says 3 robots") && e.contains("show 2"), "{e}");
        let e = bad(&|h| h.header.robots = 1);
        assert!(e.contains("says 1 robots"), "{e}");
        let e = bad(&|h| h.header.version = 9);
        assert!(e.contains("version 9"), "{e}");
        let e = bad(&|h| h.header.sample_period = 1e-300);
        assert!(e.contains("`sample_period`"), "{e}");
        let e = bad(&|h| h.time_limit = -1.0);
        assert!(e.contains("`time_limit`"), "{e}");
    }

    /// 30 % corrupted events were once skipped with an INFO line nobody sees: they are counted
    /// in the warnings.
    #[test]
    fn corrupt_events_are_counted_in_the_warnings() {
        let mut r = Rec::new(None, None);
        for k in 0..70 {
            r.truth(0.01 * f64::from(k), 0.0);
        }
        for _ in 0..30 {
            r.raw(WORLD_TRUTH, b"corrupt".to_vec(), false);
        }
        let out = rebuild(&r.events(), None).unwrap();
        assert_eq!(out.log.samples.len(), 70);
        assert!(
            out.warnings
                .iter()
                .any(|w| w.contains("30 of 101 events are corrupt")),
            "{:?}",
            out.warnings
        );
    }

    /// With the run key only signed events count; a forged `finished` (no key) is named as an
    /// authentication failure; without the key, or with another, the recording is refused.
    #[test]
    fn keyed_recordings_are_verified() {
        let k = RunKey::new(&[5; 32]).unwrap();
        let mut r = Rec::new(Some(k.clone()), None);
        r.truth(0.0, 0.0);
        r.wrench(LOGIC_ID, false);
        // A forged `finished` from "the logic", not signed.
        let h = Header {
            sender: LOGIC_ID,
            session: 1,
            seq: 50,
            sent_at: 0.0,
        };
        let forged = Message::DesiredWrench(DesiredWrenchMsg {
            stamp: 0.0,
            f_d: [0.0; 3],
            lookahead: Vec::new(),
            progress: 1.0,
            finished: true,
        });
        r.raw(
            channels::WRENCH,
            encode_message(&h, &forged).unwrap(),
            false,
        );
        r.truth(0.01, 0.0);
        let ev = r.events();
        let out = rebuild(&ev, Some(&k)).unwrap();
        assert!(!out.log.outcome.success);
        assert_eq!(out.log.samples.len(), 2);
        assert_eq!(out.auth_failures.by_sender.get(&LOGIC_ID), Some(&1));
        assert!(
            out.log
                .outcome
                .reason
                .contains("1 packets from sender 1000 failed authentication"),
            "{}",
            out.log.outcome.reason
        );
        let e = rebuild(&ev, None).unwrap_err();
        assert!(matches!(e, RecordingError::KeyNeeded { .. }), "{e}");
        // The world on another key: named as such, not as a run without samples.
        let mut r = Rec::new(Some(k.clone()), None);
        r.key = Some(RunKey::new(&[6; 32]).unwrap());
        r.truth(0.0, 0.0);
        let e = rebuild(&r.events(), Some(&k)).unwrap_err().to_string();
        assert!(
            e.contains("1 packets from sender 2000 failed authentication"),
            "{e}"
        );
        let other = RunKey::new(&[6; 32]).unwrap();
        let e = rebuild(&ev, Some(&other)).unwrap_err();
        assert!(matches!(e, RecordingError::Unauthentic { .. }), "{e}");
    }

    /// Two launches on the same prefix once mixed, and the second's report was built from the
    /// first's data. The run id in the sessions keeps them apart.
    #[test]
    fn two_runs_on_one_prefix_do_not_mix() {
        let mut a = Rec::new(None, Some(1));
        a.truth(0.0, 0.0);
        a.truth(0.01, 0.0);
        let mut b = Rec::new(None, Some(2));
        b.truth(0.0, 0.5);
        let mut ev = a.events();
        ev.extend(b.events());
        let mine = run_log_from_events(
            &ev,
            "mem",
            RebuildOptions {
                key: None,
                run_id: Some(2),
                roster: None,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(mine.log.samples.len(), 1);
        assert_eq!(mine.log.samples[0].object[0], 0.5);
        let first = rebuild(&ev, None).unwrap();
        assert_eq!(first.log.samples.len(), 2);
        assert!(first.log.samples.iter().all(|s| s.object[0] == 0.0));
        assert!(first.warnings.iter().any(|w| w.contains("other runs")));
    }
}

/// A recording of a run with per-participant keys, in both modes (Ed25519 signatures, pair
/// MACs): every event checked against the recorded roster.
#[cfg(test)]
mod signed_rebuild_tests {
    use super::*;
    use crate::recording::{LogWriter, RecordedAuth, parse_events};
    use comms::Mode;
    use comms::pairmac::PairKeys;
    use comms::roster::{Roster, SigningKey, new_key};
    use comms::signed::{RunId, Signer, Verifier};
    use comms::wire::{Header, encode_message};
    use comms::{DesiredWrenchMsg, RobotStatusMsg, TrackedRobot, TrackingMsg};
    use std::sync::Arc;

    const PREFIX: &str = "S/";

    /// Per-packet signatures (false) or pair MACs (true).
    const MODES: [bool; 2] = [false, true];

    struct Team {
        world: Authenticator,
        launcher: Authenticator,
        robot1: Authenticator,
        roster: Roster,
        launcher_key: SigningKey,
        pair_macs: bool,
    }

    fn team(run: RunId, pair_macs: bool) -> Team {
        let names: [(&str, Vec<u32>); 4] = [
            ("world", vec![WORLD_ID]),
            ("launcher", vec![channels::RECORDER_ID]),
            ("robot-0", vec![100, 1000]),
            ("robot-1", vec![101, 1001]),
        ];
        let keys: Vec<SigningKey> = names.iter().map(|_| new_key().unwrap()).collect();
        let roster = Arc::new(
            Roster::from_keys(
                names
                    .iter()
                    .zip(&keys)
                    .map(|((n, ids), k)| (n.to_string(), ids.clone(), k.verifying_key()))
                    .collect(),
            )
            .unwrap(),
        );
        let mk = |i: usize| {
            let (name, ids) = &names[i];
            let signer = Some(Signer::new(name, ids.clone(), keys[i].clone(), run));
            let verifier = Verifier::new(roster.clone(), run);
            if pair_macs {
                Authenticator::PairMac {
                    signer,
                    pairs: Arc::new(PairKeys::new(roster.clone(), name, &keys[i], run).unwrap()),
                    verifier,
                }
            } else {
                Authenticator::Signed { signer, verifier }
            }
        };
        Team {
            world: mk(0),
            launcher: mk(1),
            robot1: mk(3),
            roster: (*roster).clone(),
            launcher_key: keys[1].clone(),
            pair_macs,
        }
    }

    impl Team {
        /// How the recording is read: with pair MACs, with the launcher's key.
        fn opts(&self) -> RebuildOptions<'_> {
            RebuildOptions {
                launcher_key: self.pair_macs.then_some(&self.launcher_key),
                ..RebuildOptions::default()
            }
        }
    }

    fn header(run: RunId, t: &Team) -> RecordedHeader {
        let mut h = super::rebuild_tests::header_for_tests();
        h.run = Some(run);
        h.run_id = Some(run.session_tag());
        let roster = t.roster.file().clone();
        h.auth = Some(if t.pair_macs {
            RecordedAuth::PairMac { roster }
        } else {
            RecordedAuth::Signed { roster }
        });
        h.world_started_utime = Some(0);
        h
    }

    struct Rec {
        w: LogWriter<Vec<u8>>,
        run: RunId,
        seq: u64,
    }

    impl Rec {
        fn put(&mut self, utime: i64, ch: &str, mut data: Vec<u8>, by: &Authenticator) {
            let wire = format!("{PREFIX}{ch}");
            if ch == RUN_HEADER {
                by.seal_header(&wire, &mut data, &mut Vec::new());
            } else {
                by.seal(&wire, &mut data, &mut Vec::new());
            }
            self.w.write(utime, &wire, &data).unwrap();
        }

        fn msg(&mut self, utime: i64, sender: u32, ch: &str, m: Message, by: &Authenticator) {
            self.seq += 1;
            let h = Header {
                sender,
                session: comms::sequence::session_for(Some(self.run.session_tag()), 7),
                seq: self.seq,
                sent_at: 0.0,
            };
            self.put(utime, ch, encode_message(&h, &m).unwrap(), by);
        }
    }

    fn truth(t: f64, x: f64) -> Message {
        Message::Tracking(TrackingMsg {
            stamp: t,
            object: Some([x, 0.0, 0.0]),
            robots: (0..2)
                .map(|robot| TrackedRobot {
                    robot,
                    pose: [x - 0.3, f64::from(robot), 0.0],
                })
                .collect(),
        })
    }

    /// A run that reaches the path's end, with a robot-1 key holder's forgeries and a world
    /// frame from the future mixed in.
    fn recording(run: RunId, t: &Team) -> Vec<LogEvent> {
        let mut r = Rec {
            w: LogWriter::new(Vec::new()),
            run,
            seq: 0,
        };
        let h = serde_json::to_vec(&header(run, t)).unwrap();
        r.put(0, RUN_HEADER, h, &t.launcher);
        for k in 0..=100 {
            let time = k as f64 * 0.01;
            let utime = 1000 + (time * 1e6) as i64;
            r.msg(utime, WORLD_ID, WORLD_TRUTH, truth(time, time), &t.world);
            if k == 10 {
                // Robot 1's key: the object at the end, as the world; a status as robot 0.
                r.msg(utime, WORLD_ID, WORLD_TRUTH, truth(0.11, 1.0), &t.robot1);
                let st = Message::RobotStatus(RobotStatusMsg {
                    robot: 0,
                    stamp: 0.0,
                    mode: Mode::Push,
                    formation: None,
                    in_contact: false,
                    near_target: false,
                    f_des: 0.0,
                    f_meas: 0.0,
                    pose: [0.0; 3],
                    lateral_error: 0.0,
                    orientation_error: 0.0,
                    allocation_infeasible: false,
                    standstill: None,
                });
                r.msg(utime, 100, channels::STATUS, st, &t.robot1);
                // The world's own key, a stamp 50 s after the run began.
                r.msg(utime, WORLD_ID, WORLD_TRUTH, truth(50.0, 0.5), &t.world);
            }
        }
        // Robot 1's logic replica, under its own id: taken, as the object is at the end.
        let w = Message::DesiredWrench(DesiredWrenchMsg {
            stamp: 1.0,
            f_d: [0.0; 3],
            lookahead: Vec::new(),
            progress: 1.0,
            finished: true,
        });
        r.msg(1_002_000, 1001, channels::WRENCH, w, &t.robot1);
        parse_events(&r.w.finish().unwrap(), "mem").unwrap()
    }

    #[test]
    fn every_event_is_verified_and_failures_are_named_per_sender() {
        MODES.into_iter().for_each(every_event_is_verified);
    }

    fn every_event_is_verified(pair_macs: bool) {
        let run = RunId::random().unwrap();
        let t = team(run, pair_macs);
        let ev = recording(run, &t);
        let r = run_log_from_events(&ev, "mem", t.opts()).unwrap();
        assert!(r.log.outcome.success, "{}", r.log.outcome.reason);
        let want: std::collections::BTreeMap<u32, u64> = [(100, 1), (WORLD_ID, 1)].into();
        assert_eq!(r.auth_failures.by_sender, want);
        let all = r.warnings.join("\n");
        assert!(all.contains("sender 100 (robot-0) failed"), "{all}");
        assert!(all.contains("sender 2000 (world) failed"), "{all}");
        assert!(all.contains("1 world truth frames were stamped"), "{all}");
        // The future frame never became a sample: the last is the genuine t = 1 s.
        assert_eq!(r.log.outcome.end_time, 1.0);
        let note = r.auth_note.unwrap();
        assert!(
            note.starts_with(&format!("{} of {} events verified", ev.len() - 3, ev.len())),
            "{note}"
        );
        // Followed event by event (`launch --live`), with the same keys: the same samples and
        // events; with pair MACs and without the launcher's key: nothing (as the whole
        // rebuild refuses it below).
        let follow = |launcher_key: Option<SigningKey>| {
            let mut f = crate::follow::Follower::new(
                "mem",
                crate::follow::FollowOptions {
                    launcher_key,
                    ..Default::default()
                },
            );
            for e in &ev {
                f.push(e.clone()).unwrap();
            }
            f
        };
        let f = follow(pair_macs.then(|| t.launcher_key.clone()));
        assert_eq!(f.samples(), &r.log.samples[..]);
        assert_eq!(f.events(), &r.log.events[..]);
        assert!(!f.samples().is_empty());
        if pair_macs {
            let f = follow(None);
            assert!(f.header().is_none() && f.samples().is_empty());
        }
        // Checked against the keystore's roster: the same outcome; another keystore's: refused.
        let same = run_log_from_events(
            &ev,
            "mem",
            RebuildOptions {
                roster: Some(&t.roster),
                ..t.opts()
            },
        )
        .unwrap();
        assert!(same.log.outcome.success);
        let other = team(run, pair_macs);
        let e = run_log_from_events(
            &ev,
            "mem",
            RebuildOptions {
                roster: Some(&other.roster),
                ..t.opts()
            },
        )
        .unwrap_err();
        assert!(matches!(e, RecordingError::OtherRoster { .. }), "{e}");
        if pair_macs {
            // Without the launcher's key there is nothing to verify the events with: refused,
            // naming the option; with another keystore's launcher key: refused as such.
            let e = run_log_from_events(&ev, "mem", RebuildOptions::default()).unwrap_err();
            assert!(matches!(e, RecordingError::PairKeys { .. }), "{e}");
            assert!(e.to_string().contains("--keys"), "{e}");
            let e = run_log_from_events(
                &ev,
                "mem",
                RebuildOptions {
                    launcher_key: Some(&other.launcher_key),
                    ..RebuildOptions::default()
                },
            )
            .unwrap_err();
            assert!(e.to_string().contains("launcher key given"), "{e}");
            assert!(note.contains("launcher's pair keys"), "{note}");
        }
    }

    #[test]
    fn a_recording_of_another_run_does_not_verify_under_this_run_header() {
        MODES.into_iter().for_each(another_run_under_this_header);
    }

    fn another_run_under_this_header(pair_macs: bool) {
        // The same keys, another run: its events, behind this run's (genuinely signed) header.
        let run = RunId::random().unwrap();
        let t = team(run, pair_macs);
        let mut earlier = recording(RunId::random().unwrap(), &t);
        let now = recording(run, &t);
        earlier[0] = now[0].clone();
        let r = run_log_from_events(&earlier, "mem", t.opts()).unwrap_err();
        // Not one world frame verifies, so there is nothing to sample.
        assert!(
            matches!(r, RecordingError::NoAuthenticSamples { .. }),
            "{r}"
        );
        assert!(r.to_string().contains("sender 2000"), "{r}");
    }
}
