//! The whole 100 Hz tick of `RobotController` (estimation + safety + mode machine + allocation
//! QP + hybrid controller) allocates nothing in steady-state Push (docs/architecture.md §5,
//! docs/control.md). Counted by a global allocator that is armed per thread and only around
//! `tick`: the fake world's scripting (queue pushes into the mock) is test scaffolding, not the
//! loop.

#[path = "support/robot_world.rs"]
mod world;

use control::approach::ApproachTask;
use control::robot::{Mode, RobotConfig};
use geometry::Vec3;
use world::{Formation, World};

testalloc::install!();

#[test]
fn counting_allocator_sees_allocations() {
    let (_, n) = testalloc::count(|| std::hint::black_box(vec![1u8; 100]));
    assert!(n >= 1);
}

#[test]
fn steady_state_push_ticks_do_not_allocate() {
    let cfg = RobotConfig::default();
    let standoff = cfg.modes.standoff;
    let probe = World::new(geometry::Pose2::identity());
    let five = Formation::five(&probe);
    // Start at the pre-contact pose: Idle → Navigate → Approach → Contact → Push in ~3 s.
    let mut world = World::new(five.pre_contact_w(&world::OBJECT_START, standoff));
    let mut ctrl = world.controller(cfg);
    world.mock.motors.set_recording(false);
    ctrl.assign(five.assignment(1));
    let f_d = Vec3::new(2.0, 0.2, 0.05);
    world.wrench = Some(f_d);
    ctrl.set_wrench(f_d, world.now());
    ctrl.set_team_ready(true);
    for _ in 0..600 {
        world.step(&mut ctrl);
    }
    assert_eq!(ctrl.mode(), Mode::Push);

    let n_ticks = 2000;
    let mut total = 0;
    let mut worst = (0, 0);
    for k in 0..n_ticks {
        world.advance(&mut ctrl);
        // The logic's load estimate moves: the allocator's force settings are re-scaled
        // inside the tick.
        if k % 10 == 0 {
            ctrl.set_object_friction(0.7 + 0.7 * (k as f64 / n_ticks as f64));
        }
        let (report, n) = testalloc::count(|| ctrl.tick(&mut world.hal));
        assert_eq!(report.transition, None, "steady state");
        total += n;
        if n > worst.1 {
            worst = (k, n);
        }
    }
    assert_eq!(ctrl.mode(), Mode::Push);
    assert!(ctrl.status().f_des > 0.5);
    assert_eq!(
        total, 0,
        "{total} allocations in {n_ticks} Push ticks (worst tick {} with {})",
        worst.0, worst.1
    );
}

/// Navigate driven by the approach MPC: the tick (snapshot out, command in, MPC switch) allocates
/// nothing; the task, which may allocate, runs outside the counted region every 10th tick.
#[test]
fn navigate_ticks_driven_by_the_mpc_do_not_allocate() {
    let cfg = RobotConfig::default();
    let mut world = World::new(geometry::Pose2::new(0.6, 0.9, 0.3));
    let five = Formation::five(&world);
    let mut ctrl = world.controller(cfg.clone());
    let mut task = ApproachTask::new(&cfg.approach, ctrl.approach_link()).unwrap();
    world.mock.motors.set_recording(false);
    ctrl.assign(five.assignment(1));
    let mut total = 0;
    let mut counted = 0;
    for k in 0..400u64 {
        world.advance(&mut ctrl);
        let (_, n) = testalloc::count(|| ctrl.tick(&mut world.hal));
        if ctrl.mode() == Mode::Navigate && ctrl.status().mpc.driving {
            total += n;
            counted += 1;
        }
        if k.is_multiple_of(10) {
            task.run(world.now());
        }
    }
    assert!(counted > 200, "only {counted} ticks driven by the MPC");
    assert_eq!(
        total, 0,
        "{total} allocations in {counted} MPC-driven ticks"
    );
}
