//! The live view: the channels of `run.mcap` ([`crate::mcap_recording`]) served over the
//! Foxglove WebSocket protocol while a run goes on, so Foxglove (*Open connection*, the address
//! printed at the start) shows the run as it happens, with the same layout
//! (`docs/foxglove-layout.json`).
//!
//! The messages are the very bytes the recording holds ([`Stream`]); log time is the run's time
//! since its start, as in the file. The server runs on its own threads (the `foxglove` crate's
//! tokio runtime); [`LiveView::publish`] only hands encoded messages to it, and is called by the
//! runner between steps (by `launch` from a thread of its own, fed the packets it records),
//! never from a robot's loop. A client that connects late gets the
//! messages from then on (the scene is sent again every [`crate::mcap_recording::SCENE_PERIOD_S`]).

use crate::mcap_recording::{ChannelIndex, McapWriteError, Stream, nanos};
use crate::{Event, RunHeader, RunLog, RunOutcome, Sample};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use thiserror::Error;

/// Foxglove's default port for a live connection.
pub const DEFAULT_PORT: u16 = 8765;

/// Where the live view listens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveOptions {
    /// Address to bind (default: 127.0.0.1, this machine only).
    pub bind: IpAddr,
    /// Port (0: any free port, see [`LiveView::address`]).
    pub port: u16,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            bind: IpAddr::from([127, 0, 0, 1]),
            port: DEFAULT_PORT,
        }
    }
}

/// Why the live view could not start or send.
#[derive(Debug, Error)]
pub enum LiveError {
    /// The server could not listen (port taken, address not of this machine, …).
    #[error("the live view cannot listen on {address}: {reason}")]
    Listen {
        /// The address asked for.
        address: SocketAddr,
        /// What the server said.
        reason: String,
    },
    /// A channel could not be made.
    #[error("the live view cannot open channel {topic}: {reason}")]
    Channel {
        /// Its topic.
        topic: String,
        /// Why.
        reason: String,
    },
    /// A message could not be encoded (or has a time that cannot be a timestamp).
    #[error("live view: {0}")]
    Encode(#[from] McapWriteError),
}

/// A running live view of one run.
pub struct LiveView {
    server: Option<foxglove::WebSocketServerHandle>,
    // The server holds its context weakly: kept here for the view's life.
    _context: Arc<Context>,
    address: SocketAddr,
    channels: Vec<Arc<RawChannel>>,
    stream: Stream,
    started: bool,
    next_sample: usize,
    next_event: usize,
}

impl LiveView {
    /// Starts the server for a run with this header; its channels are advertised at once.
    pub fn start(header: &RunHeader, opts: LiveOptions) -> Result<Self, LiveError> {
        let asked = SocketAddr::new(opts.bind, opts.port);
        let stream = Stream::new(header)?;
        let ctx = Context::new();
        let channels = stream
            .channels()
            .iter()
            .map(|c| {
                ctx.channel_builder(c.topic.clone())
                    .message_encoding(c.message_encoding.clone())
                    .schema(Schema::new(
                        c.schema_name.clone(),
                        c.schema_encoding.clone(),
                        c.schema_data.clone(),
                    ))
                    .build_raw()
                    .map_err(|e| LiveError::Channel {
                        topic: c.topic.clone(),
                        reason: e.to_string(),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let server = WebSocketServer::new()
            .name(format!("cotransport {}", header.scenario))
            .bind(opts.bind.to_string(), opts.port)
            .context(&ctx)
            .start_blocking()
            .map_err(|e| LiveError::Listen {
                address: asked,
                reason: e.to_string(),
            })?;
        let address = SocketAddr::new(opts.bind, server.port());
        Ok(Self {
            server: Some(server),
            _context: ctx,
            address,
            channels,
            stream,
            started: false,
            next_sample: 0,
            next_event: 0,
        })
    }

    /// The address the server listens on (the port chosen when 0 was asked).
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.server.as_ref().map_or(0, |s| s.client_count())
    }

    fn send(channels: &[Arc<RawChannel>], ch: ChannelIndex, ns: u64, data: &[u8]) {
        channels[ch].log_with_meta(data, PartialMetadata { log_time: Some(ns) });
    }

    /// Sends what `log` holds beyond what was sent before: the run's description first, then
    /// the new samples with the new events in time order between them.
    pub fn publish(&mut self, log: &RunLog) -> Result<(), LiveError> {
        self.publish_new(&log.samples, &log.events)
    }

    /// [`Self::publish`] for a run log as parts: the samples and events so far (a launch's,
    /// rebuilt as its packets arrive: [`crate::follow`]), each a continuation of what was
    /// given before.
    pub fn publish_new(&mut self, samples: &[Sample], events: &[Event]) -> Result<(), LiveError> {
        let channels = &self.channels;
        let mut put = |ch: ChannelIndex, ns: u64, data: &[u8]| {
            Self::send(channels, ch, ns, data);
            Ok(())
        };
        if !self.started && !samples.is_empty() {
            let ns = nanos(samples[0].t, || "the first sample".into())?;
            self.stream.start(ns, &mut put)?;
            self.started = true;
        }
        for s in &samples[self.next_sample.min(samples.len())..] {
            let ns = nanos(s.t, || format!("sample at {} s", s.t))?;
            while let Some(e) = events.get(self.next_event)
                && e.t <= s.t
            {
                let ens = nanos(e.t, || format!("event {}", e.text))?;
                self.stream.event(e, ens, &mut put)?;
                self.next_event += 1;
            }
            self.stream.sample(s, ns, &mut put)?;
            self.next_sample += 1;
        }
        Ok(())
    }

    /// Sends the rest of `log` and its outcome.
    pub fn finish(&mut self, log: &RunLog) -> Result<(), LiveError> {
        self.finish_with(&log.samples, &log.events, &log.outcome)
    }

    /// [`Self::finish`] for a run log as parts.
    pub fn finish_with(
        &mut self,
        samples: &[Sample],
        events: &[Event],
        outcome: &RunOutcome,
    ) -> Result<(), LiveError> {
        self.publish_new(samples, events)?;
        let channels = &self.channels;
        let mut put = |ch: ChannelIndex, ns: u64, data: &[u8]| {
            Self::send(channels, ch, ns, data);
            Ok(())
        };
        for e in &events[self.next_event.min(events.len())..] {
            let ns = nanos(e.t, || format!("event {}", e.text))?;
            self.stream.event(e, ns, &mut put)?;
        }
        self.next_event = events.len();
        let last = samples.last().map_or(0.0, |s| s.t);
        let ns = nanos(outcome.end_time.max(last), || "the end time".into())?;
        self.stream.outcome(outcome, ns, &mut put)?;
        Ok(())
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            // Waits for the server's tasks to end, so the port is free when this returns.
            s.stop().wait_blocking();
        }
    }
}
