//! The organizer's hot path — grasp columns, zonotope rebuild, margin, J_t, J_r — must not
//! allocate. A counting global allocator proves it.

use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Robustness, Vec3, Zonotope, grasp_columns_into};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn hot_path_does_not_allocate() {
    let (poly, _) = outline(&PaperObject::T.layout()).unwrap().centered();
    let set = FeasibleSet::new(&poly, &ContactParams::default()).unwrap();
    let positions: Vec<f64> = (0..16).map(|k| 0.37 * k as f64).collect();
    let mut cols = vec![Vec3::zeros(); 16];
    let mut z = Zonotope::default();
    let f_d = Vec3::new(2.0, -1.0, 0.2);
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut sum = 0.0;
    for n in [3usize, 5, 12, 16] {
        grasp_columns_into(&set, &positions[..n], &mut cols[..n]).unwrap();
        z.rebuild_uniform(&cols[..n], 5.0).unwrap();
        let r = Robustness::evaluate(&z, f_d);
        sum += r.margin + r.j_t + r.j_r + z.ray_exit(f_d, Vec3::x()) + z.margin(f_d);
        sum += Robustness::evaluate(&z, Vec3::new(0.0, 0.0, 0.1)).j_t;
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "the hot path allocated");
}
