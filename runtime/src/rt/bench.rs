//! What `cotransport rt-report` runs: the real-time loop with a tick body like the robot's, and
//! optionally a busy thread on every other CPU.
//!
//! The body is one `RobotController::tick` on the mock HAL (tracking frame and load-cell sample
//! every tick: estimation, safety and the mode machine run) plus one allocation QP for a
//! five-robot formation (what the robot solves every tick in Push). Both are allocation-free.

use super::{Histogram, RtConfig, RtDriver, RtReport, os};
use control::allocation::{
    ActiveSetAllocator, AllocationConfig, AllocationProblem, ForceAllocator,
};
use control::robot::{RobotConfig, RobotController};
use geometry::{Polygon, Pose2, Vec3};
use hal::mock::MockHal;
use hal::{Clock, TrackingSample};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// The loop's configuration.
    pub rt: RtConfig,
    /// How long, s.
    pub seconds: f64,
    /// Busy threads pinned on every CPU but the loop's.
    pub load: bool,
    /// Run [`probe_host`] this long first, under the same load (0: skip it).
    pub probe_seconds: f64,
}

/// Where the mock world's robot stands.
pub const ROBOT: Pose2 = Pose2 {
    x: 1.0,
    y: 1.5,
    theta: 0.0,
};
/// Where the mock world's object stands.
pub const OBJECT: Pose2 = Pose2 {
    x: 2.0,
    y: 1.5,
    theta: 0.0,
};

/// The object's path in the mock world: 1 m straight ahead (+x) from [`OBJECT`], so the
/// controller's path-error watch sees an object on its path.
pub fn object_path() -> estimation::Path {
    let end = Pose2::new(OBJECT.x + 1.0, OBJECT.y, OBJECT.theta);
    estimation::Path::new(
        vec![OBJECT, end],
        estimation::DEFAULT_CHARACTERISTIC_RADIUS_M,
    )
    .expect("a 1 m straight path is valid")
}

/// Scripts `mock`'s tracking to deliver one frame, robot at `robot` and object at `object`,
/// each time its clock has moved: a tracking feed at the loop rate.
pub fn one_frame_per_tick(mock: &MockHal, robot: Pose2, object: Pose2) {
    let clock = mock.clock.clone();
    let mut last = None;
    mock.tracking.set_generator(move |_| {
        let now = clock.now();
        (last != Some(now)).then(|| {
            last = Some(now);
            TrackingSample {
                stamp: now,
                robot: Some(robot),
                object: Some(object),
            }
        })
    });
}

/// The robot-like tick body (see the module documentation).
pub struct TickBody {
    mock: MockHal,
    hal: hal::mock::MockHalParts,
    ctrl: RobotController,
    allocator: ActiveSetAllocator,
    columns: [Vec3; 5],
    f_max: [f64; 5],
    forces: [f64; 5],
    period: Duration,
}

impl TickBody {
    /// A body ticking at `period`.
    pub fn new(period: Duration) -> anyhow::Result<Self> {
        let shape = Polygon::rectangle(0.6, 0.4)?;
        let ctrl = RobotController::new(0, RobotConfig::default(), &shape, 0.2, object_path())?;
        let mock = MockHal::new();
        mock.motors.set_recording(false);
        mock.load_cell.set_constant(Some(0.7));
        one_frame_per_tick(&mock, ROBOT, OBJECT);
        let hal = mock.hal();
        // Two robots on the left edge, one each on the bottom, top and right edges.
        let columns = [
            Vec3::new(1.0, 0.0, -0.15),
            Vec3::new(1.0, 0.0, 0.15),
            Vec3::new(0.0, 1.0, -0.1),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
        ];
        Ok(Self {
            mock,
            hal,
            ctrl,
            allocator: ActiveSetAllocator::new(AllocationConfig::default())?,
            columns,
            f_max: [5.0; 5],
            forces: [0.0; 5],
            period,
        })
    }

    /// One tick; returns this robot's force from the QP (so the work is not optimised away).
    pub fn tick(&mut self) -> f64 {
        self.mock.clock.advance(self.period);
        let _ = self.ctrl.tick(&mut self.hal);
        let problem = AllocationProblem {
            grasp: &self.columns,
            f_d: Vec3::new(3.0, 0.2, 0.05),
            f_max: &self.f_max,
        };
        match self.allocator.allocate(&problem, &mut self.forces) {
            Ok(_) => self.forces[0],
            Err(_) => f64::NAN,
        }
    }
}

/// Busy threads, one pinned on each CPU other than `rt_cpu`; stopped on drop.
pub struct Load {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Load {
    /// Starts the load.
    pub fn start(rt_cpu: Option<usize>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let n = os::cpu_count();
        let threads = (0..n)
            .filter(|c| Some(*c) != rt_cpu)
            .map(|cpu| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    if let os::Privilege::Failed(why) = os::set_affinity(cpu) {
                        tracing::warn!("load thread not pinned: {why}");
                    }
                    // Integer work plus a 4 MiB memory sweep: keeps the core and the shared
                    // caches busy.
                    let mut buf = vec![0u64; 512 * 1024];
                    let mut x = 1u64;
                    while !stop.load(Ordering::Relaxed) {
                        for v in buf.iter_mut().step_by(8) {
                            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                            *v ^= x;
                        }
                    }
                    std::hint::black_box(&buf);
                })
            })
            .collect();
        Self { stop, threads }
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Gaps longer than this count as the CPU taken away from [`probe_host`]'s thread.
pub const PROBE_GAP: Duration = Duration::from_micros(50);

