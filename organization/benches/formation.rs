//! Time to the first feasible formation on the +-shape (targets, docs/organization.md: N = 5
//! ≤ 20 ms median, N = 12 ≤ 300 ms), and a full (quality) search for comparison.
//!
//! `cargo bench -p organization --bench formation`

use criterion::{Criterion, criterion_group, criterion_main};
use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Vec3};
use organization::alpso::AlpsoConfig;
use organization::{ForceBasedConfig, FormationParams, synthesize};
use std::hint::black_box;

fn plus(params: &ContactParams) -> FeasibleSet {
    let (poly, _) = outline(&PaperObject::Plus.layout()).unwrap().centered();
    FeasibleSet::new(&poly, params).unwrap()
}

fn first_feasible(d_min: f64) -> ForceBasedConfig {
    ForceBasedConfig {
        problem: FormationParams {
            d_min,
            ..FormationParams::default()
        },
        alpso: AlpsoConfig {
            stop_when_feasible: true,
            ..AlpsoConfig::default()
        },
        polish: false,
        restarts: 5,
        ..ForceBasedConfig::default()
    }
}

fn bench(c: &mut Criterion) {
    let paper = ContactParams::default();
    // Twelve of the paper's robots (r = 0.135 m) do not fit around the +-shape: I_e is 1.56 m in
    // 12 pieces of ≤ 0.175 m. The N = 12 case therefore uses smaller robots (r = 6 cm).
    let small = ContactParams {
        robot_radius: 0.06,
        sensor_length: 0.02,
        corner_margin: 0.02,
        body_clearance: 0.01,
    };
    let f_d = Vec3::new(3.0, 1.5, 0.2);
    for (n, params, d_min) in [(5usize, paper.clone(), 0.32), (12, small, 0.14)] {
        let set = plus(&params);
        let cfg = first_feasible(d_min);
        let mut seed = 0u64;
        let check = synthesize(&set, n, f_d, &[], &cfg, 0, None).unwrap();
        assert!(check.proposal.feasible, "N = {n}: {:?}", check.proposal);
        c.bench_function(&format!("first_feasible_plus_n{n}"), |b| {
            b.iter(|| {
                seed += 1;
                let r = synthesize(&set, n, black_box(f_d), &[], &cfg, seed, None).unwrap();
                assert!(r.proposal.feasible);
                r
            })
        });
    }
    let set = plus(&paper);
    let full = ForceBasedConfig::default();
    let mut seed = 0u64;
    c.bench_function("full_search_plus_n5", |b| {
        b.iter(|| {
            seed += 1;
            synthesize(&set, 5, black_box(f_d), &[], &full, seed, None).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
