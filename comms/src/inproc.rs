//! Deterministic in-process bus with injected faults, driven by simulated time.
//!
//! One [`InProcessNetwork`] is the medium; each participant holds an [`InProcessBus`] endpoint.
//! A published message is copied once per subscriber of its channel; each copy independently may
//! be lost, duplicated, delayed (base latency + uniform jitter) or held back extra (reordering).
//! A copy becomes visible to `try_recv` once the network's time reaches its delivery time; copies
//! with equal delivery times come out in publish order, so a run is reproducible for a given seed.
//! A [`FaultSchedule`] adds partitions and loss bursts in windows of the network's time
//! ([`InProcessNetwork::set_schedule`]).

use crate::bus::{Bus, BusError, Envelope, Receiver, RobotId, validate_channel};
use crate::message::Message;
use crate::schedule::{FaultSchedule, FaultScheduleError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};
use thiserror::Error;

/// Faults injected per delivered copy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultConfig {
    /// Base latency of every copy, s.
    pub latency: f64,
    /// Extra latency drawn uniformly from `[0, jitter]`, s (also reorders copies).
    pub jitter: f64,
    /// Probability that a copy is lost, in `[0, 1]`.
    pub loss: f64,
    /// Probability that a copy is delivered twice, in `[0, 1]`.
    pub duplication: f64,
    /// Probability that a copy is held back by an extra `reorder_delay`, in `[0, 1]`.
    pub reorder: f64,
    /// Extra delay of held-back copies, s.
    pub reorder_delay: f64,
}

impl Default for FaultConfig {
    /// A perfect network: no latency, no loss.
    fn default() -> Self {
        Self {
            latency: 0.0,
            jitter: 0.0,
            loss: 0.0,
            duplication: 0.0,
            reorder: 0.0,
            reorder_delay: 0.05,
        }
    }
}

/// What is wrong with a [`FaultConfig`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FaultConfigError {
    /// A time is negative or not finite.
    #[error("fault config field `{field}` = {value} s must be finite and ≥ 0")]
    BadTime {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A probability is outside `[0, 1]`.
    #[error("fault config field `{field}` = {value} must be a probability in [0, 1]")]
    BadProbability {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

impl FaultConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), FaultConfigError> {
        for (field, value) in [
            ("latency", self.latency),
            ("jitter", self.jitter),
            ("reorder_delay", self.reorder_delay),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(FaultConfigError::BadTime { field, value });
            }
        }
        for (field, value) in [
            ("loss", self.loss),
            ("duplication", self.duplication),
            ("reorder", self.reorder),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(FaultConfigError::BadProbability { field, value });
            }
        }
        Ok(())
    }
}

struct Pending {
    deliver_at: f64,
    order: u64,
    /// Shared by every copy of one publish: a copy per subscriber is a reference count, not a
    /// copy of the message (statuses reach every robot and organizer: 2N + 1 copies each).
    envelope: Arc<Envelope>,
}

/// Delivery order: earliest `deliver_at` first, publish order breaking ties. Reversed, so that
/// the max-heap of a [`Queue`] has the next copy to deliver on top.
impl Ord for Pending {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other
            .deliver_at
            .total_cmp(&self.deliver_at)
            .then(other.order.cmp(&self.order))
    }
}

impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}

impl Eq for Pending {}

/// A subscriber's id (for partitions) and its queue.
type Subscription = (RobotId, Arc<Mutex<Queue>>);

/// A subscriber's copies in flight: a receive is O(log n) at worst, not a scan of every copy
/// (16 robots' status and negotiation traffic queues thousands of them, and the scan was 99 % of
/// a 16-robot run).
///
/// Copies that arrive already in delivery order — every copy when the delay is constant, as on
/// a perfect network — go to a FIFO, the others to a heap; a receive takes the earlier of the
/// two heads. That is exactly the order of one heap (a merge of two sorted sequences), without
/// the heap's sifting of 170-byte entries on the common path (a fifth of a paper run's CPU).
#[derive(Default)]
struct Queue {
    in_order: std::collections::VecDeque<Pending>,
    out_of_order: std::collections::BinaryHeap<Pending>,
}

