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
//!
//! The end of a run: the server hands each client's messages to a queue of its own, written to
//! the socket by a task of the server's, and stopping the server discards what those queues
//! still hold (the `foxglove` crate's poller sends *Close* at once; nothing in its API flushes
//! or tells how much is left). So the outcome, the stream's last message, would be lost
//! whenever the server stopped before that task had written it. [`LiveView::close`] therefore
//! stops the server only once every client has left — a client that has the outcome has the
//! whole run and may close — or after a bounded wait ([`LINGER`]); clients still connected
//! then are counted in what it returns ([`Closed`]), so the caller says so.

use crate::mcap_recording::{ChannelIndex, McapWriteError, Stream, nanos};
use crate::{Event, RunHeader, RunLog, RunOutcome, Sample};
use foxglove::websocket::Status;
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use std::time::{Duration, Instant};
use thiserror::Error;

/// Foxglove's default port for a live connection.
pub const DEFAULT_PORT: u16 = 8765;

/// How long [`LiveView::close`] waits, after the outcome, for the clients to leave. A client
/// that stays connected (Foxglove does) is given this long to be written what is queued for it
/// (at most the server's per-client backlog, 1024 messages: the tests here see it written in
/// well under this), then the server stops and says so ([`Closed::warning`]).
pub const LINGER: Duration = Duration::from_secs(3);

/// How often [`LiveView::close`] looks whether the clients have left.
const LEAVE_POLL: Duration = Duration::from_millis(10);

/// How a live view closed ([`LiveView::close`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use = "clients still connected at the stop may have missed the end of the run: say so"]
pub struct Closed {
    /// Clients still connected when the server stopped: what their queues still held then,
    /// if anything, was not sent.
    pub still_connected: usize,
    /// How long the view waited for its clients to leave.
    pub waited: Duration,
}

impl Closed {
    /// What to tell the user when clients were still connected at the stop (`None` when every
    /// client had left, so every message sent to it was written).
    pub fn warning(&self) -> Option<String> {
        (self.still_connected > 0).then(|| {
            format!(
                "the live view stopped with {} client(s) still connected, {:.1} s after the run's end: \
                 what it had not written to them by then, if anything, was dropped (docs/foxglove.md)",
                self.still_connected,
                self.waited.as_secs_f64()
            )
        })
    }
}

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
                let ens = nanos(e.t, || format!("event {}", e.kind))?;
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
            let ns = nanos(e.t, || format!("event {}", e.kind))?;
            self.stream.event(e, ns, &mut put)?;
        }
        self.next_event = events.len();
        let last = samples.last().map_or(0.0, |s| s.t);
        let ns = nanos(outcome.end_time.max(last), || "the end time".into())?;
        self.stream.outcome(outcome, ns, &mut put)?;
        Ok(())
    }
}

impl LiveView {
    /// Stops the server, after [`Self::finish`]: once every client has left (a client that
    /// received the outcome has the whole run, and may close), or `linger` after this call,
    /// whichever comes first; the clients are told by a status message that the run has ended
    /// and when the server stops. Waits for the server's tasks to end (the port is free then).
    pub fn close(mut self, linger: Duration) -> Closed {
        let start = Instant::now();
        let mut still_connected = 0;
        if let Some(s) = self.server.take() {
            s.publish_status(Status::info(format!(
                "the run has ended (its outcome is on {}): this live view stops in {:.0} s",
                crate::mcap_recording::topics::OUTCOME,
                linger.as_secs_f64()
            )));
            loop {
                still_connected = s.client_count();
                if still_connected == 0 || start.elapsed() >= linger {
                    break;
                }
                std::thread::sleep(LEAVE_POLL);
            }
            s.stop().wait_blocking();
        }
        Closed {
            still_connected,
            waited: start.elapsed(),
        }
    }
}

impl Drop for LiveView {
    /// A view not closed ([`Self::close`]: a run that failed) stops at once, with what it sent.
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            // Waits for the server's tasks to end, so the port is free when this returns.
            s.stop().wait_blocking();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap_recording::tests::log;
    use std::net::TcpStream;
    use std::sync::mpsc;
    use tungstenite::client::IntoClientRequest;
    use tungstenite::stream::MaybeTlsStream;
    use tungstenite::{Message, WebSocket};

    type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

    /// What a client received.
    struct Got {
        /// Log times of the `/object` messages, in arrival order.
        objects: Vec<u64>,
        /// The outcome's JSON, if it came.
        outcome: Option<serde_json::Value>,
    }

