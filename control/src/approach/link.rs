//! The link between the 100 Hz [`RobotController`](crate::robot::RobotController) and the
//! approach task: the controller publishes a snapshot of what the MPC needs every tick, the task
//! publishes its latest command. Both directions are sequence locks over atomic words (one
//! writer each), so that
//!
//! * the controller's side neither allocates nor blocks: writing is a fixed number of atomic
//!   stores, and reading the command is a bounded number of attempts — if the task is
//!   interrupted mid-write, the controller keeps the command it read before;
//! * it works the same with both on one thread (the simulation's executor) and on two (the
//!   robot's SCHED_FIFO loop and the MPC on another thread).
//!
//! The task's end ([`ApproachLink`]) is not `Clone`: one writer per direction is what makes
//! the sequence lock sound.

use super::corridor::Obstacle;
use crate::allocation::MAX_ROBOTS;
use crate::capacity::{MAX_OBJECT_VERTICES, MAX_WAYPOINTS};
use geometry::{Pose2, Vec2};
use hal::Time;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering, fence};

/// Most path points in a snapshot: the start of the current segment and every waypoint.
pub const MAX_APPROACH_POINTS: usize = MAX_WAYPOINTS + 1;

/// What the approach task needs from the controller, as of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachSnapshot {
    /// Time of the tick.
    pub stamp: Time,
    /// Changes whenever the robot starts on a new path (assignment, re-plan, re-entering
    /// Navigate); a command computed for another generation is not used.
    pub generation: u64,
    /// The controller wants MPC commands: it is navigating and outside the switch-off
    /// neighbourhood of the pre-contact pose.
    pub wanted: bool,
    /// Estimated robot pose, world frame.
    pub pose_w: Pose2,
    /// The translational velocity the controller commanded this tick, world frame, m/s — the
    /// MPC's start velocity: the wheel loops follow it closely (paper §4.2), and starting from
    /// it keeps consecutive commands within the acceleration limit despite tracking noise.
    pub commanded_velocity_w: Vec2,
    /// The angular velocity commanded this tick, rad/s.
    pub commanded_omega: f64,
    /// The remaining path: the start of the current segment (the robot's position before the
    /// first waypoint), then the waypoints not yet passed.
    pub points: [Vec2; MAX_APPROACH_POINTS],
    /// Valid entries of `points`.
    pub n_points: usize,
    /// When `points` are a team plan's timed trajectory: the robot's plan clock at `stamp`
    /// (s on the plan's time axis) — the MPC then tracks the plan in time, keeping the
    /// separation in space and time the team planner checked against the teammates' plans.
    /// `None`: a path, driven at the task's own speed.
    pub plan_clock: Option<f64>,
    /// With `plan_clock`: when each of `points` is to be reached, s on the plan's time axis.
    pub times: [f64; MAX_APPROACH_POINTS],
    /// The live pre-contact pose (position and contact heading), world frame.
    pub pre_contact_w: Pose2,
    /// Velocity of the object at the pre-contact point, world frame, m/s.
    pub pre_contact_velocity_w: Vec2,
    /// Angular velocity of the object, rad/s.
    pub object_omega: f64,
    /// Teammates standing still (on the object, waiting, stopped) and how close to each the
    /// robot may come: the MPC's boxes keep clear of them (approach/corridor.rs).
    pub obstacles: [Obstacle; MAX_ROBOTS],
    /// Valid entries of `obstacles`.
    pub n_obstacles: usize,
    /// The object's footprint where it is, world frame: the MPC's boxes keep their slack clear
    /// of its side walls (approach/corridor.rs).
    pub outline: [Vec2; MAX_OBJECT_VERTICES],
    /// Valid entries of `outline`.
    pub n_outline: usize,
}

