//! Planning the whole team's set-up round a big object (a 2.0 m × 1.2 m rectangle, turned by
//! 0.2 rad) in a 6 m × 5 m lab: 4, 8 and 16 robots from rows along the two long walls to
//! pre-contact places spread evenly round the object (grid, lone paths, distance fields and the
//! space-time search, all included); and the 16 small robots round the big object of
//! scenarios/scale/big-object-16.toml.
//!
//! `cargo bench -p organization --bench team_plan`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use geometry::{Polygon, Pose2, Vec2};
use organization::navigation::{NavConfig, Obstacles};
use organization::team_plan::{TeamMember, TeamPlanConfig, plan_team};
use std::hint::black_box;

/// `n` robots: starts alternating between the bottom and the top wall, goals `off` m off the
/// object's edges, evenly spaced along its perimeter.
fn team(n: usize, pose: Pose2, half: (f64, f64), off: f64) -> Vec<TeamMember> {
    let (a, b) = (half.0 + off, half.1 + off);
    let perimeter = 4.0 * (a + b);
    (0..n)
        .map(|i| {
            let per_row = n.div_ceil(2);
            let col = i / 2;
            let x = 0.4 + 5.2 * (col as f64 + 0.5) / per_row as f64;
            let start = Vec2::new(x, if i % 2 == 0 { 0.35 } else { 4.65 });
            // Walk the offset rectangle (corners cut square) from its lower-left corner.
            let mut s = perimeter * (i as f64 + 0.5) / n as f64;
            let sides = [
                (Vec2::new(-a, -b), Vec2::new(1.0, 0.0), 2.0 * a),
                (Vec2::new(a, -b), Vec2::new(0.0, 1.0), 2.0 * b),
                (Vec2::new(a, b), Vec2::new(-1.0, 0.0), 2.0 * a),
                (Vec2::new(-a, b), Vec2::new(0.0, -1.0), 2.0 * b),
            ];
            let mut goal = Vec2::zeros();
            for (corner, dir, len) in sides {
                if s <= len {
                    // Keep off the corners, where the place would touch two edges.
                    let s = s.clamp(off + 0.05, len - off - 0.05);
                    goal = pose.transform_point(corner + dir * s);
                    break;
                }
                s -= len;
            }
            TeamMember { start, goal }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let nav = NavConfig {
        lab_max: [6.0, 5.0],
        ..NavConfig::default()
    };
    let cfg = TeamPlanConfig::default();
    let half = (1.0, 0.6);
    let shape = Polygon::rectangle(2.0 * half.0, 2.0 * half.1).unwrap();
    let pose = Pose2::new(3.0, 2.5, 0.2);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    let mut g = c.benchmark_group("team_plan");
    g.sample_size(10);
    for n in [4, 8, 16] {
        // 0.185 m: robot radius + stand-off.
        let members = team(n, pose, half, 0.185);
        // A bench of a failing plan would measure the wrong thing.
        let plan = plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap();
        eprintln!(
            "N = {n}: order #{} ({} rejected), last arrival {:.1} s",
            plan.order_index,
            plan.rejected.len(),
            plan.end_time()
        );
        g.bench_with_input(BenchmarkId::new("robots", n), &members, |b, m| {
            b.iter(|| plan_team(black_box(&nav), &cfg, &obstacles, black_box(m), 0).unwrap())
        });
    }
    g.finish();
}

/// scenarios/scale/big-object-16.toml: 16 robots (r = 6 cm) from rows along the long walls of a
/// 6 m × 5 m lab (centred on the origin) round the 1.12 m × 0.64 m object at the path's start
/// (−1.2, −0.6), goals 0.13 m off its edges (radius, sensor and stand-off). The grid's margins
/// are the scenario's (`Scenario::nav_config`: 5 cm off the walls, 3.5 cm off the object).
fn bench_scale(c: &mut Criterion) {
    let nav = NavConfig {
        lab_min: [-3.0, -2.5],
        lab_max: [3.0, 2.5],
        robot_radius: 0.06,
        wall_margin: 0.05,
        object_margin: 0.035,
        ..NavConfig::default()
    };
    let cfg = TeamPlanConfig::default();
    let half = (0.56, 0.32);
    let shape = Polygon::rectangle(2.0 * half.0, 2.0 * half.1).unwrap();
    let pose = Pose2::new(-1.2, -0.6, 0.0);
    let obstacles = Obstacles::new(Some(&shape), pose, &[]).unwrap();
    let starts: Vec<Vec2> = [-2.2, 2.2]
        .iter()
        .flat_map(|&y| (0..8).map(move |k| Vec2::new(-2.45 + 0.7 * k as f64, y)))
        .collect();
    let members: Vec<TeamMember> = team(16, pose, half, 0.13)
        .into_iter()
        .zip(starts)
        .map(|(m, start)| TeamMember { start, ..m })
        .collect();
    let plan = plan_team(&nav, &cfg, &obstacles, &members, 0).unwrap();
    eprintln!(
        "big-object-16: order #{} ({} rejected), last arrival {:.1} s",
        plan.order_index,
        plan.rejected.len(),
        plan.end_time()
    );
    let mut g = c.benchmark_group("team_plan_scale");
    g.sample_size(10);
    g.bench_function("big-object-16", |b| {
        b.iter(|| plan_team(black_box(&nav), &cfg, &obstacles, black_box(&members), 0).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench, bench_scale);
criterion_main!(benches);
