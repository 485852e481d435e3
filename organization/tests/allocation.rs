//! The inner loop does not allocate: formation evaluation never, a repeated ALPSO solve only for
//! its result vector. Counted with a global allocator wrapper.

use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Vec3};
use organization::alpso::{Alpso, AlpsoConfig};
use organization::problem::FormationProblem;
use organization::{FormationEvaluator, FormationParams};

testalloc::install!();

#[test]
fn evaluation_and_repeated_solves_do_not_allocate() {
    let (poly, _) = outline(&PaperObject::T.layout()).unwrap().centered();
    let set = FeasibleSet::new(&poly, &ContactParams::default()).unwrap();
    let mut ev = FormationEvaluator::new(&set, FormationParams::default()).unwrap();
    let w = [0.1, 0.5, 0.9, 1.3, 1.7];
    let ahead = [Vec3::new(1.0, 2.0, 0.1)];
    ev.evaluate(&w, Vec3::new(2.0, 0.0, 0.0), &ahead);
    testalloc::start();
    let mut acc = 0.0;
    for k in 0..1000 {
        acc += ev
            .evaluate(&w, Vec3::new(2.0, 0.001 * k as f64, 0.0), &ahead)
            .cost;
    }
    assert_eq!(testalloc::stop(), 0, "{acc}");

    let mut problem = FormationProblem {
        evaluator: ev,
        n: 5,
        f_d: Vec3::new(2.0, 1.0, 0.1),
        lookahead: &ahead,
    };
    let mut solver = Alpso::new(AlpsoConfig::default()).unwrap();
    solver.solve(&mut problem, 1, None).unwrap();
    let (r, allocated) = testalloc::count(|| solver.solve(&mut problem, 2, None).unwrap());
    // Only the result's `x`.
    assert!(allocated <= 1, "evaluations {}", r.evaluations);
}