impl ApproachSnapshot {
    /// A snapshot that wants nothing (before the first tick).
    pub const EMPTY: ApproachSnapshot = ApproachSnapshot {
        stamp: Time::ZERO,
        generation: 0,
        wanted: false,
        pose_w: Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        commanded_velocity_w: Vec2::new(0.0, 0.0),
        commanded_omega: 0.0,
        points: [Vec2::new(0.0, 0.0); MAX_APPROACH_POINTS],
        n_points: 0,
        plan_clock: None,
        times: [0.0; MAX_APPROACH_POINTS],
        pre_contact_w: Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        pre_contact_velocity_w: Vec2::new(0.0, 0.0),
        object_omega: 0.0,
        obstacles: [Obstacle::NONE; MAX_ROBOTS],
        n_obstacles: 0,
        outline: [Vec2::new(0.0, 0.0); MAX_OBJECT_VERTICES],
        n_outline: 0,
    };

    /// The valid path points.
    pub fn points(&self) -> &[Vec2] {
        &self.points[..self.n_points.min(MAX_APPROACH_POINTS)]
    }

    /// The valid obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles[..self.n_obstacles.min(MAX_ROBOTS)]
    }

    /// The valid vertices of the object's outline.
    pub fn outline(&self) -> &[Vec2] {
        &self.outline[..self.n_outline.min(MAX_OBJECT_VERTICES)]
    }

    /// The timing of the valid path points, if they are a timed trajectory.
    pub fn timing(&self) -> Option<super::PlanTiming<'_>> {
        self.plan_clock.map(|clock| super::PlanTiming {
            times: &self.times[..self.n_points.min(MAX_APPROACH_POINTS)],
            clock,
        })
    }
}

/// What the approach task hands the controller: the first step of its plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedCommand {
    /// Stamp of the snapshot it was computed from (the plan's time zero).
    pub stamp: Time,
    /// The snapshot's generation.
    pub generation: u64,
    /// The MPC step, s: the command ramps from the start to the end velocity over it.
    pub dt: f64,
    /// Start of the ramp (the MPC's `v₀`), world frame, m/s.
    pub start_velocity_w: Vec2,
    /// Start of the angular ramp, rad/s.
    pub start_omega: f64,
    /// End of the ramp (`v₁`), world frame, m/s.
    pub velocity_w: Vec2,
    /// End of the angular ramp, rad/s.
    pub omega: f64,
}

impl PublishedCommand {
    /// Whether every number is finite (and the step positive).
    pub fn is_finite(&self) -> bool {
        self.dt.is_finite()
            && self.dt > 0.0
            && [
                self.start_velocity_w.x,
                self.start_velocity_w.y,
                self.start_omega,
                self.velocity_w.x,
                self.velocity_w.y,
                self.omega,
            ]
            .iter()
            .all(|v| v.is_finite())
    }

    /// The commanded velocity (world) and angular velocity `age_s` after the stamp: the ramp
    /// of the MPC's model (constant acceleration over one step), then its end held.
    pub fn at(&self, age_s: f64) -> (Vec2, f64) {
        let tau = (age_s / self.dt).clamp(0.0, 1.0);
        (
            self.start_velocity_w + (self.velocity_w - self.start_velocity_w) * tau,
            self.start_omega + (self.omega - self.start_omega) * tau,
        )
    }
}

const SNAPSHOT_WORDS: usize = 3
    + 3
    + 3
    + 2 * MAX_APPROACH_POINTS
    + 1
    + 2
    + MAX_APPROACH_POINTS
    + 3
    + 3
    + 3 * MAX_ROBOTS
    + 1
    + 2 * MAX_OBJECT_VERTICES
    + 1;
const COMMAND_WORDS: usize = 3 + 6;

/// A sequence lock over `N` atomic words with one writer.
#[derive(Debug)]
struct SeqCell<const N: usize> {
    seq: AtomicU64,
    words: [AtomicU64; N],
}

impl<const N: usize> SeqCell<N> {
    fn new() -> Self {
        Self {
            seq: AtomicU64::new(0),
            words: std::array::from_fn(|_| AtomicU64::new(0)),
        }
    }

