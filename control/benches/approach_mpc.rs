//! One solve of the approach MPC at the default horizon (15) and at 20, by the structured solver
//! (`ApproachMpc`, warm-started from the previous solve as in the approach task) and by its
//! clarabel reference (the problem built per call). The states and references are those of a
//! closed-loop drive along an L-shaped path to a goal, cycled, so consecutive solves are what the
//! 10 Hz task sees. Target (issue 12): median ≤ 100 µs.

use control::approach::{
    ApproachMpc, ApproachMpcConfig, ClarabelApproachMpc, RobotState, reference_along_waypoints,
};
use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use geometry::Pose2;

/// States and references of a closed-loop drive (velocity commands applied exactly).
fn drive(c: &ApproachMpcConfig) -> Vec<(RobotState, Vec<Pose2>)> {
    let waypoints = [
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(0.8, 0.0, 0.0),
        Pose2::new(0.8, 0.6, 1.2),
    ];
    let mut mpc = ApproachMpc::new(c.clone()).expect("valid configuration");
    let mut s = RobotState {
        pose_w: Pose2::new(-0.1, 0.05, 0.3),
        ..RobotState::default()
    };
    let mut out = Vec::new();
    for _ in 0..80 {
        let mut reference = vec![Pose2::identity(); c.horizon];
        reference_along_waypoints(&waypoints, &s.pose_w, 0.2, c.dt, &mut reference)
            .expect("waypoints given");
        let cmd = mpc.track(&s, &reference).expect("the drive converges");
        out.push((s, reference));
        let a = (cmd.velocity_w - cmd.start_velocity_w) / c.dt;
        let p = s.pose_w.position() + cmd.start_velocity_w * c.dt + a * (0.5 * c.dt * c.dt);
        let th = s.pose_w.theta + 0.5 * (cmd.start_omega + cmd.omega) * c.dt;
        s = RobotState {
            pose_w: Pose2::new(p.x, p.y, th),
            velocity_w: cmd.velocity_w,
            omega: cmd.omega,
        };
    }
    out
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("approach_mpc");
    for horizon in [15usize, 20] {
        let cfg = ApproachMpcConfig {
            horizon,
            ..ApproachMpcConfig::default()
        };
        let problems = drive(&cfg);
        let mut mpc = ApproachMpc::new(cfg.clone()).expect("valid configuration");
        let mut k = 0;
        group.bench_function(BenchmarkId::new("structured", horizon), |b| {
            b.iter(|| {
                let (s, r) = &problems[k % problems.len()];
                if k % problems.len() == 0 {
                    mpc.reset_warm_start();
                }
                k += 1;
                black_box(mpc.track(s, r).expect("converges"))
            })
        });
        let reference = ClarabelApproachMpc::new(cfg).expect("valid configuration");
        let mut k = 0;
        group.bench_function(BenchmarkId::new("clarabel", horizon), |b| {
            b.iter(|| {
                let (s, r) = &problems[k % problems.len()];
                k += 1;
                black_box(reference.track(s, r).expect("solves"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
