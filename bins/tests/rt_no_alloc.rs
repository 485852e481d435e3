//! The real-time loop allocates nothing per tick (DESIGN.md §5), proved with a counting global
//! allocator: the loop machinery with the robot-like tick body (RobotController on the mock HAL
//! plus the allocation QP). The robot binary's release with its bus traffic is
//! `rt_bridge_no_alloc.rs`.

use cotransport::rt::bench::TickBody;
use cotransport::rt::{RtConfig, RtLoop};
use std::alloc::{GlobalAlloc, Layout, System};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// The counter is process-wide: the tests take turns.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn cfg() -> RtConfig {
    RtConfig {
        rate_hz: 1000.0,
        priority: None,
        cpu: None,
        lock_memory: false,
        spin_us: 0,
    }
}

#[test]
fn the_loop_and_the_robot_tick_do_not_allocate() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut body = TickBody::new(Duration::from_millis(1)).unwrap();
    // Warm up outside the measured window (first ticks tare, size buffers).
    for _ in 0..100 {
        body.tick();
    }
    let (mut start, mut end) = (0, 0);
    RtLoop::new(cfg())
        .unwrap()
        .run(|t| {
            if t.index == 10 {
                start = ALLOCS.load(Ordering::Relaxed);
            }
            body.tick();
            if t.index == 300 {
                end = ALLOCS.load(Ordering::Relaxed);
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(end - start, 0, "allocations in 290 ticks");
}
