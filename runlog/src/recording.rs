//! LCM event logs (the file format of `lcm-logger`) and the [`RunLog`] rebuilt from one: what
//! `cotransport launch` records and `cotransport report LOGFILE` reads. Pure Rust, so reading a
//! recording needs no liblcm.
//!
//! File format (big-endian, as liblcm's `lcm_eventlog`): per event the sync word `0xEDA1DA01`
//! (u32), the event number (i64), the receive time in µs since the epoch (i64), the channel's
//! length (i32), the data's length (i32), the channel bytes, the data bytes.
//!
//! A recording carries the run's static description on channel `[prefix]RUN_HEADER` (JSON of
//! [`RecordedHeader`], published by the launcher once a second): a log without it cannot be
//! turned into a report. Samples come from the world's ground truth (`WORLD_TRUTH`, a
//! `tracking_poses` at the sample period), with each robot's newest `ROBOT_STATUS` and the
//! newest `DESIRED_WRENCH` at that moment. Undecodable events are skipped and counted;
//! duplicated and stale ones are dropped as the bus drops them ([`comms::sequence`]).
//!
//! A recording is untrusted input: every header field is checked before anything is built
//! from it, a damaged stretch of the file is skipped to the next event and reported, and a
//! message counts only from the sender allowed to send it ([`runtime::channels`]): truth from
//! the world, a status about robot i from robot i's node, the wrench (and its `finished`, only
//! with the object at the path's end) from the control logic. A run with per-participant
//! signatures records its roster and run id in its header (itself signed by the launcher):
//! every event is then verified against that roster (or a keystore's,
//! [`RebuildOptions::roster`]), and only events whose signature is the claimed sender's, for
//! this run, count; with a shared run key ([`RebuildOptions::key`]) only events whose tag
//! verifies count. World truth frames whose stamps run ahead of the recording's own receive
//! clock are refused, not obeyed.

use runtime::channels;
use thiserror::Error;

mod event_log;
mod header;
mod headerless;
mod replay;

pub use crate::recorder::STATUS_SILENCE_S;
pub use event_log::{
    LogEvent, LogRead, LogWriter, SYNC, is_event_log, parse_events, parse_log, read_events,
    read_log,
};
pub(crate) use header::header_event;
pub use header::{FINISH_SLACK_M, FUTURE_SLACK_S, RecordedAuth, RecordedHeader};
pub(crate) use replay::Replay;
#[cfg(test)]
pub(crate) use replay::rebuild_tests;
pub use replay::{RebuildOptions, Rebuilt, read_recording, run_log_from_events};

/// Channel carrying the run header (JSON of [`RecordedHeader`]), after the prefix.
pub const RUN_HEADER: &str = "RUN_HEADER";
/// Channel carrying the world's true poses (a `tracking_poses`), after the prefix.
pub const WORLD_TRUTH: &str = "WORLD_TRUTH";

/// Why a recording could not be read or used.
#[derive(Debug, Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("cannot read the LCM log {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The bytes are not an LCM event log.
    #[error("{path} is not an LCM event log: {what} at byte {offset}")]
    Format {
        /// The file.
        path: String,
        /// What was wrong.
        what: String,
        /// Where.
        offset: u64,
    },
    /// No run header in the log.
    #[error(
        "{path} holds no {RUN_HEADER} event: record the channels of a `cotransport launch` run (e.g. `lcm-logger -c 'PREFIX.*'`), or, for a run without a launcher (hardware), give the scenario the team ran (`report --scenario`)"
    )]
    NoHeader {
        /// The file.
        path: String,
    },
    /// Neither a run header nor a tracking frame: nothing to sample.
    #[error(
        "{path} holds neither a {RUN_HEADER} event nor a {} frame from the world (2000): nothing to build samples from",
        channels::TRACKING
    )]
    NoTracking {
        /// The file.
        path: String,
    },
    /// A keystore was given for a recording without a run header, but no run id.
    #[error(
        "{path} has no run header to name its run: give the run's id (--run-id) with --keys to verify its signatures"
    )]
    RunIdNeeded {
        /// The file.
        path: String,
    },
    /// The run header does not parse.
    #[error("{path}: the {RUN_HEADER} event is not a run header: {reason}")]
    BadHeader {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// The recording's roster is not the keystore's.
    #[error(
        "{path}: the run header's roster is not the one of the keystore given (another run's keys, or a forged header)"
    )]
    OtherRoster {
        /// The file.
        path: String,
    },
    /// With a key, no run header authenticates.
    #[error(
        "{path}: no {RUN_HEADER} event authenticates with this key (another run's key, or the wrong --key-file?)"
    )]
    Unauthentic {
        /// The file.
        path: String,
    },
    /// With a key, no world truth frame authenticates, so there is nothing to sample.
    #[error("{path}: no world truth frame authenticates with this key ({failures})")]
    NoAuthenticSamples {
        /// The file.
        path: String,
        /// The failures per sender.
        failures: String,
    },
    /// A recording with pair MACs read without the launcher's key, or with another's.
    #[error("{path}: {reason}")]
    PairKeys {
        /// The file.
        path: String,
        /// What is missing or wrong.
        reason: String,
    },
    /// The run had a key but none was given.
    #[error(
        "{path} was recorded with a run key (its events carry tags): give the key with --key-file or {}",
        comms::auth::KEY_FILE_ENV
    )]
    KeyNeeded {
        /// The file.
        path: String,
    },
    /// The run header's robot count disagrees with every recorded truth frame.
    #[error("{path}: the run header says {header} robots, the world's truth frames show {truth}")]
    RobotCount {
        /// The file.
        path: String,
        /// Robots in the header.
        header: usize,
        /// Robots in the first truth frame.
        truth: usize,
    },
    /// The run header's path does not make a path.
    #[error("{path}: the run header's path is unusable: {reason}")]
    BadPath {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}
