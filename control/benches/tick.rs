//! One whole 100 Hz tick of `RobotController` in steady-state Push for a formation of N = 5
//! (and, for the cost against the team's size, N = 16, 32, 64 spread along the outline):
//! HAL reads (mock), tracking filter, load-cell tare/filter and contact detection, safety
//! monitor, mode machine, allocation QP (warm-started active set) and hybrid controller, wheel
//! command. Only `tick` is timed; the fake world that closes the loop (tests/support) runs
//! between timed calls. Targets (docs/control.md, docs/performance.md): median ≤ 10 µs at N = 5,
//! ≤ 50 µs at N = 64. `approach_snapshot_full` is what a tick with an approach task adds: the
//! snapshot built and written through the link's sequence lock, filled to capacity (every path
//! point, teammate and outline vertex).

#[path = "../tests/support/robot_world.rs"]
mod world;

use control::allocation::MAX_ROBOTS;
use control::approach::{ApproachSnapshot, MAX_APPROACH_POINTS, Obstacle, approach_link};
use control::capacity::MAX_OBJECT_VERTICES;
use control::robot::{Mode, RobotConfig};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use geometry::{Pose2, Vec2, Vec3};
use std::time::{Duration, Instant};
use world::{Formation, World};

fn bench(c: &mut Criterion) {
    snapshot_full(c);
    let shape = World::new(Pose2::identity());
    tick_in_push(c, "robot_tick_push_n5", Formation::five(&shape), false);
    for n in [16, 32, 64] {
        let formation = || Formation::around(&shape, n);
        tick_in_push(c, &format!("robot_tick_push_n{n}"), formation(), false);
        // The tick that solves the allocation: a new wrench every tick (at 100 Hz the logic's
        // 10 Hz wrench makes one tick in ten this one; the others reuse its answer).
        tick_in_push(
            c,
            &format!("robot_tick_push_n{n}_new_wrench"),
            formation(),
            true,
        );
    }
}

/// Ticks in steady Push; with `every_tick` the wrench changes before each timed tick.
fn tick_in_push(c: &mut Criterion, name: &str, formation: Formation, every_tick: bool) {
    let cfg = RobotConfig::default();
    let mut world = World::new(formation.pre_contact_w(&world::OBJECT_START, cfg.modes.standoff));
    let mut ctrl = world.controller(cfg);
    world.mock.motors.set_recording(false);
    ctrl.assign(formation.assignment(1));
    let f_d = Vec3::new(2.0, 0.2, 0.05);
    world.wrench = Some(f_d);
    ctrl.set_wrench(f_d, world.now());
    ctrl.set_team_ready(true);
    for _ in 0..600 {
        world.step(&mut ctrl);
    }
    assert_eq!(ctrl.mode(), Mode::Push, "the bench measures Push");

    let mut k = 0u64;
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                // The 10 Hz logic's wrench drifts a little, so the QP is not the same instance
                // every time (the world sends it every 10th tick).
                k += 1;
                let s = (k as f64 * 0.01).sin();
                world.wrench = Some(Vec3::new(2.0 + 0.3 * s, 0.2 - 0.1 * s, 0.05 + 0.02 * s));
                world.advance(&mut ctrl);
                if every_tick {
                    ctrl.set_wrench(world.wrench.unwrap_or(f_d), world.now());
                }
                let t0 = Instant::now();
                black_box(ctrl.tick(black_box(&mut world.hal)));
                total += t0.elapsed();
            }
            total
        })
    });
    assert_eq!(ctrl.mode(), Mode::Push, "still pushing after the bench");
}

/// The approach task's snapshot at capacity, built from empty and published, as
/// `RobotController`'s act step does every tick it has an approach task.
fn snapshot_full(c: &mut Criterion) {
    let (controller_end, _task_end) = approach_link();
    let mut k = 0u64;
    c.bench_function("approach_snapshot_full", |b| {
        b.iter(|| {
            k += 1;
            let x = k as f64 * 1e-6;
            let mut s = ApproachSnapshot::EMPTY;
            s.stamp = hal::Time::from_secs_f64(x);
            s.generation = k;
            s.wanted = true;
            for (i, p) in s.points.iter_mut().enumerate() {
                *p = Vec2::new(x + i as f64, 0.5);
            }
            s.n_points = MAX_APPROACH_POINTS;
            for (i, t) in s.times.iter_mut().enumerate() {
                *t = x + i as f64;
            }
            s.plan_clock = Some(x);
            for (i, o) in s.obstacles.iter_mut().enumerate() {
                *o = Obstacle {
                    position_w: Vec2::new(i as f64, x),
                    keep_out: 0.3,
                };
            }
            s.n_obstacles = MAX_ROBOTS;
            for (i, v) in s.outline.iter_mut().enumerate() {
                *v = Vec2::new(x, i as f64);
            }
            s.n_outline = MAX_OBJECT_VERTICES;
            controller_end.publish(black_box(&s));
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