    /// Only one thread may write (the ends are not `Clone`).
    fn write(&self, data: &[u64; N]) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (w, v) in self.words.iter().zip(data) {
            w.store(*v, Ordering::Relaxed);
        }
        self.seq.store(s.wrapping_add(2), Ordering::Release);
    }

    /// The words and their sequence number, if a consistent copy was read within `attempts`.
    fn try_read(&self, attempts: usize) -> Option<(u64, [u64; N])> {
        for _ in 0..attempts {
            let s1 = self.seq.load(Ordering::Acquire);
            if !s1.is_multiple_of(2) {
                std::hint::spin_loop();
                continue;
            }
            let mut out = [0u64; N];
            for (o, w) in out.iter_mut().zip(&self.words) {
                *o = w.load(Ordering::Relaxed);
            }
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s1 {
                return Some((s1, out));
            }
        }
        None
    }
}

/// Packs values into words in order.
struct Packer<'a> {
    words: &'a mut [u64],
    at: usize,
}

impl Packer<'_> {
    fn u64(&mut self, v: u64) {
        self.words[self.at] = v;
        self.at += 1;
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn vec2(&mut self, v: Vec2) {
        self.f64(v.x);
        self.f64(v.y);
    }
    fn pose(&mut self, p: &Pose2) {
        self.f64(p.x);
        self.f64(p.y);
        self.f64(p.theta);
    }
}

/// Unpacks what a [`Packer`] packed, in the same order.
struct Unpacker<'a> {
    words: &'a [u64],
    at: usize,
}

impl Unpacker<'_> {
    fn u64(&mut self) -> u64 {
        self.at += 1;
        self.words[self.at - 1]
    }
    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
    fn vec2(&mut self) -> Vec2 {
        let x = self.f64();
        Vec2::new(x, self.f64())
    }
    fn pose(&mut self) -> Pose2 {
        let (x, y) = (self.f64(), self.f64());
        Pose2::new(x, y, self.f64())
    }
}

fn pack_snapshot(s: &ApproachSnapshot) -> [u64; SNAPSHOT_WORDS] {
    let mut words = [0u64; SNAPSHOT_WORDS];
    let mut p = Packer {
        words: &mut words,
        at: 0,
    };
    p.u64(s.stamp.as_nanos());
    p.u64(s.generation);
    p.u64(u64::from(s.wanted));
    p.pose(&s.pose_w);
    p.vec2(s.commanded_velocity_w);
    p.f64(s.commanded_omega);
    for q in &s.points {
        p.vec2(*q);
    }
    p.u64(s.n_points as u64);
    p.u64(u64::from(s.plan_clock.is_some()));
    p.f64(s.plan_clock.unwrap_or(0.0));
    for t in &s.times {
        p.f64(*t);
    }
    p.pose(&s.pre_contact_w);
    p.vec2(s.pre_contact_velocity_w);
    p.f64(s.object_omega);
    for o in &s.obstacles {
        p.vec2(o.position_w);
        p.f64(o.keep_out);
    }
    p.u64(s.n_obstacles as u64);
    for v in &s.outline {
        p.vec2(*v);
    }
    p.u64(s.n_outline as u64);
    debug_assert_eq!(p.at, SNAPSHOT_WORDS);
    words
}

fn unpack_snapshot(words: &[u64; SNAPSHOT_WORDS]) -> ApproachSnapshot {
    let mut u = Unpacker { words, at: 0 };
    let mut s = ApproachSnapshot::EMPTY;
    s.stamp = Time::from_nanos(u.u64());
    s.generation = u.u64();
    s.wanted = u.u64() != 0;
    s.pose_w = u.pose();
    s.commanded_velocity_w = u.vec2();
    s.commanded_omega = u.f64();
    for q in &mut s.points {
        *q = u.vec2();
    }
    s.n_points = (u.u64() as usize).min(MAX_APPROACH_POINTS);
    let timed = u.u64() != 0;
    let clock = u.f64();
    s.plan_clock = timed.then_some(clock);
    for t in &mut s.times {
        *t = u.f64();
    }
    s.pre_contact_w = u.pose();
    s.pre_contact_velocity_w = u.vec2();
    s.object_omega = u.f64();
    for o in &mut s.obstacles {
        o.position_w = u.vec2();
        o.keep_out = u.f64();
    }
    s.n_obstacles = (u.u64() as usize).min(MAX_ROBOTS);
    for v in &mut s.outline {
        *v = u.vec2();
    }
    s.n_outline = (u.u64() as usize).min(MAX_OBJECT_VERTICES);
    s
}

