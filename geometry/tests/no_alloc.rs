//! The organizer's hot path — grasp columns, zonotope rebuild, margin, J_t, J_r — must not
//! allocate. A counting global allocator proves it.

use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Robustness, Vec3, Zonotope, grasp_columns_into};

testalloc::install!();

#[test]
fn hot_path_does_not_allocate() {
    let (poly, _) = outline(&PaperObject::T.layout()).unwrap().centered();
    let set = FeasibleSet::new(&poly, &ContactParams::default()).unwrap();
    let positions: Vec<f64> = (0..16).map(|k| 0.37 * k as f64).collect();
    let mut cols = vec![Vec3::zeros(); 16];
    let mut z = Zonotope::default();
    let f_d = Vec3::new(2.0, -1.0, 0.2);
    testalloc::start();
    let mut sum = 0.0;
    for n in [3usize, 5, 12, 16] {
        grasp_columns_into(&set, &positions[..n], &mut cols[..n]).unwrap();
        z.rebuild_uniform(&cols[..n], 5.0).unwrap();
        let r = Robustness::evaluate(&z, f_d);
        sum += r.margin + r.j_t + r.j_r + z.ray_exit(f_d, Vec3::x()) + z.margin(f_d);
        sum += Robustness::evaluate(&z, Vec3::new(0.0, 0.0, 0.1)).j_t;
    }
    let allocated = testalloc::stop();
    assert!(sum.is_finite());
    assert_eq!(allocated, 0, "the hot path allocated");
}
