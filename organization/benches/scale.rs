//! How formation synthesis grows with the team: first feasible formation and a full (quality)
//! search for N = 4, 8, 12, 16 robots on the big object of `scenarios/scale/` (4 × 4 boxes,
//! 1120 × 640 mm; robots r = 6 cm, d_min = 0.14 m), for a push with a turn and the control
//! logic's four look-ahead wrenches, as the organizer node asks it. A search may end without a
//! feasible formation (then it used all its restarts): how often it does, and the quality of what
//! it finds, `examples/formation_quality.rs` prints.
//!
//! `cargo bench -p organization --bench scale`

use criterion::{Criterion, criterion_group, criterion_main};
use geometry::boxes::{BoxPlacement, outline};
use geometry::{ContactParams, FeasibleSet, Vec3};
use organization::alpso::AlpsoConfig;
use organization::{ForceBasedConfig, FormationParams, synthesize};
use std::hint::black_box;
use std::time::Duration;

/// Robot geometry of `scenarios/scale/big-object-*.toml`.
fn robots() -> (ContactParams, f64) {
    let params = ContactParams {
        robot_radius: 0.06,
        sensor_length: 0.02,
        corner_margin: 0.02,
        body_clearance: 0.01,
    };
    (params, 0.14)
}

fn big_object(params: &ContactParams) -> FeasibleSet {
    let boxes: Vec<BoxPlacement> = [-0.42, -0.14, 0.14, 0.42]
        .into_iter()
        .flat_map(|x| [-0.24, -0.08, 0.08, 0.24].map(|y| BoxPlacement::new(x, y)))
        .collect();
    let (poly, _) = outline(&boxes).unwrap().centered();
    FeasibleSet::new(&poly, params).unwrap()
}

fn config(d_min: f64, first_feasible: bool) -> ForceBasedConfig {
    let mut cfg = ForceBasedConfig {
        problem: FormationParams {
            d_min,
            ..FormationParams::default()
        },
        ..ForceBasedConfig::default()
    };
    if first_feasible {
        cfg.alpso = AlpsoConfig {
            stop_when_feasible: true,
            ..AlpsoConfig::default()
        };
        cfg.polish = false;
        cfg.restarts = 5;
    }
    cfg
}

fn bench(c: &mut Criterion) {
    let (params, d_min) = robots();
    let set = big_object(&params);
    // The friction of 1.92 kg at μ = 0.3 is 5.7 N: a push a little above it, turning.
    let f_d = Vec3::new(6.0, 1.0, 0.3);
    let lookahead: Vec<Vec3> = (1..=4)
        .map(|k| {
            let a = 0.05 * k as f64;
            Vec3::new(6.0 * a.cos() - 1.0 * a.sin(), 6.0 * a.sin() + a.cos(), 0.3)
        })
        .collect();
    let mut group = c.benchmark_group("scale");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(10));
    for first in [true, false] {
        let name = if first {
            "first_feasible"
        } else {
            "full_search"
        };
        for n in [4usize, 8, 12, 16] {
            let cfg = config(d_min, first);
            let mut seed = 0u64;
            group.bench_function(format!("{name}_big_n{n}"), |b| {
                b.iter(|| {
                    seed += 1;
                    synthesize(&set, n, black_box(f_d), &lookahead, &cfg, seed, None).unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
