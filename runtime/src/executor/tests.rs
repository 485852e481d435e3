use super::*;
use hal::ManualClock;
use std::cell::RefCell;
use std::rc::Rc;

type Log = Rc<RefCell<Vec<(&'static str, Time)>>>;

fn logger(log: &Log, name: &'static str) -> impl FnMut(Time) + 'static {
    let log = log.clone();
    move |t| log.borrow_mut().push((name, t))
}

fn three_rates(log: &Log) -> Executor<'static> {
    let mut ex = Executor::new(Time::ZERO);
    // The onboard rates: control 100 Hz, tracking 50 Hz, logic 10 Hz.
    let ms = Duration::from_millis;
    ex.add("control", ms(10), logger(log, "control")).unwrap();
    ex.add("tracking", ms(20), logger(log, "tracking")).unwrap();
    ex.add("logic", ms(100), logger(log, "logic")).unwrap();
    ex
}

#[test]
fn simulated_rates_and_order() {
    let log: Log = Rc::default();
    let mut ex = three_rates(&log);
    assert_eq!(
        ex.step_until(Time::from_secs_f64(1.0)).unwrap(),
        101 + 51 + 11
    );
    let log = log.borrow();
    let count = |n| log.iter().filter(|(m, _)| *m == n).count();
    assert_eq!(
        (count("control"), count("tracking"), count("logic")),
        (101, 51, 11)
    );
    // Ties at t = 0 and t = 100 ms go in registration order.
    assert_eq!(
        &log[..3],
        &[
            ("control", Time::ZERO),
            ("tracking", Time::ZERO),
            ("logic", Time::ZERO)
        ]
    );
    let at_100: Vec<_> = log
        .iter()
        .filter(|(_, t)| *t == Time::from_millis(100))
        .map(|(n, _)| *n)
        .collect();
    assert_eq!(at_100, ["control", "tracking", "logic"]);
    // Non-decreasing times; every run stamped with an exact multiple of its period.
    assert!(log.windows(2).all(|w| w[0].1 <= w[1].1));
    assert!(
        log.iter()
            .filter(|(n, _)| *n == "tracking")
            .all(|(_, t)| t.as_nanos() % 20_000_000 == 0)
    );
    let s = ex.stats(TaskId(2)).unwrap();
    assert_eq!(
        (s.runs, s.overruns, s.max_lateness),
        (11, 0, Duration::ZERO)
    );
    assert_eq!(s.last_release, Some(Time::from_secs_f64(1.0)));
    assert_eq!(ex.next_release(), Some(Time::from_millis(1010)));
}

#[test]
fn simulated_run_is_independent_of_step_granularity() {
    let (a, b): (Log, Log) = (Rc::default(), Rc::default());
    let mut ea = three_rates(&a);
    let mut eb = three_rates(&b);
    ea.add_with_offset(
        "offset",
        Duration::from_millis(30),
        Duration::from_millis(5),
        logger(&a, "offset"),
    )
    .unwrap();
    eb.add_with_offset(
        "offset",
        Duration::from_millis(30),
        Duration::from_millis(5),
        logger(&b, "offset"),
    )
    .unwrap();
    for k in 0..=2000u64 {
        ea.step_until(Time::from_micros(1000 * k + 1)).unwrap(); // 1 kHz plant steps, off the grid
    }
    eb.step_until(Time::from_millis(1000)).unwrap();
    eb.step_until(Time::from_millis(2000)).unwrap();
    assert_eq!(*a.borrow(), *b.borrow());
    assert_eq!(
        a.borrow().iter().find(|(n, _)| *n == "offset").unwrap().1,
        Time::from_millis(5)
    );
}

#[test]
fn a_task_added_later_starts_at_its_first_release() {
    let log: Log = Rc::default();
    let mut ex = Executor::new(Time::ZERO);
    ex.add("early", Duration::from_millis(100), logger(&log, "early"))
        .unwrap();
    ex.step_until(Time::from_millis(450)).unwrap();
    ex.add_starting_at(
        "late",
        Duration::from_millis(100),
        Time::from_millis(500),
        logger(&log, "late"),
    )
    .unwrap();
    ex.step_until(Time::from_millis(650)).unwrap();
    let late: Vec<_> = log
        .borrow()
        .iter()
        .filter(|(n, _)| *n == "late")
        .map(|(_, t)| *t)
        .collect();
    assert_eq!(late, [Time::from_millis(500), Time::from_millis(600)]);
}

#[test]
fn zero_period_is_rejected() {
    let mut ex = Executor::new(Time::ZERO);
    assert_eq!(
        ex.add("bad", Duration::ZERO, |_t: Time| {}),
        Err(ExecutorError::ZeroPeriod { name: "bad" })
    );
    assert!(ex.is_empty());
    assert!(matches!(
        ex.run_realtime(&ManualClock::default(), &mut JumpSleeper, |_| false),
        PlanEnd::NoTasks
    ));
}

#[test]
fn overruns_are_counted_with_a_jumping_clock() {
    let clock = ManualClock::default();
    let log: Log = Rc::default();
    let mut ex = Executor::new(Time::ZERO);
    let c = clock.clone();
    let l = log.clone();
    let a = ex
        .add("a", Duration::from_millis(10), move |t: Time| {
            l.borrow_mut().push(("a", t));
            // The third run takes 35 ms of (manual) time.
            if t == Time::from_millis(20) {
                c.advance(Duration::from_millis(35));
            }
        })
        .unwrap();
    let b = ex
        .add("b", Duration::from_millis(25), logger(&log, "b"))
        .unwrap();
    let end = ex.run_realtime(&clock, &mut JumpSleeper, |now| {
        now >= Time::from_millis(100)
    });
    assert!(matches!(end, PlanEnd::Stopped));

    let sa = ex.stats(a).unwrap();
    // a: 0, 10, 20 on time; release 20 runs to 55, past its deadline 30: an overrun, and 30, 40
    // came due meanwhile (skipped); the next run is for 50, the latest due, at 55 (5 ms late);
    // then 60, 70, 80, 90 on time; 100 is not run (stop).
    assert_eq!(sa.runs, 8);
    assert_eq!(
        (sa.overruns, sa.consecutive_overruns, sa.skipped_releases),
        (1, 0, 2)
    );
    assert_eq!(sa.max_lateness, Duration::from_millis(5));
    assert_eq!(sa.max_execution, Duration::from_millis(35));
    assert_eq!(sa.total_lateness_ns, 5_000_000);
    // b: 0 on time; release 25 starts at 55 (30 ms late) and ends past its deadline 50: an
    // overrun; 50 has come due, so it runs next (at 55, after a's 50: registration order); 75.
    let sb = ex.stats(b).unwrap();
    assert_eq!((sb.runs, sb.overruns, sb.skipped_releases), (4, 1, 0));
    assert_eq!(sb.max_lateness, Duration::from_millis(30));
    let bs: Vec<_> = log
        .borrow()
        .iter()
        .filter(|(n, _)| *n == "b")
        .map(|(_, t)| t.as_nanos() / 1_000_000)
        .collect();
    assert_eq!(bs, [0, 25, 50, 75]);
    let safety_view = ex.timing_handle(a).unwrap().loop_timing();
    assert_eq!(
        (safety_view.total_overruns, safety_view.consecutive_overruns),
        (1, 0)
    );
    let names: Vec<_> = ex.report().map(|(n, s)| (n, s.runs)).collect();
    assert_eq!(names, [("a", 8), ("b", 4)]);
}

#[test]
fn a_task_sees_its_own_lateness_and_safety_trips_on_it() {
    let clock = ManualClock::default();
    let mut ex = Executor::new(Time::ZERO);
    let seen: Rc<RefCell<Vec<safety::LoopTiming>>> = Rc::default();
    let handle: Rc<RefCell<Option<TimingHandle>>> = Rc::default();
    let (c, s, h) = (clock.clone(), seen.clone(), handle.clone());
    let id = ex
        .add("control", Duration::from_millis(10), move |t: Time| {
            if let Some(h) = h.borrow().as_ref() {
                s.borrow_mut().push(h.loop_timing());
            }
            // Runs 2..=4 each take 15 ms: every following start misses its deadline.
            if (10..=30).contains(&(t.as_nanos() / 1_000_000)) {
                c.advance(Duration::from_millis(15));
            }
        })
        .unwrap();
    *handle.borrow_mut() = ex.timing_handle(id);
    ex.run_realtime(&clock, &mut JumpSleeper, |now| {
        now >= Time::from_millis(120)
    });
    let seen = seen.borrow();
    let consecutive: Vec<u32> = seen.iter().map(|t| t.consecutive_overruns).collect();
    // Each task reads its state before its run. Release 0 on time; 10 runs 10→25, past its
    // deadline 20 (overrun 1); 20 starts at 25 and runs to 40, past 30 (overrun 2; 30 came due
    // and is skipped); 40 starts on time, ends on time (0 in a row again).
    assert_eq!(consecutive[..5], [0, 0, 1, 2, 0]);
    assert_eq!(*consecutive.last().unwrap(), 0);
    let cfg = safety::SafetyConfig {
        max_consecutive_overruns: 1,
        ..Default::default()
    };
    let mut mon = safety::SafetyMonitor::new(cfg).unwrap();
    let inp = safety::SafetyInputs {
        loop_timing: Some(seen[3]),
        ..safety::SafetyInputs::at(Time::from_millis(40))
    };
    assert!(matches!(
        mon.check(&inp).unwrap().reason,
        safety::StandstillReason::Overrun { consecutive: 2, .. }
    ));
}

#[test]
fn realtime_on_the_monotonic_clock() {
    let clock = hal::MonotonicClock::new();
    let runs = Rc::new(RefCell::new(0u32));
    let r = runs.clone();
    let mut ex = Executor::new(clock.now());
    let id = ex
        .add("tick", Duration::from_millis(2), move |_t: Time| {
            *r.borrow_mut() += 1
        })
        .unwrap();
    let stop_at = clock.now() + Duration::from_millis(20);
    ex.run_realtime(&clock, &mut ThreadSleeper::default(), |now| now >= stop_at);
    let n = *runs.borrow();
    // Releases at 0, 2, …, 18 ms (20 is past the stop): at most 10 (or 11 at the boundary);
    // a loaded machine may skip some, but absolute deadlines never run more.
    assert!((1..=11).contains(&n), "runs {n}");
    let s = ex.stats(id).unwrap();
    assert_eq!(s.runs, n as u64);
    assert!(s.runs + s.skipped_releases <= 11);
}

proptest::proptest! {
    /// Against brute force: every release `start + offset + k·period ≤ T`, sorted by (time,
    /// registration index), whatever the step granularity.
    #[test]
    fn simulated_order_matches_brute_force(
        specs in proptest::collection::vec((1u64..50, 0u64..30), 1..6),
        steps in proptest::collection::vec(1u64..40, 1..30),
    ) {
        let log: Log = Rc::default();
        let names = ["t0", "t1", "t2", "t3", "t4", "t5"];
        let mut ex = Executor::new(Time::from_millis(7));
        for (i, (p, o)) in specs.iter().enumerate() {
            ex.add_with_offset(names[i], Duration::from_millis(*p), Duration::from_millis(*o), logger(&log, names[i]))
                .unwrap();
        }
        let mut t = 7;
        for s in &steps {
            t += s;
            ex.step_until(Time::from_millis(t)).unwrap();
        }
        let mut want = Vec::new();
        for (i, (p, o)) in specs.iter().enumerate() {
            let mut r = 7 + o;
            while r <= t {
                want.push((r, i));
                r += p;
            }
        }
        want.sort();
        let want: Vec<_> = want.into_iter().map(|(r, i)| (names[i], Time::from_millis(r))).collect();
        proptest::prop_assert_eq!(&*log.borrow(), &want);
    }
}
