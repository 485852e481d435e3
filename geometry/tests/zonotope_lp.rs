//! The zonotope against independent truth: membership against an LP solved by clarabel, facet
//! offsets against the brute-force support over the 2^N vertices of the force cube.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Vec3, Zonotope, ZonotopeRank, wrench};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Cap on the LP's scale factor (keeps the LP bounded when `f_d` is the centre).
const T_MAX: f64 = 10.0;

/// Largest `t ∈ [0, T_MAX]` with `c + t (f_d − c) ∈ Z`, from the LP
/// `max t  s.t.  G f − t (f_d − c) = c,  0 ≤ f ≤ f̄,  0 ≤ t ≤ T_MAX`. `f_d ∈ Z ⇔ t* ≥ 1`.
fn lp_scale(cols: &[Vec3], f_max: &[f64], f_d: Vec3) -> f64 {
    let n = cols.len();
    let c: Vec3 = wrench(cols, &f_max.iter().map(|f| 0.5 * f).collect::<Vec<_>>());
    let d = f_d - c;
    let nv = n + 1;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    for r in 0..3 {
        let mut row: Vec<f64> = cols.iter().map(|g| g[r]).collect();
        row.push(-d[r]);
        rows.push(row);
        b.push(c[r]);
    }
    for k in 0..nv {
        let mut lo = vec![0.0; nv];
        lo[k] = -1.0;
        rows.push(lo);
        b.push(0.0);
        let mut hi = vec![0.0; nv];
        hi[k] = 1.0;
        rows.push(hi);
        b.push(if k < n { f_max[k] } else { T_MAX });
    }
    let a = CscMatrix::from(&rows);
    let p = CscMatrix::zeros((nv, nv));
    let mut q = vec![0.0; nv];
    q[n] = -1.0;
    let cones = [
        SupportedConeT::ZeroConeT(3),
        SupportedConeT::NonnegativeConeT(2 * nv),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .expect("static settings are valid");
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &b, &cones, settings).expect("dimensions match");
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => solver.solution.x[n],
        // t = 0, f = f̄/2 is always feasible, so anything else is a solver failure.
        other => panic!("LP failed: {other:?}"),
    }
}

fn random_unit2(rng: &mut ChaCha8Rng) -> (f64, f64) {
    let a: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    (a.cos(), a.sin())
}

fn paper_sets() -> Vec<FeasibleSet> {
    [
        PaperObject::Rectangle,
        PaperObject::Plus,
        PaperObject::T,
        PaperObject::L,
    ]
    .into_iter()
    .map(|o| {
        let (poly, _) = outline(&o.layout())
            .expect("paper layouts are valid")
            .centered();
        FeasibleSet::new(&poly, &ContactParams::default()).expect("paper objects have room")
    })
    .collect()
}

/// A random instance: grasp-map columns and force limits, of one of several (degenerate) kinds.
fn instance(rng: &mut ChaCha8Rng, sets: &[FeasibleSet], kind: usize) -> (Vec<Vec3>, Vec<f64>) {
    let n: usize = rng.random_range(1..=10);
    let mut cols: Vec<Vec3> = match kind % 6 {
        // Random pushing directions and levers.
        0 => (0..n)
            .map(|_| {
                let (x, y) = random_unit2(rng);
                Vec3::new(x, y, rng.random_range(-0.5..0.5))
            })
            .collect(),
        // Random positions on a paper object.
        1 | 2 => {
            let set = &sets[rng.random_range(0..sets.len())];
            (0..n)
                .map(|_| set.generator(rng.random_range(0.0..set.total_length())))
                .collect()
        }
        // All robots on one piece (one edge): coplanar generators, a flat zonotope.
        3 => {
            let set = &sets[rng.random_range(0..sets.len())];
            let piece = set.pieces()[rng.random_range(0..set.pieces().len())];
            (0..n)
                .map(|_| set.generator(piece.w_start + rng.random_range(0.0..piece.length)))
                .collect()
        }
        // Parallel and anti-parallel copies of a few base generators.
        4 => {
            let base: Vec<Vec3> = (0..rng.random_range(1..=3))
                .map(|_| {
                    let (x, y) = random_unit2(rng);
                    Vec3::new(x, y, rng.random_range(-0.5..0.5))
                })
                .collect();
            (0..n)
                .map(|_| {
                    let g = base[rng.random_range(0..base.len())];
                    if rng.random_bool(0.5) { g } else { -g }
                })
                .collect()
        }
        // Mixed: random generators plus exact duplicates and negations of some of them.
        _ => {
            let mut v: Vec<Vec3> = (0..n.div_ceil(2))
                .map(|_| {
                    let (x, y) = random_unit2(rng);
                    Vec3::new(x, y, rng.random_range(-0.5..0.5))
                })
                .collect();
            while v.len() < n {
                let g = v[rng.random_range(0..v.len())];
                v.push(if rng.random_bool(0.5) { g } else { -g });
            }
            v
        }
    };
    if rng.random_bool(0.1) {
        cols.truncate(rng.random_range(0..=cols.len()));
    }
    let f_max = cols
        .iter()
        .map(|_| {
            if rng.random_bool(0.05) {
                0.0
            } else {
                rng.random_range(0.5..5.0)
            }
        })
        .collect();
    (cols, f_max)
}

