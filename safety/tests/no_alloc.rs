//! The safety check allocates nothing, healthy or tripping.

use geometry::Vec2;
use hal::Time;
use safety::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts allocations of the current thread only, so parallel tests do not interfere.
struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn checks_and_trips_do_not_allocate() {
    let mut m = SafetyMonitor::new(SafetyConfig::default()).unwrap();
    let obj = [Vec2::new(1.0, 1.0), Vec2::new(1.2, 1.1)];
    let before = ALLOCS.with(|c| c.get());
    for k in 0..1000u64 {
        let now = Time::from_millis(10 * k);
        let inp = SafetyInputs {
            robot_tracking: Stamp::At(now),
            object_tracking: Stamp::At(now),
            force_n: Some(if k == 500 { 9.0 } else { 1.0 }),
            robot_position: Some(Vec2::new(2.0, 1.5)),
            object_points: &obj,
            path_error_m: Some(0.01),
            ..SafetyInputs::at(now)
        };
        m.check(&inp);
        if k == 700 {
            m.clear();
        }
    }
    assert_eq!(ALLOCS.with(|c| c.get()) - before, 0);
    assert!(!m.is_latched());
}
