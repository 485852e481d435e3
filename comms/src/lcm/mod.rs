//! The LCM UDP-multicast transport behind the [`Bus`] trait (feature `lcm`, links liblcm).
//!
//! Each [`LcmBus`] opens two liblcm instances on the configured URL: one to publish (used from
//! the owner's thread), one read by a receive thread that decodes every packet on a subscribed
//! channel, drops duplicated and stale ones ([`crate::sequence`]), and queues the rest per
//! subscription for [`Receiver::try_recv`]. Undecodable packets (foreign fingerprint, truncated,
//! NaN, …) are counted in [`LcmStats`] and dropped, never a crash.
//!
//! With an [`Authenticator`] ([`LcmBus::with_auth`]: per-participant signatures, or a shared
//! run key with [`LcmBus::with_key`]) every packet sent carries a signature or tag and every
//! packet received must: one that does not verify is counted per claimed sender
//! ([`LcmBus::auth_failures`]) and dropped. With [`LcmConfig::run_id`] the sessions of this
//! endpoint carry the run's id, and packets of other runs on the same channels are dropped.
//!
//! Every message is sent as its own LCM type ([`crate::wire`]); a channel may carry several types
//! (the negotiation channel carries proposals, agreements and claims), told apart by fingerprint.
//! Channel naming (docs/comms.md): upper-case names of what flows, `ROBOT_STATUS`,
//! `DESIRED_WRENCH`, `STANDSTILL`, `ORG_NEGOTIATION`, `TRACKING`, `WHEEL_CMD_<id>`,
//! `SENSORS_<id>`, optionally behind [`LcmConfig::channel_prefix`].

mod config;
mod ffi;

pub use config::{LOCAL_URL, LcmConfig, LcmError};

use crate::auth::{AuthFailures, Authenticator, RunKey};
use crate::bus::{Bus, BusError, Envelope, Receiver, RobotId, validate_channel};
use crate::message::Message;
use crate::sequence::{SequenceFilter, Verdict};
pub use crate::sequence::{run_id_of, session_for};
use crate::wire::{DecodeError, Header, decode_message, encode_message};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_void};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, Weak};
use std::thread::JoinHandle;
use std::time::{SystemTime, UNIX_EPOCH};

/// Channel name start of the endpoints' private probes (never delivered nor recorded).
const PROBE_PREFIX: &str = "LCMBUS_PROBE_";

/// How long [`LcmBus::new`] waits for its own probe to come back.
const PROBE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(3);

/// What the receive side did with the packets it saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LcmStats {
    /// Packets received on any channel (count).
    pub received: u64,
    /// Packets on channels nobody here subscribed to (not decoded).
    pub unsubscribed: u64,
    /// Packets whose fingerprint is no cotransport type (another application's traffic).
    pub foreign: u64,
    /// Packets with a cotransport fingerprint that failed to decode (truncated, NaN, …).
    pub malformed: u64,
    /// Packets already delivered once (same sender, channel and sequence number).
    pub duplicates: u64,
    /// State messages older than the newest delivered, or from a sender's earlier session.
    pub stale: u64,
    /// Unauthenticated packets numbered implausibly far ahead of their session (dropped).
    pub implausible: u64,
    /// Packets whose tag did not verify with this endpoint's key (see
    /// [`LcmBus::auth_failures`] for who claimed to send them).
    pub unauthenticated: u64,
    /// Packets with a tag reaching an endpoint without a key (the others run with a key).
    pub tagged_without_key: u64,
    /// Packets from another run (their session's run id differs from [`LcmConfig::run_id`]).
    pub other_run: u64,
    /// Packets handed to subscribers.
    pub delivered: u64,
    /// Messages dropped because a subscription's queue was full (its oldest go first).
    pub overflowed: u64,
    /// Copies dropped by the scheduled network faults ([`LcmBus::set_receive_faults`]).
    pub injected: u64,
}

