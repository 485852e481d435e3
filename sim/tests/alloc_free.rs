//! The world step (plant, load cells, tracking) and the HAL calls allocate nothing: counted with
//! a wrapping global allocator.

use geometry::Pose2;
use geometry::boxes::{PaperObject, outline};
use hal::{LoadCell, Motors, Tracking};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim::{FloorZone, SimParams, SimRobot, SimWorld, hal_backend::lock};
use std::sync::{Arc, Mutex};

testalloc::install!();

#[test]
fn stepping_and_hal_calls_do_not_allocate() {
    count_allocations(SimParams::default());
}

#[test]
fn stepping_over_floor_patches_with_an_offset_mass_centre_does_not_allocate() {
    count_allocations(SimParams {
        center_of_mass_m: [0.05, -0.03],
        floor_zones: vec![
            FloorZone {
                vertices: vec![[-0.1, -1.0], [1.5, -1.0], [1.5, 1.0], [-0.1, 1.0]],
                friction: 0.6,
            },
            FloorZone {
                vertices: vec![[-1.5, -1.0], [0.0, -1.0], [-1.5, 1.0]],
                friction: 0.15,
            },
        ],
        ..SimParams::default()
    });
}

fn count_allocations(p: SimParams) {
    let shape = outline(&PaperObject::Plus.layout()).unwrap();
    let reach = p.sensor_reach_m() - 0.003;
    let robots = [
        Pose2::new(-0.42 - reach, 0.0, 0.0),
        Pose2::new(0.0, -0.36 - reach, std::f64::consts::FRAC_PI_2),
        Pose2::new(0.25, 0.08 + reach, -std::f64::consts::FRAC_PI_2),
    ];
    let w = SimWorld::new(
        &p,
        &shape,
        Pose2::identity(),
        &robots,
        ChaCha8Rng::seed_from_u64(5),
    );
    let world = Arc::new(Mutex::new(w.unwrap()));
    let mut hals = SimRobot::all(&world);
    for k in 0..6000 {
        if k == 3000 {
            testalloc::start();
        }
        lock(&world).step();
        if k % 10 == 0 {
            for h in hals.iter_mut() {
                let f = h.read().unwrap().force_n;
                let _ = h.poll().unwrap();
                let _ = h.wheel_speeds().unwrap();
                h.set_wheel_speeds([1.0 + f; 4]).unwrap();
            }
        }
    }
    assert_eq!(testalloc::stop(), 0, "allocations during 3 s of stepping");
}
