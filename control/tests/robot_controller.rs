//! One robot through every mode of docs/architecture.md §4 "Robot modes", on the `MockHal` with
//! a closed-loop fake world (`support/robot_world.rs`): the robot moves by its own wheel
//! commands, the load cell reads the sensor tip's penetration into the object, tracking arrives
//! at 50 Hz. Faults: stale tracking, load-cell read errors and NaN samples.
//!
//! Independent truth: the pushing force is checked against the allocation QP solved with
//! `ClarabelAllocator` (the interior-point reference) on the same problem; poses against the
//! world's own geometry; the standstill timing against `safety.tracking_max_age_s`.

#[path = "support/robot_world.rs"]
mod world;

use control::allocation::{AllocationProblem, ClarabelAllocator, allocate_within_reach};
use control::robot::{
    Mode, RobotConfig, RobotController, TickReport, Transition, TransitionReason,
};
use geometry::{Pose2, Vec3, wrap_angle};
use hal::mock::{LoadCellFault, MotorCommandKind};
use hal::{Device, HalError, Time};
use safety::{Body, LoadCellFaultKind, StandstillReason};
use world::{Formation, World};

/// The desired wrench in S the tests push with (mostly +x, a little +y and torque).
const F_D: Vec3 = Vec3::new(3.0, 0.2, 0.05);

struct Run {
    world: World,
    ctrl: RobotController,
    cfg: RobotConfig,
    log: Vec<(Time, Transition)>,
}

impl Run {
    fn new() -> Self {
        let cfg = RobotConfig::default();
        let world = World::new(Pose2::new(0.9, 1.2, 0.3));
        let ctrl = world.controller(cfg.clone());
        Run {
            world,
            ctrl,
            cfg,
            log: Vec::new(),
        }
    }

    fn step(&mut self) -> TickReport {
        let r = self.world.step(&mut self.ctrl);
        if let Some(t) = r.transition {
            self.log.push((self.world.now(), t));
        }
        r
    }

    fn steps(&mut self, n: usize) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Ticks until the controller enters `mode`; returns that tick's transition.
    fn until_mode(&mut self, mode: Mode, max_s: f64) -> Transition {
        let max = (max_s / world::DT).round() as usize;
        for _ in 0..max {
            if let Some(t) = self.step().transition
                && t.to == mode
            {
                return t;
            }
        }
        panic!(
            "did not reach {mode} within {max_s} s; mode {}, log {:?}",
            self.ctrl.mode(),
            self.log
        );
    }

    fn mode(&self) -> Mode {
        self.ctrl.mode()
    }

    /// Idle (tare) → Navigate → Approach → Contact → Push with the five-robot formation.
    fn drive_to_push(&mut self) -> Formation {
        self.steps(60);
        assert_eq!(self.mode(), Mode::Idle);
        let f = Formation::five(&self.world);
        self.ctrl.assign(f.assignment(1));
        self.until_mode(Mode::Approach, 15.0);
        self.until_mode(Mode::Contact, 5.0);
        self.send_wrench(F_D);
        self.ctrl.set_team_ready(true);
        self.until_mode(Mode::Push, 1.0);
        // Let the force loop settle.
        self.steps(200);
        assert_eq!(self.mode(), Mode::Push, "log {:?}", self.log);
        f
    }

    /// The 10 Hz logic starts sending `f_d` now (and keeps sending it through the world).
    fn send_wrench(&mut self, f_d: Vec3) {
        self.world.wrench = Some(f_d);
        self.ctrl.set_wrench(f_d, self.world.now());
    }

    fn last_motor_command_is_stop(&self) -> bool {
        self.world
            .mock
            .motors
            .last()
            .is_some_and(|c| c.kind == MotorCommandKind::Stop && c.rad_s == [0.0; 4])
    }
}

