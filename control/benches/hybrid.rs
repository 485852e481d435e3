//! One step of the hybrid position/force controller (errors, three PI loops, frame rotation,
//! Mecanum inverse kinematics and saturation).

use control::hybrid::{HybridConfig, HybridController, HybridInput};
use control::kinematics::MecanumConfig;
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use geometry::{Pose2, Vec2};

fn bench(c: &mut Criterion) {
    let mut ctl = HybridController::new(HybridConfig::default(), MecanumConfig::default())
        .expect("default config is valid");
    let mut inp = HybridInput {
        contact_w: Pose2::new(1.0, 0.5, 0.3),
        robot_w: Pose2::new(0.84, 0.45, 0.25),
        object_w: Pose2::new(1.2, 0.6, 0.3),
        object_velocity_w: Vec2::new(0.02, 0.01),
        object_omega: 0.05,
        chase: 1.0,
        f_meas: 1.0,
        f_des: 2.0,
        dt: 0.01,
    };
    let mut k = 0u32;
    c.bench_function("hybrid_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            inp.f_meas = 1.0 + f64::from(k % 100) * 0.01;
            black_box(ctl.step(black_box(&inp)).expect("inputs are finite"))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
