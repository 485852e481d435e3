//! A [`Bus`] for a hard real-time thread: publishing and receiving through bounded lock-free
//! queues ([`crossbeam::queue::ArrayQueue`], allocated up front), while a [`Pump`] on an
//! ordinary thread does the transport's work — encoding, system calls, its locks and its
//! allocations.
//!
//! A transport such as LCM encodes every message into a fresh buffer, takes locks shared with
//! its receive thread and sends with a system call: none of that belongs in a loop with a
//! deadline. [`bridge`] splits a bus into an [`RtBus`] for the loop and a [`Pump`] for a side
//! thread:
//!
//! - [`RtBus::publish`] moves the message into the outbound queue and wakes the pump; it does
//!   not allocate once the channel has been seen (the first publish on a channel keeps its
//!   name, once). A full queue (the pump stalled) refuses the message with
//!   [`BusError::Transport`] and counts it ([`BridgeCounts::outbound_dropped`]).
//! - [`RtBus::subscribe`] subscribes on the transport at once (set-up time: it locks and
//!   allocates); the [`Receiver`] it returns pops from that subscription's inbound queue. When
//!   the loop falls behind, the oldest message is dropped and counted
//!   ([`BridgeCounts::inbound_dropped`]) — the loop's inputs are periodic states, of which the
//!   newest matters.
//! - [`Pump::run`] forwards both ways until told to stop, waking at the latest every `idle`
//!   for inbound traffic, at once for outbound.
//!
//! What the real-time side still does: it frees the buffers of the messages it consumes (a
//! wrench's look-ahead, a tracking frame's robot list, an envelope's channel name) — with the
//! system allocator, a free of a small block goes to a per-thread cache and makes no system
//! call. Sequence numbers: [`RtBus::publish`] returns its own count of accepted messages, which
//! is the transport's sequence number when the bridge is the endpoint's only publisher.

use crate::bus::{Bus, BusError, Envelope, Receiver, RobotId, validate_channel};
use crate::message::Message;
use crossbeam::queue::ArrayQueue;
use crossbeam::sync::{Parker, Unparker};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use thiserror::Error;

/// Queue sizes of a [`bridge`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BridgeConfig {
    /// Messages the real-time side may publish before the pump takes them.
    pub outbound: usize,
    /// Messages each subscription holds for the real-time side.
    pub inbound: usize,
}

impl Default for BridgeConfig {
    /// Room for a few 100 Hz ticks of a robot's traffic (a status and now and then a
    /// standstill out; team statuses, wrench, tracking and assignments in).
    fn default() -> Self {
        Self {
            outbound: 64,
            inbound: 64,
        }
    }
}

/// A [`BridgeConfig`] that cannot work.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum BridgeError {
    /// A queue of no capacity would refuse every message.
    #[error("BridgeConfig.{0} = 0: a queue needs room for at least one message")]
    ZeroCapacity(&'static str),
}

/// What crossed the bridge, and what it had to drop.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BridgeCounts {
    /// Messages the pump handed to the transport.
    pub published: u64,
    /// Of those, messages the transport refused (logged at `debug` by the pump).
    pub publish_errors: u64,
    /// Messages refused by [`RtBus::publish`] because the outbound queue was full.
    pub outbound_dropped: u64,
    /// Messages the pump moved into inbound queues.
    pub received: u64,
    /// The oldest messages pushed out of a full inbound queue.
    pub inbound_dropped: u64,
}

#[derive(Default)]
struct Counters {
    published: AtomicU64,
    publish_errors: AtomicU64,
    outbound_dropped: AtomicU64,
    received: AtomicU64,
    inbound_dropped: AtomicU64,
}

struct Outgoing {
    channel: Arc<str>,
    msg: Message,
}

struct Subscription {
    rx: Box<dyn Receiver>,
    queue: Arc<ArrayQueue<Envelope>>,
}

struct Shared {
    bus: Mutex<Box<dyn Bus>>,
    subscriptions: Mutex<Vec<Subscription>>,
    outbound: ArrayQueue<Outgoing>,
    inbound_capacity: usize,
    counters: Counters,
}

impl Shared {
    fn bus(&self) -> MutexGuard<'_, Box<dyn Bus>> {
        // A panic while holding the lock leaves the bus as it was: keep using it.
        self.bus.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn subscriptions(&self) -> MutexGuard<'_, Vec<Subscription>> {
        self.subscriptions.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn counts(&self) -> BridgeCounts {
        let c = &self.counters;
        BridgeCounts {
            published: c.published.load(Ordering::Relaxed),
            publish_errors: c.publish_errors.load(Ordering::Relaxed),
            outbound_dropped: c.outbound_dropped.load(Ordering::Relaxed),
            received: c.received.load(Ordering::Relaxed),
            inbound_dropped: c.inbound_dropped.load(Ordering::Relaxed),
        }
    }
}

