//! The world step (plant, load cells, tracking) and the HAL calls allocate nothing: counted with
//! a wrapping global allocator.

use geometry::Pose2;
use geometry::boxes::{PaperObject, outline};
use hal::{LoadCell, Motors, Tracking};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{SimParams, SimRobot, SimWorld, hal_backend::lock};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the test's own thread counts: the harness's threads may allocate at any time.
    static ARMED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if ARMED.with(|a| a.get()) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_and_hal_calls_do_not_allocate() {
    let p = SimParams::default();
    let shape = outline(&PaperObject::Plus.layout()).unwrap();
    let reach = p.sensor_reach_m() - 0.003;
    let robots = [
        Pose2::new(-0.42 - reach, 0.0, 0.0),
        Pose2::new(0.0, -0.36 - reach, std::f64::consts::FRAC_PI_2),
        Pose2::new(0.25, 0.08 + reach, -std::f64::consts::FRAC_PI_2),
    ];
    let w = SimWorld::new(
        &p,
        &shape,
        Pose2::identity(),
        &robots,
        ChaCha8Rng::seed_from_u64(5),
    );
    let world = Arc::new(Mutex::new(w.unwrap()));
    let mut hals = SimRobot::all(&world);
    let mut before = 0;
    for k in 0..6000 {
        if k == 3000 {
            before = ALLOCS.load(Ordering::Relaxed);
        }
        lock(&world).step();
        if k % 10 == 0 {
            for h in hals.iter_mut() {
                let f = h.read().unwrap().force_n;
                let _ = h.poll().unwrap();
                let _ = h.wheel_speeds().unwrap();
                h.set_wheel_speeds([1.0 + f; 4]).unwrap();
            }
        }
    }
    let after = ALLOCS.load(Ordering::Relaxed);
    ARMED.with(|a| a.set(false));
    eprintln!("first 3 s: {before}");
    assert_eq!(after - before, 0, "allocations during 3 s of stepping");
}
