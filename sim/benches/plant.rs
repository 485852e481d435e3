//! Plant alone at 1 kHz: 5 robots pushing a 5-box +-shaped object. Target (docs/sim.md,
//! *Performance*): ≥ 500× real time on one core: 100 s simulated (100 000 steps) in ≤ 0.2 s,
//! i.e. ≤ 2 µs per step.
//!
//! `cargo bench -p sim --bench plant`
//!
//! Each case is measured twice: wall time (criterion's default) and the benchmark thread's CPU
//! time (`cpu/…`). On a shared machine wall time also counts the time slices other jobs take;
//! CPU time is what the plant itself costs.

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use geometry::Pose2;
use geometry::boxes::{PaperObject, outline};
use sim::{FloorZone, Plant, SimParams};
use std::f64::consts::FRAC_PI_2;
use std::hint::black_box;

/// Five robots around the Plus object, tips 3 mm in, all driving forwards: the object slides
/// and turns, so friction, sensor contacts and disc contacts are all active.
fn pushing_plant(params: &SimParams, settle_steps: usize) -> Plant {
    let shape = outline(&PaperObject::Plus.layout()).expect("built-in layout is valid");
    let reach = params.sensor_reach_m() - 0.003;
    let robots = [
        Pose2::new(-0.42 - reach, 0.0, 0.0),
        Pose2::new(-0.25, -0.08 - reach, FRAC_PI_2),
        Pose2::new(0.25, -0.08 - reach, FRAC_PI_2),
        Pose2::new(0.0, -0.36 - reach, FRAC_PI_2),
        Pose2::new(0.25, 0.08 + reach, -FRAC_PI_2),
    ];
    let mut plant = Plant::new(params, &shape, Pose2::identity(), &robots).expect("valid setup");
    let g = plant.mecanum();
    for (i, v) in [0.05, 0.05, 0.03, 0.04, 0.01].iter().enumerate() {
        plant
            .set_wheel_command(i, g.inverse([*v, 0.0, 0.0]))
            .expect("robot exists");
    }
    for _ in 0..settle_steps {
        plant.step();
    }
    plant
}

/// CPU time of the calling thread (`CLOCK_THREAD_CPUTIME_ID`).
struct ThreadCpu;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux supports.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns() - start
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &NanosFormatter
    }
}

/// Nanoseconds shown as ns/µs/ms/s, like criterion's wall-time output.
struct NanosFormatter;

impl ValueFormatter for NanosFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e-3, "µs")
        } else if typical < 1e9 {
            (1e-6, "ms")
        } else {
            (1e-9, "s")
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }
    fn scale_throughputs(&self, _: f64, _: &Throughput, values: &mut [f64]) -> &'static str {
        values.iter_mut().for_each(|v| *v = 1e9 / *v);
        "runs/s"
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

fn cases() -> Vec<(&'static str, Plant)> {
    // From t = 1 s the robots are still bumping into contact and hitting their traction limits
    // (the friction is re-solved nearly every step); from t = 4 s the push is steady. The last
    // case puts the object across the edges of two floor patches (a rectangle of μ 0.6 and a
    // triangle of μ 0.15): every step looks up every support point's coefficient.
    let patches = vec![
        FloorZone {
            vertices: vec![[0.0, -1.0], [1.5, -1.0], [1.5, 1.0], [0.0, 1.0]],
            friction: 0.6,
        },
        FloorZone {
            vertices: vec![[-1.5, -1.0], [0.0, -1.0], [-1.5, 1.0]],
            friction: 0.15,
        },
    ];
    [
        ("default_grid_4cm_from_1s", 0.04, 1000, Vec::new()),
        ("default_grid_4cm_from_4s", 0.04, 4000, Vec::new()),
        ("grid_2cm_from_1s", 0.02, 1000, Vec::new()),
        ("patch_edges_4cm_from_1s", 0.04, 1000, patches),
    ]
    .into_iter()
    .map(|(name, spacing, settle, floor_zones)| {
        let params = SimParams {
            grid_spacing_m: spacing,
            // The grid asked for, however many points it takes.
            max_support_points: usize::MAX,
            floor_zones,
            ..SimParams::default()
        };
        (name, pushing_plant(&params, settle))
    })
    .collect()
}

fn run_1s(mut p: Plant) -> Pose2 {
    for _ in 0..1000 {
        p.step();
    }
    black_box(p.object().pose)
}

fn bench_cpu(c: &mut Criterion<ThreadCpu>) {
    for (name, start) in cases() {
        c.bench_function(
            &format!("cpu/plant_1s_simulated_5_robots_plus_{name}"),
            |b| b.iter_batched(|| start.clone(), run_1s, BatchSize::SmallInput),
        );
    }
}

fn bench(c: &mut Criterion) {
    for (name, start) in cases() {
        c.bench_function(&format!("plant_1s_simulated_5_robots_plus_{name}"), |b| {
            b.iter_batched(|| start.clone(), run_1s, BatchSize::SmallInput)
        });
    }
}

criterion_group!(benches, bench);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = bench_cpu
}
criterion_main!(benches, cpu);
