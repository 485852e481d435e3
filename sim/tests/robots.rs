//! Robots, sensor unit and disc contacts against closed forms: spring law, traction limit,
//! no interpenetration, momentum exchange with the object.

use geometry::{Polygon, Pose2, Vec2};
use sim::{Plant, SimParams};
use std::f64::consts::FRAC_PI_2;

fn params() -> SimParams {
    SimParams::default().noiseless()
}

/// A 1 m square of 1000 kg/m² (1 t: μ m g ≈ 2.9 kN ≫ any robot force): a wall that stays put.
fn wall_plant(p: &SimParams, robot: Pose2) -> Plant {
    let heavy = SimParams {
        areal_density_kg_m2: 1000.0,
        grid_spacing_m: 0.1,
        ..p.clone()
    };
    Plant::new(
        &heavy,
        &Polygon::rectangle(1.0, 1.0).unwrap(),
        Pose2::identity(),
        &[robot],
    )
    .unwrap()
}

fn run(plant: &mut Plant, seconds: f64) {
    for _ in 0..(seconds / plant.params().dt_s).round() as usize {
        plant.step();
    }
}

#[test]
fn pushing_a_wall_settles_at_the_traction_limit_and_reads_k_delta() {
    let p = params();
    // Tip 1 cm in front of the wall's left face (x = −0.5), facing +x.
    let start = Pose2::new(-0.5 - p.sensor_reach_m() - 0.01, 0.1, 0.0);
    let mut pl = wall_plant(&p, start);
    let g = pl.mecanum();
    pl.set_wheel_command(0, g.inverse([0.05, 0.0, 0.0]))
        .unwrap();
    run(&mut pl, 4.0);
    let r = *pl.robot(0).unwrap();
    assert!(r.velocity.norm() < 1e-6, "settled: {:?}", r.velocity);
    let delta_geom = r.pose.x + p.sensor_reach_m() - (-0.5);
    assert!((r.sensor_compression_m - delta_geom).abs() < 1e-9);
    let k_delta = p.sensor_stiffness_n_m * delta_geom;
    assert!(
        (r.sensor_force_n - k_delta).abs() < 1e-6,
        "{} vs k δ = {k_delta}",
        r.sensor_force_n
    );
    // Commanded 5 cm/s against a wall: the wheels slip, the push is the traction limit.
    assert!((r.sensor_force_n - p.traction_force_max_n).abs() < 1e-6 * p.traction_force_max_n);
    assert!(
        r.wheel_rad_s.iter().all(|&w| w > 1.6),
        "wheels still spin: {:?}",
        r.wheel_rad_s
    );
    assert!(
        pl.object().pose.position().norm() < 1e-9,
        "the wall did not move"
    );
}

#[test]
fn a_p_force_loop_on_the_true_force_settles_on_its_setpoint() {
    let p = params();
    let start = Pose2::new(-0.5 - p.sensor_reach_m() - 0.005, 0.0, 0.0);
    let mut pl = wall_plant(&p, start);
    let g = pl.mecanum();
    let f_des = 3.0;
    for _ in 0..300 {
        let f = pl.robot(0).unwrap().sensor_force_n;
        let v = (0.02 * (f_des - f)).clamp(-0.1, 0.1);
        pl.set_wheel_command(0, g.inverse([v, 0.0, 0.0])).unwrap();
        run(&mut pl, 0.01);
    }
    let r = pl.robot(0).unwrap();
    // No velocity droop: below the traction limit the wheels grip, so at rest f = f_des exactly.
    assert!(
        (r.sensor_force_n - f_des).abs() < 1e-3,
        "{}",
        r.sensor_force_n
    );
}

#[test]
fn free_robot_follows_mecanum_kinematics_with_the_wheel_lag() {
    let p = params();
    let mut pl = Plant::new(
        &p,
        &Polygon::rectangle(0.28, 0.16).unwrap(),
        Pose2::new(5.0, 5.0, 0.0),
        &[Pose2::new(0.0, 0.0, 0.3)],
    )
    .unwrap();
    let g = pl.mecanum();
    let twist = [0.1, -0.05, 0.4];
    pl.set_wheel_command(0, g.inverse(twist)).unwrap();
    run(&mut pl, p.wheel_lag_s);
    // After one time constant the first-order lag has reached 1 − 1/e of the command.
    let r = *pl.robot(0).unwrap();
    let body = r.pose.rotate_inv(r.velocity);
    let frac = 1.0 - (-1.0f64).exp();
    assert!((body.x / twist[0] - frac).abs() < 0.02, "{body:?}");
    assert!((r.omega / twist[2] - frac).abs() < 0.02);
    run(&mut pl, 1.0);
    let r = *pl.robot(0).unwrap();
    let body = r.pose.rotate_inv(r.velocity);
    // The world-frame target is taken at the start of each step while the robot turns by ω dt
    // within it: an O(|v| ω dt) lag.
    assert!((body - Vec2::new(twist[0], twist[1])).norm() < 1e-4);
    assert!((r.omega - twist[2]).abs() < 1e-9);
    // Saturation: a command beyond the wheel-speed limit is clamped per wheel.
    pl.set_wheel_command(0, [100.0; 4]).unwrap();
    run(&mut pl, 1.0);
    let r = pl.robot(0).unwrap();
    assert!((r.wheel_rad_s[0] - p.wheel_speed_max_rad_s).abs() < 1e-6);
}