impl Queue {
    fn push(&mut self, copy: Pending) {
        // `Pending`'s order is reversed for the max-heap: "greater" delivers earlier.
        match self.in_order.back() {
            Some(last) if copy > *last => self.out_of_order.push(copy),
            _ => self.in_order.push_back(copy),
        }
    }

    fn peek(&self) -> Option<&Pending> {
        match (self.in_order.front(), self.out_of_order.peek()) {
            (Some(a), Some(b)) => Some(if b > a { b } else { a }),
            (a, b) => a.or(b),
        }
    }

    fn pop(&mut self) -> Option<Pending> {
        let from_heap = match (self.in_order.front(), self.out_of_order.peek()) {
            (Some(a), Some(b)) => b > a,
            (None, Some(_)) => true,
            _ => false,
        };
        if from_heap {
            self.out_of_order.pop()
        } else {
            self.in_order.pop_front()
        }
    }
}

struct Shared {
    now: f64,
    faults: FaultConfig,
    schedule: FaultSchedule,
    rng: ChaCha8Rng,
    order: u64,
    /// Per channel, its name for the envelopes and every subscription.
    subscribers: BTreeMap<String, (Arc<str>, Vec<Subscription>)>,
    stats: NetworkStats,
}

/// Counters of what the network did, for tests and reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetworkStats {
    /// Messages published.
    pub published: u64,
    /// Copies dropped by injected loss (steady and bursts).
    pub lost: u64,
    /// Copies dropped because a partition separated sender and subscriber.
    pub partitioned: u64,
    /// Extra copies made by injected duplication.
    pub duplicated: u64,
    /// Copies scheduled for delivery (including duplicates).
    pub scheduled: u64,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding the lock leaves plain data behind; keep using it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The shared medium. Clone it freely: clones refer to the same network.
#[derive(Clone)]
pub struct InProcessNetwork {
    shared: Arc<Mutex<Shared>>,
}

impl InProcessNetwork {
    /// A network with the given faults, its random choices seeded by `seed`.
    pub fn new(faults: FaultConfig, seed: u64) -> Result<Self, FaultConfigError> {
        faults.validate()?;
        Ok(Self {
            shared: Arc::new(Mutex::new(Shared {
                now: 0.0,
                faults,
                schedule: FaultSchedule::default(),
                rng: ChaCha8Rng::seed_from_u64(seed),
                order: 0,
                subscribers: BTreeMap::new(),
                stats: NetworkStats::default(),
            })),
        })
    }

    /// A perfect network (no faults).
    pub fn perfect() -> Self {
        // The default config is valid by construction.
        Self::new(FaultConfig::default(), 0).expect("default faults are valid")
    }

    /// An endpoint for participant `id`.
    pub fn endpoint(&self, id: RobotId) -> InProcessBus {
        InProcessBus {
            network: self.clone(),
            id,
            next_seq: 0,
        }
    }

    /// Sets the simulated time, s. Time never goes backwards; earlier values are ignored.
    pub fn set_time(&self, t: f64) {
        let mut s = lock(&self.shared);
        if t > s.now {
            s.now = t;
        }
    }

    /// Advances the simulated time by `dt` seconds.
    pub fn advance(&self, dt: f64) {
        let now = self.now();
        self.set_time(now + dt.max(0.0));
    }

    /// Current simulated time, s.
    pub fn now(&self) -> f64 {
        lock(&self.shared).now
    }

    /// Replaces the injected faults (e.g. to heal a partition mid-test).
    pub fn set_faults(&self, faults: FaultConfig) -> Result<(), FaultConfigError> {
        faults.validate()?;
        lock(&self.shared).faults = faults;
        Ok(())
    }

    /// Schedules partitions and loss bursts on the network's time (replacing earlier ones).
    pub fn set_schedule(&self, schedule: FaultSchedule) -> Result<(), FaultScheduleError> {
        schedule.validate()?;
        lock(&self.shared).schedule = schedule;
        Ok(())
    }

    /// What the network did so far.
    pub fn stats(&self) -> NetworkStats {
        lock(&self.shared).stats
    }

