//! Edge cases of the allocation QP: degenerate grasp maps, redundant equality rows, input
//! errors, and the dense QP's value against the paper's objective written out directly.

use control::allocation::{
    ActiveSetAllocator, AllocationConfig, AllocationError, AllocationProblem, AllocationStatus,
    ClarabelAllocator, DenseQp, ForceAllocator, Softening, objective, wrench,
};
use geometry::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn strict() -> AllocationConfig {
    AllocationConfig {
        softening: Softening {
            along: 0.0,
            across: 0.0,
            torque: 0.0,
        },
        ..AllocationConfig::default()
    }
}

fn both(config: &AllocationConfig, p: &AllocationProblem<'_>) -> (AllocationStatus, Vec<f64>) {
    let n = p.grasp.len();
    let mut fast = ActiveSetAllocator::new(config.clone()).unwrap();
    let mut reference = ClarabelAllocator::new(config.clone()).unwrap();
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    let sa = fast.allocate(p, &mut a).unwrap();
    let sb = reference.allocate(p, &mut b).unwrap();
    assert_eq!(sa, sb);
    for i in 0..n {
        assert!((a[i] - b[i]).abs() <= 1e-6, "{a:?} vs {b:?}");
    }
    (sa, a)
}

#[test]
fn dense_qp_value_equals_objective() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut qp = DenseQp::default();
    for _ in 0..500 {
        let n = rng.random_range(1..=16);
        let grasp: Vec<Vec3> = (0..n)
            .map(|_| {
                Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-0.3..0.3),
                )
            })
            .collect();
        let f_max = vec![5.0; n];
        let config = AllocationConfig {
            q: [
                rng.random_range(0.0..3.0),
                rng.random_range(0.0..3.0),
                rng.random_range(0.0..300.0),
            ],
            r: rng.random_range(1e-6..1.0),
            f_set: rng.random_range(0.0..3.0),
            q_tilde: rng.random_range(0.0..0.5),
            ..AllocationConfig::default()
        };
        let p = AllocationProblem {
            grasp: &grasp,
            f_d: Vec3::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-1.0..1.0),
            ),
            f_max: &f_max,
        };
        qp.build(&config, &p, true).unwrap();
        let f: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..6.0)).collect();
        let a = qp.value(&f);
        let b = objective(&config, &p, &f);
        assert!((a - b).abs() <= 1e-10 * (1.0 + b.abs()), "{a} vs {b}");
    }
}

#[test]
fn redundant_equalities_consistent_and_inconsistent() {
    // All robots push along +x through the same lever arm: the f_x and τ rows are parallel
    // (redundant), the f_y row is identically zero.
    let l = 0.1;
    let grasp = [Vec3::new(1.0, 0.0, l); 4];
    let f_max = [5.0; 4];
    let consistent = AllocationProblem {
        grasp: &grasp,
        f_d: Vec3::new(6.0, 0.0, 6.0 * l),
        f_max: &f_max,
    };
    let (s, f) = both(&strict(), &consistent);
    assert_eq!(s, AllocationStatus::Optimal);
    assert!((wrench(&grasp, &f) - consistent.f_d).norm() < 1e-9);
    let inconsistent = AllocationProblem {
        f_d: Vec3::new(6.0, 0.0, 0.0),
        ..consistent
    };
    assert_eq!(
        both(&strict(), &inconsistent).0,
        AllocationStatus::Infeasible
    );
    let no_y = AllocationProblem {
        f_d: Vec3::new(6.0, 1.0, 6.0 * l),
        ..consistent
    };
    assert_eq!(both(&strict(), &no_y).0, AllocationStatus::Infeasible);
}

