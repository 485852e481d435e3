//! What every process of a multi-process run shares: its command-line arguments, channel names,
//! the stop signal, a bus shared by two users of one process, and tracking frames from LCM.

use anyhow::{Context, Result};
use comms::auth::RunKey;
use comms::lcm::{LcmBus, LcmConfig};
use comms::{Bus, BusError, Message, Receiver, RobotId};
use geometry::Pose2;
use hal::{Clock, MonotonicClock, Time, Tracking, TrackingSample};
use runtime::nodes::io::TrackingSource;
use sim::TrackingFrame;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Motion-capture frames, world → everyone.
pub const TRACKING: &str = "TRACKING";
pub use runtime::channels::{RECORDER_ID, WORLD_ID, organizer_id, robot_node_id as robot_id};

/// Wheel commands for robot `i`, robot → world.
pub fn wheel_channel(i: usize) -> String {
    format!("WHEEL_CMD_{i}")
}
/// Sensor readings of robot `i`, world → robot.
pub fn sensors_channel(i: usize) -> String {
    format!("SENSORS_{i}")
}
/// Assignments for robot `i`, organizer → robot.
pub fn assignment_channel(i: usize) -> String {
    format!("ASSIGNMENT_{i}")
}

/// Arguments every process of a run takes (the launcher passes the same to all).
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// Scenario file or built-in name.
    #[arg(long)]
    pub scenario: String,
    /// Seed (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Organizer plug-in.
    #[arg(long, default_value = organization::registry::default_organizer().name(),
          value_parser = crate::cli::organizer_arg())]
    pub organizer: &'static organization::Registration,
    /// LCM URL; use `?ttl=1` to reach other machines of the subnet.
    #[arg(long, default_value = comms::lcm::LOCAL_URL)]
    pub url: String,
    /// Channel prefix, so independent runs can share one multicast group.
    #[arg(long, default_value = "")]
    pub prefix: String,
    /// Run key file: sign every packet and take only packets signed with the same key
    /// (docs/comms.md; default: the file named by COTRANSPORT_KEY_FILE, else no key).
    #[arg(long)]
    pub key_file: Option<PathBuf>,
    /// Run id: this run's sessions carry it, and packets of other runs on the same channels
    /// are dropped (`launch` gives every run one).
    #[arg(long)]
    pub run_id: Option<u32>,
}

impl ProcessArgs {
    /// The scenario.
    pub fn scenario(&self) -> Result<scenario::Scenario> {
        crate::cli::load_scenario(&self.scenario)
    }

    /// The LCM configuration.
    pub fn lcm(&self) -> LcmConfig {
        LcmConfig {
            url: self.url.clone(),
            channel_prefix: self.prefix.clone(),
            run_id: self.run_id,
            ..LcmConfig::default()
        }
    }

    /// The run key (`--key-file`, else COTRANSPORT_KEY_FILE) and the file it came from; `None`
    /// when neither is given.
    pub fn key(&self) -> Result<Option<(RunKey, PathBuf)>> {
        Ok(RunKey::from_option_or_env(self.key_file.as_deref())?)
    }

    /// Opens an endpoint with id `id`, messages stamped with `clock`, signed with the run key
    /// if there is one.
    pub fn open(&self, id: RobotId, clock: impl Fn() -> f64 + Send + 'static) -> Result<LcmBus> {
        let key = self.key()?.map(|(k, _)| k);
        let mut bus = LcmBus::with_key(id, &self.lcm(), key)
            .with_context(|| format!("opening LCM endpoint {id} on {}", self.url))?;
        bus.set_clock(clock);
        Ok(bus)
    }

