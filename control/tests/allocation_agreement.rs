//! The fast active-set allocator against the clarabel reference on ≥ 10,000 seeded random
//! instances, plus an independent KKT check of every fast solution.

// Dense linear algebra on fixed arrays is clearest with explicit indices.
#![allow(clippy::needless_range_loop)]

use control::allocation::active_set::ActiveRow;
use control::allocation::{
    ActiveSetAllocator, AllocationConfig, AllocationProblem, AllocationStatus, ClarabelAllocator,
    ForceAllocator, Softening, objective, wrench,
};
use geometry::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Generic,
    ZeroSoftening,
    Outside,
    Parallel,
    TinyR,
}

struct Instance {
    config: AllocationConfig,
    grasp: Vec<Vec3>,
    f_max: Vec<f64>,
    f_d: Vec3,
}

fn column(rng: &mut ChaCha8Rng) -> Vec3 {
    let phi: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    Vec3::new(phi.cos(), phi.sin(), rng.random_range(-0.3..0.3))
}

fn instance(rng: &mut ChaCha8Rng, kind: Kind) -> Instance {
    instance_of(rng, kind, 3..=12)
}

/// An instance of `kind` with a robot count drawn from `sizes` (at least 4 for tiny R).
fn instance_of(
    rng: &mut ChaCha8Rng,
    kind: Kind,
    sizes: std::ops::RangeInclusive<usize>,
) -> Instance {
    let n = match kind {
        Kind::TinyR => rng.random_range((*sizes.start()).max(4)..=*sizes.end()),
        _ => rng.random_range(sizes),
    };
    let mut grasp: Vec<Vec3> = (0..n).map(|_| column(rng)).collect();
    if kind == Kind::Parallel {
        // Exact copies and same-direction generators (scaled lever arm zero) make G's columns
        // parallel, so the optimum's active sets are degenerate.
        let copies = rng.random_range(1..n);
        for k in 0..copies {
            let src = rng.random_range(0..n);
            let dst = (src + 1 + k) % n;
            grasp[dst] = grasp[src];
        }
    }
    let f_max: Vec<f64> = (0..n)
        .map(|_| {
            if rng.random_bool(0.8) {
                5.0
            } else {
                rng.random_range(1.0..6.0)
            }
        })
        .collect();
    let f0: Vec<f64> = f_max.iter().map(|m| rng.random_range(0.0..*m)).collect();
    let inside = wrench(&grasp, &f0);
    let f_d = match kind {
        Kind::Outside => {
            let a: f64 = rng.random_range(-3.2..3.2);
            // Beyond what the team can push: 30–80 N is for up to 12 robots, a larger team
            // (up to 6 N each) needs the wrench grown with it.
            let team = (n as f64 / 4.0).max(3.0) / 3.0;
            let m = rng.random_range(30.0..80.0) * team;
            Vec3::new(
                m * a.cos(),
                m * a.sin(),
                rng.random_range(-10.0..10.0) * team,
            )
        }
        Kind::ZeroSoftening => inside,
        _ => {
            inside
                + Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-0.2..0.2),
                )
        }
    };
    let mut softening = Softening {
        along: rng.random_range(0.05..1.0),
        across: rng.random_range(0.02..0.5),
        torque: rng.random_range(0.01..0.2),
    };
    match kind {
        Kind::ZeroSoftening => {
            softening = Softening {
                along: 0.0,
                across: 0.0,
                torque: 0.0,
            }
        }
        _ => {
            // Partly degenerate softening in some instances.
            if rng.random_bool(0.1) {
                softening.along = 0.0;
            }
            if rng.random_bool(0.1) {
                softening.across = 0.0;
            }
            if rng.random_bool(0.1) {
                softening.torque = 0.0;
            }
        }
    }
    let config = AllocationConfig {
        q: [
            rng.random_range(0.5..2.0),
            rng.random_range(0.5..2.0),
            rng.random_range(10.0..200.0),
        ],
        r: if kind == Kind::TinyR {
            1e-6
        } else {
            10f64.powf(rng.random_range(-3.0..0.0))
        },
        f_set: rng.random_range(0.0..2.0),
        q_tilde: rng.random_range(0.0..0.2),
        softening,
        ..AllocationConfig::default()
    };
    Instance {
        config,
        grasp,
        f_max,
        f_d,
    }
}

