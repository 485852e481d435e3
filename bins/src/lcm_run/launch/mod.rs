//! `cotransport launch SCENARIO`: the world, one robot process and one organizer process per
//! robot, each a separate OS process talking over LCM; the launcher records every packet of the
//! run's channels into an LCM event log (`run.lcmlog`, the `lcm-logger` format), stops the
//! processes when the path is completed, a standstill is announced, a process dies or the time
//! limit passes, and then writes the same outputs as `run`, rebuilt from the recording
//! ([`runlog::recording`]); with `--live` the run is served to Foxglove as it goes on
//! ([`super::live`]). Children get SIGTERM when the launcher ends (also when it is killed:
//! `PR_SET_PDEATHSIG`), so no process outlives a run.

mod options;
mod team;

pub use options::{
    KILL_AFTER_PUSH_S, KillRobot, LCM_MAX_CHANNEL, LaunchOptions, check_options, run_channels,
};

use super::common::{RECORDER_ID, WORLD_ID, install_stop_handler, stop_requested};
use anyhow::{Context, Result, bail};
use comms::Message;
use comms::wire::decode_message;
use runlog::metrics::Metrics;
use runlog::recording::{LogWriter, RUN_HEADER, RecordedHeader, WORLD_TRUTH, parse_events};
use runlog::{RunEnd, RunHeader};
use runtime::channels::{is_logic, is_robot_node};
use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, Instant};
use team::{Team, bin_path, inject, log_tail, spawn};

/// The stop reason of a launch ended by SIGINT or SIGTERM.
const INTERRUPTED: &str = "interrupted";

/// Most packets the launcher records and judges before it looks at the clock again.
const TAP_BUDGET: usize = 2000;

/// Name of the recording in the output folder.
pub const RECORDING_FILE: &str = "run.lcmlog";

/// The HIL run's figures for the operator: each robot's loop timing, and the fault's outcome.
fn print_hil(h: &super::hil::HilOutputs) {
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.0}"));
    for (i, r) in h.robots.iter().enumerate() {
        match r.as_ref().and_then(|r| r.timing.as_ref()) {
            Some(t) => println!(
                "robot {i} loop: {} ticks, {} overruns, jitter p99 {} µs, p99.9 {} µs, max {} µs (SCHED_FIFO {})",
                t.ticks,
                t.overruns,
                f(t.jitter_p99_us),
                f(t.jitter_p999_us),
                f(t.jitter_max_us),
                t.fifo
            ),
            None => println!("robot {i} loop: no timing recorded"),
        }
    }
    if let Some(fo) = &h.fault {
        println!(
            "fault {}:{}: cause {}; wheels zeroed {}",
            fo.robot,
            fo.kind,
            fo.cause.as_deref().unwrap_or("none recorded"),
            fo.zero
                .as_ref()
                .map_or("— not observed".to_string(), |z| format!(
                    "by {} {:.2} ms after the injection{}",
                    z.by,
                    z.after_injection_ms,
                    z.after_cause_ms.map_or(String::new(), |d| format!(
                        ", {}",
                        super::hil::relative_to_cause(d)
                    ))
                ))
        );
    }
}