/// Splits `bus` into its real-time side and the pump that serves it (module documentation).
pub fn bridge(bus: Box<dyn Bus>, cfg: BridgeConfig) -> Result<(RtBus, Pump), BridgeError> {
    if cfg.outbound == 0 {
        return Err(BridgeError::ZeroCapacity("outbound"));
    }
    if cfg.inbound == 0 {
        return Err(BridgeError::ZeroCapacity("inbound"));
    }
    let id = bus.id();
    let shared = Arc::new(Shared {
        bus: Mutex::new(bus),
        subscriptions: Mutex::new(Vec::new()),
        outbound: ArrayQueue::new(cfg.outbound),
        inbound_capacity: cfg.inbound,
        counters: Counters::default(),
    });
    let parker = Parker::new();
    let rt = RtBus {
        shared: shared.clone(),
        id,
        channels: Vec::with_capacity(8),
        accepted: 0,
        wake: parker.unparker().clone(),
    };
    Ok((rt, Pump { shared, parker }))
}

/// The real-time side of a [`bridge`].
pub struct RtBus {
    shared: Arc<Shared>,
    id: RobotId,
    /// Names of the channels published on so far: a publish clones one (a reference count),
    /// so the name is allocated once per channel rather than once per message.
    channels: Vec<Arc<str>>,
    accepted: u64,
    wake: Unparker,
}

impl RtBus {
    /// What crossed the bridge so far.
    pub fn counts(&self) -> BridgeCounts {
        self.shared.counts()
    }

    fn channel(&mut self, name: &str) -> Arc<str> {
        if let Some(c) = self.channels.iter().find(|c| ***c == *name) {
            return c.clone();
        }
        let c: Arc<str> = Arc::from(name);
        self.channels.push(c.clone());
        c
    }
}

impl Bus for RtBus {
    fn id(&self) -> RobotId {
        self.id
    }

    fn publish(&mut self, channel: &str, msg: Message) -> Result<u64, BusError> {
        validate_channel(channel)?;
        let out = Outgoing {
            channel: self.channel(channel),
            msg,
        };
        if self.shared.outbound.push(out).is_err() {
            self.shared
                .counters
                .outbound_dropped
                .fetch_add(1, Ordering::Relaxed);
            self.wake.unpark();
            return Err(BusError::Transport {
                channel: channel.to_owned(),
                reason: "the bridge's outbound queue is full (its pump is not running)".into(),
            });
        }
        self.wake.unpark();
        let seq = self.accepted;
        self.accepted += 1;
        Ok(seq)
    }

    fn subscribe(&mut self, channel: &str) -> Result<Box<dyn Receiver>, BusError> {
        let rx = self.shared.bus().subscribe(channel)?;
        let queue = Arc::new(ArrayQueue::new(self.shared.inbound_capacity));
        self.shared.subscriptions().push(Subscription {
            rx,
            queue: queue.clone(),
        });
        Ok(Box::new(RtReceiver { queue }))
    }
}

/// A subscription's real-time side: pops what the pump forwarded.
struct RtReceiver {
    queue: Arc<ArrayQueue<Envelope>>,
}

impl Receiver for RtReceiver {
    fn try_recv(&mut self) -> Option<Envelope> {
        self.queue.pop()
    }
}

/// The transport side of a [`bridge`]: run it on an ordinary thread.
pub struct Pump {
    shared: Arc<Shared>,
    parker: Parker,
}

impl Pump {
    /// Forwards what is waiting, both ways, once; returns how many messages it moved.
    pub fn pump(&self) -> usize {
        let mut moved = 0;
        let c = &self.shared.counters;
        if !self.shared.outbound.is_empty() {
            let mut bus = self.shared.bus();
            while let Some(out) = self.shared.outbound.pop() {
                if let Err(e) = bus.publish(&out.channel, out.msg) {
                    tracing::debug!(channel = %out.channel, error = %e, "bridge: publish failed");
                    c.publish_errors.fetch_add(1, Ordering::Relaxed);
                }
                c.published.fetch_add(1, Ordering::Relaxed);
                moved += 1;
            }
        }
        for s in self.shared.subscriptions().iter_mut() {
            while let Some(env) = s.rx.try_recv() {
                if s.queue.force_push(env).is_some() {
                    c.inbound_dropped.fetch_add(1, Ordering::Relaxed);
                }
                c.received.fetch_add(1, Ordering::Relaxed);
                moved += 1;
            }
        }
        moved
    }

    /// Pumps until `stop` is set: at once when the real-time side publishes, and at the latest
    /// every `idle` for inbound traffic. Whatever is waiting when `stop` is seen still goes out.
    pub fn run(&self, stop: &AtomicBool, idle: Duration) {
        while !stop.load(Ordering::Relaxed) {
            self.pump();
            self.parker.park_timeout(idle);
        }
        self.pump();
    }

