//! Faults in the hardware loop: CAN heartbeat loss (both ways), I²C errors of the FX29 on the
//! load-cell path, stale tracking and loop overruns each zero the wheel commands (standstill)
//! within one tick, and the reason is logged.
//!
//! Fault-injecting mocks: an FX29 on a fake I²C bus that NACKs on demand, the mock HAL's
//! motors and tracking, the HIL rig paused or the robot loop paused on the in-memory CAN bus,
//! and the real-time loop's `Tick` with overruns.

use control::robot::{Assignment, Mode, RobotConfig, RobotController, TickReport};
use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};
use geometry::{ContactParams, FeasibleSet, Polygon, Pose2, Vec2};
use hal::fx29::{Fx29, Fx29Config};
use hal::mock::{MockHal, MockMotors, MockTracking, MotorCommandKind};
use hal::{Clock, Hal, LoadCell, ManualClock};
use hil_rig::loopback::{Loopback, LoopbackSetup};
use runtime::rt::{RtConfig, RtLoop, Tick};
use safety::StandstillReason;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

// ---------------------------------------------------------------------------------------------
// Log capture: the reason must be in the logs, not only in the status.

#[derive(Clone, Default)]
struct Logs(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for Logs {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for Logs {
    type Writer = Logs;
    fn make_writer(&'a self) -> Logs {
        self.clone()
    }
}

impl Logs {
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
    }
}

fn capture() -> (Logs, tracing::subscriber::DefaultGuard) {
    let logs = Logs::default();
    let sub = tracing_subscriber::fmt()
        .with_writer(logs.clone())
        .with_ansi(false)
        .finish();
    (logs.clone(), tracing::subscriber::set_default(sub))
}

fn assert_logged(logs: &Logs, reason: &StandstillReason) {
    let text = logs.text();
    assert!(
        text.contains("standstill latched") && text.contains(&reason.to_string()),
        "reason {reason} not logged:\n{text}"
    );
}

// ---------------------------------------------------------------------------------------------
// A robot on the mock HAL (motors, tracking) with any load cell, navigating towards an object.

/// An FX29 on a fake I²C bus: answers every measurement with `counts`, or NACKs while `nack`.
#[derive(Clone)]
struct FakeFx29Bus {
    nack: Arc<AtomicBool>,
    counts: u16,
}

impl ErrorType for FakeFx29Bus {
    type Error = ErrorKind;
}

impl I2c for FakeFx29Bus {
    fn transaction(&mut self, address: u8, ops: &mut [Operation<'_>]) -> Result<(), ErrorKind> {
        assert_eq!(address, 0x28);
        if self.nack.load(Ordering::Relaxed) {
            return Err(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address));
        }
        for op in ops {
            if let Operation::Read(buf) = op {
                // Status 0 (valid), 14 bits of counts, big-endian.
                buf[0] = ((self.counts >> 8) as u8) & 0x3F;
                buf[1] = (self.counts & 0xFF) as u8;
            }
        }
        Ok(())
    }
}

struct MockRobot<L> {
    mock: MockHal,
    hal: Hal<MockMotors, L, MockTracking, ManualClock>,
    ctrl: RobotController,
    tracking_on: bool,
    ticks: u64,
    last_frame: Option<hal::Time>,
}

impl<L: LoadCell> MockRobot<L> {
    fn new(load_cell: impl FnOnce(ManualClock) -> L) -> Self {
        let mock = MockHal::new();
        let m = mock.hal();
        let hal = Hal::new(m.motors, load_cell(mock.clock.clone()), m.tracking, m.clock);
        let shape = Polygon::rectangle(0.6, 0.4).unwrap();
        let params = ContactParams::default();
        let set = FeasibleSet::new(&shape, &params).unwrap();
        let mut ctrl = RobotController::new(
            0,
            RobotConfig::default(),
            &shape,
            params.offset(),
            runtime::rt::bench::object_path(),
        )
        .unwrap();
        let target = set.closest(Vec2::new(-1.0, 0.0)).unwrap();
        ctrl.assign(Assignment::new(1, 0, &[target.generator()], &[5.0], target, &[]).unwrap());
        Self {
            mock,
            hal,
            ctrl,
            tracking_on: true,
            ticks: 0,
            last_frame: None,
        }
    }

    /// 10 ms on: a tracking frame every other tick (50 Hz), then a controller tick.
    fn step(&mut self) -> TickReport {
        self.mock.clock.advance(Duration::from_millis(10));
        let now = self.mock.clock.now();
        if self.tracking_on && self.ticks.is_multiple_of(2) {
            // The robot stays where it is (the mock has no physics): it keeps navigating.
            self.mock.tracking.push_poses(
                now,
                Pose2::new(0.8, 1.5, 0.0),
                runtime::rt::bench::OBJECT,
            );
            self.last_frame = Some(now);
        }
        self.ticks += 1;
        self.ctrl.tick(&mut self.hal)
    }

    /// Past the start-up grace and the tare, driving.
    fn drive(&mut self) {
        for _ in 0..150 {
            self.step();
        }
        assert_eq!(self.ctrl.mode(), Mode::Navigate);
        let last = self.mock.motors.last().unwrap();
        assert_eq!(last.kind, MotorCommandKind::Set);
        assert!(
            last.rad_s.iter().any(|w| w.abs() > 0.1),
            "driving: {last:?}"
        );
    }

    /// The tick that latched: a standstill with its reason, and the motors got a zero command
    /// in that same tick.
    fn assert_stopped_in(&self, r: &TickReport) -> StandstillReason {
        let ev = r.standstill.expect("standstill latched in this tick");
        assert_eq!(self.ctrl.mode(), Mode::Standstill);
        let last = self.mock.motors.last().unwrap();
        assert_eq!(last.stamp, self.mock.clock.now(), "commanded in this tick");
        assert_eq!((last.kind, last.rad_s), (MotorCommandKind::Stop, [0.0; 4]));
        ev.reason
    }
}

#[test]
fn fx29_i2c_nack_stops_the_wheels_in_the_same_tick() {
    let (logs, _g) = capture();
    let nack = Arc::new(AtomicBool::new(false));
    let bus = FakeFx29Bus {
        nack: nack.clone(),
        counts: 1000 + 50,
    };
    let mut r = MockRobot::new(|clock| Fx29::new(bus, clock, Fx29Config::default()).unwrap());
    r.drive();
    nack.store(true, Ordering::Relaxed);
    let rep = r.step();
    let reason = r.assert_stopped_in(&rep);
    assert!(
        matches!(reason, StandstillReason::LoadCellFault { .. }),
        "{reason:?}"
    );
    assert_logged(&logs, &reason);
    // The bus recovers, the latch holds.
    nack.store(false, Ordering::Relaxed);
    for _ in 0..20 {
        r.step();
        assert_eq!(r.mock.motors.last().unwrap().kind, MotorCommandKind::Stop);
    }
}

#[test]
fn stale_tracking_stops_the_wheels_within_one_tick_of_the_limit() {
    let (logs, _g) = capture();
    let mut r = MockRobot::new(|clock| {
        let m = MockHal::with_clock(clock);
        m.load_cell.set_constant(Some(0.4));
        m.load_cell
    });
    r.drive();
    r.tracking_on = false;
    let last = r.last_frame.unwrap();
    let limit = RobotConfig::default().safety.tracking_max_age_s;
    let rep = loop {
        let rep = r.step();
        if rep.standstill.is_some() {
            break rep;
        }
        assert!(r.mock.clock.now().secs_since(last) <= limit + 1e-9);
    };
    let age = r.mock.clock.now().secs_since(last);
    assert!(
        age > limit && age <= limit + 0.01 + 1e-9,
        "tripped at {age} s"
    );
    let reason = r.assert_stopped_in(&rep);
    assert!(matches!(reason, StandstillReason::TrackingStale { .. }));
    assert_logged(&logs, &reason);
}

#[test]
fn loop_overruns_reported_by_the_rt_loop_stop_the_wheels_in_the_next_tick() {
    let (logs, _g) = capture();
    let mut r = MockRobot::new(|clock| {
        let m = MockHal::with_clock(clock);
        m.load_cell.set_constant(Some(0.4));
        m.load_cell
    });
    r.drive();
    let max = RobotConfig::default().safety.max_consecutive_overruns;
    // What the RT loop hands the body after `max` late releases in a row.
    let tick = Tick {
        index: 151,
        deadline_ns: 0,
        lateness_ns: 2_000_000,
        overruns: u64::from(max),
        consecutive_overruns: max,
    };
    r.ctrl.set_loop_timing(tick.loop_timing());
    let rep = r.step();
    let reason = r.assert_stopped_in(&rep);
    assert_eq!(
        reason,
        StandstillReason::Overrun {
            consecutive: max,
            lateness_s: 0.002
        }
    );
    assert_logged(&logs, &reason);
}

#[test]
fn the_rt_loop_reports_real_overruns_to_the_body() {
    // A body that takes three periods: the next release sees the overrun (lower bounds only,
    // no timing assertions).
    let mut seen = Vec::with_capacity(16);
    RtLoop::new(RtConfig {
        rate_hz: 200.0,
        priority: None,
        cpu: None,
        lock_memory: false,
        spin_us: 0,
    })
    .unwrap()
    .run(|t| {
        seen.push(t.loop_timing());
        if (3..6).contains(&t.index) {
            std::thread::sleep(Duration::from_millis(15));
        }
        if t.index >= 7 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert!(seen[6].consecutive_overruns >= 3, "{seen:?}");
    assert!(seen[6].total_overruns >= 3);
}

// ---------------------------------------------------------------------------------------------
// CAN: the robot over the in-memory bus with the HIL rig.

fn pushing() -> Loopback {
    let setup = LoopbackSetup::new(scenario::builtin::builtin(scenario::builtin::DEFAULT).unwrap());
    let mut lb = Loopback::new(&setup).unwrap();
    for _ in 0..20_000 {
        lb.step().unwrap();
        if lb.ctrl.mode() == Mode::Push {
            break;
        }
    }
    for _ in 0..500 {
        lb.step().unwrap();
    }
    assert_eq!(lb.ctrl.mode(), Mode::Push);
    assert!(lb.plant_wheel_command().iter().any(|w| w.abs() > 1e-3));
    lb
}

#[test]
fn rig_silence_stops_the_robot_within_one_tick_of_the_feedback_timeout() {
    let (logs, _g) = capture();
    let mut lb = pushing();
    // Align to just after a robot tick, then the rig (drive, load cell, heartbeat) goes quiet.
    while lb.step().unwrap().is_none() {}
    lb.rig_running = false;
    let timeout = (hal::can::CanNodeConfig::default().feedback_timeout_s * 1000.0).round() as u64;
    let mut ms = 0u64;
    let rep = loop {
        ms += 1;
        if let Some(r) = lb.step().unwrap()
            && r.standstill.is_some()
        {
            break r;
        }
        assert!(ms <= timeout + 10, "no standstill {ms} ms into the silence");
    };
    // Safety's own load-cell staleness watch (load_cell_max_age_s = 50 ms) may see the silence
    // on the same tick as the CAN feedback timeout; either way it is the silence that trips.
    assert!(ms + 10 > timeout, "tripped at {ms} ms, before any timeout");
    let reason = rep.standstill.unwrap().reason;
    assert_eq!(lb.ctrl.mode(), Mode::Standstill);
    assert_logged(&logs, &reason);
    // The stop went out in that tick: once the rig listens again, its first step zeroes the
    // wheels (the robot has not ticked in between).
    lb.rig_running = true;
    lb.robot_running = false;
    let stops = lb.rig.stats().stops;
    lb.step().unwrap();
    assert_eq!(lb.rig.stats().stops, stops + 1, "a stop frame was queued");
    assert_eq!(lb.plant_wheel_command(), [0.0; 4]);
}

#[test]
fn robot_silence_stops_the_drive_after_the_drive_timeout() {
    let (logs, _g) = capture();
    let mut lb = pushing();
    while lb.step().unwrap().is_none() {}
    lb.robot_running = false;
    let timeout_ms = (hal::can::protocol::DRIVE_TIMEOUT_S * 1000.0).round() as u64;
    let mut ms = 0u64;
    while !lb.rig.is_stopped() {
        lb.step().unwrap();
        ms += 1;
        assert!(ms <= timeout_ms + 2, "drive still running {ms} ms in");
    }
    assert!(ms > timeout_ms - 1, "stopped at {ms} ms");
    assert_eq!(lb.plant_wheel_command(), [0.0; 4]);
    assert_eq!(lb.rig.stats().timeouts, 1);
    assert!(logs.text().contains("wheels stopped"), "{}", logs.text());
}
