//! The in-process simulated transport (`cotransport run`): the simulator's world, one robot node
//! and one organizer node per robot and the control logic, exchanging messages over the
//! in-process bus, all driven by one [`Executor`] on simulated time — deterministic for a
//! scenario and a seed.

use anyhow::{Context, Result};
use comms::InProcessNetwork;
use control::logic::ControlLogic;
use control::robot::{Mode, RobotController, TickReport};
use estimation::PoseFilter;
use hal::Time;
use organization::Registration;
use rand::SeedableRng;
use runlog::recorder::{LogicState, Recorder};
use runlog::{Event, EventKind, InfoSource, RunEnd, RunHeader, RunLog, RunOutcome};
use runtime::executor::Executor;
use runtime::nodes::logic::{LogicNode, TeamForces};
use runtime::nodes::organizer::{OrganizerNode, OrganizerNodeParts};
use runtime::nodes::robot::{PeerOptions, RobotNode};
use runtime::nodes::robot_task::{RobotParts, TickHooks, bind_robot};
use runtime::plan::{Role, TaskPlan};
use scenario::Scenario;
use sim::{SharedWorld, SimRobot, SimWorld};
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Seed (noise, network faults, organizer searches).
    pub seed: u64,
    /// Organizer plug-in (one of `organization::ORGANIZERS`).
    pub organizer: &'static Registration,
    /// Sampling period of the log, s.
    pub sample_period: f64,
}

/// Period of the control logic (the paper's 10 Hz).
pub use runtime::plan::LOGIC_PERIOD;

/// Logic periods between two calls of the progress callback (about one simulated second).
const PROGRESS_EVERY: u64 = 1000 / LOGIC_PERIOD.as_millis() as u64;

/// The robots' own no-progress watch (runtime's logic node) ends a stuck run with a standstill;
/// these are its settings.
pub use safety::{NO_PROGRESS_LIMIT_S, NO_PROGRESS_MIN_ADVANCE_M};

/// Why the team could not be set up since the last formation was adopted, if it could not: the
/// team plan failed, or the organizer's formation cannot be set up at all (robots that do not
/// fit at `d_min`, a wrench out of reach).
fn setup_failure(events: &[Event]) -> Option<String> {
    events
        .iter()
        .rev()
        .take_while(|e| !matches!(e.kind, EventKind::Formation { .. }))
        .find_map(|e| match &e.kind {
            EventKind::Setup { note } if note.is_failure() => Some(note.to_string()),
            _ => None,
        })
}

/// Logs what organizer `i` noted about the team's set-up (`setup` events).
fn log_setup_notes(rec: &mut Recorder, t: Time, i: usize, organizer: &mut OrganizerNode) {
    for note in organizer.take_notes() {
        rec.event(Event {
            t: t.as_secs_f64(),
            robot: Some(i),
            kind: EventKind::Setup { note },
        });
    }
}

/// The simulator's motion capture as the nodes' tracking source.
fn world_tracking(world: &SharedWorld) -> impl FnMut(Time) -> hal::TrackingFrame + use<> {
    let world = world.clone();
    move |_now| sim::hal_backend::lock(&world).tracking_frame().clone()
}

/// What the in-process run adds around a robot's tick: its status (the one its team hears),
/// standstills and approach events to the run's recorder, and the first standstill as the
/// run's end.
struct RunLogHooks {
    rec: Rc<RefCell<Recorder>>,
    /// Why the first robot stood still, and whether it only followed a teammate's
    /// announcement (see the run's stop below).
    stop: Rc<RefCell<Option<RunStop>>>,
}

/// The standstill that ends the run: how (typed), in words, and whether the robot only
/// followed a teammate's announcement.
#[derive(Debug, Clone)]
struct RunStop {
    end: RunEnd,
    words: String,
    from_peer: bool,
}

