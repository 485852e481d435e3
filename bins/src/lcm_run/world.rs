//! The world process: the simulator's plant, load cells and 50 Hz motion capture stepped on the
//! wall clock, serving the robot processes over LCM. Per robot it takes the newest
//! `WHEEL_CMD_<i>` (a robot silent for [`COMMAND_TIMEOUT_S`] is stopped, as a motor controller's
//! watchdog would) and publishes `SENSORS_<i>` at 100 Hz; it publishes each tracking frame on
//! `TRACKING` when the tracking model delivers it, and the true poses on `WORLD_TRUTH` at the
//! log's sample period for the recorder. Messages are stamped with the world's simulated time,
//! which follows the wall clock from the process start.

use super::common::{
    ProcessArgs, TRACKING, WORLD_ID, install_stop_handler, sensors_channel, stop_requested,
    wheel_channel,
};
use anyhow::{Context, Result};
use comms::{Bus, ForceStatus, Message, Receiver, RobotSensorsMsg, TrackedRobot, TrackingMsg};
use geometry::Pose2;
use hal::{Clock, MonotonicClock, SampleStatus, Time};
use rand::SeedableRng;
use runlog::recording::WORLD_TRUTH;
use runtime::executor::{Executor, ThreadSleeper, fallible};
use sim::SimWorld;
use std::time::Duration;

/// A robot whose wheel commands stop for this long is stopped, s.
pub const COMMAND_TIMEOUT_S: f64 = 0.1;
/// Sensor publishing period, s.
const SENSOR_PERIOD_S: f64 = 0.01;
/// Ground-truth publishing period, s (the run log's sample period).
pub const TRUTH_PERIOD_S: f64 = 0.01;

/// How often the world catches up with the wall clock.
const WORLD_PERIOD: Duration = Duration::from_millis(1);

fn pose3(p: Pose2) -> [f64; 3] {
    [p.x, p.y, p.theta]
}

/// Whose wheel commands the world takes for robot i.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WheelsFrom {
    /// Robot i's node (`--hal lcm-sim`: its HAL is this world's robot).
    #[default]
    Robot,
    /// Robot i's HIL rig (`launch --hil`: the robot drives over CAN, its rig passes the
    /// commands on under [`runtime::channels::rig_id`]).
    Rig,
}

impl WheelsFrom {
    /// The sender robot `i`'s wheel commands count from.
    pub fn sender(self, i: usize) -> comms::RobotId {
        match self {
            Self::Robot => super::common::robot_id(i),
            Self::Rig => runtime::channels::rig_id(i),
        }
    }
}

