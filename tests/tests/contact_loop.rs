//! The contact loop closed over the simulated plant — the robot runtime (`RobotController`) on
//! the sim HAL with the default sensor and tracking noise, against an immovable wall: the step
//! response of the force from the preload to a pushing force, and contact held as a stable
//! state (docs/control.md, *The contact loop*).
//!
//! Independent truth: the plant's own spring reading (its true force, not the controller's
//! filtered estimate) and the set-points.

use control::robot::{Assignment, Mode, RobotConfig, RobotController};
use geometry::{ContactParams, FeasibleSet, Polygon, Pose2, Vec2, Vec3};
use rand::SeedableRng;
use sim::{SharedWorld, SimParams, SimRobot, SimWorld, hal_backend::lock, load_cell::SimRng};
use std::sync::{Arc, Mutex};

/// A 1 m square of 1 t: μ m g ≈ 2.9 kN, a wall no robot moves.
fn wall(p: &SimParams, robot: Pose2, seed: u64) -> SharedWorld {
    let heavy = SimParams {
        areal_density_kg_m2: 1000.0,
        grid_spacing_m: 0.1,
        ..p.clone()
    };
    let w = SimWorld::new(
        &heavy,
        &Polygon::rectangle(1.0, 1.0).unwrap(),
        Pose2::identity(),
        &[robot],
        SimRng::seed_from_u64(seed),
    )
    .unwrap();
    Arc::new(Mutex::new(w))
}

struct Rig {
    world: SharedWorld,
    hal: SimRobot,
    ctrl: RobotController,
    preload: f64,
    /// (time s, mode, true sensor force N) at every control tick.
    trace: Vec<(f64, Mode, f64)>,
}

impl Rig {
    fn new(seed: u64) -> Self {
        let p = SimParams::default();
        let params = ContactParams {
            robot_radius: p.robot_radius_m,
            sensor_length: p.sensor_length_m,
            ..ContactParams::default()
        };
        let shape = Polygon::rectangle(1.0, 1.0).unwrap();
        let set = FeasibleSet::new(&shape, &params).unwrap();
        // The middle of the wall's left face.
        let place = set.closest(Vec2::new(-0.5 - params.offset(), 0.0)).unwrap();
        let mut cfg = RobotConfig::default();
        cfg.mecanum.wheel_radius = p.wheel_radius_m;
        cfg.mecanum.lx = p.half_wheelbase_m;
        cfg.mecanum.ly = p.half_track_m;
        cfg.mecanum.max_wheel_speed = p.wheel_speed_max_rad_s;
        // The paper's 4 m × 3 m lab round the wall.
        (cfg.safety.workspace.x_min_m, cfg.safety.workspace.x_max_m) = (-2.0, 2.0);
        (cfg.safety.workspace.y_min_m, cfg.safety.workspace.y_max_m) = (-1.5, 1.5);
        let standoff = cfg.modes.standoff;
        let start = Pose2::new(-0.5 - params.offset() - standoff, 0.0, 0.0);
        let world = wall(&p, start, seed);
        let hal = SimRobot::new(&world, 0).unwrap();
        let preload = cfg.modes.preload;
        // A path from where the wall stands: its path error stays 0.
        let path = estimation::Path::new(
            vec![Pose2::identity(), Pose2::new(1.0, 0.0, 0.0)],
            estimation::DEFAULT_CHARACTERISTIC_RADIUS_M,
        )
        .unwrap();
        let mut ctrl = RobotController::new(0, cfg, &shape, params.offset(), path).unwrap();
        ctrl.assign(Assignment::new(1, 0, &[place.generator()], &[5.0], place, &[]).unwrap());
        Rig {
            world,
            hal,
            ctrl,
            preload,
            trace: Vec::new(),
        }
    }

    /// Runs `seconds` at the 100 Hz control rate with the plant at its own 1 kHz.
    fn run(&mut self, seconds: f64) {
        let end = lock(&self.world).now() + std::time::Duration::from_secs_f64(seconds);
        let mut next = lock(&self.world).now();
        while lock(&self.world).now() < end {
            let now = lock(&self.world).now();
            if now >= next {
                self.ctrl.tick(&mut self.hal);
                let f = lock(&self.world).plant().robots()[0].sensor_force_n;
                self.trace.push((now.as_secs_f64(), self.ctrl.mode(), f));
                next += std::time::Duration::from_millis(10);
            }
            lock(&self.world).step();
        }
    }

    fn since(&self, t0: f64) -> impl Iterator<Item = &(f64, Mode, f64)> {
        self.trace.iter().filter(move |s| s.0 >= t0)
    }
}

#[test]
fn contact_is_a_stable_state_and_the_force_steps_without_bouncing() {
    for seed in [1, 2, 3] {
        let mut rig = Rig::new(seed);
        // Tare, drive up, approach, touch.
        rig.run(12.0);
        assert_eq!(
            rig.ctrl.mode(),
            Mode::Contact,
            "seed {seed}: in contact ({:?})",
            rig.ctrl.status().standstill
        );
        // Waiting in Contact for 20 s with the preload, under tracking and load-cell noise:
        // contact is never lost, and the true force never leaves the sensor.
        let t_wait = rig.trace.last().unwrap().0;
        rig.run(20.0);
        let waiting: Vec<_> = rig.since(t_wait).collect();
        assert!(
            waiting.iter().all(|s| s.1 == Mode::Contact),
            "seed {seed}: stayed in Contact"
        );
        let min_wait = waiting.iter().map(|s| s.2).fold(f64::INFINITY, f64::min);
        assert!(
            min_wait > 0.0,
            "seed {seed}: the sensor never left the wall while waiting (least {min_wait} N)"
        );
        let mean_wait = waiting.iter().map(|s| s.2).sum::<f64>() / waiting.len() as f64;
        assert!(
            (mean_wait - rig.preload).abs() < 0.05,
            "seed {seed}: preload held on average: {mean_wait} N"
        );

        // Step to Push with a wrench whose allocation is 3 N for the one robot.
        rig.ctrl.set_team_ready(true);
        let t_step = rig.trace.last().unwrap().0;
        for _ in 0..500 {
            let now = lock(&rig.world).now();
            rig.ctrl.set_wrench(Vec3::new(3.0, 0.0, 0.0), now);
            rig.run(0.01);
        }
        let pushing: Vec<_> = rig.since(t_step + 0.02).collect();
        assert!(
            pushing.iter().all(|s| s.1 == Mode::Push),
            "seed {seed}: stayed in Push"
        );
        // Settled within 2 s to 5 % of the set-point, overshoot below 25 %, never off the wall.
        let f_des = rig.ctrl.status().f_des;
        assert!(
            f_des > 10.0 * rig.preload,
            "seed {seed}: a real step: f_des {f_des}"
        );
        let peak = pushing.iter().map(|s| s.2).fold(0.0, f64::max);
        assert!(peak < 1.25 * f_des, "seed {seed}: overshoot to {peak} N");
        let late: Vec<_> = rig.since(t_step + 2.0).collect();
        let mean_late = late.iter().map(|s| s.2).sum::<f64>() / late.len() as f64;
        assert!(
            (mean_late - f_des).abs() < 0.05 * f_des,
            "seed {seed}: settled at {mean_late} N"
        );
        assert!(pushing.iter().all(|s| s.2 > 0.0), "seed {seed}: no bounce");
    }
}