/// Slot 0's force from the reference QP solver, floored at the preload.
fn reference_force(f: &Formation, f_d: Vec3, preload: f64) -> f64 {
    let columns = f.columns();
    let problem = AllocationProblem {
        grasp: &columns,
        f_d,
        f_max: &f.f_max,
    };
    let mut out = vec![0.0; columns.len()];
    // The robot exerts the part of the wrench within the formation's reach; the reference
    // solver finds it the same way.
    let mut clarabel = ClarabelAllocator::new(RobotConfig::default().allocation).unwrap();
    allocate_within_reach(&mut clarabel, &problem, &mut out).unwrap();
    out[0].max(preload)
}

#[test]
fn every_transition_of_a_transport_cycle_with_its_reason() {
    use TransitionReason as R;
    let mut run = Run::new();
    let m = run.cfg.modes.clone();

    // Idle while the load cell tares (away from the object): wheels stopped.
    run.steps(60);
    assert_eq!(run.mode(), Mode::Idle);
    assert!(run.log.is_empty());
    assert!(run.world.mock.motors.is_stopped());
    assert!(
        run.ctrl.status().f_meas.abs() < 1e-9,
        "tare removes the {} N offset",
        world::BIAS
    );

    // Idle → Navigate on assign.
    let five = Formation::five(&run.world);
    run.ctrl.assign(five.assignment(1));
    let t = run.step().transition.expect("assign starts navigation");
    assert_eq!(
        (t.from, t.to, t.reason),
        (Mode::Idle, Mode::Navigate, R::AssignmentReceived)
    );

    // Navigate → Approach at the pre-contact pose.
    let t = run.until_mode(Mode::Approach, 15.0);
    assert_eq!(t.reason, R::PreContactReached);
    let pre = five.pre_contact_w(&run.world.object, m.standoff);
    let r = run.world.robot;
    // The decision used the pose of the tick before this one's motion: allow one tick of travel.
    let slack = 0.25 * world::DT;
    assert!(
        (r.position() - pre.position()).norm() < m.pre_contact_tolerance + slack,
        "robot {r:?} vs pre-contact {pre:?}"
    );
    assert!(wrap_angle(r.theta - pre.theta).abs() < m.pre_contact_heading_tolerance + 0.01);
    assert_eq!(run.ctrl.status().f_des, 0.0);
    assert!(run.world.contact_force() == 0.0, "still off the object");

    // Approach → Contact when the load cell reads contact.
    let t = run.until_mode(Mode::Contact, 5.0);
    assert_eq!(t.reason, R::ContactDetected);
    assert!(
        run.world.contact_force() >= run.cfg.contact.on_threshold_n,
        "contact is reported only once the sensor feels it: {} N",
        run.world.contact_force()
    );

    // Contact holds the preload and waits for the team.
    // The force loop's slow pole is at ≈ −1/s for this stiffness: give it 4 s.
    for _ in 0..400 {
        assert_eq!(run.step().transition, None, "waits for set_team_ready");
        assert_eq!(run.ctrl.status().f_des, m.preload);
    }
    assert!(run.ctrl.status().near_target);
    assert!(
        (run.world.contact_force() - m.preload).abs() < 0.03,
        "preload held: {} N",
        run.world.contact_force()
    );

    // Contact → Push on team ready; f_des is the QP's component for slot 0.
    run.send_wrench(F_D);
    run.ctrl.set_team_ready(true);
    let t = run.step().transition.expect("team ready starts pushing");
    assert_eq!(
        (t.from, t.to, t.reason),
        (Mode::Contact, Mode::Push, R::TeamReady)
    );
    let f_ref = reference_force(&five, F_D, m.preload);
    assert!(
        f_ref > m.preload + 0.2,
        "the test pushes harder than the preload: {f_ref}"
    );
    for _ in 0..500 {
        assert_eq!(run.step().transition, None);
        let s = run.ctrl.status();
        assert!(
            (s.f_des - f_ref).abs() < 1e-6,
            "f_des {} vs clarabel {f_ref}",
            s.f_des
        );
        assert!(!s.allocation_infeasible);
    }
    assert!(
        (run.world.contact_force() - f_ref).abs() < 0.02 * f_ref,
        "force tracks f_des: {} vs {f_ref}",
        run.world.contact_force()
    );

    // The object creeps away in the pushing direction: the feed-forward keeps the force.
    run.world.object_velocity = geometry::Vec2::new(0.01, 0.0);
    for _ in 0..200 {
        assert_eq!(run.step().transition, None);
    }
    assert!(
        (run.world.contact_force() - f_ref).abs() < 0.1 * f_ref,
        "force with a moving object: {} vs {f_ref}",
        run.world.contact_force()
    );
    run.world.object_velocity = geometry::Vec2::zeros();

    // Contact lost in Push → Approach; found again → Contact → Push. The object is taken away
    // (its contact switched off) and put back 2 cm further along the push, as an object that
    // slid away from this robot would be: the robot must close the gap gently.
    run.world.contact_enabled = false;
    let away = (run.world.object.position() - run.world.robot.position()).normalize() * 0.02;
    run.world.object = Pose2::new(
        run.world.object.x + away.x,
        run.world.object.y + away.y,
        run.world.object.theta,
    );
    // Judged on the moving average (it must first drain the force), then debounced:
    // `off_count` samples below the release threshold.
    let lost_after_s =
        run.cfg.force_filter.window_s + (run.cfg.contact.off_count + 2) as f64 * world::DT;
    let t = run.until_mode(Mode::Approach, lost_after_s);
    assert_eq!((t.from, t.reason), (Mode::Push, R::ContactLost));
    run.world.contact_enabled = true;
    let t = run.until_mode(Mode::Contact, 2.0);
    assert_eq!(t.reason, R::ContactDetected);
    let t = run.step().transition.expect("the team is still ready");
    assert_eq!((t.to, t.reason), (Mode::Push, R::TeamReady));
    run.steps(100);

    // A new position elsewhere on the edge → Reorganize → (backed off) → Navigate → … → Push.
    let four = Formation::four_moved(&run.world);
    run.ctrl.assign(four.assignment(2));
    let t = run
        .step()
        .transition
        .expect("a new place releases the object");
    assert_eq!(
        (t.from, t.to, t.reason),
        (Mode::Push, Mode::Reorganize, R::FormationChanged)
    );
    assert_eq!(
        run.ctrl.assignment().unwrap().formation_id,
        1,
        "backs off the old place first"
    );
    let t = run.until_mode(Mode::Navigate, 3.0);
    assert_eq!(t.reason, R::BackedOff);
    assert_eq!(run.ctrl.assignment().unwrap().formation_id, 2);
    assert_eq!(run.world.contact_force(), 0.0);
    let tip_x = run.world.robot.x + World::offset();
    let edge_x = run.world.object.x - world::WIDTH / 2.0;
    assert!(
        edge_x - tip_x >= 0.8 * m.standoff - 0.01,
        "sensor {} m off the edge",
        edge_x - tip_x
    );
    let t = run.until_mode(Mode::Approach, 10.0);
    assert_eq!(t.reason, R::PreContactReached);
    let pre = four.pre_contact_w(&run.world.object, m.standoff);
    assert!((run.world.robot.position() - pre.position()).norm() < m.pre_contact_tolerance + slack);
    run.until_mode(Mode::Contact, 5.0);
    run.until_mode(Mode::Push, 0.1);
    run.steps(100);
    let f_ref4 = reference_force(&four, F_D, m.preload);
    assert!((run.ctrl.status().f_des - f_ref4).abs() < 1e-6);

    // The whole log: every transition, in order, each with its reason.
    let got: Vec<_> = run
        .log
        .iter()
        .map(|(_, t)| (t.from, t.to, t.reason))
        .collect();
    use Mode::*;
    let expected = vec![
        (Idle, Navigate, R::AssignmentReceived),
        (Navigate, Approach, R::PreContactReached),
        (Approach, Contact, R::ContactDetected),
        (Contact, Push, R::TeamReady),
        (Push, Approach, R::ContactLost),
        (Approach, Contact, R::ContactDetected),
        (Contact, Push, R::TeamReady),
        (Push, Reorganize, R::FormationChanged),
        (Reorganize, Navigate, R::BackedOff),
        (Navigate, Approach, R::PreContactReached),
        (Approach, Contact, R::ContactDetected),
        (Contact, Push, R::TeamReady),
    ];
    assert_eq!(got, expected);
    for (_, t) in &run.log {
        assert!(!t.reason.to_string().is_empty());
    }
}