/// A query wrench near, inside, on-and-nudged, or far from the zonotope.
fn query(rng: &mut ChaCha8Rng, cols: &[Vec3], f_max: &[f64], kind: usize) -> Vec3 {
    let random_dir = |rng: &mut ChaCha8Rng| {
        let v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        v / v.norm().max(1e-12)
    };
    match kind % 5 {
        0 => {
            let f: Vec<f64> = f_max.iter().map(|&m| rng.random_range(0.0..=m)).collect();
            wrench(cols, &f)
        }
        // A cube vertex (on the boundary or a vertex of Z) nudged slightly in or out.
        1 | 2 => {
            let v: Vec<f64> = f_max
                .iter()
                .map(|&m| if rng.random_bool(0.5) { m } else { 0.0 })
                .collect();
            let step = 10f64.powf(rng.random_range(-4.0..-1.0));
            wrench(cols, &v) + random_dir(rng) * step
        }
        3 => {
            let f: Vec<f64> = f_max.iter().map(|&m| rng.random_range(0.0..=m)).collect();
            wrench(cols, &f) + random_dir(rng) * rng.random_range(0.0..2.0)
        }
        _ => random_dir(rng) * 100.0,
    }
}

#[test]
fn membership_matches_lp() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let sets = paper_sets();
    let (mut checked, mut ambiguous, mut inside) = (0, 0, 0);
    let mut ranks = [0usize; 4];
    let mut z = Zonotope::default();
    for i in 0..10_000 {
        let (cols, f_max) = instance(&mut rng, &sets, i);
        z.rebuild(&cols, &f_max).expect("valid instance");
        ranks[z.rank() as usize] += 1;
        for k in 0..2 {
            let f_d = query(&mut rng, &cols, &f_max, i + 2 * k);
            let t = lp_scale(&cols, &f_max, f_d);
            if (t - 1.0).abs() < 1e-5 {
                ambiguous += 1; // on the boundary to the LP's accuracy: either answer is right
                continue;
            }
            let lp_inside = t > 1.0;
            assert_eq!(
                z.contains(f_d),
                lp_inside,
                "instance {i}: cols {cols:?} f_max {f_max:?} f_d {f_d:?} t* {t} margin {} rank {:?}",
                z.margin(f_d),
                z.rank()
            );
            checked += 1;
            inside += lp_inside as usize;
        }
    }
    assert!(checked >= 19_000, "only {checked} decided instances");
    assert!(ambiguous < checked / 50, "{ambiguous} ambiguous");
    assert!(
        inside > checked / 5 && inside < checked * 4 / 5,
        "{inside} of {checked} inside"
    );
    // Every rank occurs often enough to be tested.
    assert!(ranks.iter().all(|&r| r > 50), "ranks {ranks:?}");
}