    /// The arguments as command-line words, for a child process.
    pub fn to_args(&self, seed: u64) -> Vec<String> {
        let mut args = vec![
            "--scenario".into(),
            self.scenario.clone(),
            "--seed".into(),
            seed.to_string(),
            "--organizer".into(),
            self.organizer.name().into(),
            "--url".into(),
            self.url.clone(),
            "--prefix".into(),
            self.prefix.clone(),
        ];
        if let Some(k) = &self.key_file {
            args.extend(["--key-file".into(), k.display().to_string()]);
        }
        if let Some(r) = self.run_id {
            args.extend(["--run-id".into(), r.to_string()]);
        }
        args
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Makes SIGINT and SIGTERM set the stop flag instead of killing the process, so loops finish
/// their tick, stop the motors and exit.
pub fn install_stop_handler() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// True once SIGINT or SIGTERM arrived.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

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

/// Moves a sender's stamps onto the local clock without synchronised clocks: the offset
/// `local receipt − sender's send time` is smallest for the packet that travelled fastest, so
/// the running minimum estimates the clocks' offset plus the least network delay (well under a
/// millisecond on one machine or a wired LAN). It creeps up by 10 µs per second so that clock
/// drift is followed. Stamps converted with it keep their order and spacing, unlike "now minus
/// age", which inherits the jitter of when a packet happened to be read.
#[derive(Debug, Clone, Copy, Default)]
pub struct ClockOffset {
    best: Option<(f64, Time)>,
}

impl ClockOffset {
    /// Updates the estimate with a packet the sender sent at `sent_at` (its clock, s) and that
    /// was read at `now` (ours).
    pub fn observe(&mut self, now: Time, sent_at: f64) {
        let off = now.as_secs_f64() - sent_at;
        self.best = Some(match self.best {
            Some((b, at)) => {
                let crept = b + 1e-5 * now.secs_since(at).max(0.0);
                if off < crept {
                    (off, now)
                } else {
                    (crept, now)
                }
            }
            None => (off, now),
        });
    }

    /// `stamp` (sender's clock, s) on our clock; never after `now`.
    pub fn local(&self, now: Time, stamp: f64) -> Time {
        let Some((off, _)) = self.best else {
            return now;
        };
        let t = stamp + off;
        if !t.is_finite() || t <= 0.0 {
            return Time::ZERO;
        }
        Time::from_secs_f64(t).min(now)
    }
}

/// Tracking frames from the `TRACKING` channel, as the in-process nodes see them.
pub struct LcmTracking {
    rx: Box<dyn Receiver>,
    frame: TrackingFrame,
    offset: ClockOffset,
}

impl LcmTracking {
    /// Frames of `n` robots from a subscription to [`TRACKING`].
    pub fn new(rx: Box<dyn Receiver>, n: usize) -> Self {
        Self {
            rx,
            offset: ClockOffset::default(),
            frame: TrackingFrame {
                stamp: Time::ZERO,
                delivered: Time::ZERO,
                seq: 0,
                object: None,
                robots: vec![None; n],
            },
        }
    }
}

/// Converts a tracking message into a frame of `n` robots (robot id = index).
pub fn frame_from(m: &comms::TrackingMsg, robots: &mut [Option<Pose2>]) -> Option<Pose2> {
    robots.iter_mut().for_each(|r| *r = None);
    for r in &m.robots {
        if let Some(slot) = robots.get_mut(r.robot as usize) {
            *slot = Some(Pose2::new(r.pose[0], r.pose[1], r.pose[2]));
        }
    }
    m.object.map(|o| Pose2::new(o[0], o[1], o[2]))
}

impl LcmTracking {
    /// Reads every frame that arrived; true when a new one was taken (the newest).
    fn drain(&mut self, now: Time) -> bool {
        let mut newest = None;
        while let Some(env) = self.rx.try_recv() {
            if let Message::Tracking(m) = env.msg
                && env.sender == WORLD_ID
            {
                self.offset.observe(now, env.sent_at);
                newest = Some(m);
            }
        }
        let Some(m) = newest else {
            return false;
        };
        let f = &mut self.frame;
        f.object = frame_from(&m, &mut f.robots);
        f.stamp = self.offset.local(now, m.stamp);
        f.delivered = now;
        f.seq += 1;
        true
    }

    /// The newest frame not yet returned, as robot `index` sees it (`None` when no new frame
    /// arrived): the [`hal::Tracking`] view, without copying the whole frame.
    pub fn poll_robot(&mut self, now: Time, index: usize) -> Option<TrackingSample> {
        if !self.drain(now) {
            return None;
        }
        let f = &self.frame;
        Some(TrackingSample {
            stamp: f.stamp,
            robot: f.robots.get(index).copied().flatten(),
            object: f.object,
        })
    }
}

impl TrackingSource for LcmTracking {
    fn latest(&mut self, now: Time) -> TrackingFrame {
        self.drain(now);
        self.frame.clone()
    }
}

/// Motion capture over LCM as one robot's [`hal::Tracking`]: the `TRACKING` frames, this
/// robot's pose and the object's, stamped on `clock`. The tracking part of
/// [`super::hal::LcmRobotHal`], and the tracking of a hardware robot (`--hal can|rpi`).
pub struct LcmRobotTracking {
    inner: LcmTracking,
    index: usize,
    clock: MonotonicClock,
}

impl LcmRobotTracking {
    /// Robot `index` of `n`, frames from a subscription to [`TRACKING`].
    pub fn new(rx: Box<dyn Receiver>, index: usize, n: usize, clock: MonotonicClock) -> Self {
        Self {
            inner: LcmTracking::new(rx, n),
            index,
            clock,
        }
    }
}

impl Tracking for LcmRobotTracking {
    fn poll(&mut self) -> Result<Option<TrackingSample>, hal::HalError> {
        Ok(self.inner.poll_robot(self.clock.now(), self.index))
    }
}