/// Checks the standstill is a stop, latched while the fault is gone, and cleared only
/// explicitly (back to Idle, assignment kept, Navigate next).
fn assert_latched_then_clear(run: &mut Run) {
    assert_eq!(run.mode(), Mode::Standstill);
    assert!(
        run.last_motor_command_is_stop(),
        "{:?}",
        run.world.mock.motors.last()
    );
    let reason = run
        .ctrl
        .status()
        .standstill
        .expect("status carries the reason");
    run.world.tracking_on = true;
    run.world.force_from_world = true;
    run.world.mock.load_cell.set_persistent_fault(None);
    for _ in 0..100 {
        let r = run.step();
        assert_eq!(r.transition, None, "latched");
        assert!(run.last_motor_command_is_stop());
    }
    assert_eq!(run.ctrl.status().standstill, Some(reason));
    let t = run.ctrl.clear_standstill().expect("clears a standstill");
    assert_eq!(
        (t.from, t.to, t.reason),
        (Mode::Standstill, Mode::Idle, TransitionReason::Cleared)
    );
    let t = run.step().transition.expect("the assignment is kept");
    assert_eq!(
        (t.to, t.reason),
        (Mode::Navigate, TransitionReason::AssignmentReceived)
    );
    assert_eq!(run.ctrl.status().standstill, None);
}

