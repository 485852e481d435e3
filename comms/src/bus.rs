//! The transport-neutral publish/subscribe interface.

use crate::message::Message;
pub use crate::robot_id::RobotId;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A message as delivered: who sent it, its per-sender sequence number, and when it was sent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Sender of the message.
    pub sender: RobotId,
    /// Sequence number, counted per sender from 0 across all channels; duplicates share it.
    pub seq: u64,
    /// Channel the message was published on (shared by the copies of one message: a copy per
    /// subscriber costs no allocation).
    pub channel: std::sync::Arc<str>,
    /// Sender's clock when published, s.
    pub sent_at: f64,
    /// The payload.
    pub msg: Message,
}

/// Why a publish or subscribe was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BusError {
    /// Channel names must be non-empty and printable ASCII without spaces (LCM's rule).
    #[error("invalid channel name {0:?}: use non-empty printable ASCII without spaces")]
    InvalidChannel(String),
    /// The transport is gone (e.g. the network was dropped).
    #[error("the transport is closed")]
    Closed,
    /// The message cannot be put on the wire (it would not decode on the other side).
    #[error("cannot send {kind} on channel {channel:?}: {reason}")]
    Unencodable {
        /// Channel it was published on.
        channel: String,
        /// Message kind ([`Message::kind`]).
        kind: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The transport failed to send (e.g. the socket refused the packet).
    #[error("transport error on channel {channel:?}: {reason}")]
    Transport {
        /// Channel it was published on.
        channel: String,
        /// What the transport said.
        reason: String,
    },
}

/// A subscription: polled without blocking.
pub trait Receiver: Send {
    /// Next delivered message, if any is ready now.
    fn try_recv(&mut self) -> Option<Envelope>;

    /// Drains every message ready now.
    fn drain(&mut self) -> Vec<Envelope> {
        let mut out = Vec::new();
        while let Some(e) = self.try_recv() {
            out.push(e);
        }
        out
    }
}

/// One participant's connection to a publish/subscribe transport.
///
/// Each endpoint has a sender id and stamps outgoing messages with increasing sequence numbers.
/// Subscribers also receive their own endpoint's messages (as with UDP multicast); filter on
/// [`Envelope::sender`] when that is unwanted.
pub trait Bus: Send {
    /// This endpoint's id.
    fn id(&self) -> RobotId;
    /// Publishes `msg` on `channel`; returns the sequence number it was given.
    fn publish(&mut self, channel: &str, msg: Message) -> Result<u64, BusError>;
    /// Subscribes to `channel`; the receiver sees messages published after this call.
    fn subscribe(&mut self, channel: &str) -> Result<Box<dyn Receiver>, BusError>;
}

/// Checks a channel name against the rule in [`BusError::InvalidChannel`].
pub fn validate_channel(channel: &str) -> Result<(), BusError> {
    if channel.is_empty() || !channel.bytes().all(|b| b.is_ascii_graphic()) {
        return Err(BusError::InvalidChannel(channel.to_owned()));
    }
    Ok(())
}