impl TickHooks<SimRobot> for RunLogHooks {
    fn after(&mut self, node: &mut RobotNode<SimRobot>, rep: &TickReport, t: Time) {
        let id = node.index;
        let ts = t.as_secs_f64();
        let mut rec = self.rec.borrow_mut();
        rec.status(ts, &node.status_msg(t), rep.transition.map(|tr| tr.reason));
        if let Some(tr) = rep.transition {
            let from_peer = matches!(
                tr.reason,
                control::robot::TransitionReason::Safety(safety::StandstillReason::External(
                    safety::ExternalSource::Peer { .. }
                ))
            );
            // The run ends for the reason of the robot that stopped the team, which may latch
            // its own a few node ticks after a teammate has heard of it.
            let replaces = match &*self.stop.borrow() {
                None => true,
                Some(first) => first.from_peer && !from_peer,
            };
            if tr.to == Mode::Standstill && replaces {
                let end = match tr.reason {
                    control::robot::TransitionReason::Safety(reason) => RunEnd::Standstill {
                        source: id as u32,
                        reason,
                    },
                    _ => RunEnd::Other,
                };
                *self.stop.borrow_mut() = Some(RunStop {
                    end,
                    words: format!("robot {id} standstill: {}", tr.reason),
                    from_peer,
                });
            }
        }
        if let Some(ev) = rep.standstill {
            rec.standstill(ts, id as u32, ev.reason);
        }
        if let Some(ev) = rep.approach {
            // MPC engaged, stale, or switched off for the cautious approach (with the distance
            // and heading it switched at).
            rec.event(Event {
                t: ts,
                robot: Some(id),
                kind: EventKind::Approach { change: ev },
            });
        }
    }
}

/// Runs one simulated transport. `progress(sim_time_s, path_progress)` is called about once per
/// simulated second.
pub fn simulate(
    s: &Scenario,
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<RunLog> {
    simulate_until(s, opts, progress, &AtomicBool::new(false))
}

/// [`simulate`], ended at the control-logic step in which `stop` is found set (SIGINT or
/// SIGTERM, [`crate::interrupt`]): the log is complete up to that step, with the reason
/// [`crate::interrupt::INTERRUPTED`].
pub fn simulate_until(
    s: &Scenario,
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64, f64),
    stop_flag: &AtomicBool,
) -> Result<RunLog> {
    simulate_watched(s, opts, progress, stop_flag, &mut |_, _| Ok(()))
}