    /// A client of the protocol (`foxglove.sdk.v1`, from its specification): subscribes to
    /// `/object` and `/outcome`, says on `first` when the first object state came, and reads
    /// until the outcome — then closes the connection itself if `leave` — or until the server
    /// closes it.
    fn client(addr: SocketAddr, leave: bool, first: mpsc::Sender<()>) -> Got {
        let mut req = format!("ws://{addr}").into_client_request().unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (mut ws, _): (Socket, _) = tungstenite::connect(req).unwrap();
        if let MaybeTlsStream::Plain(s) = ws.get_mut() {
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        }
        let (mut object, mut outcome) = (None, None);
        while object.is_none() || outcome.is_none() {
            let Message::Text(t) = ws.read().unwrap() else {
                continue;
            };
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            if v["op"] != "advertise" {
                continue;
            }
            for c in v["channels"].as_array().unwrap() {
                match c["topic"].as_str() {
                    Some("/object") => object = c["id"].as_u64(),
                    Some("/outcome") => outcome = c["id"].as_u64(),
                    _ => {}
                }
            }
        }
        let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": [
            {"id": 1, "channelId": object},
            {"id": 2, "channelId": outcome},
        ]});
        ws.send(Message::text(subscribe.to_string())).unwrap();
        let mut got = Got {
            objects: Vec::new(),
            outcome: None,
        };
        loop {
            let b = match ws.read() {
                Ok(Message::Binary(b)) => b,
                Ok(_) => continue,
                Err(
                    tungstenite::Error::ConnectionClosed
                    | tungstenite::Error::AlreadyClosed
                    | tungstenite::Error::Protocol(
                        tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
                    ),
                ) => return got,
                Err(e) => panic!("reading: {e}"),
            };
            // Message data: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
            assert_eq!(b[0], 1, "a message-data frame");
            let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
            match u32::from_le_bytes(b[1..5].try_into().unwrap()) {
                1 => {
                    if got.objects.is_empty() {
                        let _ = first.send(());
                    }
                    got.objects.push(log_time);
                }
                2 => {
                    got.outcome = Some(serde_json::from_slice(&b[13..]).unwrap());
                    if leave {
                        // The close handshake completes in the reads that follow.
                        ws.close(None).unwrap();
                    }
                }
                other => panic!("a message for subscription {other}"),
            }
        }
    }

    /// A run served to one client: samples one at a time until the client has one (its
    /// subscription is in effect), then the rest at once with the outcome — the end of a run,
    /// where the server has the most left to write — then [`LiveView::close`] with `linger`.
    /// Returns what the client got, how the view closed, and the log times of that last burst.
    fn serve(leave: bool, linger: Duration) -> (Got, Closed, Vec<u64>) {
        // Fewer messages on /object than the server's per-client backlog (1024), so it drops
        // none of them to make room.
        let times: Vec<f64> = (0..800).map(|k| f64::from(k) * 0.02).collect();
        let run = log(&times, Vec::new());
        let mut view = LiveView::start(
            &run.header,
            LiveOptions {
                port: 0,
                ..LiveOptions::default()
            },
        )
        .unwrap();
        let (tx, rx) = mpsc::channel();
        let addr = view.address();
        let c = std::thread::spawn(move || client(addr, leave, tx));
        let mut k = 0;
        while rx.try_recv().is_err() {
            k += 1;
            assert!(k < 400, "the client got no object state");
            view.publish_new(&run.samples[..k], &[]).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        let burst = times[k..].iter().map(|t| nanos(*t, String::new).unwrap());
        let burst = burst.collect();
        view.finish(&run).unwrap();
        let closed = view.close(linger);
        (c.join().unwrap(), closed, burst)
    }

    /// A client that closes on the outcome (it has the whole run then): the view stops as soon
    /// as it has left, and it got every message of the run's last burst and the outcome. (With
    /// the server stopped right after the outcome was handed to it, the outcome was lost.)
    #[test]
    fn a_client_that_leaves_on_the_outcome_got_everything_and_the_view_stops_then() {
        let linger = Duration::from_secs(20);
        let (got, closed, burst) = serve(true, linger);
        let outcome = got.outcome.expect("the outcome reached the client");
        assert_eq!(outcome["reason"], "path completed");
        assert_eq!(closed.still_connected, 0);
        assert!(closed.warning().is_none());
        assert!(closed.waited < linger, "waited {:?}", closed.waited);
        assert!(
            got.objects.ends_with(&burst),
            "the last burst, whole and in order"
        );
        assert!(got.objects.windows(2).all(|w| w[0] < w[1]));
    }

    /// A client that stays connected (as Foxglove does) is given `linger`, then the server
    /// stops and says it did so with a client connected; the client had the outcome.
    #[test]
    fn a_client_that_stays_is_given_the_linger_then_counted() {
        let linger = Duration::from_millis(1500);
        let (got, closed, burst) = serve(false, linger);
        assert_eq!(got.outcome.expect("the outcome came")["success"], true);
        assert!(got.objects.ends_with(&burst));
        assert_eq!(closed.still_connected, 1);
        assert!(closed.waited >= linger, "waited {:?}", closed.waited);
        let w = closed
            .warning()
            .expect("a client was connected at the stop");
        assert!(w.contains("1 client(s) still connected"), "{w}");
    }
}
