//! Configuration and errors of the LCM transport.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// LCM's default multicast group and port with `ttl=0`: packets never leave this machine.
pub const LOCAL_URL: &str = "udpm://239.255.76.67:7667?ttl=0";

/// How an [`super::LcmBus`] reaches the others.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LcmConfig {
    /// LCM provider URL (no unit), e.g. `udpm://239.255.76.67:7667?ttl=1` to reach robots on
    /// other machines of the subnet; `ttl=0` (the default) keeps traffic on this machine.
    pub url: String,
    /// Prepended to every channel name on the wire (no unit), so independent runs can share one
    /// multicast group (`RUN1/` …); empty by default. Receivers see the name without it.
    pub channel_prefix: String,
    /// Messages each subscription holds before the oldest is dropped (count).
    pub queue_capacity: usize,
    /// Packets liblcm queues for the receive thread before it drops (count).
    pub lcm_queue_capacity: usize,
    /// How long the receive thread waits for a packet before checking for shutdown, ms.
    pub poll_ms: u32,
    /// The run this endpoint belongs to (no unit): its sessions carry the id in their upper 32
    /// bits, and packets whose session carries another id are dropped, so two runs on the same
    /// channels do not mix. `None` (default): sessions carry no run id and every run's packets
    /// are taken.
    pub run_id: Option<u32>,
}

impl Default for LcmConfig {
    fn default() -> Self {
        Self {
            url: LOCAL_URL.to_owned(),
            channel_prefix: String::new(),
            queue_capacity: 4096,
            lcm_queue_capacity: 1000,
            poll_ms: 20,
            run_id: None,
        }
    }
}

/// Why an LCM transport could not be set up.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LcmError {
    /// The URL is empty or holds a NUL byte.
    #[error("LCM URL {0:?} is not usable (empty or contains NUL)")]
    BadUrl(String),
    /// The channel prefix is not printable ASCII without spaces.
    #[error("channel prefix {0:?}: use printable ASCII without spaces")]
    BadPrefix(String),
    /// A capacity or the poll period is zero or too large.
    #[error("LCM config field `{field}` = {value} must be in 1..={max}")]
    BadNumber {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: u64,
        /// Largest allowed.
        max: u64,
    },
    /// liblcm refused the URL (no multicast route, bad provider, socket error — it prints why).
    #[error(
        "liblcm could not open {0:?} (for udpm: is there a multicast route? see docs/comms.md)"
    )]
    Create(String),
    /// Our own probe packets never came back: multicast loopback does not work here.
    #[error("LCM on {0:?} does not receive its own packets (multicast loopback or route missing?)")]
    NotReceiving(String),
    /// The endpoint cannot sign as its own id (no key, or the id is another participant's).
    #[error("authentication: {0}")]
    Identity(String),
    /// The receive thread could not be started.
    #[error("could not start the LCM receive thread: {0}")]
    Thread(String),
}

impl LcmConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), LcmError> {
        if self.url.is_empty() || self.url.contains('\0') {
            return Err(LcmError::BadUrl(self.url.clone()));
        }
        if !self.channel_prefix.bytes().all(|b| b.is_ascii_graphic()) {
            return Err(LcmError::BadPrefix(self.channel_prefix.clone()));
        }
        for (field, value, max) in [
            ("queue_capacity", self.queue_capacity as u64, 1 << 20),
            (
                "lcm_queue_capacity",
                self.lcm_queue_capacity as u64,
                1 << 20,
            ),
            ("poll_ms", u64::from(self.poll_ms), 1000),
        ] {
            if value == 0 || value > max {
                return Err(LcmError::BadNumber { field, value, max });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_local() {
        let c = LcmConfig::default();
        c.validate().unwrap();
        assert!(c.url.ends_with("ttl=0"));
        let back: LcmConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn bad_fields_are_named() {
        let c = LcmConfig {
            poll_ms: 0,
            ..LcmConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(LcmError::BadNumber {
                field: "poll_ms",
                ..
            })
        ));
        let c = LcmConfig {
            channel_prefix: "a b".into(),
            ..LcmConfig::default()
        };
        assert!(matches!(c.validate(), Err(LcmError::BadPrefix(_))));
        let c = LcmConfig {
            url: String::new(),
            ..LcmConfig::default()
        };
        assert!(matches!(c.validate(), Err(LcmError::BadUrl(_))));
    }
}
