//! How formation synthesis grows with the team: first feasible formation and a full (quality)
//! search for N = 4, 8, 12, 16 robots on the big object of `scenarios/scale/big-object-*.toml`
//! (4 × 4 boxes, 1120 × 640 mm; robots r = 6 cm, d_min = 0.14 m), and for N = 4 … 64 on objects
//! that grow with the team (`scenarios/scale/team-*.toml`, written by
//! scripts/scale-scenarios.py), for a push a little above the object's friction with a turn and
//! the control logic's four look-ahead wrenches, as the organizer node asks it. A search may end without a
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
    grid_object(params, 4, 4)
}

/// `cols × rows` boxes of 280 × 160 mm side by side, centred.
fn grid_object(params: &ContactParams, cols: usize, rows: usize) -> FeasibleSet {
    let at = |k: usize, count: usize, size: f64| (k as f64 - (count as f64 - 1.0) / 2.0) * size;
    let boxes: Vec<BoxPlacement> = (0..cols)
        .flat_map(|i| {
            (0..rows).map(move |j| BoxPlacement::new(at(i, cols, 0.28), at(j, rows, 0.16)))
        })
        .collect();
    let (poly, _) = outline(&boxes).unwrap().centered();
    FeasibleSet::new(&poly, params).unwrap()
}

/// The boxes of `scenarios/scale/team-N.toml` (scripts/scale-scenarios.py).
fn team_object(n: usize) -> (usize, usize) {
    match n {
        4 => (2, 2),
        8 => (3, 3),
        16 => (4, 4),
        32 => (8, 6),
        _ => (12, 12),
    }
}

/// A push 10 % above the friction of `boxes` boxes (0.12 kg each, μ = 0.3) with a small turn,
/// and the logic's four look-ahead wrenches turning with the path.
fn push_for(boxes: usize) -> (Vec3, Vec<Vec3>) {
    let f = 1.1 * 0.3 * 0.12 * boxes as f64 * 9.81;
    let (side, torque) = (f / 6.0, 0.05 * f);
    let f_d = Vec3::new(f, side, torque);
    let lookahead = (1..=4)
        .map(|k| {
            let a = 0.05 * k as f64;
            Vec3::new(
                f * a.cos() - side * a.sin(),
                f * a.sin() + side * a.cos(),
                torque,
            )
        })
        .collect();
    (f_d, lookahead)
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
    // Objects that grow with the team: first feasible formation only (a full search at 64
    // robots takes seconds per sample).
    for n in [4usize, 8, 16, 32, 64] {
        let (cols, rows) = team_object(n);
        let set = grid_object(&params, cols, rows);
        let (f_d, lookahead) = push_for(cols * rows);
        let cfg = config(d_min, true);
        let mut seed = 0u64;
        group.bench_function(format!("first_feasible_team_n{n}"), |b| {
            b.iter(|| {
                seed += 1;
                synthesize(&set, n, black_box(f_d), &lookahead, &cfg, seed, None).unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
