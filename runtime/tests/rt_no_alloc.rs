//! The real-time loop allocates nothing per tick (docs/architecture.md §5), proved with a counting
//! global allocator: the loop machinery with the robot-like tick body (RobotController on the mock
//! HAL plus the allocation QP). The robot binary's release with its bus traffic is
//! `rt_bridge_no_alloc.rs`.

use runtime::rt::bench::TickBody;
use runtime::rt::{RtConfig, RtLoop};
use std::ops::ControlFlow;
use std::time::Duration;

testalloc::install!();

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
    let mut body = TickBody::new(Duration::from_millis(1)).unwrap();
    // Warm up outside the measured window (first ticks tare, size buffers).
    for _ in 0..100 {
        body.tick();
    }
    let mut allocated = None;
    RtLoop::new(cfg())
        .unwrap()
        .run(|t| {
            if t.index == 10 {
                // Counted on the loop's own thread, from this release to release 300.
                testalloc::start();
            }
            body.tick();
            if t.index == 300 {
                allocated = Some(testalloc::stop());
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(allocated, Some(0), "allocations in 290 ticks");
}