/// What a thread that never sleeps and makes no system call saw of its CPU: the floor under
/// any loop's jitter on this machine (the stalls no code in the loop can avoid).
#[derive(Debug, Clone, PartialEq)]
pub struct HostProbe {
    /// The thread's priority, CPU and memory locking, as the loop's.
    pub config: RtConfig,
    /// What was in force.
    pub privileges: super::Privileges,
    /// Time spent spinning, s.
    pub seconds: f64,
    /// Lengths of the gaps between consecutive clock reads longer than [`PROBE_GAP`].
    pub gaps: Histogram,
    /// CPU time the hypervisor took meanwhile ([`os::steal_time`]).
    pub host_steal: Option<Duration>,
}

impl std::fmt::Display for HostProbe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.config;
        writeln!(
            f,
            "host probe: a thread spinning {:.1} s (no sleep, no system call) at {} on {} ({}):",
            self.seconds,
            c.priority
                .map_or("the normal scheduler".to_string(), |p| format!(
                    "SCHED_FIFO {p}"
                )),
            c.cpu.map_or("any CPU".to_string(), |c| format!("cpu {c}")),
            self.privileges.fifo,
        )?;
        let g = &self.gaps;
        write!(
            f,
            "  lost its CPU {} times for > {} µs, longest {:.0} µs",
            g.total(),
            PROBE_GAP.as_micros(),
            g.max().as_secs_f64() * 1e6
        )?;
        if let Some(st) = self.host_steal {
            write!(f, "; host steal {:.1} ms", st.as_secs_f64() * 1e3)?;
        }
        Ok(())
    }
}

/// Spins on a thread with `rt`'s privileges for `seconds`, timing every gap between two reads
/// of the clock. In bursts of 0.4 s with 0.1 s sleeps between, so that the kernel's real-time
/// throttling (950 ms of every second by default) never cuts in.
pub fn probe_host(rt: &RtConfig, seconds: f64) -> HostProbe {
    let cfg = rt.clone();
    std::thread::scope(|s| {
        s.spawn(|| {
            let privileges = super::apply_privileges(&cfg);
            let steal_before = os::steal_time(cfg.cpu);
            let mut gaps = Histogram::new();
            let total = (seconds.max(0.0) * 1e9) as u64;
            let burst = 400_000_000u64;
            let threshold = PROBE_GAP.as_nanos() as u64;
            let mut spun = 0u64;
            while spun < total {
                let start = os::now_ns();
                let end = start + burst.min(total - spun);
                let mut prev = start;
                while prev < end {
                    let now = os::now_ns();
                    if now - prev > threshold {
                        gaps.record(now - prev);
                    }
                    prev = now;
                }
                spun += prev - start;
                std::thread::sleep(Duration::from_millis(100));
            }
            HostProbe {
                privileges,
                seconds: spun as f64 * 1e-9,
                gaps,
                host_steal: os::steal_since(cfg.cpu, steal_before),
                config: cfg.clone(),
            }
        })
        .join()
        .unwrap_or_else(|_| unreachable!("the probe does not panic"))
    })
}

/// Runs the loop with [`TickBody`] for `opts.seconds` and returns the report, with the
/// [`probe_host`] run before it when asked for.
pub fn measure(opts: &BenchOptions) -> anyhow::Result<(RtReport, Option<HostProbe>)> {
    let rt = RtDriver::new(opts.rt.clone())?;
    let period = Duration::from_nanos(opts.rt.period_ns());
    let mut body = TickBody::new(period)?;
    let ticks = (opts.seconds * opts.rt.rate_hz).round().max(1.0) as u64;
    let _load = opts.load.then(|| Load::start(opts.rt.cpu));
    let probe = (opts.probe_seconds > 0.0).then(|| probe_host(&opts.rt, opts.probe_seconds));
    let done = AtomicU64::new(0);
    let mut sink = 0.0;
    let run = rt.run(
        |plan| {
            plan.add("tick", period, |_t: hal::Time| {
                sink += body.tick();
                done.fetch_add(1, Ordering::Relaxed);
            })
        },
        |_| done.load(Ordering::Relaxed) >= ticks,
    )?;
    std::hint::black_box(sink);
    Ok((run.report, probe))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_body_solves_the_qp_and_a_short_measurement_runs() {
        let mut body = TickBody::new(Duration::from_millis(1)).unwrap();
        let f = body.tick();
        assert!(f.is_finite() && f > 0.0, "slot 0 pushes: {f}");
        let r = measure(&BenchOptions {
            rt: RtConfig {
                rate_hz: 1000.0,
                priority: None,
                cpu: None,
                lock_memory: false,
                spin_us: 0,
            },
            seconds: 0.2,
            load: true,
            probe_seconds: 0.05,
        })
        .unwrap();
        assert_eq!(r.0.ticks, 200);
        let probe = r.1.expect("asked for");
        assert!((0.04..0.2).contains(&probe.seconds), "{probe}");
    }
}
