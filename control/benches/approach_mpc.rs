//! One solve of the approach MPC at the default horizon (15) and at 20, by the structured solver
//! (`ApproachMpc`, warm-started from the previous solve as in the approach task) and by its
//! clarabel reference (the problem built per call). The states and references are those of a
//! closed-loop drive along an L-shaped path to a goal, cycled, so consecutive solves are what the
//! 10 Hz task sees. `structured_corridor` solves the task's constrained problem (the corridor
//! and stand-off boxes of approach/corridor.rs) along the same path. Target: median ≤ 100 µs;
//! `p99` prints the 50th, 99th percentile and the largest of single solves of the corridor
//! problem at the default horizon (target: p99 ≤ 100 µs).

use control::approach::corridor::{CorridorConfig, Start, corridor_boxes};
use control::approach::reference::reference_with_arcs;
use control::approach::{
    ApproachMpc, ApproachMpcConfig, ApproachPath, ClarabelApproachMpc, Corridor, MpcState,
    reference_along_waypoints,
};
use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use geometry::{Pose2, Vec2};
use std::time::Instant;

/// One constrained problem: state, reference, the boxes' frame angle and bounds.
type Boxed = (MpcState, Vec<Pose2>, f64, Vec<Vec2>, Vec<Vec2>);

/// States, references and corridors of a closed-loop drive of the approach task's problem
/// (path follower's L-shaped path, then the pre-contact pose facing +y).
fn drive_in_corridor(c: &ApproachMpcConfig) -> Vec<Boxed> {
    let waypoints = [Vec2::new(0.0, 0.0), Vec2::new(0.8, 0.0)];
    let path = ApproachPath {
        waypoints: &waypoints,
        goal: Pose2::new(0.8, 0.6, std::f64::consts::FRAC_PI_2),
        goal_velocity: Vec2::zeros(),
        goal_omega: 0.0,
    };
    let mut mpc = ApproachMpc::new(c.clone()).expect("valid configuration");
    let mut s = MpcState {
        pose_w: Pose2::new(-0.01, 0.01, 0.3),
        ..MpcState::default()
    };
    let h = c.horizon;
    let mut out = Vec::new();
    for _ in 0..80 {
        let mut reference = vec![Pose2::identity(); h];
        let mut arcs = vec![0.0; h];
        let arc = reference_with_arcs(
            &path,
            None,
            s.pose_w.position(),
            0.2,
            2.0,
            0.015,
            0.05,
            c.dt,
            &mut reference,
            |k, a| arcs[k] = a,
        )
        .expect("finite path");
        let (mut lo, mut hi) = (vec![Vec2::zeros(); h], vec![Vec2::zeros(); h]);
        let start = Start {
            position_w: s.pose_w.position(),
            velocity_w: s.velocity_w,
            arc,
        };
        let angle = corridor_boxes(
            &CorridorConfig::default(),
            &path,
            &start,
            &arcs,
            &[],
            &[],
            c.max_accel,
            c.dt,
            &mut lo,
            &mut hi,
        )
        .expect("finite corridor");
        let corridor = Corridor {
            angle,
            lower: &lo,
            upper: &hi,
        };
        let cmd = mpc
            .track_in(&s, &reference, &corridor)
            .expect("the drive converges");
        out.push((s, reference, angle, lo.clone(), hi.clone()));
        let a = (cmd.velocity_w - cmd.start_velocity_w) / c.dt;
        let p = s.pose_w.position() + cmd.start_velocity_w * c.dt + a * (0.5 * c.dt * c.dt);
        let th = s.pose_w.theta + 0.5 * (cmd.start_omega + cmd.omega) * c.dt;
        s = MpcState {
            pose_w: Pose2::new(p.x, p.y, th),
            velocity_w: cmd.velocity_w,
            omega: cmd.omega,
        };
    }
    out
}

fn solve_boxed(mpc: &mut ApproachMpc, problems: &[Boxed], k: usize) {
    let (s, r, angle, lo, hi) = &problems[k % problems.len()];
    if k.is_multiple_of(problems.len()) {
        mpc.reset_warm_start();
    }
    let corridor = Corridor {
        angle: *angle,
        lower: lo,
        upper: hi,
    };
    black_box(mpc.track_in(s, r, &corridor).expect("converges"));
}

/// Percentiles of single corridor solves at the default horizon (printed, not a criterion
/// measurement: criterion reports means and medians only).
fn p99(_: &mut Criterion) {
    let cfg = ApproachMpcConfig::default();
    let problems = drive_in_corridor(&cfg);
    let mut mpc = ApproachMpc::new(cfg).expect("valid configuration");
    let mut times: Vec<f64> = Vec::new();
    for k in 0..problems.len() * 50 {
        let t = Instant::now();
        solve_boxed(&mut mpc, &problems, k);
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((q * times.len() as f64).ceil() as usize).clamp(1, times.len()) - 1];
    println!(
        "approach_mpc/structured_corridor/15 single solves: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs ({} solves)",
        at(0.5),
        at(0.99),
        times[times.len() - 1],
        times.len()
    );
}

/// States and references of a closed-loop drive (velocity commands applied exactly).
fn drive(c: &ApproachMpcConfig) -> Vec<(MpcState, Vec<Pose2>)> {
    let waypoints = [
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(0.8, 0.0, 0.0),
        Pose2::new(0.8, 0.6, 1.2),
    ];
    let mut mpc = ApproachMpc::new(c.clone()).expect("valid configuration");
    let mut s = MpcState {
        pose_w: Pose2::new(-0.1, 0.05, 0.3),
        ..MpcState::default()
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
        s = MpcState {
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
                if k.is_multiple_of(problems.len()) {
                    mpc.reset_warm_start();
                }
                k += 1;
                black_box(mpc.track(s, r).expect("converges"))
            })
        });
        let boxed = drive_in_corridor(&cfg);
        let mut k = 0;
        group.bench_function(BenchmarkId::new("structured_corridor", horizon), |b| {
            b.iter(|| {
                solve_boxed(&mut mpc, &boxed, k);
                k += 1;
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

criterion_group!(benches, p99, bench);
criterion_main!(benches);
