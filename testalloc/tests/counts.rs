//! The counter sees allocations, reallocations and zeroed allocations of its own thread, not
//! those of other threads, and nothing when the code allocates nothing.

testalloc::install!();

#[test]
fn counts_this_threads_allocations_only() {
    let (v, n) = testalloc::count(|| {
        let mut v: Vec<u64> = Vec::with_capacity(1);
        v.extend([1, 2, 3]);
        let z = vec![0u8; 64];
        (v, z)
    });
    // with_capacity, the growth (realloc), the zeroed vec.
    assert!(n >= 3, "{n}");
    drop(v);

    // A first spawn outside the count, so one-time set-up of threads is not compared below.
    std::thread::scope(|s| {
        s.spawn(|| ());
    });
    let (_, n) = testalloc::count(|| {
        std::hint::black_box((0..100u64).sum::<u64>());
        // Another thread's allocations do not count here.
        std::thread::scope(|s| {
            s.spawn(|| std::hint::black_box(vec![1u8; 1000]));
        });
    });
    // Spawning allocates on this thread (the thread's handle); the child's vector does not
    // count: compare with the same spawn allocating nothing.
    let (_, spawn_only) = testalloc::count(|| {
        std::thread::scope(|s| {
            s.spawn(|| ());
        });
    });
    assert_eq!(n, spawn_only);

    let (_, n) = testalloc::count(|| std::hint::black_box([0u8; 256]).len());
    assert_eq!(n, 0);
}
