//! Building the navigation grid (default 2 cm cells over the 4 m × 3 m lab) around the T-shaped
//! object and four teammates, as every hand-over does: `OccupancyGrid::build` against the same
//! grid computed cell by cell from `Obstacles::clearance` (the build before the pruning).
//!
//! `cargo bench -p organization --bench grid`

use criterion::{Criterion, criterion_group, criterion_main};
use geometry::boxes::{PaperObject, outline};
use geometry::{Pose2, Vec2};
use organization::navigation::{NavConfig, Obstacles, OccupancyGrid};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let (shape, _) = outline(&PaperObject::T.layout()).unwrap().centered();
    let cfg = NavConfig::default();
    let robots = [
        Vec2::new(1.2, 1.0),
        Vec2::new(2.8, 1.1),
        Vec2::new(2.0, 2.3),
        Vec2::new(1.9, 0.6),
    ];
    let obstacles = Obstacles::new(Some(&shape), Pose2::new(2.0, 1.5, 0.4), &robots).unwrap();
    let mut g = c.benchmark_group("grid");
    g.bench_function("build (pruned)", |b| {
        b.iter(|| OccupancyGrid::build(black_box(&cfg), black_box(&obstacles)).unwrap())
    });
    g.bench_function("cell by cell (clearance)", |b| {
        b.iter(|| {
            let res = cfg.resolution;
            let nx = ((cfg.lab_max[0] - cfg.lab_min[0]) / res).floor() as usize;
            let ny = ((cfg.lab_max[1] - cfg.lab_min[1]) / res).floor() as usize;
            let inflate = res * std::f64::consts::FRAC_1_SQRT_2;
            let mut blocked = vec![false; nx * ny];
            for iy in 0..ny {
                for ix in 0..nx {
                    let p = Vec2::new(
                        cfg.lab_min[0] + (ix as f64 + 0.5) * res,
                        cfg.lab_min[1] + (iy as f64 + 0.5) * res,
                    );
                    blocked[iy * nx + ix] = black_box(&obstacles).clearance(&cfg, p) < inflate;
                }
            }
            blocked
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
