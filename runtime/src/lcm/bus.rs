//! One LCM endpoint shared by two users of a process (a node and its assignment sink), and the
//! authentication failures it saw.

use comms::lcm::LcmBus;
use comms::{Bus, BusError, Message, Receiver, RobotId};
use std::sync::{Arc, Mutex};

/// One endpoint used by two parts of a process (a node and its assignment sink).
#[derive(Clone)]
pub struct SharedBus(pub Arc<Mutex<LcmBus>>);

impl SharedBus {
    fn with<R>(&self, f: impl FnOnce(&mut LcmBus) -> R) -> R {
        let mut g = self.0.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut g)
    }

    /// The endpoint's packets that failed authentication so far.
    pub fn auth_failures(&self) -> comms::auth::AuthFailures {
        self.with(|b| b.auth_failures())
    }
}

/// Warns, naming each sender, about packets that failed authentication (a key mismatch, or
/// forgeries), so that it is read as such rather than as what it led to (a stale sensor …).
pub fn warn_auth_failures(what: &str, failures: &comms::auth::AuthFailures) {
    if !failures.is_empty() {
        tracing::warn!("{what}: {}", failures.summary());
    }
}

impl Bus for SharedBus {
    fn id(&self) -> RobotId {
        self.with(|b| b.id())
    }
    fn publish(&mut self, channel: &str, msg: Message) -> Result<u64, BusError> {
        self.with(|b| b.publish(channel, msg))
    }
    fn subscribe(&mut self, channel: &str) -> Result<Box<dyn Receiver>, BusError> {
        self.with(|b| b.subscribe(channel))
    }
}
