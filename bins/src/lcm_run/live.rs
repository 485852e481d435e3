//! `launch --live`: the launch's channels (those of `run.mcap`) served to Foxglove while it
//! runs, as `run --live` serves an in-process run ([`runlog::live`]).
//!
//! The view is built from the packets the launcher records, in the order it records them: the
//! launcher hands each one over ([`LaunchLive::feed`]: a copy into a bounded queue, never a
//! wait) to a thread of the view's own, which rebuilds the run log as they arrive with the
//! recording's own replay ([`runlog::follow`]: signatures checked, senders judged, samples
//! thinned as the report's) and sends what is new every [`PUBLISH_PERIOD`]. The launcher's
//! loop thus does no rebuilding, encoding or sending. When the run has ended, its outcome (the
//! launcher's, from the whole recording) closes the stream ([`LaunchLive::finish`]).

use anyhow::{Context, Result};
use comms::lcm::RawPacket;
use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};
use runlog::follow::{FollowOptions, Follower};
use runlog::live::{LiveOptions, LiveView};
use runlog::recording::LogEvent;
use runlog::{RunHeader, RunOutcome};
use std::net::SocketAddr;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often the view sends what is new (every sample is sent; this bounds how often).
pub const PUBLISH_PERIOD: Duration = Duration::from_millis(50);

/// Packets waiting for the view's thread; beyond, new ones are dropped from the view (never
/// from the recording) and counted ([`LaunchLive::finish`] reports them).
pub const QUEUE: usize = 1 << 16;

enum Feed {
    Packet(LogEvent),
    End(RunOutcome),
}

/// The live view of a running launch.
pub struct LaunchLive {
    tx: Option<Sender<Feed>>,
    thread: Option<JoinHandle<Result<()>>>,
    address: SocketAddr,
    next: i64,
    dropped: u64,
}

impl LaunchLive {
    /// Starts the server for the run `header` describes (its channels are advertised at once)
    /// and prints its address on stderr (`live view: ws://…`); `recording` names the
    /// recording in messages, `follow` checks the packets as the rebuild of the recording will.
    pub fn start(
        header: &RunHeader,
        opts: LiveOptions,
        recording: &str,
        follow: FollowOptions,
    ) -> Result<Self> {
        let view = LiveView::start(header, opts)?;
        let address = view.address();
        let (tx, rx) = bounded(QUEUE);
        let follower = Follower::new(recording, follow);
        let thread = std::thread::Builder::new()
            .name("live view".into())
            .spawn(move || serve(view, follower, rx))
            .context("starting the live view's thread")?;
        eprintln!("live view: ws://{address} (Foxglove: Open connection; docs/foxglove.md)");
        Ok(Self {
            tx: Some(tx),
            thread: Some(thread),
            address,
            next: 0,
            dropped: 0,
        })
    }

    /// The address the server listens on.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Hands a recorded packet to the view (a copy; never waits).
    pub fn feed(&mut self, p: &RawPacket) {
        let Some(tx) = &self.tx else { return };
        let e = LogEvent {
            number: self.next,
            utime: p.recv_utime,
            channel: p.channel.clone(),
            data: p.data.clone(),
        };
        match tx.try_send(Feed::Packet(e)) {
            Ok(()) => self.next += 1,
            Err(TrySendError::Full(_)) => self.dropped += 1,
            // The view's thread has ended on an error: `finish` tells it.
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// Sends the rest of the run and its outcome, and stops the server. A view that failed is
    /// an error here, naming why; the run's outputs do not depend on it.
    pub fn finish(mut self, outcome: &RunOutcome) -> Result<()> {
        if let Some(tx) = self.tx.take() {
            // The thread drains the queue before it takes this: waits at most for that.
            let _ = tx.send(Feed::End(outcome.clone()));
        }
        self.join()?;
        if self.dropped > 0 {
            anyhow::bail!(
                "the live view fell behind and missed {} packets (the recording and the report have them all)",
                self.dropped
            );
        }
        Ok(())
    }

    fn join(&mut self) -> Result<()> {
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(served)) => served,
            Some(Err(_)) => anyhow::bail!("the live view's thread panicked"),
            None => Ok(()),
        }
    }
}

impl Drop for LaunchLive {
    /// A launch that failed: the view stops with what it sent (no outcome).
    fn drop(&mut self) {
        self.tx.take();
        let _ = self.join();
    }
}

/// The view's thread: the packets into the follower, what is new out every [`PUBLISH_PERIOD`].
fn serve(mut view: LiveView, mut follower: Follower, rx: Receiver<Feed>) -> Result<()> {
    let mut due = Instant::now() + PUBLISH_PERIOD;
    loop {
        match rx.recv_deadline(due) {
            Ok(Feed::Packet(e)) => follower.push(e)?,
            Ok(Feed::End(outcome)) => {
                view.finish_with(follower.samples(), follower.events(), &outcome)?;
                return Ok(());
            }
            Err(RecvTimeoutError::Timeout) => {}
            // The launch failed (the launcher dropped its end): nothing more to send.
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
        if Instant::now() >= due {
            view.publish_new(follower.samples(), follower.events())?;
            due = Instant::now() + PUBLISH_PERIOD;
        }
    }
}
