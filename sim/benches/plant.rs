//! Plant alone at 1 kHz: 5 robots pushing a 5-box +-shaped object. The target is ≥ 500×
//! real time on one core: 100 s simulated (100 000 steps) in ≤ 0.2 s, i.e. ≤ 2 µs per step.
//!
//! `cargo bench -p sim --bench plant`

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use geometry::Pose2;
use geometry::boxes::{PaperObject, outline};
use sim::{Plant, SimParams};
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

fn bench(c: &mut Criterion) {
    // From t = 1 s the robots are still bumping into contact and hitting their traction limits
    // (the friction is re-solved nearly every step); from t = 4 s the push is steady.
    let cases = [
        ("default_grid_4cm_from_1s", 0.04, 1000),
        ("default_grid_4cm_from_4s", 0.04, 4000),
        ("grid_2cm_from_1s", 0.02, 1000),
    ];
    for (name, spacing, settle) in cases {
        let params = SimParams {
            grid_spacing_m: spacing,
            ..SimParams::default()
        };
        let start = pushing_plant(&params, settle);
        c.bench_function(&format!("plant_1s_simulated_5_robots_plus_{name}"), |b| {
            b.iter_batched(
                || start.clone(),
                |mut p| {
                    for _ in 0..1000 {
                        p.step();
                    }
                    black_box(p.object().pose)
                },
                BatchSize::SmallInput,
            )
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
