//! Dispatching registered tasks allocates nothing, under the simulated clock and in the
//! real-time runner (with a jumping manual clock).

use control::executor::{Executor, JumpSleeper};
use hal::{ManualClock, Time};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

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
fn dispatch_does_not_allocate() {
    let count = Cell::new(0u64);
    let clock = ManualClock::default();
    let mut ex = Executor::new(Time::ZERO);
    ex.add("control", Duration::from_millis(10), |_t: Time| {
        count.set(count.get() + 1)
    })
    .unwrap();
    let c = clock.clone();
    ex.add("logic", Duration::from_millis(100), move |t: Time| {
        // Occasionally "runs long" so the overrun path is exercised too.
        if t.as_nanos().is_multiple_of(700_000_000) {
            c.advance(Duration::from_millis(30));
        }
    })
    .unwrap();
    let before = ALLOCS.with(|c| c.get());
    ex.step_until(Time::from_secs_f64(10.0));
    ex.run_realtime(&clock, &mut JumpSleeper, |now| {
        now >= Time::from_secs_f64(30.0)
    });
    let after = ALLOCS.with(|c| c.get());
    assert_eq!(after - before, 0);
    assert!(count.get() > 2000);
}