#[test]
fn tracking_stale_trips_standstill_within_one_tick_after_the_limit() {
    let mut run = Run::new();
    run.drive_to_push();
    let limit = run.cfg.safety.tracking_max_age_s;
    // Stop right after a frame was sent.
    while run.world.ticks % 2 != 1 {
        run.step();
    }
    run.world.tracking_on = false;
    let last = run.world.last_tracking.unwrap();
    let t = loop {
        if let Some(t) = run.step().transition {
            break t;
        }
        assert!(
            run.world.now().secs_since(last) <= limit + 1e-9,
            "not tripped in time"
        );
    };
    let age = run.world.now().secs_since(last);
    assert!(
        age > limit && age <= limit + world::DT + 1e-9,
        "tripped at age {age} s"
    );
    assert_eq!(t.from, Mode::Push);
    match t.reason {
        TransitionReason::Safety(StandstillReason::TrackingStale { body, age_s }) => {
            assert_eq!(body, Body::Robot);
            assert!((age_s - age).abs() < 1e-9);
        }
        other => panic!("unexpected reason {other:?}"),
    }
    assert_latched_then_clear(&mut run);
}

#[test]
fn tracking_stale_trips_standstill_from_every_moving_mode() {
    for mode in [Mode::Navigate, Mode::Approach, Mode::Contact] {
        let mut run = Run::new();
        // Past the start-up grace, in which tracking is not watched yet.
        let grace = (run.cfg.modes.startup_grace / world::DT) as usize;
        run.steps(grace + 10);
        run.ctrl.assign(Formation::five(&run.world).assignment(1));
        run.until_mode(mode, 15.0);
        run.world.tracking_on = false;
        let blind_at = run.world.now();
        // Blind: the robot holds (modes.tracking_hold_s) and latches only at the safety limit.
        let latch = run.cfg.safety.tracking_max_age_s;
        let t = run.until_mode(Mode::Standstill, latch + 0.1);
        let blind_for = run.world.now().secs_since(blind_at);
        assert!(
            blind_for >= latch - 0.03,
            "latched after {blind_for} s blind, before the {latch} s limit"
        );
        assert_eq!(t.from, mode);
        assert!(matches!(
            t.reason,
            TransitionReason::Safety(StandstillReason::TrackingStale { .. })
        ));
        assert_latched_then_clear(&mut run);
    }
}