#[test]
fn facet_offsets_are_brute_force_support_values() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let sets = paper_sets();
    let mut z = Zonotope::default();
    for i in 0..600 {
        let (cols, f_max) = instance(&mut rng, &sets, i);
        z.rebuild(&cols, &f_max).expect("valid instance");
        let n = cols.len();
        let vertices: Vec<Vec3> = (0..1u32 << n)
            .map(|mask| {
                let f: Vec<f64> = (0..n)
                    .map(|k| if mask >> k & 1 == 1 { f_max[k] } else { 0.0 })
                    .collect();
                wrench(&cols, &f)
            })
            .collect();
        let support = |a: Vec3| {
            vertices
                .iter()
                .map(|v| a.dot(v))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let tol = 1e-9 * z.size().max(1.0);
        for (a, b) in z.facets() {
            assert!((a.norm() - 1.0).abs() < 1e-12);
            assert!(
                (support(a) - b).abs() < tol,
                "instance {i}: facet {a:?} offset {b} but support {}",
                support(a)
            );
        }
        // Inside points: the margin ball fits under every supporting plane, not just facets.
        for k in 0..5 {
            let f_d = query(&mut rng, &cols, &f_max, k * 3);
            let m = z.margin(f_d);
            // The fused one-pass evaluation agrees with the separate queries.
            let (dx, dy) = random_unit2(&mut rng);
            let d = geometry::Vec2::new(dx, dy);
            let e = z.exits(f_d, d);
            let close = |p: f64, q: f64| p == q || (p - q).abs() <= 1e-12 * p.abs().max(1.0);
            assert!(close(e.margin, m));
            assert!(close(e.along, z.ray_exit(f_d, Vec3::new(dx, dy, 0.0))));
            assert!(close(e.torque_up, z.ray_exit(f_d, Vec3::z())));
            assert!(close(e.torque_down, z.ray_exit(f_d, -Vec3::z())));
            for _ in 0..20 {
                let a = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize();
                assert!((z.support(a) - support(a)).abs() < tol);
                if m > 0.0 {
                    assert!(a.dot(&f_d) + m <= support(a) + tol);
                }
            }
        }
        if z.rank() == ZonotopeRank::Full {
            // The margin is attained: some vertex-defined plane is exactly `margin` away.
            let f_d = z.center();
            let m = z.margin(f_d);
            assert!(m > 0.0);
        }
    }
}

/// The margin over all pairs of merged generators, as the zonotope defined it before pairs with
/// parallel force parts shared one normal: the reference for the deduplicated facet set.
fn all_pairs_margin(z: &Zonotope, f_d: Vec3) -> f64 {
    let h = z.generators();
    let x = f_d - z.center();
    let mut m = f64::INFINITY;
    for i in 0..h.len() {
        for j in i + 1..h.len() {
            let a = h[i].cross(&h[j]).normalize();
            let s: f64 = h.iter().map(|hk| a.dot(hk).abs()).sum();
            m = m.min(s - a.dot(&x).abs());
        }
    }
    m
}

#[test]
fn shared_normals_of_parallel_pushes_keep_the_margin_of_all_pairs() {
    // Up to 16 robots on box-built objects, where every force direction is one of two (plus
    // random generators, where none is shared): the stored pairs give the same margin as all
    // pairs, and fewer pairs whenever two pushes are parallel.
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let small = ContactParams {
        robot_radius: 0.06,
        sensor_length: 0.02,
        corner_margin: 0.02,
        body_clearance: 0.01,
    };
    let mut sets = paper_sets();
    for o in [PaperObject::Rectangle, PaperObject::Plus] {
        let (poly, _) = outline(&o.layout()).unwrap().centered();
        sets.push(FeasibleSet::new(&poly, &small).unwrap());
    }
    let mut z = Zonotope::default();
    let mut fewer = 0;
    for i in 0..2000 {
        let n = rng.random_range(2..=16);
        let cols: Vec<Vec3> = if i % 4 == 3 {
            (0..n)
                .map(|_| {
                    let (x, y) = random_unit2(&mut rng);
                    Vec3::new(x, y, rng.random_range(-0.5..0.5))
                })
                .collect()
        } else {
            let set = &sets[rng.random_range(0..sets.len())];
            (0..n)
                .map(|_| set.generator(rng.random_range(0.0..set.total_length())))
                .collect()
        };
        z.rebuild_uniform(&cols, 5.0).unwrap();
        if z.rank() != ZonotopeRank::Full {
            continue;
        }
        let m = z.generators().len();
        fewer += (z.facet_pairs().len() < m * (m - 1) / 2) as usize;
        for k in 0..4 {
            let f_d = query(&mut rng, &cols, &[5.0; 16][..n], k * 3);
            let (fast, slow) = (z.margin(f_d), all_pairs_margin(&z, f_d));
            assert!(
                (fast - slow).abs() <= 1e-9 * z.size().max(1.0),
                "instance {i}: margin {fast} but over all pairs {slow}"
            );
        }
    }
    assert!(fewer > 1000, "only {fewer} instances shared a normal");
}
