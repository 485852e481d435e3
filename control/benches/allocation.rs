//! Allocation QP (4), N = 5: the active-set solver (target ≤ 3 µs median) and clarabel on the
//! same instances; after the criterion groups it prints the median-time ratio measured in the
//! same run.
//!
//! Instances: 256 seeded random grasp maps (f_d near Z) solved cold (new G each call: Cholesky
//! and no useful warm start), and a 100 Hz-like sequence (fixed G, slowly moving f_d: cached
//! factor, warm-started active set; f_d inside or near Z as the organizer keeps it).

use control::allocation::{
    ActiveSetAllocator, AllocationConfig, AllocationProblem, ClarabelAllocator, ForceAllocator,
};
use criterion::{Criterion, black_box, criterion_group};
use geometry::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

const N: usize = 5;

struct Instance {
    grasp: [Vec3; N],
    f_d: Vec3,
}

fn random_instances(count: usize) -> Vec<Instance> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    (0..count)
        .map(|_| {
            let grasp: [Vec3; N] = std::array::from_fn(|_| {
                let phi: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
                Vec3::new(phi.cos(), phi.sin(), rng.random_range(-0.15..0.15))
            });
            let f0: [f64; N] = std::array::from_fn(|_| rng.random_range(0.0..5.0));
            let w: Vec3 = grasp.iter().zip(f0).map(|(g, f)| g * f).sum();
            let f_d = w + Vec3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.05..0.05),
            );
            Instance { grasp, f_d }
        })
        .collect()
}

fn sequence(count: usize) -> Vec<Instance> {
    let grasp = [
        Vec3::new(1.0, 0.0, 0.05),
        Vec3::new(1.0, 0.0, -0.06),
        Vec3::new(0.0, 1.0, 0.1),
        Vec3::new(0.0, -1.0, 0.08),
        Vec3::new(-0.6, 0.8, -0.02),
    ];
    // f_d = G f(t) + a small offset, f(t) smooth inside the box: what the 100 Hz loop sees while
    // the organizer keeps f_d inside (or near) the manipulation space.
    (0..count)
        .map(|k| {
            let t = k as f64 * 0.01;
            let f: [f64; N] =
                std::array::from_fn(|i| 2.5 + 2.0 * (t * (0.5 + 0.3 * i as f64)).sin());
            let w: Vec3 = grasp.iter().zip(f).map(|(g, fi)| g * fi).sum();
            Instance {
                grasp,
                f_d: w + Vec3::new(0.3 * (2.0 * t).cos(), 0.2 * (1.5 * t).sin(), 0.02 * t.sin()),
            }
        })
        .collect()
}

const F_MAX: [f64; N] = [5.0; N];

fn run(solver: &mut dyn ForceAllocator, inst: &Instance, out: &mut [f64; N]) {
    let p = AllocationProblem {
        grasp: &inst.grasp,
        f_d: inst.f_d,
        f_max: &F_MAX,
    };
    black_box(
        solver
            .allocate(black_box(&p), out)
            .expect("benchmark instances are valid"),
    );
}

fn bench(c: &mut Criterion) {
    let cold = random_instances(256);
    let seq = sequence(1000);
    let config = AllocationConfig::default();
    let mut fast = ActiveSetAllocator::new(config.clone()).expect("default config is valid");
    let mut reference = ClarabelAllocator::new(config).expect("default config is valid");
    let mut out = [0.0; N];
    for (name, set) in [("random", &cold), ("sequence", &seq)] {
        let mut g = c.benchmark_group(format!("allocation_n5_{name}"));
        let mut k = 0;
        g.bench_function("active_set", |b| {
            b.iter(|| {
                k = (k + 1) % set.len();
                run(&mut fast, &set[k], &mut out)
            })
        });
        g.bench_function("clarabel", |b| {
            b.iter(|| {
                k = (k + 1) % set.len();
                run(&mut reference, &set[k], &mut out)
            })
        });
        g.finish();
    }
}

/// Median per-call time (s) over `rounds` passes through the instance set.
fn median_time(solver: &mut dyn ForceAllocator, set: &[Instance], rounds: usize) -> f64 {
    let mut out = [0.0; N];
    let mut times = Vec::with_capacity(set.len() * rounds);
    for _ in 0..rounds {
        for inst in set {
            let t = Instant::now();
            run(solver, inst, &mut out);
            times.push(t.elapsed().as_secs_f64());
        }
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn ratio() {
    let config = AllocationConfig::default();
    for (name, set) in [
        ("random", random_instances(256)),
        ("sequence", sequence(1000)),
    ] {
        let mut fast = ActiveSetAllocator::new(config.clone()).expect("default config is valid");
        let mut reference =
            ClarabelAllocator::new(config.clone()).expect("default config is valid");
        let mut raw = ClarabelAllocator::new(config.clone())
            .expect("default config is valid")
            .with_polish(false);
        let tf = median_time(&mut fast, &set, 20);
        let tc = median_time(&mut reference, &set, 2);
        let tr = median_time(&mut raw, &set, 2);
        eprintln!(
            "allocation N=5 {name}: active-set median {:.2} µs; clarabel (polished reference) \
             median {:.1} µs, ratio {:.1}; clarabel unpolished median {:.1} µs, ratio {:.1}",
            tf * 1e6,
            tc * 1e6,
            tc / tf,
            tr * 1e6,
            tr / tf
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    ratio();
}