fn pack_command(c: &PublishedCommand) -> [u64; COMMAND_WORDS] {
    let mut words = [0u64; COMMAND_WORDS];
    let mut p = Packer {
        words: &mut words,
        at: 0,
    };
    p.u64(c.stamp.as_nanos());
    p.u64(c.generation);
    p.f64(c.dt);
    p.vec2(c.start_velocity_w);
    p.f64(c.start_omega);
    p.vec2(c.velocity_w);
    p.f64(c.omega);
    debug_assert_eq!(p.at, COMMAND_WORDS);
    words
}

fn unpack_command(words: &[u64; COMMAND_WORDS]) -> PublishedCommand {
    let mut u = Unpacker { words, at: 0 };
    PublishedCommand {
        stamp: Time::from_nanos(u.u64()),
        generation: u.u64(),
        dt: u.f64(),
        start_velocity_w: u.vec2(),
        start_omega: u.f64(),
        velocity_w: u.vec2(),
        omega: u.f64(),
    }
}

#[derive(Debug)]
struct Shared {
    snapshot: SeqCell<SNAPSHOT_WORDS>,
    command: SeqCell<COMMAND_WORDS>,
}

/// Attempts of the controller's side at reading a consistent command (a writer interrupted
/// mid-write on the same core would never finish while the controller spins).
const CONTROLLER_READ_ATTEMPTS: usize = 2;
/// Attempts of the task's side at reading a consistent snapshot (the controller's write is a
/// few hundred nanoseconds and is not preempted by the task).
const TASK_READ_ATTEMPTS: usize = 10_000;

/// A new link: the controller's end and the task's end.
pub fn approach_link() -> (ControllerEnd, ApproachLink) {
    let shared = Arc::new(Shared {
        snapshot: SeqCell::new(),
        command: SeqCell::new(),
    });
    (
        ControllerEnd {
            shared: Arc::clone(&shared),
            last_seq: None,
            last: None,
        },
        ApproachLink { shared },
    )
}

/// The controller's end: writes snapshots, reads commands. Allocation- and wait-free.
#[derive(Debug)]
pub struct ControllerEnd {
    shared: Arc<Shared>,
    last_seq: Option<u64>,
    last: Option<PublishedCommand>,
}

impl ControllerEnd {
    /// Publishes this tick's snapshot.
    pub fn publish(&self, snapshot: &ApproachSnapshot) {
        self.shared.snapshot.write(&pack_snapshot(snapshot));
    }

    /// The latest command the task published (the previous one if it is being written right
    /// now), or `None` before the first.
    pub fn latest(&mut self) -> Option<PublishedCommand> {
        if let Some((seq, words)) = self.shared.command.try_read(CONTROLLER_READ_ATTEMPTS)
            && seq != 0
            && self.last_seq != Some(seq)
        {
            self.last_seq = Some(seq);
            self.last = Some(unpack_command(&words));
        }
        self.last
    }

    /// Whether the task's end still exists.
    pub fn connected(&self) -> bool {
        Arc::strong_count(&self.shared) > 1
    }
}

/// The approach task's end: reads snapshots, writes commands.
#[derive(Debug)]
pub struct ApproachLink {
    shared: Arc<Shared>,
}

impl ApproachLink {
    /// The latest snapshot, or `None` before the controller's first tick (or if none could be
    /// read consistently, which needs a writer stuck mid-write).
    pub fn snapshot(&self) -> Option<ApproachSnapshot> {
        match self.shared.snapshot.try_read(TASK_READ_ATTEMPTS) {
            Some((seq, words)) if seq != 0 => Some(unpack_snapshot(&words)),
            _ => None,
        }
    }

