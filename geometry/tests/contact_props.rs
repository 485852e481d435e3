//! Property tests of the feasible contact set on random non-convex polygons: at every feasible
//! position the robot disc stays clear of the object and the sensor tip lies on its boundary.

use geometry::boxes::{BoxPlacement, outline};
use geometry::{ContactParams, FeasibleSet, Polygon, Vec2, cross2};
use proptest::prelude::*;

/// Star-shaped polygon: vertices at increasing angles with random radii (simple by construction).
fn star(radii: &[f64], jitter: &[f64]) -> Option<Polygon> {
    let n = radii.len();
    let v = (0..n)
        .map(|k| {
            let a = (k as f64 + 0.8 * jitter[k]) / n as f64 * std::f64::consts::TAU;
            Vec2::new(radii[k] * a.cos(), radii[k] * a.sin())
        })
        .collect();
    Polygon::new(v).ok().map(|p| p.centered().0)
}

/// Union of boxes on a coarse grid, grown from one box so it is connected.
fn box_union(steps: &[(u8, bool)]) -> Option<Polygon> {
    let mut cells = vec![(0i32, 0i32)];
    for &(dir, turn) in steps {
        let base = cells[if turn { 0 } else { cells.len() - 1 }];
        let next = match dir % 4 {
            0 => (base.0 + 1, base.1),
            1 => (base.0 - 1, base.1),
            2 => (base.0, base.1 + 1),
            _ => (base.0, base.1 - 1),
        };
        if !cells.contains(&next) {
            cells.push(next);
        }
    }
    let boxes: Vec<BoxPlacement> = cells
        .iter()
        .map(|&(i, j)| BoxPlacement::new(0.28 * i as f64, 0.16 * j as f64))
        .collect();
    // Holes (a ring of boxes) are rejected by `outline`; skip those cases.
    outline(&boxes).ok().map(|p| p.centered().0)
}

fn check(poly: &Polygon, params: &ContactParams) -> Result<(), TestCaseError> {
    let Ok(set) = FeasibleSet::new(poly, params) else {
        return Ok(()); // too jagged for any robot: nothing to check
    };
    let samples = 400;
    for k in 0..samples {
        let w = set.total_length() * (k as f64 + 0.37) / samples as f64;
        check_point(poly, params, &set, w)?;
    }
    for piece in set.pieces() {
        // Piece ends are where clipping bites; test just inside both.
        check_point(poly, params, &set, piece.w_start)?;
        check_point(poly, params, &set, piece.w_end() - 1e-10)?;
    }
    Ok(())
}

fn check_point(
    poly: &Polygon,
    params: &ContactParams,
    set: &FeasibleSet,
    w: f64,
) -> Result<(), TestCaseError> {
    let c = set.point(w);
    let d = poly.distance_to_boundary(c.robot_center);
    // Every other edge is at least radius + clearance away; the own edge at the offset.
    let least = (params.robot_radius + params.body_clearance).min(params.offset());
    prop_assert!(
        d >= least - 1e-9,
        "disc overlaps the object at w = {w}: distance {d}"
    );
    prop_assert!(
        !poly.contains(c.robot_center),
        "robot centre inside at w = {w}"
    );
    prop_assert!(
        poly.distance_to_boundary(c.contact) < 1e-9,
        "contact off the boundary"
    );
    // The sensor tip is the centre moved by r along the heading.
    let dir = Vec2::new(c.heading.cos(), c.heading.sin());
    let tip = c.robot_center + dir * params.offset();
    prop_assert!((tip - c.contact).norm() < 1e-9);
    // Pushing inward: just behind the contact point is inside the object.
    prop_assert!(poly.contains(c.contact + c.normal * 1e-7));
    // The sensor segment between disc and tip touches the object only at the tip.
    for (a, b) in poly.edges() {
        let from = c.robot_center;
        let to = c.contact - c.normal * 1e-7;
        prop_assert!(!geometry::polygon::segments_intersect(from, to, a, b));
    }
    prop_assert!((c.lever - cross2(c.contact, c.normal)).abs() < 1e-12);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn star_polygons(radii in prop::collection::vec(0.1f64..1.2, 4..14),
                     jitter in prop::collection::vec(-0.5f64..0.5, 14),
                     radius in 0.05f64..0.2, sensor in 0.0f64..0.05, margin in 0.0f64..0.05,
                     clearance in 0.0f64..0.03) {
        if let Some(poly) = star(&radii, &jitter) {
            let params = ContactParams { robot_radius: radius, sensor_length: sensor, corner_margin: margin, body_clearance: clearance };
            check(&poly, &params)?;
        }
    }

    #[test]
    fn box_unions(steps in prop::collection::vec((0u8..4, any::<bool>()), 1..9)) {
        if let Some(poly) = box_union(&steps) {
            check(&poly, &ContactParams::default())?;
        }
    }
}

#[test]
fn paper_objects() {
    use geometry::boxes::PaperObject;
    for obj in [
        PaperObject::Rectangle,
        PaperObject::Plus,
        PaperObject::T,
        PaperObject::L,
    ] {
        let (poly, _) = outline(&obj.layout()).unwrap().centered();
        let params = ContactParams::default();
        let set = FeasibleSet::new(&poly, &params).unwrap();
        // Every edge of the paper objects is long enough for a robot.
        let edges: std::collections::BTreeSet<usize> =
            set.pieces().iter().map(|p| p.edge).collect();
        assert_eq!(edges.len(), poly.len(), "{obj:?}");
        check(&poly, &params).unwrap();
    }
}

#[test]
fn random_shapes_are_mostly_usable() {
    // Guards the property tests against passing vacuously on empty feasible sets.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut usable = 0;
    for _ in 0..100 {
        let n = rng.random_range(4..14);
        let radii: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..1.2)).collect();
        let jitter: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..0.5)).collect();
        if let Some(poly) = star(&radii, &jitter) {
            usable += FeasibleSet::new(&poly, &ContactParams::default()).is_ok() as usize;
        }
    }
    assert!(usable > 70, "{usable}");
}