impl LcmStats {
    /// Packets refused as bad: foreign plus malformed.
    pub fn bad_packets(&self) -> u64 {
        self.foreign + self.malformed
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding the lock leaves plain data behind; keep using it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

type Queue = Mutex<VecDeque<Envelope>>;

/// A packet as it came off the network, before decoding: what a recorder writes to an LCM log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawPacket {
    /// Channel name on the wire, [`LcmConfig::channel_prefix`] included.
    pub channel: String,
    /// Receive time, µs since the Unix epoch (liblcm's stamp).
    pub recv_utime: i64,
    /// The payload.
    pub data: Vec<u8>,
}

type RawQueue = Mutex<VecDeque<RawPacket>>;

struct Shared {
    /// This endpoint's private probe channel, and whether the probe came back.
    probe_channel: String,
    probe_seen: AtomicBool,
    prefix: String,
    queue_capacity: usize,
    subs: Mutex<BTreeMap<String, Vec<Weak<Queue>>>>,
    taps: Mutex<Vec<Weak<RawQueue>>>,
    filter: Mutex<SequenceFilter>,
    stats: Mutex<LcmStats>,
    auth: Option<Authenticator>,
    run_id: Option<u32>,
    failures: Mutex<AuthFailures>,
    /// Scheduled network faults applied on receipt, and the local clock they read.
    faults: Mutex<Option<crate::receive_faults::ReceiveFaults>>,
    started: std::time::Instant,
}

impl Shared {
    /// One packet from the receive thread.
    fn on_packet(&self, wire_channel: &str, bytes: &[u8], recv_utime: i64) {
        if wire_channel == self.probe_channel {
            self.probe_seen.store(true, Ordering::Release);
            return;
        }
        if wire_channel.starts_with(self.prefix.as_str()) && !wire_channel.starts_with(PROBE_PREFIX)
        {
            let mut taps = lock(&self.taps);
            taps.retain(|w| w.strong_count() > 0);
            for t in taps.iter().filter_map(Weak::upgrade) {
                let mut q = lock(&t);
                if q.len() >= self.queue_capacity {
                    q.pop_front();
                    lock(&self.stats).overflowed += 1;
                }
                q.push_back(RawPacket {
                    channel: wire_channel.to_owned(),
                    recv_utime,
                    data: bytes.to_vec(),
                });
            }
        }
        let queues: Vec<Arc<Queue>> = {
            let mut subs = lock(&self.subs);
            match subs.get_mut(wire_channel) {
                Some(list) => {
                    list.retain(|w| w.strong_count() > 0);
                    list.iter().filter_map(Weak::upgrade).collect()
                }
                None => Vec::new(),
            }
        };
        let mut stats = lock(&self.stats);
        stats.received += 1;
        if queues.is_empty() {
            stats.unsubscribed += 1;
            return;
        }
        let payload = match &self.auth {
            Some(a) => match a.open(wire_channel, bytes) {
                Some(p) => p,
                None => {
                    stats.unauthenticated += 1;
                    let mut auth = lock(&self.failures);
                    if auth.is_empty() {
                        tracing::warn!(
                            channel = wire_channel,
                            "a packet failed authentication (another key, or none?)"
                        );
                    }
                    auth.record(bytes);
                    return;
                }
            },
            None => bytes,
        };
        let (header, msg) = match decode_message(payload) {
            Ok(v) => v,
            Err(e) => {
                match e {
                    DecodeError::UnknownFingerprint(_) => stats.foreign += 1,
                    DecodeError::TrailingBytes(n, _)
                        if self.auth.is_none() && crate::auth::looks_like_trailer(n) =>
                    {
                        stats.tagged_without_key += 1
                    }
                    _ => stats.malformed += 1,
                }
                tracing::debug!(channel = wire_channel, error = %e, "dropped an LCM packet");
                return;
            }
        };
        if self.run_id.is_some_and(|r| run_id_of(header.session) != r) {
            stats.other_run += 1;
            return;
        }
        if let Some(f) = lock(&self.faults).as_mut() {
            let local_s = self.started.elapsed().as_secs_f64();
            if f.drops(header.sender, header.sent_at, local_s) {
                stats.injected += 1;
                return;
            }
        }
        let verdict = lock(&self.filter).check(
            header.sender,
            header.session,
            wire_channel,
            header.seq,
            msg.is_state(),
            self.auth.is_some(),
        );
        match verdict {
            Verdict::Duplicate => stats.duplicates += 1,
            Verdict::Stale => stats.stale += 1,
            Verdict::Implausible => stats.implausible += 1,
            Verdict::Deliver => {
                stats.delivered += 1;
                let channel = wire_channel
                    .strip_prefix(self.prefix.as_str())
                    .unwrap_or(wire_channel)
                    .into();
                let env = Envelope {
                    sender: header.sender,
                    seq: header.seq,
                    channel,
                    sent_at: header.sent_at,
                    msg,
                };
                for q in queues {
                    let mut q = lock(&q);
                    if q.len() >= self.queue_capacity {
                        q.pop_front();
                        stats.overflowed += 1;
                    }
                    q.push_back(env.clone());
                }
            }
        }
    }
}

/// A liblcm instance handed between threads.
struct Instance(*mut ffi::LcmT);

// SAFETY: liblcm instances are not tied to the thread that created them; each of ours is used by
// one thread at a time (the publisher through `&mut LcmBus`, the receiver by its thread only).
unsafe impl Send for Instance {}

impl Instance {
    fn create(url: &str) -> Result<Self, LcmError> {
        let c = CString::new(url).map_err(|_| LcmError::BadUrl(url.to_owned()))?;
        // SAFETY: `c` is a valid NUL-terminated string for the duration of the call.
        let p = unsafe { ffi::lcm_create(c.as_ptr()) };
        if p.is_null() {
            return Err(LcmError::Create(url.to_owned()));
        }
        Ok(Self(p))
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the pointer came from lcm_create and is destroyed exactly once, here.
        unsafe { ffi::lcm_destroy(self.0) };
    }
}

unsafe extern "C" fn on_lcm_packet(
    rbuf: *const ffi::LcmRecvBuf,
    channel: *const c_char,
    user: *mut c_void,
) {
    // SAFETY: liblcm passes a valid receive buffer and channel string for this call only, and
    // `user` is the `Shared` the receive thread keeps alive while it handles packets.
    let (bytes, channel, shared, utime) = unsafe {
        let rbuf = &*rbuf;
        let bytes: &[u8] = if rbuf.data.is_null() || rbuf.data_size == 0 {
            &[]
        } else {
            std::slice::from_raw_parts(rbuf.data as *const u8, rbuf.data_size as usize)
        };
        (
            bytes,
            CStr::from_ptr(channel),
            &*(user as *const Shared),
            rbuf.recv_utime,
        )
    };
    // A panic must not cross into C; the packet is simply lost then.
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match channel.to_str() {
        Ok(ch) => shared.on_packet(ch, bytes, utime),
        Err(_) => {
            let mut s = lock(&shared.stats);
            s.received += 1;
            s.unsubscribed += 1;
        }
    }));
}

