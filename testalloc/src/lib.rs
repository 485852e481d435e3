#![warn(missing_docs)]
//! A counting global allocator for the tests that prove a hot path allocates nothing.
//!
//! A test binary installs it with [`install!`] (each test binary needs its own
//! `#[global_allocator]`), then counts what one thread allocates:
//!
//! ```ignore
//! testalloc::install!();
//!
//! #[test]
//! fn the_tick_does_not_allocate() {
//!     let ((), n) = testalloc::count(|| tick());
//!     assert_eq!(n, 0);
//! }
//! ```
//!
//! Only allocations of the thread that armed the counter, while armed, are counted
//! (`alloc`, `alloc_zeroed`, `realloc`; freeing is not an allocation), so tests running in
//! parallel do not disturb each other. A loop on its own thread arms it from inside
//! ([`start`] / [`stop`]), e.g. from one release to a later one.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

/// The allocator: the system allocator, counting. Install it with [`install!`].
pub struct CountingAllocator;

thread_local! {
    // Const-initialised and without destructors: reading them never allocates.
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

/// Set by the first allocation through [`CountingAllocator`]: a binary that forgot
/// [`install!`] would count nothing and pass every test, so [`start`] refuses to run there.
static INSTALLED: AtomicBool = AtomicBool::new(false);

fn note() {
    if !INSTALLED.load(Ordering::Relaxed) {
        INSTALLED.store(true, Ordering::Relaxed);
    }
    // `try_with`: during thread teardown the slot may be gone; nothing is counted then.
    let _ = ARMED.try_with(|armed| {
        if armed.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call is forwarded unchanged to the system allocator; only a thread-local
// counter is touched besides.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Declares [`CountingAllocator`] the test binary's global allocator.
#[macro_export]
macro_rules! install {
    () => {
        #[global_allocator]
        static TESTALLOC_COUNTING_ALLOCATOR: $crate::CountingAllocator = $crate::CountingAllocator;
    };
}

/// Starts counting this thread's allocations from zero.
///
/// # Panics
/// When [`CountingAllocator`] is not the global allocator (no [`install!`] in this binary):
/// the count would stay 0 whatever the code does.
pub fn start() {
    assert!(
        INSTALLED.load(Ordering::Relaxed),
        "testalloc::install!() is missing in this test binary: nothing would be counted"
    );
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
}

/// Stops counting and returns this thread's allocations since [`start`].
pub fn stop() -> u64 {
    ARMED.with(|a| a.set(false));
    COUNT.with(Cell::get)
}

/// Runs `f` and returns its result with the number of allocations this thread made in it.
pub fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    start();
    let r = f();
    (r, stop())
}
