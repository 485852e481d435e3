//! A recording's run log as its events arrive: what `launch --live` shows while the run goes
//! on. The events pass through the very replay the whole recording is rebuilt with
//! ([`crate::recording::run_log_from_events`]), so the samples and events so far are those the
//! report will hold, as far as the run has got (the replay is causal: an event changes only
//! what comes after it).
//!
//! Until a run header (of the run asked for, authentic) has come, events wait, up to
//! [`MAX_WAITING`]; then they are replayed in the order they came, as the whole recording's
//! rebuild takes them. Every event goes through the replay (and its signature check), also on
//! channels that give no sample: the duplicate filter judges a sender's packets across its
//! channels, so leaving some out could let through what the report drops.

use crate::recording::{LogEvent, RUN_HEADER, RecordingError, Replay, header_event};
use crate::{Event, RunHeader, Sample};

/// Events kept while no run header has come; beyond, the earliest are dropped (and counted).
pub const MAX_WAITING: usize = 10_000;

/// How a followed recording's events are checked: as [`crate::recording::RebuildOptions`],
/// owned, so that the follower can live on another thread than the one that made it.
#[derive(Debug, Clone, Default)]
pub struct FollowOptions {
    /// The run key: only events whose tag verifies count.
    pub key: Option<comms::auth::RunKey>,
    /// Take the run header with this run id; `None`: the first header.
    pub run_id: Option<u32>,
    /// The roster to verify a signed recording against; `None`: the header's own.
    pub roster: Option<comms::roster::Roster>,
    /// The launcher's private key, which verifies a recording made with pair MACs (as
    /// [`crate::recording::RebuildOptions::launcher_key`]).
    pub launcher_key: Option<comms::roster::SigningKey>,
}

/// A run log rebuilt event by event.
pub struct Follower {
    opts: FollowOptions,
    path: String,
    waiting: std::collections::VecDeque<LogEvent>,
    dropped_waiting: u64,
    replay: Option<Replay>,
}

impl Follower {
    /// A follower of the recording named `path` (for messages).
    pub fn new(path: &str, opts: FollowOptions) -> Self {
        Self {
            opts,
            path: path.to_owned(),
            waiting: Default::default(),
            dropped_waiting: 0,
            replay: None,
        }
    }

    /// Takes the next event. An error only when the run header found cannot describe a run
    /// (the same error the whole recording's rebuild gives); events keep being taken after it
    /// as if the header had not come.
    pub fn push(&mut self, e: LogEvent) -> Result<(), RecordingError> {
        if let Some(r) = &mut self.replay {
            r.push(&e);
            return Ok(());
        }
        if e.channel.ends_with(RUN_HEADER)
            && let Some((prefix, rec, auth)) = header_event(
                &e,
                self.opts.key.as_ref(),
                self.opts.roster.as_ref(),
                self.opts.launcher_key.as_ref(),
                self.opts.run_id,
            )
        {
            let mut r = Replay::new(prefix, rec, auth, false, &self.path, Default::default())?;
            for w in self.waiting.drain(..) {
                r.push(&w);
            }
            self.replay = Some(r);
            return Ok(());
        }
        if self.waiting.len() == MAX_WAITING {
            self.waiting.pop_front();
            self.dropped_waiting += 1;
        }
        self.waiting.push_back(e);
        Ok(())
    }

    /// The run's description, once its header has come.
    pub fn header(&self) -> Option<&RunHeader> {
        self.replay.as_ref().map(Replay::header)
    }

    /// The samples so far.
    pub fn samples(&self) -> &[Sample] {
        self.replay.as_ref().map_or(&[][..], Replay::samples)
    }

    /// The events (mode changes, formations, standstills) so far.
    pub fn events(&self) -> &[Event] {
        self.replay.as_ref().map_or(&[][..], Replay::events)
    }

    /// Events dropped while waiting for the run header (beyond [`MAX_WAITING`]).
    pub fn dropped_waiting(&self) -> u64 {
        self.dropped_waiting
    }
}

#[cfg(test)]
mod tests {
    // The follower against the whole rebuild over varied recordings is in
    // `recording::rebuild_tests` (with the recordings made there).
    use super::*;
    use crate::recording::{RebuildOptions, run_log_from_events};

    fn event(channel: &str, data: &[u8]) -> LogEvent {
        LogEvent {
            number: 0,
            utime: 0,
            channel: channel.into(),
            data: data.to_vec(),
        }
    }

    #[test]
    fn without_a_header_nothing_is_built_and_the_wait_is_bounded() {
        let mut f = Follower::new("t", FollowOptions::default());
        for _ in 0..MAX_WAITING + 5 {
            f.push(event("T/ROBOT_STATUS", b"x")).unwrap();
        }
        assert!(f.header().is_none() && f.samples().is_empty() && f.events().is_empty());
        assert_eq!(f.dropped_waiting(), 5);
        assert_eq!(f.waiting.len(), MAX_WAITING);
    }

    #[test]
    fn a_header_that_cannot_describe_a_run_is_the_rebuilds_error() {
        let mut bad = crate::recording::rebuild_tests::header_for_tests();
        bad.header.robots = 0;
        let e = event("T/RUN_HEADER", &serde_json::to_vec(&bad).unwrap());
        let mut f = Follower::new("t", FollowOptions::default());
        let err = f.push(e.clone()).unwrap_err();
        let whole = run_log_from_events(&[e], "t", RebuildOptions::default()).unwrap_err();
        assert_eq!(err.to_string(), whole.to_string());
        assert!(f.header().is_none());
    }

    #[test]
    fn a_header_of_another_run_is_not_followed() {
        let mut h = crate::recording::rebuild_tests::header_for_tests();
        h.run_id = Some(3);
        let mut f = Follower::new(
            "t",
            FollowOptions {
                run_id: Some(7),
                ..Default::default()
            },
        );
        f.push(event("T/RUN_HEADER", &serde_json::to_vec(&h).unwrap()))
            .unwrap();
        assert!(f.header().is_none());
        let mut f = Follower::new(
            "t",
            FollowOptions {
                run_id: Some(3),
                ..Default::default()
            },
        );
        f.push(event("T/RUN_HEADER", &serde_json::to_vec(&h).unwrap()))
            .unwrap();
        assert_eq!(f.header(), Some(&h.header));
    }
}