/// The receive instance with its catch-all subscription, made before the thread starts so that
/// nothing published after [`LcmBus::new`] returns is missed.
struct Subscribed {
    inst: Instance,
    sub: *mut ffi::LcmSubscriptionT,
}

// SAFETY: see `Instance`; the subscription belongs to the instance and moves with it.
unsafe impl Send for Subscribed {}

impl Subscribed {
    fn new(inst: Instance, shared: &Arc<Shared>, cfg: &LcmConfig) -> Result<Self, LcmError> {
        let user = Arc::as_ptr(shared) as *mut c_void;
        // SAFETY: `inst` is live; `user` points to the `Shared` that the receive thread holds an
        // `Arc` of until after it unsubscribes.
        let sub = unsafe { ffi::lcm_subscribe(inst.0, c".*".as_ptr(), Some(on_lcm_packet), user) };
        if sub.is_null() {
            return Err(LcmError::Create(cfg.url.clone()));
        }
        // SAFETY: `sub` is the live subscription just made.
        unsafe { ffi::lcm_subscription_set_queue_capacity(sub, cfg.lcm_queue_capacity as i32) };
        Ok(Self { inst, sub })
    }
}

impl Drop for Subscribed {
    fn drop(&mut self) {
        // SAFETY: `sub` belongs to the live `inst`, which is destroyed after this.
        unsafe { ffi::lcm_unsubscribe(self.inst.0, self.sub) };
    }
}