#[test]
fn load_cell_read_error_trips_standstill_at_once() {
    let mut run = Run::new();
    run.drive_to_push();
    run.world.force_from_world = false;
    run.world
        .mock
        .load_cell
        .push_fault(LoadCellFault::ReadError(HalError::Timeout {
            device: Device::LoadCell,
        }));
    let r = run.step();
    let t = r
        .transition
        .expect("the read error stops the robot in the same tick");
    assert_eq!(
        (t.from, t.to, t.reason),
        (
            Mode::Push,
            Mode::Standstill,
            TransitionReason::Safety(StandstillReason::LoadCellFault {
                kind: LoadCellFaultKind::ReadError
            })
        )
    );
    assert_eq!(r.standstill.map(|e| e.reason), Some(t.reason_standstill()));
    assert_latched_then_clear(&mut run);
}

#[test]
fn nan_load_cell_samples_trip_standstill() {
    let mut run = Run::new();
    run.drive_to_push();
    let max = run.cfg.safety.load_cell_max_rejections;
    run.world.force_from_world = false;
    run.world
        .mock
        .load_cell
        .set_persistent_fault(Some(LoadCellFault::Nan));
    let mut ticks = 0;
    let t = loop {
        ticks += 1;
        if let Some(t) = run.step().transition {
            break t;
        }
        assert!(ticks < max, "no standstill after {ticks} NaN samples");
    };
    assert_eq!(ticks, max, "the {max}th rejected sample trips");
    assert_eq!(
        t.reason,
        TransitionReason::Safety(StandstillReason::LoadCellFault {
            kind: LoadCellFaultKind::Rejections { consecutive: max }
        })
    );
    assert_latched_then_clear(&mut run);
}

trait ReasonOf {
    fn reason_standstill(&self) -> StandstillReason;
}

impl ReasonOf for Transition {
    fn reason_standstill(&self) -> StandstillReason {
        match self.reason {
            TransitionReason::Safety(r) => r,
            other => panic!("not a safety transition: {other:?}"),
        }
    }
}

#[test]
fn tick_report_names_a_standstill_only_on_the_tick_it_latches() {
    // TickReport::standstill is documented as "newly latched this tick": a node that logs or
    // broadcasts it must see it once, not at 100 Hz for as long as the latch holds.
    let mut run = Run::new();
    run.drive_to_push();
    run.world.tracking_on = false;
    let mut seen = Vec::new();
    let ticks = ((run.cfg.safety.tracking_max_age_s + 0.5) / world::DT) as usize;
    for _ in 0..ticks {
        let r = run.step();
        if let Some(e) = r.standstill {
            seen.push((run.world.now(), e));
        }
    }
    assert_eq!(run.mode(), Mode::Standstill);
    assert_eq!(
        seen.len(),
        1,
        "reported on every latched tick: {} times",
        seen.len()
    );
    assert_eq!(seen[0].1.at, seen[0].0);
}

#[test]
fn load_cell_not_ready_is_transient_but_a_silent_cell_still_trips() {
    // HalError::is_transient: NotReady means "no data yet, try again next tick" (the FX29's
    // first read after a restart), not a fault. A cell that stays silent is caught by the
    // staleness watch instead.
    let not_ready = || {
        LoadCellFault::ReadError(HalError::NotReady {
            device: Device::LoadCell,
        })
    };
    let mut run = Run::new();
    run.drive_to_push();
    run.world.force_from_world = false;
    run.world.mock.load_cell.push_fault(not_ready());
    assert_eq!(run.step().transition, None, "one NotReady is no fault");
    run.world.force_from_world = true;
    run.steps(50);
    assert_eq!(run.mode(), Mode::Push);

    run.world.force_from_world = false;
    run.world
        .mock
        .load_cell
        .set_persistent_fault(Some(not_ready()));
    let max_age = run.cfg.safety.load_cell_max_age_s;
    let ticks = (max_age / world::DT).round() as usize + 1;
    let mut tripped = None;
    for k in 1..=ticks {
        if let Some(t) = run.step().transition {
            tripped = Some((k, t));
            break;
        }
    }
    let (k, t) = tripped.expect("a silent load cell stops the robot");
    assert_eq!(k, ticks, "first tick past load_cell_max_age_s");
    assert_eq!(
        t.reason,
        TransitionReason::Safety(StandstillReason::LoadCellFault {
            kind: LoadCellFaultKind::Stale
        })
    );
    assert_latched_then_clear(&mut run);
}

