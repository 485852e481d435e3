//! Quality of the formations the force-based search finds: over 20 seeds per object (the push
//! direction turning with the seed), the median cost (3a) and zonotope margin of a full search
//! and of a first-feasible search, with the evaluations and CPU time they took. It uses only
//! the crate's public API, so the same file measures another revision of the search.
//!
//! `cargo run --release -p organization --example formation_quality [SEEDS]` (default 20)

use geometry::boxes::{BoxPlacement, PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Vec3};
use organization::alpso::AlpsoConfig;
use organization::{ForceBasedConfig, FormationParams, synthesize};
use std::time::Instant;

struct Case {
    name: &'static str,
    boxes: Vec<BoxPlacement>,
    params: ContactParams,
    n: usize,
    d_min: f64,
    /// Push magnitude, N (about 1.5 × the object's floor friction).
    push: f64,
}

fn cases() -> Vec<Case> {
    let paper = ContactParams::default();
    let small = ContactParams {
        robot_radius: 0.06,
        sensor_length: 0.02,
        corner_margin: 0.02,
        body_clearance: 0.01,
    };
    let big: Vec<BoxPlacement> = [-0.42, -0.14, 0.14, 0.42]
        .into_iter()
        .flat_map(|x| [-0.24, -0.08, 0.08, 0.24].map(|y| BoxPlacement::new(x, y)))
        .collect();
    let mut v = vec![
        Case {
            name: "rectangle",
            boxes: PaperObject::Rectangle.layout(),
            params: paper.clone(),
            n: 4,
            d_min: 0.30,
            push: 2.1,
        },
        Case {
            name: "plus",
            boxes: PaperObject::Plus.layout(),
            params: paper.clone(),
            n: 5,
            d_min: 0.32,
            push: 2.6,
        },
        Case {
            name: "t",
            boxes: PaperObject::T.layout(),
            params: paper.clone(),
            n: 5,
            d_min: 0.32,
            push: 2.6,
        },
        Case {
            name: "l",
            boxes: PaperObject::L.layout(),
            params: paper,
            n: 3,
            d_min: 0.32,
            push: 1.6,
        },
    ];
    for n in [4, 8, 12, 16] {
        v.push(Case {
            name: ["big-4", "big-8", "big-12", "big-16"][n / 4 - 1],
            boxes: big.clone(),
            params: small.clone(),
            n,
            d_min: 0.14,
            push: 6.0,
        });
    }
    v
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .map_or(20, |a| a.parse().expect("SEEDS is a whole number"));
    println!(
        "{:<10} {:>3} {:<6} {:>8} {:>10} {:>10} {:>10} {:>10}",
        "object", "N", "search", "feasible", "cost med", "margin med", "evals med", "ms med"
    );
    for case in cases() {
        let (poly, _) = outline(&case.boxes).unwrap().centered();
        let set = FeasibleSet::new(&poly, &case.params).unwrap();
        for first in [true, false] {
            let mut cfg = ForceBasedConfig {
                problem: FormationParams {
                    d_min: case.d_min,
                    ..FormationParams::default()
                },
                ..ForceBasedConfig::default()
            };
            if first {
                cfg.alpso = AlpsoConfig {
                    stop_when_feasible: true,
                    ..AlpsoConfig::default()
                };
                cfg.polish = false;
                cfg.restarts = 5;
            }
            let (mut costs, mut margins, mut evals, mut ms) = (vec![], vec![], vec![], vec![]);
            let mut feasible = 0;
            for seed in 1..=seeds {
                let a = std::f64::consts::TAU * seed as f64 / seeds as f64;
                let f_d = Vec3::new(case.push * a.cos(), case.push * a.sin(), 0.1);
                let lookahead: Vec<Vec3> = (1..=4)
                    .map(|k| {
                        let b = a + 0.05 * k as f64;
                        Vec3::new(case.push * b.cos(), case.push * b.sin(), 0.1)
                    })
                    .collect();
                let t0 = Instant::now();
                let r = synthesize(&set, case.n, f_d, &lookahead, &cfg, seed, None).unwrap();
                ms.push(t0.elapsed().as_secs_f64() * 1e3);
                evals.push(r.evaluations as f64);
                if r.proposal.feasible {
                    feasible += 1;
                    costs.push(r.proposal.cost);
                    margins.push(r.proposal.margin);
                }
            }
            let (cost, margin) = if costs.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                (median(costs), median(margins))
            };
            println!(
                "{:<10} {:>3} {:<6} {:>5}/{seeds} {:>10.4} {:>10.4} {:>10.0} {:>10.2}",
                case.name,
                case.n,
                if first { "first" } else { "full" },
                feasible,
                cost,
                margin,
                median(evals),
                median(ms),
            );
        }
    }
}