fn receive_loop(rx: Subscribed, shared: Arc<Shared>, stop: Arc<AtomicBool>, poll_ms: u32) {
    while !stop.load(Ordering::Relaxed) {
        // SAFETY: the instance is live and only this thread uses it.
        let r = unsafe { ffi::lcm_handle_timeout(rx.inst.0, poll_ms as i32) };
        if r < 0 {
            tracing::warn!("lcm_handle_timeout failed; retrying");
            std::thread::sleep(std::time::Duration::from_millis(u64::from(poll_ms)));
        }
    }
    // Unsubscribe before the `Shared` the callback points to can go.
    drop(rx);
    drop(shared);
}

fn wall_clock() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// One participant's endpoint on an LCM network.
pub struct LcmBus {
    id: RobotId,
    session: u64,
    next_seq: u64,
    prefix: String,
    publisher: Instance,
    shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    clock: Box<dyn Fn() -> f64 + Send>,
    /// Reused by every signature.
    scratch: Vec<u8>,
}

impl LcmBus {
    /// Opens an endpoint for participant `id` and starts its receive thread. Messages are stamped
    /// with the wall clock (s since the Unix epoch) unless [`LcmBus::set_clock`] says otherwise.
    pub fn new(id: RobotId, cfg: &LcmConfig) -> Result<Self, LcmError> {
        Self::with_key(id, cfg, None)
    }

    /// [`LcmBus::new`] with a run key: every packet sent is signed, every packet received must
    /// carry a valid tag ([`crate::auth`]); `None` is [`LcmBus::new`].
    pub fn with_key(id: RobotId, cfg: &LcmConfig, key: Option<RunKey>) -> Result<Self, LcmError> {
        Self::with_auth(id, cfg, key.map(Authenticator::Shared))
    }

    /// [`LcmBus::new`] with an authenticator: every packet sent is signed (or tagged), every
    /// packet received must verify; with signatures, `id` must be one of the signing
    /// participant's bus ids.
    pub fn with_auth(
        id: RobotId,
        cfg: &LcmConfig,
        auth: Option<Authenticator>,
    ) -> Result<Self, LcmError> {
        cfg.validate()?;
        if let Some(a @ (Authenticator::Signed { .. } | Authenticator::PairMac { .. })) = &auth {
            match a.signer() {
                None => {
                    return Err(LcmError::Identity(format!(
                        "endpoint {id} has no signing key"
                    )));
                }
                Some(s) if !s.speaks_as(id) => {
                    return Err(LcmError::Identity(format!(
                        "endpoint {id} is not among the bus ids of participant {}",
                        s.name()
                    )));
                }
                Some(_) => {}
            }
        }
        // A new session per endpoint tells receivers that numbering restarts; the time in ns and
        // the process id differ between incarnations (this is no randomness the run depends on).
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let incarnation =
            nanos ^ (u64::from(std::process::id()) << 40) ^ u64::from(id).rotate_left(20);
        let session = session_for(cfg.run_id, incarnation);
        let publisher = Instance::create(&cfg.url)?;
        let receiver = Instance::create(&cfg.url)?;
        let shared = Arc::new(Shared {
            probe_channel: format!("{PROBE_PREFIX}{id}_{:x}", session),
            probe_seen: AtomicBool::new(false),
            prefix: cfg.channel_prefix.clone(),
            queue_capacity: cfg.queue_capacity,
            subs: Mutex::new(BTreeMap::new()),
            taps: Mutex::new(Vec::new()),
            filter: Mutex::new(SequenceFilter::new()),
            stats: Mutex::new(LcmStats::default()),
            auth,
            run_id: cfg.run_id,
            failures: Mutex::new(AuthFailures::default()),
            faults: Mutex::new(None),
            started: std::time::Instant::now(),
        });
        let stop = Arc::new(AtomicBool::new(false));
        let rx = Subscribed::new(receiver, &shared, cfg)?;
        let thread = {
            let (shared, stop, poll_ms) = (shared.clone(), stop.clone(), cfg.poll_ms);
            std::thread::Builder::new()
                .name(format!("lcm-rx-{id}"))
                .spawn(move || receive_loop(rx, shared, stop, poll_ms))
                .map_err(|e| LcmError::Thread(e.to_string()))?
        };
        let mut bus = Self {
            id,
            session,
            next_seq: 0,
            prefix: cfg.channel_prefix.clone(),
            publisher,
            shared,
            stop,
            thread: Some(thread),
            clock: Box::new(wall_clock),
            scratch: Vec::new(),
        };
        bus.wait_until_receiving(&cfg.url)?;
        Ok(bus)
    }