/// Runs the world until SIGINT/SIGTERM (or `duration_s` of simulated time, if given), taking
/// robot i's wheel commands from `wheels`. When its command watchdog stops a turning robot it
/// prints a [`runtime::hil::ZeroSeen`] line on stdout.
pub fn run_world(args: &ProcessArgs, duration_s: Option<f64>, wheels: WheelsFrom) -> Result<()> {
    install_stop_handler();
    let s = args.scenario()?;
    let seed = args.seed.unwrap_or(s.seed);
    let object = s.object()?;
    let path = s.path_poses()?;
    let params = s.sim_params()?;
    let n = s.robots.count;
    let mut world = SimWorld::new(
        &params,
        &object.shape,
        path[0],
        &s.robots.start_poses(),
        sim::load_cell::SimRng::seed_from_u64(seed),
    )
    .context("building the simulated world")?;
    // The scenario's sensor faults live in the world, as in the in-process run.
    world
        .set_sensor_faults(s.fault_plan()?.sensors)
        .context("the scenario's sensor faults")?;
    let clock = world.clock();
    let mut bus = args.open(WORLD_ID, move || clock.now().as_secs_f64())?;
    let mut rx_cmd: Vec<Box<dyn Receiver>> = (0..n)
        .map(|i| bus.subscribe(&wheel_channel(i)))
        .collect::<Result<_, _>>()?;
    let sensor_channels: Vec<String> = (0..n).map(sensors_channel).collect();
    let mut cmd = vec![([0.0f64; 4], f64::NEG_INFINITY); n];
    let mut stopped = vec![true; n];
    let mut next_sensors = 0.0;
    let mut next_truth = 0.0;
    let mut last_seq = 0;
    let mut send_errors = 0u64;
    tracing::info!(robots = n, "world running");
    // The world's one task: every millisecond of wall time, the plant catches up with it and
    // publishes what its sensors and cameras produced meanwhile.
    let wall = MonotonicClock::new();
    let mut exec = Executor::new(wall.now());
    exec.add(
        "world",
        WORLD_PERIOD,
        fallible(|release: Time| -> Result<()> {
            let target = release;
            while world.now() < target {
                let t = world.now().as_secs_f64();
                for (i, rx) in rx_cmd.iter_mut().enumerate() {
                    while let Some(env) = rx.try_recv() {
                        if let Message::WheelCommand(c) = env.msg
                            && c.robot as usize == i
                            && env.sender == wheels.sender(i)
                        {
                            cmd[i] = (c.rad_s, t);
                            stopped[i] = false;
                        }
                    }
                    if !stopped[i] && t - cmd[i].1 > COMMAND_TIMEOUT_S {
                        tracing::warn!(
                            robot = i,
                            "no wheel command for {COMMAND_TIMEOUT_S} s: stopped"
                        );
                        if cmd[i].0 != [0.0; 4] {
                            let z = runtime::hil::ZeroSeen {
                                robot: i,
                                unix_us: runtime::hil::unix_us_now(),
                                by: runtime::hil::ZeroBy::WorldWatchdog,
                            };
                            println!("{}", z.line());
                        }
                        stopped[i] = true;
                    }
                    let w = if stopped[i] { [0.0; 4] } else { cmd[i].0 };
                    world.set_wheel_speeds(i, w)?;
                }
                world.step();
                let t = world.now().as_secs_f64();
                let mut out: Vec<(&str, Message)> = Vec::new();
                if t + 1e-9 >= next_sensors {
                    next_sensors += SENSOR_PERIOD_S;
                    for (i, ch) in sensor_channels.iter().enumerate() {
                        let wheels = world.wheel_reading(i)?;
                        let Some(f) = world.load_cell(i)? else {
                            continue;
                        };
                        let force_status = match f.status {
                            SampleStatus::Valid => ForceStatus::Valid,
                            SampleStatus::Stale => ForceStatus::Stale,
                            SampleStatus::Fault => ForceStatus::Fault,
                        };
                        out.push((
                            ch,
                            Message::RobotSensors(RobotSensorsMsg {
                                robot: i as u32,
                                wheel_stamp: wheels.stamp.as_secs_f64(),
                                wheel_rad_s: wheels.rad_s,
                                force_stamp: f.stamp.as_secs_f64(),
                                force_n: f.force_n,
                                force_status,
                            }),
                        ));
                    }
                }
                let f = world.tracking_frame();
                if f.seq != last_seq {
                    last_seq = f.seq;
                    out.push((
                        TRACKING,
                        Message::Tracking(TrackingMsg {
                            stamp: f.stamp.as_secs_f64(),
                            object: f.object.map(pose3),
                            robots: f
                                .robots
                                .iter()
                                .enumerate()
                                .filter_map(|(i, p)| {
                                    p.map(|p| TrackedRobot {
                                        robot: i as u32,
                                        pose: pose3(p),
                                    })
                                })
                                .collect(),
                        }),
                    ));
                }
                if t + 1e-9 >= next_truth {
                    next_truth += TRUTH_PERIOD_S;
                    let plant = world.plant();
                    out.push((
                        WORLD_TRUTH,
                        Message::Tracking(TrackingMsg {
                            stamp: t,
                            object: Some(pose3(plant.object().pose)),
                            robots: plant
                                .robots()
                                .iter()
                                .enumerate()
                                .map(|(i, r)| TrackedRobot {
                                    robot: i as u32,
                                    pose: pose3(r.pose),
                                })
                                .collect(),
                        }),
                    ));
                }
                for (ch, m) in out {
                    if let Err(e) = bus.publish(ch, m) {
                        if send_errors == 0 {
                            tracing::warn!(channel = ch, error = %e, "publish failed");
                        }
                        send_errors += 1;
                    }
                }
            }
            Ok(())
        }),
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let end = exec.run_realtime(
        &wall,
        &mut ThreadSleeper {
            spin: Duration::ZERO,
        },
        |now| stop_requested() || duration_s.is_some_and(|d| now.as_secs_f64() > d),
    );
    drop(exec);
    if !end.is_normal() {
        tracing::error!(?end, "world plan ended");
    }
    let st = bus.stats();
    super::common::warn_auth_failures("world", &bus.auth_failures());
    tracing::info!(
        t = world.now().as_secs_f64(),
        bad_packets = st.bad_packets(),
        duplicates = st.duplicates,
        stale = st.stale,
        send_errors,
        "world stopped"
    );
    Ok(())
}