#[test]
fn discs_never_interpenetrate_the_object_or_each_other_by_more_than_a_millimetre() {
    let p = params();
    let shape = Polygon::rectangle(0.28, 0.16).unwrap();
    // A robot rams the box side-on with its disc (not the sensor) at full wheel speed, and two
    // robots collide head-on.
    let r = p.robot_radius_m;
    let robots = [
        Pose2::new(-0.14 - r - 0.05, 0.0, FRAC_PI_2),
        Pose2::new(0.0, 1.0, 0.0),
        Pose2::new(0.6, 1.0, std::f64::consts::PI),
    ];
    let mut pl = Plant::new(&p, &shape, Pose2::identity(), &robots).unwrap();
    let g = pl.mecanum();
    // Robot 0 faces +y; driving along its −y axis moves it along world +x, into the box.
    pl.set_wheel_command(0, [100.0, -100.0, -100.0, 100.0])
        .unwrap();
    pl.set_wheel_command(1, g.inverse([0.6, 0.0, 0.0])).unwrap();
    pl.set_wheel_command(2, g.inverse([0.6, 0.0, 0.0])).unwrap();
    let _ = g;
    let mut max_sensor = 0.0f64;
    for _ in 0..3000 {
        pl.step();
        max_sensor = max_sensor.max(pl.robot(0).unwrap().sensor_force_n);
    }
    assert!(
        pl.max_penetration_m() < 1e-3,
        "max overlap {} m",
        pl.max_penetration_m()
    );
    assert!(
        pl.object().pose.x > 0.1,
        "the disc pushed the box: {:?}",
        pl.object().pose
    );
    assert_eq!(max_sensor, 0.0, "pushing with the disc is not measured");
}

#[test]
fn a_robot_pushing_the_box_moves_it_with_the_force_it_measures() {
    // Quasi-static pushing through the centre: once sliding steadily, the measured force equals
    // the floor friction μ m g (Newton's third law through the sensor).
    let p = params();
    let shape = Polygon::rectangle(0.28, 0.16).unwrap();
    let start = Pose2::new(-0.14 - p.sensor_reach_m() - 0.005, 0.0, 0.0);
    let mut pl = Plant::new(&p, &shape, Pose2::identity(), &[start]).unwrap();
    let g = pl.mecanum();
    pl.set_wheel_command(0, g.inverse([0.05, 0.0, 0.0]))
        .unwrap();
    run(&mut pl, 3.0);
    let mumg = p.mu * pl.object_mass() * 9.81;
    let mut mean = 0.0;
    let n = 1000;
    for _ in 0..n {
        pl.step();
        mean += pl.robot(0).unwrap().sensor_force_n / n as f64;
    }
    assert!(
        (pl.object().velocity.x - 0.05).abs() < 1e-3,
        "box moves with the robot"
    );
    assert!(
        (mean - mumg).abs() < 0.01 * mumg,
        "measured {mean} vs μmg {mumg}"
    );
    let o = pl.object().pose;
    // A single frictionless point push is an unstable equilibrium (any turn moves the line of
    // push off the centre), and Gauss–Seidel's sweep order seeds a tiny asymmetry; over 0.2 m
    // it stays far below tracking noise.
    assert!(o.theta.abs() < 1e-3 && o.y.abs() < 1e-4, "{o:?}");
}

#[test]
fn no_energy_gain_when_a_sliding_object_hits_idle_robots() {
    // Kinetic energy plus the sensor springs' ½ k δ² never rises: friction, wheel grip (robots
    // commanded to stand still), contact and sensor damping only dissipate.
    let p = params();
    let shape = Polygon::rectangle(0.28, 0.16).unwrap();
    let reach = p.sensor_reach_m();
    let robots = [
        // Facing the box's right face with the sensor, and one beside its path with the disc.
        Pose2::new(0.14 + reach + 0.05, 0.0, std::f64::consts::PI),
        Pose2::new(0.0, 0.08 + p.robot_radius_m + 0.002, 0.0),
    ];
    let mut pl = Plant::new(&p, &shape, Pose2::identity(), &robots).unwrap();
    pl.set_object_velocity(Vec2::new(0.8, 0.05), 0.5);
    let energy = |pl: &Plant| {
        pl.kinetic_energy()
            + pl.robots()
                .iter()
                .map(|r| 0.5 * p.sensor_stiffness_n_m * r.sensor_compression_m.powi(2))
                .sum::<f64>()
    };
    let mut e = energy(&pl);
    let mut touched = false;
    for _ in 0..3000 {
        pl.step();
        touched |= pl.robots()[0].sensor_force_n > 0.0;
        let e2 = energy(&pl);
        assert!(e2 <= e + 1e-9, "energy rose from {e} to {e2}");
        e = e2;
    }
    assert!(touched, "the object reached the sensor");
    assert!(pl.max_penetration_m() < 1e-3);
}