    /// Publishes a command.
    pub fn publish(&self, command: &PublishedCommand) {
        self.shared.command.write(&pack_command(command));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot(k: u64) -> ApproachSnapshot {
        let mut s = ApproachSnapshot::EMPTY;
        s.stamp = Time::from_millis(10 * k);
        s.generation = k;
        s.wanted = k.is_multiple_of(2);
        s.pose_w = Pose2::new(k as f64, -(k as f64), 0.5);
        s.commanded_velocity_w = Vec2::new(0.1, 0.2);
        s.commanded_omega = -0.3;
        s.n_points = 3;
        for (i, p) in s.points.iter_mut().enumerate() {
            *p = Vec2::new(i as f64 + k as f64, 2.0 * i as f64);
        }
        s.pre_contact_w = Pose2::new(1.0, 2.0, 3.0);
        s.pre_contact_velocity_w = Vec2::new(0.01, -0.02);
        s.object_omega = 0.04;
        s.n_obstacles = (k % 4) as usize;
        for (i, o) in s.obstacles.iter_mut().enumerate() {
            o.position_w = Vec2::new(-(i as f64), k as f64);
            o.keep_out = 0.29 + 0.001 * i as f64;
        }
        s.n_outline = (k % 5) as usize;
        for (i, v) in s.outline.iter_mut().enumerate() {
            *v = Vec2::new(0.1 * i as f64, -(k as f64));
        }
        if k.is_multiple_of(3) {
            s.plan_clock = Some(0.25 * k as f64);
            for (i, t) in s.times.iter_mut().enumerate() {
                *t = i as f64 + 0.5;
            }
        }
        s
    }

    #[test]
    fn round_trips_on_one_thread() {
        let (mut ctrl, task) = approach_link();
        assert_eq!(task.snapshot(), None);
        assert_eq!(ctrl.latest(), None);
        ctrl.publish(&snapshot(4));
        assert_eq!(task.snapshot(), Some(snapshot(4)));
        let cmd = PublishedCommand {
            stamp: Time::from_millis(40),
            generation: 4,
            dt: 0.1,
            start_velocity_w: Vec2::new(0.1, 0.0),
            start_omega: 0.0,
            velocity_w: Vec2::new(0.15, 0.0),
            omega: 0.1,
        };
        task.publish(&cmd);
        assert_eq!(ctrl.latest(), Some(cmd));
        assert!(ctrl.connected());
        drop(task);
        assert!(!ctrl.connected());
        assert_eq!(ctrl.latest(), Some(cmd), "the last command stays readable");
    }

    #[test]
    fn ramps_then_holds() {
        let cmd = PublishedCommand {
            stamp: Time::ZERO,
            generation: 0,
            dt: 0.1,
            start_velocity_w: Vec2::new(0.0, 0.0),
            start_omega: 0.2,
            velocity_w: Vec2::new(0.04, 0.0),
            omega: 0.0,
        };
        let (v, w) = cmd.at(0.05);
        assert!((v.x - 0.02).abs() < 1e-15 && (w - 0.1).abs() < 1e-15);
        assert_eq!(cmd.at(0.3), (cmd.velocity_w, cmd.omega));
        assert_eq!(cmd.at(-1.0), (cmd.start_velocity_w, cmd.start_omega));
    }

    /// A reader on another thread never sees a torn snapshot: every field of a snapshot it
    /// reads belongs to the same write.
    #[test]
    fn no_torn_reads_across_threads() {
        let (ctrl, task) = approach_link();
        let writer = std::thread::spawn(move || {
            for k in 1..20_000u64 {
                ctrl.publish(&snapshot(k));
            }
        });
        let mut seen = 0;
        while !writer.is_finished() || seen == 0 {
            if let Some(s) = task.snapshot() {
                assert_eq!(s, snapshot(s.generation), "torn read");
                seen += 1;
            }
        }
        writer.join().unwrap();
        assert!(seen > 0);
    }
}