#[test]
fn stale_wrench_in_push_and_a_peer_request_trip_standstill() {
    let mut run = Run::new();
    run.drive_to_push();
    run.world.wrench = None;
    let t = run.until_mode(Mode::Standstill, run.cfg.safety.wrench_max_age_s + 0.2);
    match t.reason {
        TransitionReason::Safety(StandstillReason::WrenchStale { age_s }) => {
            let limit = run.cfg.safety.wrench_max_age_s;
            assert!(
                age_s > limit && age_s <= limit + world::DT + 1e-9,
                "age {age_s}"
            );
        }
        other => panic!("unexpected reason {other:?}"),
    }
    run.world.wrench = Some(F_D);
    assert_latched_then_clear(&mut run);

    let mut run = Run::new();
    run.drive_to_push();
    run.ctrl
        .request_standstill(safety::ExternalSource::Peer { robot: 3 }, run.world.now());
    let t = run
        .step()
        .transition
        .expect("a peer's standstill stops this robot at once");
    assert_eq!(
        t.reason,
        TransitionReason::Safety(StandstillReason::External(safety::ExternalSource::Peer {
            robot: 3
        }))
    );
    assert_latched_then_clear(&mut run);
}

#[test]
fn the_object_leaving_its_path_trips_the_path_error_standstill() {
    let mut run = Run::new();
    run.drive_to_push();
    // The object slides sideways off its straight path (y = const) at 5 cm/s.
    run.world.object_velocity = geometry::Vec2::new(0.0, 0.05);
    let limit = run.cfg.safety.path_error_limit_m;
    let t = run.until_mode(Mode::Standstill, limit / 0.05 + 1.0);
    // Truth: the distance of the world's object to the line y = OBJECT_START.y.
    let truth = (run.world.object.y - world::OBJECT_START.y).abs();
    match t.reason {
        TransitionReason::Safety(StandstillReason::PathError { error_m, limit_m }) => {
            assert_eq!(limit_m, limit);
            assert!(error_m > limit, "{error_m}");
            // The estimate lags the truth by at most the filter's lag (a few ticks at 5 cm/s).
            assert!((error_m - truth).abs() < 0.01, "{error_m} vs {truth}");
        }
        other => panic!("unexpected reason {other:?}"),
    }
}

/// The preload follows the object's identified friction down (never up), and never below the
/// smallest force the contact test sees; contact is then judged lost below half of it.
#[test]
fn the_preload_is_scaled_to_the_object_but_stays_detectable() {
    let world = World::new(Pose2::identity());
    let cfg = RobotConfig::default();
    let mut ctrl = world.controller(cfg.clone());
    let preload = cfg.modes.preload;
    let detectable = cfg.contact.shift_sigmas * cfg.contact.noise_std_n;
    assert_eq!(ctrl.preload(), preload, "nothing known: as configured");
    ctrl.set_object_friction(cfg.allocation.nominal_load_n / 2.0);
    assert!((ctrl.preload() - preload / 2.0).abs() < 1e-12);
    ctrl.set_object_friction(0.01);
    assert!((ctrl.preload() - detectable).abs() < 1e-12);
    for ignored in [f64::NAN, -1.0, f64::INFINITY] {
        ctrl.set_object_friction(ignored);
        assert!((ctrl.preload() - detectable).abs() < 1e-12, "{ignored}");
    }
    ctrl.set_object_friction(10.0 * cfg.allocation.nominal_load_n);
    assert_eq!(ctrl.preload(), preload, "a heavy object: as configured");
}