#[test]
fn a_tip_entering_the_footprint_sideways_reads_its_spring_force_not_a_spike() {
    // The tip slides along −y, 1 mm inside the wall's left face (x = −0.5), and enters the
    // footprint across the top face: its penetration along the axis jumps from 0 to 1 mm in one
    // step while nothing moves along the axis. The reading is bounded by the spring's k·1 mm and
    // the damper at the relative speed (5 cm/s), not a damper spike of 1 mm per 1 ms step (21 N).
    let p = params();
    let start = Pose2::new(-0.499 - p.sensor_reach_m(), 0.52, 0.0);
    let mut pl = wall_plant(&p, start);
    let g = pl.mecanum();
    pl.set_wheel_command(0, g.inverse([0.0, -0.05, 0.0]))
        .unwrap();
    let mut peak: f64 = 0.0;
    for _ in 0..(1.5 / p.dt_s) as usize {
        pl.step();
        peak = peak.max(pl.robot(0).unwrap().sensor_force_n);
    }
    let r = *pl.robot(0).unwrap();
    assert!(
        r.pose.y < 0.47,
        "the tip went past the corner: {:?}",
        r.pose
    );
    let k_delta = p.sensor_stiffness_n_m * 0.001;
    let bound = k_delta + p.sensor_damping_n_s_m * 0.05;
    assert!(
        peak <= 1.02 * bound,
        "peak {peak} N against k·δ + c·v = {bound} N"
    );
    assert!(peak >= 0.9 * k_delta, "the tip is inside: {peak} N");
}

/// Mechanical energy of the plant: kinetic energy plus the sensors' spring energy.
fn mechanical_energy(pl: &Plant) -> f64 {
    let k = pl.params().sensor_stiffness_n_m;
    pl.kinetic_energy()
        + pl.robots()
            .iter()
            .map(|r| 0.5 * k * r.sensor_compression_m.powi(2))
            .sum::<f64>()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(12))]

    /// Robots push a light box from random sides at random speeds for random times (work
    /// input), then their wheels are stopped; once the wheels stand still nothing puts work into
    /// the plant, so its mechanical energy never grows, through contacts and releases alike.
    #[test]
    fn without_work_input_the_mechanical_energy_never_grows(
        sides in proptest::collection::vec((0usize..4, -0.15f64..0.15, 0.02f64..0.2, 0.1f64..0.8), 1..4),
    ) {
        let p = params();
        let box_shape = Polygon::rectangle(0.56, 0.32).unwrap();
        let reach = p.sensor_reach_m();
        // One robot per chosen side, 1 cm off the edge, facing the box.
        let mut starts = Vec::new();
        let mut used = [false; 4];
        for &(side, along, _, _) in &sides {
            if used[side] { continue; }
            used[side] = true;
            let (x, y, th) = match side {
                0 => (-0.28 - reach - 0.01, along, 0.0),
                1 => (0.28 + reach + 0.01, along, std::f64::consts::PI),
                2 => (along * 2.0, -0.16 - reach - 0.01, FRAC_PI_2),
                _ => (along * 2.0, 0.16 + reach + 0.01, -FRAC_PI_2),
            };
            starts.push((Pose2::new(x, y, th), side));
        }
        let poses: Vec<Pose2> = starts.iter().map(|s| s.0).collect();
        let mut pl = Plant::new(&p, &box_shape, Pose2::identity(), &poses).unwrap();
        let g = pl.mecanum();
        let dt = p.dt_s;
        let longest = sides.iter().map(|s| s.3).fold(0.0, f64::max);
        let mut t = 0.0;
        while t < longest {
            for (i, (_, side)) in starts.iter().enumerate() {
                let (_, _, speed, dur) = sides.iter().find(|s| s.0 == *side).copied().unwrap();
                let v = if t < dur { speed } else { 0.0 };
                pl.set_wheel_command(i, g.inverse([v, 0.0, 0.0])).unwrap();
            }
            pl.step();
            t += dt;
        }
        for i in 0..starts.len() {
            pl.set_wheel_command(i, [0.0; 4]).unwrap();
        }
        // Wheel lag (50 ms): after 1 s the wheels stand still to 1e-9.
        run(&mut pl, 1.0);
        let mut e = mechanical_energy(&pl);
        for _ in 0..(2.0 / dt) as usize {
            pl.step();
            let e2 = mechanical_energy(&pl);
            proptest::prop_assert!(e2 <= e * (1.0 + 1e-9) + 1e-12, "energy rose from {} to {}", e, e2);
            e = e2;
        }
    }
}