/// [`simulate_until`], with `observe(the recorder, simulated time)` called after every control-logic
/// step (`run --live` serves the new samples and keeps real-time pace in it); an error it
/// returns ends the run with that error.
pub fn simulate_watched(
    s: &Scenario,
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64, f64),
    stop_flag: &AtomicBool,
    observe: &mut dyn FnMut(&Recorder, f64) -> Result<()>,
) -> Result<RunLog> {
    let wall = std::time::Instant::now();
    let object = s.object()?;
    let set = s.feasible_set()?;
    let path = s.path_poses()?;
    let params = s.sim_params()?;
    let robot_cfg = s.robot_config_for_sim()?;
    let n = s.robots.count;
    let starts = s.robots.start_poses();
    let world: SharedWorld = Arc::new(Mutex::new(
        SimWorld::new(
            &params,
            &object.shape,
            path[0],
            &starts,
            sim::load_cell::SimRng::seed_from_u64(opts.seed),
        )
        .context("building the simulated world")?,
    ));
    let clock = sim::hal_backend::lock(&world).clock();
    let net = InProcessNetwork::new(s.network.clone(), opts.seed ^ 0x0005_eed0_fb05)
        .map_err(|e| anyhow::anyhow!("network: {e}"))?;
    let offset = s.robots.contact_params().offset();

    // Every robot watches every other: silence past a timeout that the network's loss cannot
    // explain (docs/runtime.md) takes a robot out of the team; the others re-form without it.
    let nw = &s.network;
    let peer_timeout = runtime::team::peer_timeout_s(
        nw.loss,
        nw.latency
            + nw.jitter
            + if nw.reorder > 0.0 {
                nw.reorder_delay
            } else {
                0.0
            },
        runtime::plan::CONTROL_PERIOD.as_secs_f64(),
    );
    let mut robots = Vec::with_capacity(n);
    for (i, hal) in SimRobot::all(&world).into_iter().enumerate() {
        let ctrl = RobotController::new(
            i as u32,
            robot_cfg.clone(),
            &object.shape,
            offset,
            s.logic_path()?,
        )?;
        let mut node = RobotNode::new(
            i,
            n,
            ctrl,
            hal,
            // Robot nodes are 100 + i on the bus; the organizers, which negotiate as members
            // 0..N, are i.
            Box::new(net.endpoint(runtime::channels::robot_node_id(i))),
        )?;
        node.set_peer_options(PeerOptions {
            restamp_on_receipt: false,
            silent_peer_timeout: peer_timeout,
        });
        robots.push(Rc::new(RefCell::new(node)));
    }
    let mut organizers = Vec::with_capacity(n);
    // The organizers solve the same team-plan problem; in one process one of them plans it.
    let team_plans = std::sync::Arc::new(organization::TeamPlanMemo::new());
    for (i, robot) in robots.iter().enumerate() {
        let plug_in = s.build_organizer(opts.organizer, i as u32, opts.seed)?;
        let mut node = OrganizerNode::new(OrganizerNodeParts {
            index: i,
            n,
            organizer: plug_in,
            negotiation: s.negotiation.clone(),
            bus: Box::new(net.endpoint(runtime::channels::organizer_id(i))),
            set: set.clone(),
            shape: object.shape.clone(),
            tracking: Box::new(world_tracking(&world)),
            robot: Box::new(robot.clone()),
            nav: s.nav_config(),
            f_max: s.robots.max_force,
            params: s.formation_params(),
            min_hold: s.formation_min_hold,
            robot_modes: s.robot.modes.clone(),
            setup: s.setup.clone(),
        })?;
        // The same view rule as the robot nodes, on the same statuses.
        node.set_peer_options(PeerOptions {
            restamp_on_receipt: false,
            silent_peer_timeout: peer_timeout,
        });
        node.set_team_size_check(crate::team_size::team_size_check(s)?);
        node.set_obstruction_path(
            s.logic_path()?,
            s.logic.lookahead_count as f64 * s.logic.lookahead_spacing,
        );
        node.share_team_plans(team_plans.clone());
        organizers.push(Rc::new(RefCell::new(node)));
    }
    // Every robot's replica of the control logic, on the frames its robot sees.
    let mut logics = Vec::with_capacity(n);
    for i in 0..n {
        logics.push(Rc::new(RefCell::new(LogicNode::new(
            ControlLogic::new(
                s.logic.clone(),
                path.clone(),
                &object.shape,
                s.prior_load()?,
            )?,
            PoseFilter::new(robot_cfg.object_filter.clone())?,
            Box::new(world_tracking(&world)),
            Box::new(net.endpoint(runtime::channels::logic_id(i))),
            TeamForces {
                robots: n,
                offset,
                max_force: s.robots.max_force,
            },
        )?)));
    }
    let eval_path = s.logic_path()?;

    let header = RunHeader::for_run(
        s,
        &object.shape,
        &path,
        opts.seed,
        opts.organizer.name(),
        opts.sample_period,
    );
    let rec = Rc::new(RefCell::new(Recorder::new(header, eval_path)));
    // Why the first robot stood still, and whether it only followed a teammate's announcement:
    // the run ends for the reason of the robot that stopped the team, which may latch its own
    // a few node ticks after a teammate has heard of it.
    let stop: Rc<RefCell<Option<RunStop>>> = Rc::new(RefCell::new(None));

    let mut exec = Executor::new(Time::ZERO);
    {
        let world = world.clone();
        let net = net.clone();
        exec.add(
            "plant",
            Duration::from_secs_f64(params.dt_s),
            move |t: Time| {
                sim::hal_backend::lock(&world).run_until(t);
                net.set_time(t.as_secs_f64());
            },
        )?;
    }
    // The whole team's plan on one executor: every robot's control tick, every organizer's
    // negotiation and planning, the logic (docs/runtime.md).
    // The scenario's faults: sensors in the simulator, partitions and loss bursts on the bus,
    // robot losses by the "faults" task below (docs/faults.md).
    let faults = s.fault_plan()?;
    sim::hal_backend::lock(&world)
        .set_sensor_faults(faults.sensors.clone())
        .context("the scenario's sensor faults")?;
    net.set_schedule(faults.network_schedule(runtime::channels::participants_of))
        .map_err(|e| anyhow::anyhow!("the scenario's network faults: {e}"))?;
    let alive: Vec<Rc<Cell<bool>>> = (0..n).map(|_| Rc::new(Cell::new(true))).collect();
    let approach_period = robot_cfg
        .approach
        .enabled
        .then(|| Duration::from_secs_f64(robot_cfg.approach.mpc.dt));
    let plan = TaskPlan::new(
        n,
        Duration::from_secs_f64(s.organizer_period),
        approach_period,
    );
    // Every robot's slice of the plan, bound as on every front end (its control tick with the
    // run log's hooks and the robot's safe state, its approach MPC, its logic replica feeding
    // it directly), registered below in the team plan's order.
    let mut bound = Vec::with_capacity(n);
    for i in 0..n {
        let live = alive[i].clone();
        bound.push(bind_robot(
            &plan,
            RobotParts {
                index: i,
                node: &*robots[i],
                hooks: RunLogHooks {
                    rec: rec.clone(),
                    stop: stop.clone(),
                },
                logic: &*logics[i],
                inbox: &*robots[i],
                approach: &robot_cfg.approach,
                live: move || live.get(),
            },
        )?);
    }
    for spec in plan.tasks() {
        let id = match spec.role {
            Role::Control(i) | Role::Approach(i) | Role::Logic(i) => {
                bound[i].register_role(&mut exec, spec.role)?;
                continue;
            }
            Role::Negotiation(i) => {
                let everyone = alive.clone();
                let alive = alive[i].clone();
                let oc = organizers[i].clone();
                let rec_c = rec.clone();
                let mut seen_view = oc.borrow().view().clone();
                let mut seen_obstruction = None;
                exec.add_with_offset(
                    spec.role.name(),
                    spec.period,
                    spec.offset,
                    move |t: Time| {
                        if !alive.get() {
                            return;
                        }
                        let adopted = oc.borrow_mut().comm_tick(t);
                        log_setup_notes(&mut rec_c.borrow_mut(), t, i, &mut oc.borrow_mut());
                        // Each robot's view as its organizer sees it: under a partition they
                        // differ, so every change is the robot's own event.
                        let view = oc.borrow().view().clone();
                        if view != seen_view {
                            rec_c.borrow_mut().event(Event {
                                t: t.as_secs_f64(),
                                robot: Some(i),
                                kind: EventKind::View {
                                    change: runtime::view::ViewChange::between(&seen_view, &view),
                                },
                            });
                            seen_view = view;
                        }
                        let obstructed = oc.borrow().obstructed();
                        if obstructed != seen_obstruction {
                            if let Some(reason) = obstructed {
                                rec_c.borrow_mut().event(Event {
                                    t: t.as_secs_f64(),
                                    robot: Some(i),
                                    kind: EventKind::Obstruction {
                                        reason,
                                        rejoin_window_s: runtime::nodes::organizer::REJOIN_WINDOW_S,
                                    },
                                });
                            }
                            seen_obstruction = obstructed;
                        }
                        if let Some(a) = adopted {
                            let mut r = rec_c.borrow_mut();
                            // One organizer logs the team's formations: the first live one.
                            if everyone.iter().position(|a| a.get()) == Some(i) {
                                r.formation(t.as_secs_f64(), a.digest, a.positions.to_vec());
                            }
                            if let Some(e) = a.nav_error {
                                r.event(Event {
                                    t: t.as_secs_f64(),
                                    robot: Some(i),
                                    kind: EventKind::Info {
                                        about: InfoSource::Navigation,
                                        error: e.to_string(),
                                    },
                                });
                            }
                        }
                    },
                )?
            }
            Role::Planning(i) => {
                let alive = alive[i].clone();
                let op = organizers[i].clone();
                let rec = rec.clone();
                exec.add_with_offset(
                    spec.role.name(),
                    spec.period,
                    spec.offset,
                    move |t: Time| {
                        if !alive.get() {
                            return;
                        }
                        let r = op.borrow_mut().plan_tick(t);
                        log_setup_notes(&mut rec.borrow_mut(), t, i, &mut op.borrow_mut());
                        if let Err(e) = r {
                            rec.borrow_mut().event(Event {
                                t: t.as_secs_f64(),
                                robot: Some(i),
                                kind: EventKind::Info {
                                    about: InfoSource::Organizer,
                                    error: e.to_string(),
                                },
                            });
                        }
                    },
                )?
            }
        };
        exec.set_overrun_policy(id, spec.policy);
    }
    if !s.faults.is_empty() {
        let robots = robots.clone();
        let alive = alive.clone();
        let rec = rec.clone();
        let mut announced = vec![false; s.faults.len()];
        let specs = s.faults.clone();
        let mut losses = faults.robot_losses.clone();
        let mut all_push_since: Option<Time> = None;
        exec.add("faults", runtime::plan::CONTROL_PERIOD, move |t: Time| {
            let ts = t.as_secs_f64();
            for (spec, done) in specs.iter().zip(announced.iter_mut()) {
                if !*done && spec.starts_at().is_some_and(|from| ts >= from) {
                    *done = true;
                    rec.borrow_mut().event(Event {
                        t: ts,
                        robot: None,
                        kind: EventKind::Fault {
                            fault: spec.to_string(),
                        },
                    });
                }
            }
            let pushing = robots
                .iter()
                .zip(&alive)
                .all(|(r, a)| !a.get() || r.borrow().ctrl.mode() == Mode::Push);
            if !pushing {
                all_push_since = None;
            } else if all_push_since.is_none() {
                all_push_since = Some(t);
            }
            losses.retain(|loss| {
                if !loss.is_due(t, all_push_since) {
                    return true;
                }
                // The whole robot dies: controller, organizer, logic; its motor controller's
                // watchdog stops the wheels.
                alive[loss.robot].set(false);
                let _ = hal::Motors::stop(robots[loss.robot].borrow_mut().hal_mut());
                let mut rec = rec.borrow_mut();
                rec.event(Event {
                    t: ts,
                    robot: Some(loss.robot),
                    kind: EventKind::RobotLost { id: loss.robot },
                });
                rec.lost(ts, loss.robot, runlog::ModeCause::Stopped);
                false
            });
        })?;
    }
    {
        let world = world.clone();
        let logics = logics.clone();
        let alive = alive.clone();
        let rec = rec.clone();
        exec.add_with_offset(
            "recorder",
            Duration::from_secs_f64(opts.sample_period),
            Duration::from_millis(1),
            move |t: Time| {
                let w = sim::hal_backend::lock(&world);
                let o = w.plant().object().pose;
                let mut rec = rec.borrow_mut();
                // The first live robot's replica (robot 0's unless it is lost; they agree).
                let live = alive.iter().position(|a| a.get()).unwrap_or(0);
                if let Some(l) = logics[live].borrow().last {
                    rec.logic(LogicState {
                        reference: Some([l.reference.x, l.reference.y, l.reference.theta]),
                        wrench: [l.f_d_s.x, l.f_d_s.y, l.f_d_s.z],
                        progress: l.progress,
                        load_estimate: Some([
                            l.load.load.friction_force,
                            l.load.load.friction_torque,
                            l.load.force_std,
                        ]),
                    });
                }
                let truth = w.plant().robots();
                rec.sample(t.as_secs_f64(), [o.x, o.y, o.theta], |i| {
                    let p = truth[i].pose;
                    [p.x, p.y, p.theta]
                });
            },
        )?;
    }

    let limit = Time::from_secs_f64(s.time_limit);
    let mut t = Time::ZERO;
    let mut completion = None;
    let mut peer_stop_seen = false;
    let mut step = 0u64;
    // The loop looks at the outcome once per control-logic period, so a completion time is
    // exact to that period (100 ms), not rounded up to the next second.
    let (end, reason) = loop {
        t = t.saturating_add(LOGIC_PERIOD);
        step += 1;
        if let Err(end) = exec.step_until(t) {
            break (RunEnd::Other, format!("the plan ended: {end:?}"));
        }
        observe(&rec.borrow(), t.as_secs_f64())?;
        if stop_flag.load(Ordering::Relaxed) {
            break (
                RunEnd::Interrupted,
                crate::interrupt::INTERRUPTED.to_string(),
            );
        }
        // The progress as the first live robot's replica sees it (robot 0 may be lost).
        let live = (0..n).find(|&i| alive[i].get()).unwrap_or(0);
        let (p, finished) = logics[live]
            .borrow()
            .last
            .map_or((0.0, false), |l| (l.progress, l.finished));
        let finished = finished
            || logics
                .iter()
                .any(|l| l.borrow().last.is_some_and(|l| l.finished));
        if step.is_multiple_of(PROGRESS_EVERY) {
            progress(t.as_secs_f64(), p);
        }
        if finished {
            completion = Some(t.as_secs_f64());
            break (RunEnd::Completed, "path completed".to_string());
        }
        // A stop heard from a teammate waits one period for the teammate's own reason.
        if let Some(r) = stop.borrow().clone() {
            if !r.from_peer || peer_stop_seen {
                break (r.end, r.words);
            }
            peer_stop_seen = true;
        }
        if t >= limit {
            break (
                RunEnd::TimeLimit,
                format!("time limit of {} s reached", s.time_limit),
            );
        }
    };
    drop(exec);
    let _ = clock;
    let rec = Rc::try_unwrap(rec)
        .map_err(|_| anyhow::anyhow!("run log still shared after the run"))?
        .into_inner();
    // A run that ends setting up, after the team plan failed, ends for the planner's reason.
    let team_pushing = robots.iter().all(|r| r.borrow().ctrl.mode() == Mode::Push);
    let reason = match setup_failure(rec.events()) {
        Some(cause) if completion.is_none() && !team_pushing && end != RunEnd::Interrupted => {
            format!("{reason}; {cause}")
        }
        _ => reason,
    };
    Ok(rec.finish(RunOutcome {
        success: completion.is_some(),
        completion_time: completion,
        reason,
        end,
        end_time: t.as_secs_f64(),
        wall_time: wall.elapsed().as_secs_f64(),
    }))
}