    fn publish(&self, channel: &str, sender: RobotId, seq: u64, msg: Message) {
        let mut guard = lock(&self.shared);
        let s = &mut *guard;
        s.stats.published += 1;
        let Some((name, subs)) = s.subscribers.get(channel) else {
            return;
        };
        let envelope = Arc::new(Envelope {
            sender,
            seq,
            channel: name.clone(),
            sent_at: s.now,
            msg,
        });
        let loss = (s.faults.loss + s.schedule.extra_loss(s.now)).min(1.0);
        for (receiver, q) in subs {
            if s.schedule.separates(s.now, envelope.sender, *receiver) {
                s.stats.partitioned += 1;
                continue;
            }
            if loss > 0.0 && s.rng.random::<f64>() < loss {
                s.stats.lost += 1;
                continue;
            }
            let copies =
                if s.faults.duplication > 0.0 && s.rng.random::<f64>() < s.faults.duplication {
                    s.stats.duplicated += 1;
                    2
                } else {
                    1
                };
            for _ in 0..copies {
                let mut delay = s.faults.latency;
                if s.faults.jitter > 0.0 {
                    delay += s.rng.random::<f64>() * s.faults.jitter;
                }
                if s.faults.reorder > 0.0 && s.rng.random::<f64>() < s.faults.reorder {
                    delay += s.faults.reorder_delay;
                }
                s.order += 1;
                s.stats.scheduled += 1;
                lock(q).push(Pending {
                    deliver_at: s.now + delay,
                    order: s.order,
                    envelope: Arc::clone(&envelope),
                });
            }
        }
    }
}

/// One participant's endpoint on an [`InProcessNetwork`].
pub struct InProcessBus {
    network: InProcessNetwork,
    id: RobotId,
    next_seq: u64,
}

impl InProcessBus {
    /// The network this endpoint is on.
    pub fn network(&self) -> &InProcessNetwork {
        &self.network
    }
}

impl Bus for InProcessBus {
    fn id(&self) -> RobotId {
        self.id
    }

    fn publish(&mut self, channel: &str, msg: Message) -> Result<u64, BusError> {
        validate_channel(channel)?;
        let seq = self.next_seq;
        self.next_seq += 1;
        self.network.publish(channel, self.id, seq, msg);
        Ok(seq)
    }

    fn subscribe(&mut self, channel: &str) -> Result<Box<dyn Receiver>, BusError> {
        validate_channel(channel)?;
        let queue = Arc::new(Mutex::new(Queue::default()));
        lock(&self.network.shared)
            .subscribers
            .entry(channel.to_owned())
            .or_insert_with(|| (channel.into(), Vec::new()))
            .1
            .push((self.id, queue.clone()));
        Ok(Box::new(InProcessReceiver {
            network: self.network.clone(),
            queue,
        }))
    }
}

struct InProcessReceiver {
    network: InProcessNetwork,
    queue: Arc<Mutex<Queue>>,
}