    /// What crossed the bridge so far.
    pub fn counts(&self) -> BridgeCounts {
        self.shared.counts()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inproc::InProcessNetwork;
    use crate::runtime::StandstillMsg;

    /// A standstill told apart from others by `n`.
    fn standstill(source: RobotId, n: u32) -> Message {
        Message::Standstill(StandstillMsg {
            source,
            reason: vocabulary::StandstillReason::Overrun {
                consecutive: n,
                lateness_s: 0.0,
            },
        })
    }

    fn net() -> InProcessNetwork {
        InProcessNetwork::perfect()
    }

    #[test]
    fn messages_cross_both_ways_in_order() {
        let net = net();
        let mut peer = net.endpoint(9);
        let mut peer_rx = peer.subscribe("OUT").unwrap();
        let (mut rt, pump) = bridge(Box::new(net.endpoint(1)), BridgeConfig::default()).unwrap();
        let mut rx = rt.subscribe("IN").unwrap();
        for k in 0..5 {
            assert_eq!(rt.publish("OUT", standstill(1, k as u32)).unwrap(), k);
            peer.publish("IN", standstill(9, k as u32)).unwrap();
        }
        assert!(
            rx.try_recv().is_none(),
            "nothing arrives before the pump runs"
        );
        net.advance(1.0);
        pump.pump();
        net.advance(1.0);
        let out: Vec<_> = peer_rx.drain().into_iter().map(|e| e.msg).collect();
        let want: Vec<_> = (0..5).map(|k| standstill(1, k as u32)).collect();
        assert_eq!(out, want);
        pump.pump();
        let got: Vec<_> = rx.drain().into_iter().map(|e| (e.sender, e.msg)).collect();
        let want: Vec<_> = (0..5).map(|k| (9, standstill(9, k as u32))).collect();
        assert_eq!(got, want);
        let c = pump.counts();
        assert_eq!((c.published, c.received, c.inbound_dropped), (5, 5, 0));
    }

    #[test]
    fn a_full_outbound_queue_refuses_and_counts() {
        let net = net();
        let cfg = BridgeConfig {
            outbound: 2,
            inbound: 2,
        };
        let (mut rt, pump) = bridge(Box::new(net.endpoint(1)), cfg).unwrap();
        rt.publish("OUT", standstill(1, 97)).unwrap();
        rt.publish("OUT", standstill(1, 98)).unwrap();
        let e = rt.publish("OUT", standstill(1, 99)).unwrap_err();
        assert!(e.to_string().contains("outbound queue is full"), "{e}");
        assert_eq!(rt.counts().outbound_dropped, 1);
        assert_eq!(pump.pump(), 2);
        rt.publish("OUT", standstill(1, 100)).unwrap();
    }

    #[test]
    fn a_full_inbound_queue_keeps_the_newest() {
        let net = net();
        let mut peer = net.endpoint(9);
        let cfg = BridgeConfig {
            outbound: 4,
            inbound: 2,
        };
        let (mut rt, pump) = bridge(Box::new(net.endpoint(1)), cfg).unwrap();
        let mut rx = rt.subscribe("IN").unwrap();
        for k in 0..5 {
            peer.publish("IN", standstill(9, k as u32)).unwrap();
        }
        net.advance(1.0);
        pump.pump();
        let got: Vec<_> = rx.drain().into_iter().map(|e| e.msg).collect();
        assert_eq!(got, vec![standstill(9, 3), standstill(9, 4)]);
        assert_eq!(pump.counts().inbound_dropped, 3);
    }

    #[test]
    fn bad_input_is_refused_by_name() {
        let net = net();
        assert_eq!(
            bridge(
                Box::new(net.endpoint(1)),
                BridgeConfig {
                    outbound: 0,
                    inbound: 1
                }
            )
            .err(),
            Some(BridgeError::ZeroCapacity("outbound"))
        );
        let (mut rt, _pump) = bridge(Box::new(net.endpoint(1)), BridgeConfig::default()).unwrap();
        assert!(matches!(
            rt.publish("a b", standstill(1, 120)),
            Err(BusError::InvalidChannel(_))
        ));
        assert!(rt.subscribe("").is_err());
    }

    #[test]
    fn the_pump_thread_forwards_until_stopped() {
        let net = net();
        let mut peer = net.endpoint(9);
        let mut peer_rx = peer.subscribe("OUT").unwrap();
        let (mut rt, pump) = bridge(Box::new(net.endpoint(1)), BridgeConfig::default()).unwrap();
        let stop = AtomicBool::new(false);
        std::thread::scope(|s| {
            // The pump moves to its thread (it is `Send`, not `Sync`).
            s.spawn(|| {
                let pump = pump;
                pump.run(&stop, Duration::from_millis(1));
            });
            for k in 0..100 {
                while rt.publish("OUT", standstill(1, k as u32)).is_err() {
                    std::thread::yield_now();
                }
            }
            stop.store(true, Ordering::Relaxed);
        });
        net.advance(1.0);
        assert_eq!(peer_rx.drain().len(), 100);
        assert_eq!(rt.counts().published, 100);
    }
}
