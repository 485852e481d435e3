//! Dispatching registered tasks allocates nothing, under the simulated clock and in the
//! real-time runner (with a jumping manual clock).

use hal::{ManualClock, Time};
use runtime::executor::{Executor, JumpSleeper};
use std::cell::Cell;
use std::time::Duration;

testalloc::install!();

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
    testalloc::start();
    ex.step_until(Time::from_secs_f64(10.0)).unwrap();
    ex.run_realtime(&clock, &mut JumpSleeper, |now| {
        now >= Time::from_secs_f64(30.0)
    });
    assert_eq!(testalloc::stop(), 0);
    assert!(count.get() > 2000);
}