/// KKT conditions of (4) checked from the problem data: primal feasibility, stationarity of
/// the directly computed gradient of (4a), multiplier signs and complementarity.
fn check_kkt(fast: &ActiveSetAllocator, inst: &Instance, f: &[f64]) {
    let qp = fast.last_qp();
    let n = f.len();
    assert!(qp.violation(f) <= 1e-9, "infeasible: {}", qp.violation(f));
    let c = &inst.config;
    let q = Vec3::new(c.q[0], c.q[1], c.q[2]);
    let e = wrench(&inst.grasp, f) - inst.f_d;
    let mut grad: Vec<f64> = (0..n)
        .map(|i| {
            2.0 * inst.grasp[i].dot(&q.component_mul(&e)) + 2.0 * c.r * (f[i] - c.f_set)
                - c.q_tilde * inst.grasp[i].dot(&inst.f_d)
        })
        .collect();
    for (row, lambda) in fast.active_set() {
        let (a, rhs) = match row {
            ActiveRow::Equality(k) => (&qp.eq[k], qp.eq_rhs[k]),
            ActiveRow::Inequality(k) => {
                assert!(lambda >= -1e-9, "negative multiplier {lambda}");
                (&qp.ineq[k], qp.ineq_rhs[k])
            }
        };
        let act: f64 = (0..n).map(|i| a[i] * f[i]).sum();
        assert!(
            (act - rhs).abs() <= 1e-8,
            "active row not tight: {}",
            act - rhs
        );
        for i in 0..n {
            grad[i] += lambda * a[i];
        }
    }
    let scale = 1.0 + inst.f_d.norm() * q.max();
    let g = grad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        g <= 1e-11 * scale,
        "stationarity residual {g} (scale {scale})"
    );
}

/// Spectral condition number of the Hessian.
fn condition(qp: &control::allocation::DenseQp) -> f64 {
    let n = qp.n;
    let h = nalgebra::DMatrix::from_fn(n, n, |i, j| qp.h[i][j]);
    let e = h.symmetric_eigenvalues();
    e.max() / e.min()
}

#[test]
fn active_set_agrees_with_clarabel() {
    agreement(20261213, 10_500, 3..=12, 10);
}

/// Teams beyond the paper's, up to the capacity: the same agreement and KKT checks.
#[test]
fn active_set_agrees_with_clarabel_on_large_teams() {
    // κ(H) grows with the team, so the conditioning floor is needed a little more often.
    agreement(20261224, 1_000, 17..=control::allocation::MAX_ROBOTS, 5);
}

/// `instances` random instances of every kind with robot counts from `sizes`: the fast solver's
/// status, forces and objective against Clarabel's, and its KKT conditions; at most
/// `max_relaxed` of them may differ by more than 1e-6 (within the conditioning floor).
fn agreement(
    seed: u64,
    instances: usize,
    sizes: std::ops::RangeInclusive<usize>,
    max_relaxed: usize,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kinds = [
        Kind::Generic,
        Kind::ZeroSoftening,
        Kind::Outside,
        Kind::Parallel,
        Kind::TinyR,
    ];
    let mut count = [0usize; 5];
    let mut infeasible = [0usize; 5];
    let (mut worst_f, mut worst_obj) = (0.0f64, 0.0f64);
    let mut relaxed = 0usize;
    for k in 0..instances {
        let kind = kinds[k % kinds.len()];
        let inst = instance_of(&mut rng, kind, sizes.clone());
        let problem = AllocationProblem {
            grasp: &inst.grasp,
            f_d: inst.f_d,
            f_max: &inst.f_max,
        };
        let n = inst.grasp.len();
        let mut fast = ActiveSetAllocator::new(inst.config.clone()).unwrap();
        let mut reference = ClarabelAllocator::new(inst.config.clone()).unwrap();
        let (mut f1, mut f2) = (vec![0.0; n], vec![0.0; n]);
        let s1 = fast.allocate(&problem, &mut f1).unwrap();
        let s2 = reference.allocate(&problem, &mut f2).unwrap();
        assert_eq!(s1, s2, "instance {k} ({kind:?}): status differs");
        check_kkt(&fast, &inst, &f1);
        let df = f1
            .iter()
            .zip(&f2)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let o1 = objective(&inst.config, &problem, &f1);
        let o2 = objective(&inst.config, &problem, &f2);
        let dobj = (o1 - o2).abs() / o1.abs().max(1.0);
        // Forward-error floor of any backward-stable solver: 100·ε·κ(H)·‖f‖. It exceeds 1e-6 only
        // for the tiny-R family (κ up to ~1e9), where (4a) is nearly flat along null(G).
        let floor = 100.0
            * f64::EPSILON
            * condition(fast.last_qp())
            * f1.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let tol = floor.max(1e-6);
        if df > 1e-6 {
            relaxed += 1;
        }
        assert!(
            df <= tol,
            "instance {k} ({kind:?}): |Δf| = {df:e} > {tol:e}\n{f1:?}\n{f2:?}"
        );
        assert!(dobj <= 1e-6, "instance {k} ({kind:?}): Δobj = {dobj:e}");
        worst_f = worst_f.max(df);
        worst_obj = worst_obj.max(dobj);
        let i = kinds.iter().position(|x| *x == kind).unwrap();
        count[i] += 1;
        if s1 == AllocationStatus::Infeasible {
            infeasible[i] += 1;
        }
    }
    eprintln!(
        "per kind {count:?}, infeasible {infeasible:?}, worst |Δf| {worst_f:e}, worst Δobj \
         {worst_obj:e}, beyond 1e-6 (within the conditioning floor) in {relaxed}"
    );
    assert!(
        relaxed <= max_relaxed,
        "conditioning floor needed too often: {relaxed}"
    );
    // Every "outside" instance takes the box-only fallback.
    assert_eq!(infeasible[2], count[2]);
    // The feasible families are mostly feasible (the test would be vacuous otherwise).
    assert!(infeasible[1] == 0 && infeasible[0] < count[0] / 2);
}