/// Runs `cotransport launch`; returns the metrics. Options are checked before anything is
/// started or written; the outputs appear in `opts.out` only when the run completed (an
/// existing folder there is replaced as a whole, never partly overwritten). An interrupted run
/// (SIGINT, SIGTERM) writes its outputs and then returns [`crate::interrupt::Interrupted`].
pub fn launch(opts: &LaunchOptions) -> Result<Metrics> {
    install_stop_handler();
    let s = opts.process.scenario()?;
    check_options(opts, &s)?;
    let seed = opts.process.seed.unwrap_or(s.seed);
    let n = s.robots.count;
    let time_limit = opts.time_limit.unwrap_or(s.time_limit);
    let bin_dir = match &opts.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()?
            .parent()
            .map(Path::to_path_buf)
            .context("the launcher's folder")?,
    };
    let world_bin = bin_path(&bin_dir, "cotransport-world")?;
    let robot_bin = bin_path(&bin_dir, "cotransport-robot")?;
    let org_bin = bin_path(&bin_dir, "cotransport-organizer")?;
    let rig_bin = if opts.hil {
        let p = bin_dir.join(super::hil::RIG_BIN);
        if !p.exists() {
            bail!(
                "{} not found: --hil needs the rig, `cargo build --release -p hil-rig --features lcm`",
                p.display()
            );
        }
        Some(p)
    } else {
        None
    };
    let ports = if opts.hil {
        super::hil::free_udp_ports(n)?
    } else {
        Vec::new()
    };
    let staging = crate::report::atomic::StagedDir::new(&opts.out)
        .with_context(|| format!("preparing the outputs of {}", opts.out.display()))?;
    // The run's id and keys go to every process (a keystore by its path, a run key by its
    // file's), and every process of this run carries the run's id in its sessions.
    let mut process = opts.process.clone();
    let trust = super::trust::prepare(&mut process, opts.no_auth, n, opts.hil, staging.path())?;
    let opts = &LaunchOptions {
        process,
        ..opts.clone()
    };
    let run_tag = opts.process.run_id.map(|r| r.session_tag());
    let key = match &trust {
        super::trust::RunTrust::SharedKey => opts.process.key()?.map(|(k, _)| k),
        _ => None,
    };
    // What the run's processes take is what the launcher takes: its own view of the bus.
    let auth = opts.process.authenticator(RECORDER_ID)?;
    // With pair MACs the launcher's key is what reads the recording (live and after the run).
    let launcher_key = trust.launcher_key()?;
    tracing::info!("{}", trust.describe(opts.process.run_id));
    let logs = staging.path().join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;

    let object = s.object()?;
    let path = s.path_poses()?;
    let recorded = RecordedHeader {
        header: RunHeader::for_run(
            &s,
            &object.shape,
            &path,
            seed,
            opts.process.organizer.name(),
            crate::report::SAMPLE_PERIOD,
        ),
        characteristic_radius: s.logic.characteristic_radius,
        time_limit,
        finish_tolerance: Some(s.logic.finish_tolerance),
        run_id: run_tag,
        run: opts.process.run_id,
        auth: Some(trust.recorded()),
        world_started_utime: Some(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_micros() as i64),
        ),
    };
    let header_json = serde_json::to_vec(&recorded)?;
    let rec_path = staging.path().join(RECORDING_FILE);
    let mut live = match opts.live {
        Some(o) => Some(super::live::LaunchLive::start(
            &recorded.header,
            o,
            &rec_path.display().to_string(),
            runlog::follow::FollowOptions {
                key: key.clone(),
                run_id: run_tag,
                roster: trust.roster().cloned(),
                launcher_key: launcher_key.clone(),
            },
        )?),
        None => None,
    };

    let mut recorder = opts.process.open(RECORDER_ID, || 0.0)?;
    let mut tap = recorder.tap();
    let mut writer = LogWriter::new(BufWriter::new(
        std::fs::File::create(&rec_path)
            .with_context(|| format!("creating {}", rec_path.display()))?,
    ));
    let wall = Instant::now();
    let args = opts.process.to_args(seed);
    let mut team = Team(Vec::new());
    let world_spawned = Instant::now();
    let mut world_args = args.clone();
    if opts.hil {
        world_args.push("--hil".into());
    }
    team.0.push(spawn(&world_bin, &world_args, "world", &logs)?);
    // The rigs start with the world, so that each serves its robot's bus before the robot
    // starts.
    if let Some(rig_bin) = &rig_bin {
        for (i, port) in ports.iter().enumerate() {
            let mut a = args.clone();
            a.extend(super::hil::rig_args(i, *port));
            team.0.push(spawn(rig_bin, &a, &format!("rig-{i}"), &logs)?);
        }
    }
    // The fault of a HIL run: when it was injected, and the faulted robot's process's end.
    let mut fault = opts.fault;
    let mut injected: Option<super::hil::Injected> = None;
    let mut faulted_exit: Option<String> = None;
    // Processes of the faulted robot that left the watch, stopped with the rest at the end.
    let mut retired = Team(Vec::new());
    let mut future_stamps = 0u64;
    let mut started = false;
    let mut last_header = None::<Instant>;
    let mut world_t = 0.0;
    let mut world_object: Option<[f64; 3]> = None;
    let mut early_finish = 0u64;
    let mut live_auth = comms::auth::AuthFailures::default();
    let mut stop_at: Option<(Instant, String, RunEnd)> = None;
    // Robot losses: `--kill-robot` and the scenario's `robot-loss` faults, each the whole robot
    // (its controller's and its organizer's processes), as in the in-process run.
    let mut losses: Vec<KillRobot> = opts.kill_robot.into_iter().collect();
    for l in s.fault_plan()?.robot_losses {
        losses.push(KillRobot {
            robot: l.robot,
            at: match l.at {
                scenario::LossTime::Push => None,
                scenario::LossTime::Seconds(t) => Some(t),
            },
        });
    }
    let mut modes = vec![control::robot::Mode::Idle; n];
    let mut all_push_at: Option<f64> = None;
    // Robots whose process ended by itself once the team had started: (robot, world time, exit).
    let mut ended_robots: Vec<(usize, f64, String)> = Vec::new();
    let wait_world = Instant::now();
    loop {
        if last_header.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            recorder
                .publish_header(RUN_HEADER, &header_json)
                .context("publishing the run header")?;
            last_header = Some(Instant::now());
        }
        // A bounded share per round: on a machine too loaded to keep up, the checks below (the
        // time limit, `--kill-robot`, `--fault`) still run on what was read so far.
        let mut budget = TAP_BUDGET;
        while budget > 0
            && let Some(p) = tap.try_recv()
        {
            budget -= 1;
            writer.write(p.recv_utime, &p.channel, &p.data)?;
            if let Some(l) = &mut live {
                l.feed(&p);
            }
            let ch = p
                .channel
                .strip_prefix(opts.process.prefix.as_str())
                .unwrap_or(&p.channel);
            // What the run's processes would take: authentic, of this run, from the sender
            // allowed to send it (the recording is judged the same way when rebuilt).
            // Only what the launcher judges by is verified here (an Ed25519 check costs tens
            // of µs, a pair MAC about one; the recording keeps every packet, and the rebuild
            // verifies them all).
            let judged = [
                WORLD_TRUTH,
                runtime::channels::STATUS,
                runtime::channels::WRENCH,
                runtime::channels::STANDSTILL,
            ];
            if !judged.contains(&ch) {
                continue;
            }
            let data = match &auth {
                Some(a) => match a.open(&p.channel, &p.data) {
                    Some(d) => d,
                    None => {
                        live_auth.record(&p.data);
                        continue;
                    }
                },
                None => &p.data[..],
            };
            let Ok((h, msg)) = decode_message(data) else {
                continue;
            };
            if run_tag.is_some_and(|r| comms::sequence::run_id_of(h.session) != r) {
                continue;
            }
            match (ch, msg) {
                // The world's clock starts after the launcher started it: a later stamp is
                // from the future, and obeyed it would end the run at a false time limit.
                (WORLD_TRUTH, Message::Tracking(t))
                    if h.sender == WORLD_ID
                        && t.stamp
                            > world_spawned.elapsed().as_secs_f64()
                                + runlog::recording::FUTURE_SLACK_S =>
                {
                    future_stamps += 1;
                }
                (WORLD_TRUTH, Message::Tracking(t)) if h.sender == WORLD_ID => {
                    world_t = t.stamp;
                    world_object = t.object.or(world_object);
                }
                (runtime::channels::STATUS, Message::RobotStatus(st))
                    if is_robot_node(h.sender, st.robot) =>
                {
                    if let Some(m) = modes.get_mut(st.robot as usize) {
                        *m = st.mode;
                    }
                    let push = control::robot::Mode::Push;
                    if all_push_at.is_none() && modes.iter().all(|m| *m == push) {
                        all_push_at = Some(world_t);
                    }
                }
                (runtime::channels::WRENCH, Message::DesiredWrench(w))
                    if w.finished && stop_at.is_none() && is_logic(h.sender) =>
                {
                    // Only with the object really at the end: a `finished` sent earlier is
                    // no completion (the rebuild ignores it too).
                    if world_object.is_some_and(|o| recorded.at_path_end(o)) {
                        stop_at =
                            Some((Instant::now(), "path completed".into(), RunEnd::Completed));
                    } else {
                        early_finish += 1;
                    }
                }
                (runtime::channels::STANDSTILL, Message::Standstill(st))
                    if stop_at.is_none() && st.source == h.sender =>
                {
                    // Record half a second more: the others' reaction is part of the run.
                    stop_at = Some((
                        Instant::now() + Duration::from_millis(500),
                        format!("standstill from {}: {}", st.source, st.reason),
                        RunEnd::Standstill {
                            source: st.source,
                            reason: st.reason,
                        },
                    ));
                }
                _ => {}
            }
        }
        if !started {
            if world_t > 0.0 {
                for i in 0..n {
                    let mut a = args.clone();
                    a.extend(["--index".into(), i.to_string()]);
                    team.0
                        .push(spawn(&org_bin, &a, &format!("organizer-{i}"), &logs)?);
                    if let Some(port) = ports.get(i) {
                        a.extend(super::hil::robot_args(
                            i,
                            *port,
                            &super::hil::timing_file(&logs, i),
                            fault.filter(|f| f.robot == i).map(|f| f.kind),
                        ));
                    }
                    team.0
                        .push(spawn(&robot_bin, &a, &format!("robot-{i}"), &logs)?);
                }
                started = true;
            } else if wait_world.elapsed() > Duration::from_secs(20) {
                let auth = if live_auth.is_empty() {
                    String::new()
                } else {
                    format!("; {}", live_auth.summary())
                };
                bail!(
                    "the world process published nothing in 20 s{auth}; the end of its log:\n{}",
                    log_tail(&logs.join("world.log"), 20)
                );
            }
        }
        if started {
            losses.retain(|k| {
                let Some(at) = k.at.or(all_push_at.map(|t| t + KILL_AFTER_PUSH_S)) else {
                    return true;
                };
                if world_t < at {
                    return true;
                }
                tracing::warn!(
                    robot = k.robot,
                    t = world_t,
                    "robot loss: killing its robot and organizer processes"
                );
                let names = [
                    format!("robot-{}", k.robot),
                    format!("organizer-{}", k.robot),
                ];
                // The dead robot's processes are no longer children to watch for exits.
                team.0.retain_mut(|p| {
                    if names.contains(&p.name) {
                        let _ = p.child.kill();
                        let _ = p.child.wait();
                        false
                    } else {
                        true
                    }
                });
                false
            });
        }
        if started
            && let Some(f) = fault
            && f.at
                .or(all_push_at.map(|t| t + KILL_AFTER_PUSH_S))
                .is_some_and(|at| world_t >= at)
        {
            fault = None;
            injected = Some(super::hil::Injected {
                world_t,
                unix_us: runtime::hil::unix_us_now(),
            });
            tracing::warn!(
                robot = f.robot,
                t = world_t,
                kind = f.kind.name(),
                "--fault injected"
            );
            inject(&mut team, f);
            // The killed rig's end is the fault's, not a failure of the run: it leaves the
            // watch, and the robot it drove finds its drive lost and leaves the team.
            if f.kind == super::hil::FaultKind::RigLost
                && let Some(p) = team.take(&format!("rig-{}", f.robot))
            {
                retired.0.push(p);
            }
        }
        // A robot process that ends by itself once the team runs is a lost robot, as on a lab's
        // network: a hardware robot's loop leaves the team in its safe state on a fault of its
        // own (docs/runtime.md, *Ways out of the hardware loop*) and exits 1 — the faulted
        // robot's, after its fault's injection, as it should. Its organizer and rig leave with
        // it; the others go on, and the run's outcome is the team's. Before the start (or the
        // faulted robot's before its fault), an exit is a failure of the launch.
        if started {
            for r in 0..n {
                let faulted = opts.fault.is_some_and(|f| f.robot == r);
                if faulted && (injected.is_none() || faulted_exit.is_some()) {
                    continue;
                }
                let Some(st) = team.take_exited(&format!("robot-{r}")) else {
                    continue;
                };
                if faulted {
                    tracing::warn!(robot = r, status = %st, "the faulted robot's process ended");
                    faulted_exit = Some(st.to_string());
                } else {
                    tracing::warn!(
                        robot = r,
                        t = world_t,
                        status = %st,
                        "a robot's process ended: the team goes on without it"
                    );
                    ended_robots.push((r, world_t, st.to_string()));
                }
                for name in [format!("organizer-{r}"), format!("rig-{r}")] {
                    if let Some(p) = team.take(&name) {
                        retired.0.push(p);
                    }
                }
                // A rig finishes its step (its last zero line) and exits on SIGTERM.
                retired.signal_all(libc::SIGTERM);
            }
        }
        if stop_at.is_none() {
            if let Some((name, st)) = team.exited() {
                stop_at = Some((
                    Instant::now(),
                    format!("process {name} exited ({st})"),
                    RunEnd::Other,
                ));
            } else if world_t >= time_limit {
                stop_at = Some((
                    Instant::now(),
                    format!("time limit of {time_limit} s reached"),
                    RunEnd::TimeLimit,
                ));
            } else if stop_requested() {
                stop_at = Some((Instant::now(), INTERRUPTED.into(), RunEnd::Interrupted));
            }
        }
        if let Some((at, ..)) = &stop_at
            && Instant::now() >= *at
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let (reason, end) = stop_at.map_or((String::new(), RunEnd::Other), |s| (s.1, s.2));
    let interrupted = end == RunEnd::Interrupted;
    team.stop(Duration::from_secs(2));
    retired.stop(Duration::from_secs(2));
    // The last packets in flight.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(100) {
        while let Some(p) = tap.try_recv() {
            writer.write(p.recv_utime, &p.channel, &p.data)?;
            if let Some(l) = &mut live {
                l.feed(&p);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    writer.finish()?;
    let stats = recorder.stats();
    drop(recorder);
    trust.forget_private_keys()?;
    if future_stamps > 0 {
        tracing::warn!(
            future_stamps,
            "world truth frames stamped after the launcher's own clock: refused"
        );
    }
    if early_finish > 0 {
        tracing::warn!(
            early_finish,
            "`finished` wrenches while the object was not at the path's end: ignored"
        );
    }
    let bytes = std::fs::read(&rec_path)?;
    let events = parse_events(&bytes, &rec_path.display().to_string())?;
    let rebuilt = runlog::recording::run_log_from_events(
        &events,
        &rec_path.display().to_string(),
        runlog::recording::RebuildOptions {
            key: key.as_ref(),
            run_id: run_tag,
            roster: trust.roster(),
            launcher_key: launcher_key.as_ref(),
            ..Default::default()
        },
    )?;
    let mut log = rebuilt.log;
    for (r, t, st) in &ended_robots {
        log.events.push(runlog::Event {
            t: *t,
            robot: Some(*r),
            kind: runlog::EventKind::ProcessEnded {
                id: *r,
                status: st.clone(),
            },
        });
    }
    log.events.sort_by(|a, b| a.t.total_cmp(&b.t));
    let hil = if opts.hil {
        let (out, events) = super::hil::collect(
            &logs,
            n,
            opts.fault.map(|f| (f, injected, faulted_exit.clone())),
        )?;
        log.events.extend(events);
        log.events.sort_by(|a, b| a.t.total_cmp(&b.t));
        std::fs::write(
            staging.path().join(super::hil::HIL_FILE),
            serde_json::to_vec_pretty(&out)?,
        )?;
        Some(out)
    } else {
        None
    };
    // The launcher's own stop (time limit, a process that exited, an interrupt) is the run's
    // end unless the rebuild found it completed or a standstill stopped the team (the rebuild
    // says which, from the recording; a completion the rebuild did not confirm stays its word).
    if !log.outcome.success
        && !reason.is_empty()
        && !matches!(end, RunEnd::Standstill { .. } | RunEnd::Completed)
    {
        log.outcome.reason = reason;
        log.outcome.end = end;
        // A key mismatch is the cause to name, not what it led to.
        if !rebuilt.auth_failures.is_empty() {
            log.outcome.reason = format!(
                "{} ({})",
                log.outcome.reason,
                rebuilt.auth_failures.summary()
            );
        }
    }
    log.outcome.wall_time = wall.elapsed().as_secs_f64();
    // The view sends the outcome and closes while the outputs are written.
    if let Some(l) = &mut live {
        l.end(&log.outcome);
    }
    tracing::info!(
        events = events.len(),
        overflowed = stats.overflowed,
        "recording complete"
    );
    let metrics = crate::report::rebuild(staging.path(), &log, None)?;
    staging
        .commit()
        .with_context(|| format!("moving the outputs into {}", opts.out.display()))?;
    if !opts.quiet {
        for w in &rebuilt.warnings {
            eprintln!("warning: {w}");
        }
        eprintln!("{}", trust.describe(opts.process.run_id));
        if let Some(note) = &rebuilt.auth_note {
            eprintln!("{note}");
        }
        crate::report::summary::print_metrics(
            &s.name,
            &metrics,
            &log.outcome.reason,
            log.outcome.wall_time,
            log.outcome.end_time,
        );
        if let Some(h) = &hil {
            print_hil(h);
        }
        println!(
            "wrote {}/{{metrics.json, log.json, report.html, run.mcap, {RECORDING_FILE}, {}logs/}}",
            opts.out.display(),
            if hil.is_some() { "hil.json, " } else { "" }
        );
    }
    // The outputs come from the recording, whole: a view that failed spoils none of them.
    for w in live
        .map(super::live::LaunchLive::finish)
        .unwrap_or_default()
    {
        eprintln!("warning: {w}");
    }
    if interrupted {
        return Err(crate::interrupt::Interrupted {
            what: format!("the run so far is in {}", opts.out.display()),
        }
        .into());
    }
    Ok(metrics)
}