#[test]
fn coplanar_generators_with_softening() {
    // Rank-2 G (no lever arms): any τ_des beyond Δτ is infeasible, within it is fine.
    let grasp = [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(0.0, -1.0, 0.0),
    ];
    let f_max = [5.0; 4];
    let config = AllocationConfig::default();
    let ok = AllocationProblem {
        grasp: &grasp,
        f_d: Vec3::new(2.0, 1.0, 0.9 * config.softening.torque),
        f_max: &f_max,
    };
    assert_eq!(both(&config, &ok).0, AllocationStatus::Optimal);
    let bad = AllocationProblem {
        f_d: Vec3::new(2.0, 1.0, 0.5),
        ..ok
    };
    assert_eq!(both(&config, &bad).0, AllocationStatus::Infeasible);
}

#[test]
fn zero_desired_wrench_and_zero_bounds() {
    let grasp = [
        Vec3::new(1.0, 0.0, 0.1),
        Vec3::new(-1.0, 0.0, 0.1),
        Vec3::new(0.0, 1.0, -0.1),
    ];
    let p = AllocationProblem {
        grasp: &grasp,
        f_d: Vec3::zeros(),
        f_max: &[5.0, 5.0, 5.0],
    };
    both(&AllocationConfig::default(), &p);
    let zero = AllocationProblem {
        f_max: &[0.0, 0.0, 0.0],
        ..p
    };
    let (_, f) = both(&AllocationConfig::default(), &zero);
    assert!(f.iter().all(|v| v.abs() < 1e-9));
}

#[test]
fn input_errors_are_typed() {
    let mut s = ActiveSetAllocator::new(AllocationConfig::default()).unwrap();
    let g = [Vec3::new(1.0, 0.0, 0.0); 3];
    let mut out = [0.0; 3];
    let p = |grasp: &'static [Vec3], f_max: &'static [f64]| AllocationProblem {
        grasp,
        f_d: Vec3::new(1.0, 0.0, 0.0),
        f_max,
    };
    assert_eq!(
        s.allocate(&p(&[], &[]), &mut []),
        Err(AllocationError::NoRobots)
    );
    let over = control::allocation::MAX_ROBOTS + 1;
    let many: &'static [Vec3] = Box::leak(vec![Vec3::new(1.0, 0.0, 0.0); over].into_boxed_slice());
    let many_max: &'static [f64] = Box::leak(vec![5.0; over].into_boxed_slice());
    let mut out_over = vec![0.0; over];
    assert!(matches!(
        s.allocate(&p(many, many_max), &mut out_over),
        Err(AllocationError::TooManyRobots { n, .. }) if n == over
    ));
    let problem = AllocationProblem {
        grasp: &g,
        f_d: Vec3::new(1.0, 0.0, 0.0),
        f_max: &[5.0, 5.0],
    };
    assert!(matches!(
        s.allocate(&problem, &mut out),
        Err(AllocationError::BoundsLength { .. })
    ));
    let problem = AllocationProblem {
        f_max: &[5.0, -1.0, 5.0],
        ..problem
    };
    assert!(matches!(
        s.allocate(&problem, &mut out),
        Err(AllocationError::InvalidBound { index: 1, .. })
    ));
    let problem = AllocationProblem {
        f_max: &[5.0; 3],
        f_d: Vec3::new(f64::NAN, 0.0, 0.0),
        ..problem
    };
    assert_eq!(
        s.allocate(&problem, &mut out),
        Err(AllocationError::NonFiniteWrench)
    );
    let problem = AllocationProblem {
        f_d: Vec3::zeros(),
        ..problem
    };
    assert!(matches!(
        s.allocate(&problem, &mut [0.0; 2]),
        Err(AllocationError::OutputLength { .. })
    ));
    let bad = AllocationConfig {
        r: 0.0,
        ..AllocationConfig::default()
    };
    assert!(matches!(
        ActiveSetAllocator::new(bad.clone()),
        Err(AllocationError::Config(_))
    ));
    assert!(matches!(
        ClarabelAllocator::new(bad),
        Err(AllocationError::Config(_))
    ));
}