#[test]
fn warm_start_sequence_matches_cold_solves() {
    // A slowly moving f_d with a fixed G, as in the 100 Hz loop.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let grasp: Vec<Vec3> = (0..6).map(|_| column(&mut rng)).collect();
    let f_max = vec![5.0; 6];
    let config = AllocationConfig::default();
    let mut warm = ActiveSetAllocator::new(config.clone()).unwrap();
    let mut reference = ClarabelAllocator::new(config).unwrap();
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let f_d = Vec3::new(4.0 * t.cos(), 4.0 * (0.7 * t).sin(), 0.3 * (1.3 * t).sin());
        let p = AllocationProblem {
            grasp: &grasp,
            f_d,
            f_max: &f_max,
        };
        let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
        let sa = warm.allocate(&p, &mut a).unwrap();
        let sb = reference.allocate(&p, &mut b).unwrap();
        assert_eq!(sa, sb, "step {k}");
        for i in 0..6 {
            assert!((a[i] - b[i]).abs() <= 1e-6, "step {k}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn warm_start_saves_iterations() {
    // Same slowly varying sequence solved by one warm solver and by fresh (cold) solvers.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let grasp: Vec<Vec3> = (0..8).map(|_| column(&mut rng)).collect();
    let f_max = vec![5.0; 8];
    let config = AllocationConfig::default();
    let mut warm = ActiveSetAllocator::new(config.clone()).unwrap();
    let (mut it_warm, mut it_cold) = (0usize, 0usize);
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let f0: Vec<f64> = (0..8)
            .map(|i| 2.5 + 2.4 * (t * (0.3 + 0.1 * i as f64)).sin())
            .collect();
        let f_d = wrench(&grasp, &f0);
        let p = AllocationProblem {
            grasp: &grasp,
            f_d,
            f_max: &f_max,
        };
        let mut a = [0.0; 8];
        let mut b = [0.0; 8];
        warm.allocate(&p, &mut a).unwrap();
        it_warm += warm.iterations();
        let mut cold = ActiveSetAllocator::new(config.clone()).unwrap();
        cold.allocate(&p, &mut b).unwrap();
        it_cold += cold.iterations();
        for i in 0..8 {
            assert!((a[i] - b[i]).abs() < 1e-9);
        }
    }
    eprintln!(
        "iterations per solve: warm {:.2}, cold {:.2}",
        it_warm as f64 / 2000.0,
        it_cold as f64 / 2000.0
    );
    assert!(it_warm <= it_cold);
}

#[test]
fn near_degenerate_instances() {
    // Tiny positive softening (rows nearly an equality pair), up to 16 robots, some bounds zero,
    // f_d exactly on a vertex wrench G f0 with f0 at the box corners.
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let (mut compared, mut worst, mut reference_worse) = (0usize, 0.0f64, 0usize);
    for k in 0..2000 {
        let n = rng.random_range(3..=16);
        let grasp: Vec<Vec3> = (0..n).map(|_| column(&mut rng)).collect();
        let f_max: Vec<f64> = (0..n)
            .map(|_| if rng.random_bool(0.1) { 0.0 } else { 5.0 })
            .collect();
        let f0: Vec<f64> = f_max
            .iter()
            .map(|m| if rng.random_bool(0.5) { *m } else { 0.0 })
            .collect();
        let f_d = wrench(&grasp, &f0);
        let eps = 10f64.powf(rng.random_range(-9.0..-4.0));
        let config = AllocationConfig {
            softening: Softening {
                along: eps,
                across: eps * rng.random_range(0.1..1.0),
                torque: eps,
            },
            ..AllocationConfig::default()
        };
        let inst = Instance {
            config: config.clone(),
            grasp,
            f_max,
            f_d,
        };
        let p = AllocationProblem {
            grasp: &inst.grasp,
            f_d: inst.f_d,
            f_max: &inst.f_max,
        };
        let mut fast = ActiveSetAllocator::new(config.clone()).unwrap();
        let mut reference = ClarabelAllocator::new(config).unwrap();
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        let sa = fast.allocate(&p, &mut a).unwrap();
        check_kkt(&fast, &inst, &a);
        let sb = reference.allocate(&p, &mut b).unwrap();
        assert_eq!(
            sa,
            AllocationStatus::Optimal,
            "instance {k}: f_d = G f0 is feasible"
        );
        // The interior point may call a nearly-flat feasible set infeasible; only compare when
        // it agrees that the problem is feasible.
        if sb == AllocationStatus::Optimal {
            let df = a
                .iter()
                .zip(&b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            compared += 1;
            worst = worst.max(df);
            if df > 1e-6 {
                // Degenerate vertices defeat the reference's polishing; the fast answer has
                // passed the KKT check, so it must then be at least as good in (4a) while the
                // reference is at most slightly infeasible.
                let oa = objective(&inst.config, &p, &a);
                let ob = objective(&inst.config, &p, &b);
                let viol_b = fast.last_qp().violation(&b);
                eprintln!(
                    "instance {k}: |Δf| {df:e}, obj fast − ref {:e}, ref violation {viol_b:e}",
                    oa - ob
                );
                assert!(
                    oa <= ob + 1e-9 * (1.0 + ob.abs()) || viol_b > 1e-9,
                    "instance {k}"
                );
                reference_worse += 1;
            }
        }
    }
    eprintln!(
        "near-degenerate: compared {compared} of 2000, worst |Δf| {worst:e}, \
         {reference_worse} beyond 1e-6 where the reference is the worse point"
    );
    assert!(compared >= 1000);
    assert!(reference_worse <= 10);
}

/// The control tick re-scales the setpoint of a warm allocator (`set_f_set`, keeping its factor
/// cache and warm start): it must give what a fresh allocator with that setpoint gives, and what
/// the reference solver gives.
#[test]
fn a_rescaled_setpoint_agrees_with_a_fresh_allocator_and_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(20261224);
    let mut warm = ActiveSetAllocator::new(AllocationConfig::default()).unwrap();
    let mut compared = 0;
    for _ in 0..2_000 {
        let inst = instance(&mut rng, Kind::Generic);
        let scaled = AllocationConfig {
            f_set: inst.config.f_set * rng.random_range(0.02..1.0),
            ..inst.config.clone()
        };
        warm.set_config(inst.config.clone()).unwrap();
        let problem = AllocationProblem {
            grasp: &inst.grasp,
            f_d: inst.f_d,
            f_max: &inst.f_max,
        };
        let n = inst.grasp.len();
        let mut before = vec![0.0; n];
        let _ = warm.allocate(&problem, &mut before);
        warm.set_f_set(scaled.f_set).unwrap();
        let mut f_warm = vec![0.0; n];
        let mut f_fresh = vec![0.0; n];
        let mut f_ref = vec![0.0; n];
        let s_warm = warm.allocate(&problem, &mut f_warm);
        let s_fresh = ActiveSetAllocator::new(scaled.clone())
            .unwrap()
            .allocate(&problem, &mut f_fresh);
        let s_ref = ClarabelAllocator::new(scaled.clone())
            .unwrap()
            .allocate(&problem, &mut f_ref);
        match (s_warm, s_fresh, s_ref) {
            (
                Ok(AllocationStatus::Optimal),
                Ok(AllocationStatus::Optimal),
                Ok(AllocationStatus::Optimal),
            ) => {
                compared += 1;
                for i in 0..n {
                    assert!(
                        (f_warm[i] - f_fresh[i]).abs() <= 1e-9,
                        "warm {f_warm:?} fresh {f_fresh:?}"
                    );
                }
                let best = objective(&scaled, &problem, &f_ref);
                let gap = objective(&scaled, &problem, &f_warm) - best;
                assert!(gap <= 1e-6 * (1.0 + best.abs()), "gap {gap}");
            }
            (a, b, _) => assert_eq!(
                a.map_err(|e| e.to_string()),
                b.map_err(|e| e.to_string()),
                "the warm and the fresh solver disagree on the status"
            ),
        }
    }
    assert!(
        compared > 1_000,
        "only {compared} optimal instances compared"
    );
}