    /// Sends probes to ourselves until one comes back: liblcm sets up its receive side (group
    /// membership, self-test) in the background, and packets arriving before that are lost.
    fn wait_until_receiving(&mut self, url: &str) -> Result<(), LcmError> {
        let channel = CString::new(self.shared.probe_channel.clone())
            .map_err(|_| LcmError::BadUrl(url.to_owned()))?;
        let t0 = std::time::Instant::now();
        while t0.elapsed() < PROBE_TIMEOUT {
            // SAFETY: the instance is live; channel and payload are valid for the call.
            unsafe {
                ffi::lcm_publish(self.publisher.0, channel.as_ptr(), [0u8].as_ptr().cast(), 1)
            };
            let wait = std::time::Instant::now();
            while wait.elapsed() < std::time::Duration::from_millis(20) {
                if self.shared.probe_seen.load(Ordering::Acquire) {
                    return Ok(());
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        Err(LcmError::NotReceiving(url.to_owned()))
    }

    /// Replaces the clock that stamps `sent_at`, s (e.g. the robot's monotonic clock).
    pub fn set_clock(&mut self, clock: impl Fn() -> f64 + Send + 'static) {
        self.clock = Box::new(clock);
    }

    /// Applies scheduled network faults (partitions, loss bursts) to what this endpoint
    /// receives from now on: the scenario's `[[faults]]` over a real network, where nothing
    /// else simulates them ([`crate::receive_faults`]).
    pub fn set_receive_faults(&mut self, faults: crate::receive_faults::ReceiveFaults) {
        *lock(&self.shared.faults) = Some(faults);
    }

    /// This endpoint's session (incarnation) as sent in every header.
    pub fn session(&self) -> u64 {
        self.session
    }

    /// A raw feed of every packet on every channel under this endpoint's prefix (subscribed or
    /// not, undecoded, duplicates included), in arrival order: for recording a run as an LCM log.
    /// Holds `queue_capacity` packets; poll it often.
    pub fn tap(&mut self) -> RawTap {
        let queue = Arc::new(Mutex::new(VecDeque::new()));
        lock(&self.shared.taps).push(Arc::downgrade(&queue));
        RawTap { queue }
    }

    /// What the receive side did so far.
    pub fn stats(&self) -> LcmStats {
        *lock(&self.shared.stats)
    }

    /// The packets that failed authentication so far, per claimed sender (empty without a key).
    pub fn auth_failures(&self) -> AuthFailures {
        lock(&self.shared.failures).clone()
    }

    /// True when this endpoint signs and verifies (a run key or per-participant signatures).
    pub fn is_keyed(&self) -> bool {
        self.shared.auth.is_some()
    }

    /// Publishes raw bytes on a channel (prefix applied), bypassing encoding — signed when the
    /// endpoint has a key: for tests that inject foreign or broken packets, and for the run
    /// header (JSON).
    pub fn publish_raw(&mut self, channel: &str, bytes: &[u8]) -> Result<(), BusError> {
        validate_channel(channel)?;
        match &self.shared.auth {
            Some(a) => {
                let mut signed = bytes.to_vec();
                a.seal(
                    &format!("{}{channel}", self.prefix),
                    &mut signed,
                    &mut self.scratch,
                );
                self.send(channel, &signed)
            }
            None => self.send(channel, bytes),
        }
    }

    /// Publishes the run header (JSON) on `channel`: as [`LcmBus::publish_raw`], but with pair
    /// MACs signed with the endpoint's Ed25519 key ([`Authenticator::seal_header`]).
    pub fn publish_header(&mut self, channel: &str, bytes: &[u8]) -> Result<(), BusError> {
        validate_channel(channel)?;
        match &self.shared.auth {
            Some(a) => {
                let mut signed = bytes.to_vec();
                a.seal_header(
                    &format!("{}{channel}", self.prefix),
                    &mut signed,
                    &mut self.scratch,
                );
                self.send(channel, &signed)
            }
            None => self.send(channel, bytes),
        }
    }

    /// Sends bytes as they are on `channel` (prefix applied).
    fn send(&mut self, channel: &str, bytes: &[u8]) -> Result<(), BusError> {
        let wire = format!("{}{channel}", self.prefix);
        // validate_channel and the config's prefix rule allow printable ASCII only: no NUL.
        let c = CString::new(wire).map_err(|_| BusError::InvalidChannel(channel.to_owned()))?;
        let len = u32::try_from(bytes.len()).map_err(|_| BusError::Transport {
            channel: channel.to_owned(),
            reason: format!("{} bytes is too large for one LCM message", bytes.len()),
        })?;
        // SAFETY: the instance is live; `c` and `bytes` are valid for the call, which copies them.
        let r = unsafe {
            ffi::lcm_publish(
                self.publisher.0,
                c.as_ptr(),
                bytes.as_ptr() as *const c_void,
                len,
            )
        };
        if r != 0 {
            return Err(BusError::Transport {
                channel: channel.to_owned(),
                reason: format!("lcm_publish returned {r}"),
            });
        }
        Ok(())
    }
}

impl Bus for LcmBus {
    fn id(&self) -> RobotId {
        self.id
    }

    fn publish(&mut self, channel: &str, msg: Message) -> Result<u64, BusError> {
        validate_channel(channel)?;
        let seq = self.next_seq;
        let header = Header {
            sender: self.id,
            session: self.session,
            seq,
            sent_at: (self.clock)(),
        };
        let mut bytes = encode_message(&header, &msg).map_err(|e| BusError::Unencodable {
            channel: channel.to_owned(),
            kind: msg.kind(),
            reason: e.to_string(),
        })?;
        self.next_seq += 1;
        if let Some(a) = &self.shared.auth {
            a.seal(
                &format!("{}{channel}", self.prefix),
                &mut bytes,
                &mut self.scratch,
            );
        }
        self.send(channel, &bytes)?;
        Ok(seq)
    }

    fn subscribe(&mut self, channel: &str) -> Result<Box<dyn Receiver>, BusError> {
        validate_channel(channel)?;
        let queue = Arc::new(Mutex::new(VecDeque::new()));
        lock(&self.shared.subs)
            .entry(format!("{}{channel}", self.prefix))
            .or_default()
            .push(Arc::downgrade(&queue));
        Ok(Box::new(LcmReceiver { queue }))
    }
}

impl Drop for LcmBus {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            // The thread only ends by seeing `stop`; a panic in it has nothing left to report.
            let _ = t.join();
        }
    }
}

/// A subscription on an [`LcmBus`].
pub struct LcmReceiver {
    queue: Arc<Queue>,
}

impl Receiver for LcmReceiver {
    fn try_recv(&mut self) -> Option<Envelope> {
        lock(&self.queue).pop_front()
    }
}

/// A raw feed from [`LcmBus::tap`].
pub struct RawTap {
    queue: Arc<RawQueue>,
}

impl RawTap {
    /// The next packet received, if any.
    pub fn try_recv(&mut self) -> Option<RawPacket> {
        lock(&self.queue).pop_front()
    }
}
