//! Hot path of the formation search: for one formation, build the zonotope and evaluate margin,
//! J_t and J_r. Targets (docs/geometry.md §5): N = 5 median ≤ 1 µs, N = 12 ≤ 10 µs.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Robustness, Vec3, Zonotope, grasp_columns_into};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let (poly, _) = outline(&PaperObject::Plus.layout())
        .expect("paper layout is valid")
        .centered();
    let set = FeasibleSet::new(&poly, &ContactParams::default()).expect("plus has room");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let f_d = Vec3::new(1.5, 0.8, 0.1);
    let mut group = c.benchmark_group("zonotope");
    for n in [5usize, 12] {
        let positions: Vec<f64> = (0..n)
            .map(|_| rng.random_range(0.0..set.total_length()))
            .collect();
        let mut cols = vec![Vec3::zeros(); n];
        grasp_columns_into(&set, &positions, &mut cols).expect("lengths match");
        let mut z = Zonotope::default();
        group.bench_with_input(
            BenchmarkId::new("build+margin+jt+jr", n),
            &cols,
            |b, cols| {
                b.iter(|| {
                    z.rebuild_uniform(black_box(cols), 5.0).expect("valid");
                    black_box(Robustness::evaluate(&z, black_box(f_d)))
                })
            },
        );
        group.bench_with_input(BenchmarkId::new("build", n), &cols, |b, cols| {
            b.iter(|| z.rebuild_uniform(black_box(cols), 5.0).expect("valid"))
        });
        z.rebuild_uniform(&cols, 5.0).expect("valid");
        group.bench_function(BenchmarkId::new("margin+jt+jr", n), |b| {
            b.iter(|| black_box(Robustness::evaluate(&z, black_box(f_d))))
        });
        group.bench_with_input(
            BenchmarkId::new("positions+build+margin+jt+jr", n),
            &positions,
            |b, positions| {
                b.iter(|| {
                    grasp_columns_into(&set, black_box(positions), &mut cols).expect("valid");
                    z.rebuild_uniform(&cols, 5.0).expect("valid");
                    black_box(Robustness::evaluate(&z, black_box(f_d)))
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
