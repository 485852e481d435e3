//! Zero heap allocations per call in steady state, counted by a global allocator. Counting is
//! per thread (a thread-local switch), so tests running in parallel do not disturb each other.

use control::allocation::{
    ActiveSetAllocator, AllocationConfig, AllocationProblem, ForceAllocator,
};
use geometry::Vec3;

testalloc::install!();

fn grasp5() -> [Vec3; 5] {
    [
        Vec3::new(1.0, 0.0, 0.05),
        Vec3::new(1.0, 0.0, -0.06),
        Vec3::new(0.0, 1.0, 0.1),
        Vec3::new(0.0, -1.0, 0.08),
        Vec3::new(-1.0, 0.0, 0.0),
    ]
}

#[test]
fn counting_allocator_sees_allocations() {
    let ((), n) = testalloc::count(|| {
        let v = vec![1u8; 100];
        std::hint::black_box(v);
    });
    assert!(n >= 1);
}

#[test]
fn active_set_allocate_does_not_allocate() {
    let grasp = grasp5();
    let f_max = [5.0; 5];
    let mut solver = ActiveSetAllocator::new(AllocationConfig::default()).unwrap();
    let mut out = [0.0; 5];
    let problem = |k: usize| AllocationProblem {
        grasp: &grasp,
        f_d: Vec3::new(
            3.0 * (k as f64 * 0.01).cos(),
            2.0 * (k as f64 * 0.013).sin(),
            0.2 * (k as f64 * 0.02).sin(),
        ),
        f_max: &f_max,
    };
    // Warm-up call (nothing is allocated lazily, but steady state is what is specified).
    solver.allocate(&problem(0), &mut out).unwrap();
    let ((), n) = testalloc::count(|| {
        for k in 1..2000 {
            // Includes infeasible instances (large f_d) for the box-only fallback path.
            let mut p = problem(k);
            if k % 7 == 0 {
                p.f_d *= 20.0;
            }
            std::hint::black_box(solver.allocate(&p, &mut out).unwrap());
        }
    });
    assert_eq!(n, 0, "allocate made {n} heap allocations");
}

#[test]
fn hybrid_step_and_kinematics_do_not_allocate() {
    use control::hybrid::{HybridConfig, HybridController, HybridInput};
    use control::kinematics::MecanumConfig;
    use geometry::{Pose2, Vec2};
    let mut c = HybridController::new(HybridConfig::default(), MecanumConfig::default()).unwrap();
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
    c.step(&inp).unwrap();
    let ((), n) = testalloc::count(|| {
        for k in 0..2000 {
            inp.f_meas = 1.0 + (k as f64 * 0.01).sin();
            let out = c.step(&inp).unwrap();
            std::hint::black_box(c.mecanum().forward(&out.wheel_speeds));
        }
    });
    assert_eq!(n, 0, "hybrid step made {n} heap allocations");
}