impl Receiver for InProcessReceiver {
    fn try_recv(&mut self) -> Option<Envelope> {
        let now = self.network.now();
        let mut q = lock(&self.queue);
        // Earliest ready copy first; publish order breaks ties so delivery is deterministic. The
        // earliest of all copies is ready exactly when any is.
        if q.peek()?.deliver_at <= now {
            // The last receiver takes the message itself, the others a copy.
            q.pop().map(|p| Arc::unwrap_or_clone(p.envelope))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::PositionClaim;

    fn claim(slot: usize) -> Message {
        Message::PositionClaim(PositionClaim {
            round: 0,
            slot,
            position: 0.0,
        })
    }

    fn slot(e: &Envelope) -> usize {
        match &e.msg {
            Message::PositionClaim(c) => c.slot,
            other => panic!("unexpected {other:?}"),
        }
    }

    proptest::proptest! {
        /// The FIFO-plus-heap queue delivers exactly as one heap would, whatever mix of
        /// in-order and out-of-order copies and interleaved receives.
        #[test]
        fn queue_delivers_in_the_order_of_one_heap(
            ops in proptest::collection::vec((0u8..4, 0u32..50), 1..300)
        ) {
            let mut queue = Queue::default();
            let mut reference = std::collections::BinaryHeap::new();
            let (mut now, mut order) = (0.0, 0u64);
            let envelope = || Arc::new(Envelope {
                sender: 0,
                seq: 0,
                channel: "X".into(),
                sent_at: 0.0,
                msg: claim(0),
            });
            for (op, delay) in ops {
                if op == 0 {
                    let (a, b) = (queue.pop(), reference.pop());
                    proptest::prop_assert_eq!(a.map(|p| p.order), b.map(|p: Pending| p.order));
                    continue;
                }
                now += 0.01 * f64::from(op - 1);
                order += 1;
                // Half the copies with no delay (in order), the rest delayed (often out of order).
                let deliver_at = now + if delay < 25 { 0.0 } else { 0.001 * f64::from(delay) };
                queue.push(Pending { deliver_at, order, envelope: envelope() });
                reference.push(Pending { deliver_at, order, envelope: envelope() });
                proptest::prop_assert_eq!(
                    queue.peek().map(|p| p.order),
                    reference.peek().map(|p| p.order)
                );
            }
            while let Some(b) = reference.pop() {
                proptest::prop_assert_eq!(queue.pop().map(|p| p.order), Some(b.order));
            }
            proptest::prop_assert!(queue.pop().is_none());
        }
    }

    #[test]
    fn perfect_network_delivers_in_order_to_all_subscribers_including_sender() {
        let net = InProcessNetwork::perfect();
        let mut a = net.endpoint(1);
        let mut b = net.endpoint(2);
        let mut ra = a.subscribe("NEG").unwrap();
        let mut rb = b.subscribe("NEG").unwrap();
        for k in 0..5 {
            assert_eq!(a.publish("NEG", claim(k)).unwrap(), k as u64);
        }
        let got: Vec<_> = rb.drain();
        assert_eq!(
            got.iter().map(slot).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4]
        );
        assert!(got.iter().all(|e| e.sender == 1));
        assert_eq!(ra.drain().len(), 5);
        assert!(rb.try_recv().is_none());
    }

    #[test]
    fn latency_holds_messages_until_time_advances() {
        let faults = FaultConfig {
            latency: 0.1,
            ..FaultConfig::default()
        };
        let net = InProcessNetwork::new(faults, 1).unwrap();
        let mut a = net.endpoint(1);
        let mut r = net.endpoint(2).subscribe("X").unwrap();
        a.publish("X", claim(0)).unwrap();
        net.advance(0.099);
        assert!(r.try_recv().is_none());
        net.advance(0.002);
        assert!(r.try_recv().is_some());
    }

    #[test]
    fn loss_rate_and_duplication_match_configuration_and_are_seeded() {
        let faults = FaultConfig {
            loss: 0.3,
            duplication: 0.1,
            jitter: 0.01,
            ..FaultConfig::default()
        };
        let run = |seed| {
            let net = InProcessNetwork::new(faults.clone(), seed).unwrap();
            let mut a = net.endpoint(1);
            let mut r = net.endpoint(2).subscribe("X").unwrap();
            for k in 0..10_000 {
                a.publish("X", claim(k)).unwrap();
            }
            net.advance(1.0);
            (r.drain().iter().map(slot).collect::<Vec<_>>(), net.stats())
        };
        let (got, stats) = run(7);
        let lost = stats.lost as f64 / 10_000.0;
        assert!((lost - 0.3).abs() < 0.02, "loss {lost}");
        let dup = stats.duplicated as f64 / (10_000 - stats.lost) as f64;
        assert!((dup - 0.1).abs() < 0.02, "dup {dup}");
        assert_eq!(got.len() as u64, stats.scheduled);
        // Jitter reorders.
        assert!(got.windows(2).any(|w| w[0] > w[1]));
        assert_eq!(run(7).0, got, "same seed, same deliveries");
        assert_ne!(run(8).0, got);
    }

    #[test]
    fn bad_config_and_channel_are_rejected() {
        let bad = FaultConfig {
            loss: 1.5,
            ..FaultConfig::default()
        };
        assert!(matches!(
            InProcessNetwork::new(bad, 0),
            Err(FaultConfigError::BadProbability { field: "loss", .. })
        ));
        let mut a = InProcessNetwork::perfect().endpoint(0);
        assert_eq!(
            a.publish("has space", claim(0)),
            Err(BusError::InvalidChannel("has space".into()))
        );
    }
}
