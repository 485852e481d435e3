//! Formation synthesis on the paper's four objects, and ALPSO against exhaustive search.

use comms::Mode;
use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Pose2, Vec3};
use organization::{
    Decision, ForceBasedConfig, ForceBasedOrganizer, FormationEvaluator, FormationParams,
    GeometricOrganizer, KnownRobot, Organizer, OrganizerInput, synthesize,
};

fn set_for(obj: PaperObject) -> FeasibleSet {
    let (poly, _) = outline(&obj.layout()).unwrap().centered();
    FeasibleSet::new(&poly, &ContactParams::default()).unwrap()
}

fn robots(n: usize) -> Vec<KnownRobot> {
    (0..n)
        .map(|i| KnownRobot {
            id: i as u32,
            pose_w: Pose2::new(i as f64, -1.0, 0.0),
            mode: Mode::Idle,
        })
        .collect()
}

/// Push magnitudes × 8 directions × three torques.
fn wrenches(forces: &[f64], torques: &[f64]) -> Vec<Vec3> {
    let mut out = Vec::new();
    for &f in forces {
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4 + 0.1;
            for &t in torques {
                out.push(Vec3::new(f * a.cos(), f * a.sin(), t));
            }
        }
    }
    out
}

#[test]
fn feasible_formations_for_the_paper_scenarios() {
    let cases = [
        // 6 N along the long axis is impossible for the rectangle: see the test below.
        (
            PaperObject::Rectangle,
            4,
            wrenches(&[2.0, 4.0], &[-0.3, 0.0, 0.3]),
        ),
        (
            PaperObject::Plus,
            5,
            wrenches(&[2.0, 4.0, 6.0], &[-0.3, 0.0, 0.3]),
        ),
        (
            PaperObject::T,
            5,
            wrenches(&[2.0, 4.0, 6.0], &[-0.3, 0.0, 0.3]),
        ),
        // Three robots of 5 N: the l-circle path needs at most 5 N (paper, Sec. 5).
        (PaperObject::L, 3, wrenches(&[2.0, 3.0], &[-0.2, 0.0, 0.2])),
    ];
    let cfg = ForceBasedConfig::default();
    let mut failures = Vec::new();
    for (obj, n, ws) in cases {
        let set = set_for(obj);
        let mut ev = FormationEvaluator::new(&set, cfg.problem.clone()).unwrap();
        for (k, f_d) in ws.iter().enumerate() {
            let r = synthesize(&set, n, *f_d, &[], &cfg, k as u64, None).unwrap();
            let p = &r.proposal;
            if !p.feasible {
                let e = ev.evaluate(&p.positions, *f_d, &[]);
                failures.push(format!(
                    "{obj:?} N={n} f_d={:.2?}: margin {:.3} free {:.3}",
                    f_d.as_slice(),
                    e.margin,
                    e.min_free_distance
                ));
                continue;
            }
            // Independent check of the claim with a fresh evaluation.
            let e = ev.evaluate(&p.positions, *f_d, &[]);
            assert!(e.feasible && e.margin >= 0.0 && e.min_free_distance >= 0.32 - 0.27 - 1e-9);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn organizer_keeps_a_working_formation_and_replans_a_broken_one() {
    let set = set_for(PaperObject::Plus);
    let rs = robots(5);
    let mut org: Box<dyn Organizer> =
        Box::new(ForceBasedOrganizer::new(ForceBasedConfig::default(), 0).unwrap());
    let f_d = Vec3::new(3.0, 0.0, 0.0);
    let input = OrganizerInput {
        set: &set,
        object_pose_w: Pose2::identity(),
        f_d,
        lookahead: &[],
        robots: &rs,
        current: None,
        occupied: &[],
    };
    let Decision::Propose(first) = org.organize(&input).unwrap() else {
        panic!("no formation yet: must propose");
    };
    assert!(first.feasible);
    // Same wrench again: nothing better by the hysteresis margin (ALPSO restarts from it).
    let again = org
        .organize(&OrganizerInput {
            current: Some(&first.positions),
            occupied: &[],
            ..input
        })
        .unwrap();
    if let Decision::Propose(p) = &again {
        assert!(p.cost < first.cost - 0.05, "{p:?} vs {first:?}");
    }
    // Opposite push: the current formation cannot do it, so a new one must come.
    let back = Vec3::new(-3.0, 0.0, 0.0);
    let mut ev = FormationEvaluator::new(&set, FormationParams::default()).unwrap();
    assert!(!ev.evaluate(&first.positions, back, &[]).feasible);
    let d = org
        .organize(&OrganizerInput {
            f_d: back,
            current: Some(&first.positions),
            occupied: &[],
            ..input
        })
        .unwrap();
    match d {
        Decision::Propose(p) => assert!(p.feasible),
        Decision::Keep => panic!("kept a formation that cannot push backwards"),
    }
}

#[test]
fn lookahead_wrenches_are_honoured() {
    let set = set_for(PaperObject::Rectangle);
    let cfg = ForceBasedConfig::default();
    let f_d = Vec3::new(2.0, 0.0, 0.0);
    let ahead = [Vec3::new(1.4, 1.4, 0.1), Vec3::new(0.0, 2.0, -0.1)];
    let p = synthesize(&set, 4, f_d, &ahead, &cfg, 1, None)
        .unwrap()
        .proposal;
    assert!(p.feasible);
    let mut ev = FormationEvaluator::new(&set, cfg.problem.clone()).unwrap();
    for w in std::iter::once(f_d).chain(ahead) {
        assert!(ev.evaluate(&p.positions, w, &[]).margin >= cfg.problem.required_margin - 1e-3);
    }
}

#[test]
fn geometric_baseline_spreads_over_the_back_edges() {
    let set = set_for(PaperObject::Rectangle);
    let rs = robots(4);
    let mut org: Box<dyn Organizer> = Box::new(GeometricOrganizer::default());
    let input = OrganizerInput {
        set: &set,
        object_pose_w: Pose2::identity(),
        f_d: Vec3::new(3.0, 0.0, 0.0),
        lookahead: &[],
        robots: &rs,
        current: None,
        occupied: &[],
    };
    let Decision::Propose(p) = org.organize(&input).unwrap() else {
        panic!("must propose")
    };
    for &w in &p.positions {
        // Pushing +x: every robot pushes with a normal having a +x component.
        assert!(set.point(w).normal.x > 0.09, "{w}");
    }
    assert_eq!(org.name(), "geometric");
}

/// Exhaustive optimum of (3) for N = 3 over a grid of I_e (sorted triples: the cost is symmetric).
fn grid_optimum(set: &FeasibleSet, f_d: Vec3, step: f64) -> f64 {
    let mut ev = FormationEvaluator::new(set, FormationParams::default()).unwrap();
    let m = (set.total_length() / step).floor() as usize;
    let mut best = f64::INFINITY;
    for i in 0..m {
        for j in i + 1..m {
            for k in j + 1..m {
                let w = [i as f64 * step, j as f64 * step, k as f64 * step];
                let e = ev.evaluate(&w, f_d, &[]);
                if e.robust && e.cost < best {
                    best = e.cost;
                }
            }
        }
    }
    best
}

#[test]
fn alpso_matches_exhaustive_search_for_three_robots() {
    let set = set_for(PaperObject::L);
    let f_d = Vec3::new(2.0, 1.0, 0.1);
    let optimum = grid_optimum(&set, f_d, 0.005);
    assert!(optimum.is_finite() && optimum < 0.0);
    let cfg = ForceBasedConfig::default();
    let runs = 40;
    let mut good = 0;
    let mut worst = f64::NEG_INFINITY;
    for seed in 0..runs {
        let p = synthesize(&set, 3, f_d, &[], &cfg, seed, None)
            .unwrap()
            .proposal;
        assert!(p.feasible);
        worst = worst.max(p.cost);
        if p.cost <= optimum + 0.05 * optimum.abs() {
            good += 1;
        }
    }
    assert!(
        good * 100 >= 95 * runs,
        "{good}/{runs} within 5 % of {optimum} (worst {worst})"
    );
}

#[test]
fn rectangle_cannot_push_six_newtons_lengthwise() {
    // Only the 320 mm end edges push along x. Their feasible pieces are 320 − 2·30 = 260 mm long,
    // but two robots need 320 mm between centres (d_min), so each end holds one robot: at most
    // 5 N along x. The solver must not claim otherwise.
    let set = set_for(PaperObject::Rectangle);
    let cfg = ForceBasedConfig::default();
    let p = synthesize(&set, 4, Vec3::new(6.0, 0.0, 0.0), &[], &cfg, 0, None)
        .unwrap()
        .proposal;
    assert!(!p.feasible, "{p:?}");
    let ok = synthesize(&set, 4, Vec3::new(4.5, 0.0, 0.0), &[], &cfg, 0, None)
        .unwrap()
        .proposal;
    assert!(ok.feasible, "{ok:?}");
}
