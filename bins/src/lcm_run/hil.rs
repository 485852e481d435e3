//! `launch --hil`: the hardware-in-the-loop team. Every robot runs as `cotransport-robot --hal
//! can --iface udp:127.0.0.1:PORT` (its real-time loop on the CAN node backend) against its own
//! rig process, `cotransport-hil-bridge` (hil-rig/src/bridge.rs), which plays the robot's drive
//! and load cell from the world's plant over LCM and passes the robot's wheel commands on to
//! the world, signed as participant `rig-i`; the world (`--hil`) takes robot i's wheels from
//! the rig only. Tracking comes from the world over LCM, as for every launched robot.
//!
//! `--fault ROBOT:KIND@PHASE` tests an exit path of one robot in the whole team: the robot's
//! hidden `--test-fault KIND` arms its loop's fault hook, which the launcher fires with SIGUSR1
//! at PHASE (`rig-lost` SIGKILLs the rig instead). When the faulted robot's process has ended,
//! its organizer is stopped and its rig too, and the rest of the team goes on, as after
//! `--kill-robot`. At the end the run's events name the cause (the robot's own exit record)
//! and the first zero wheel command after it (the rig's, or the world's watchdog's, line), with
//! the delays; each robot's loop timing goes to `hil.json` in the outputs.

use anyhow::{Context, Result, bail};
use runtime::hil::{RobotRtRecord, ZeroSeen};
use serde::Serialize;
use std::path::Path;

/// The rig binary a HIL launch starts.
pub const RIG_BIN: &str = "cotransport-hil-bridge";

/// Name of the HIL outputs in the output folder.
pub const HIL_FILE: &str = "hil.json";

/// Encoder and load-cell frames older than this are a timeout for a robot of a HIL team, s:
/// they come from the world one LCM hop and one UDP hop away (the LCM-simulated robot's load
/// cell has the same allowance, `robot::LCM_LOAD_CELL_MAX_AGE_S`).
pub const HIL_FEEDBACK_TIMEOUT_S: f64 = 0.2;

/// What a `--fault` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The robot's loop task panics.
    Panic,
    /// The robot's loop task returns an error.
    Error,
    /// Every run of the robot's loop overruns until the overrun limit ends it.
    Overrun,
    /// The robot's rig process is killed (SIGKILL): the drive falls silent.
    RigLost,
}

impl FaultKind {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Panic => "panic",
            Self::Error => "error",
            Self::Overrun => "overrun",
            Self::RigLost => "rig-lost",
        }
    }

    /// Parses a name of [`FaultKind::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        [Self::Panic, Self::Error, Self::Overrun, Self::RigLost]
            .into_iter()
            .find(|k| k.name() == s)
    }

    /// The robot's `--test-fault` value, for a fault of its loop.
    pub fn robot_option(self) -> Option<&'static str> {
        match self {
            Self::RigLost => None,
            k => Some(k.name()),
        }
    }
}

/// `--fault ROBOT:KIND@PHASE`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HilFault {
    /// Robot index.
    pub robot: usize,
    /// What is done.
    pub kind: FaultKind,
    /// World time, s; `None` = `launch::KILL_AFTER_PUSH_S` after every robot is in Push.
    pub at: Option<f64>,
}

/// Parses `ROBOT:KIND@PHASE` (PHASE as `--kill-robot`'s: seconds or `push`).
pub fn parse_fault(s: &str) -> Result<HilFault, String> {
    let (robot, rest) = s.split_once(':').ok_or_else(|| {
        format!("{s:?}: expected ROBOT:KIND@PHASE, e.g. 1:panic@push or 2:rig-lost@20")
    })?;
    let robot = robot
        .parse()
        .map_err(|_| format!("{robot:?} is no robot index"))?;
    let (kind, phase) = rest
        .split_once('@')
        .ok_or_else(|| format!("{s:?}: expected ROBOT:KIND@PHASE (PHASE: seconds or push)"))?;
    let kind = FaultKind::from_name(kind)
        .ok_or_else(|| format!("{kind:?} is no fault kind: panic, error, overrun or rig-lost"))?;
    let at = if phase == "push" {
        None
    } else {
        // Its range is checked with the scenario, as `--kill-robot`'s.
        Some(
            phase
                .parse::<f64>()
                .map_err(|_| format!("{phase:?} is no time in s (or push)"))?,
        )
    };
    Ok(HilFault { robot, kind, at })
}

/// `n` UDP ports free on the loopback interface now (each robot's CAN bus to its rig).
pub fn free_udp_ports(n: usize) -> Result<Vec<u16>> {
    // Held together until all are known, so that no two are the same.
    let socks: Vec<std::net::UdpSocket> = (0..n)
        .map(|_| std::net::UdpSocket::bind("127.0.0.1:0"))
        .collect::<std::io::Result<_>>()
        .context("finding free UDP ports for the robots' CAN buses")?;
    socks.iter().map(|s| Ok(s.local_addr()?.port())).collect()
}

/// The `--iface` of robot `i`'s CAN bus on `port`.
pub fn iface(port: u16) -> String {
    format!("udp:127.0.0.1:{port}")
}

/// The rig's arguments for robot `i` (after the run's process arguments).
pub fn rig_args(i: usize, port: u16) -> Vec<String> {
    vec![
        "--index".into(),
        i.to_string(),
        "--iface".into(),
        iface(port),
    ]
}

/// Robot `i`'s hardware arguments in a HIL run (after its `--index`).
pub fn robot_args(i: usize, port: u16, timing: &Path, fault: Option<FaultKind>) -> Vec<String> {
    let mut a: Vec<String> = vec![
        "--hal".into(),
        "can".into(),
        "--iface".into(),
        iface(port),
        "--node".into(),
        i.to_string(),
        "--can-feedback-timeout".into(),
        HIL_FEEDBACK_TIMEOUT_S.to_string(),
        "--timing-file".into(),
        timing.display().to_string(),
    ];
    if let Some(k) = fault.and_then(FaultKind::robot_option) {
        a.extend(["--test-fault".into(), k.into()]);
    }
    a
}

/// Where robot `i`'s `--timing-file` goes in the logs folder.
pub fn timing_file(logs: &Path, i: usize) -> std::path::PathBuf {
    logs.join(format!("robot-{i}.timing.json"))
}

/// The injection of the fault, as the launcher did it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Injected {
    /// World time (the launcher's newest), s.
    pub world_t: f64,
    /// When, µs since the Unix epoch.
    pub unix_us: i64,
}

/// The first zero wheel command after the fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZeroAfterFault {
    /// Who saw it, how (`rig-command`, `rig-stop`, `rig-timeout`, `world-watchdog`).
    pub by: String,
    /// After the injection, ms.
    pub after_injection_ms: f64,
    /// After the robot's own cause (its exit record's time), ms, when it recorded one;
    /// negative when the wheels were stopped before the robot found its cause.
    pub after_cause_ms: Option<f64>,
}

/// What a `--fault` led to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultOutcome {
    /// Robot index.
    pub robot: usize,
    /// The fault's kind.
    pub kind: &'static str,
    /// When it was injected (`None`: the run ended before its phase).
    pub injected: Option<Injected>,
    /// The robot's cause and standstill, from its exit record.
    pub cause: Option<String>,
    /// The cause after the injection, ms.
    pub cause_after_injection_ms: Option<f64>,
    /// The robot's own zero command after its cause, ms (its exit record).
    pub robot_zeroed_after_cause_ms: Option<f64>,
    /// The first observation of zeroed wheels at or after the injection.
    pub zero: Option<ZeroAfterFault>,
    /// The robot process's exit status, when it ended during the run.
    pub robot_process_exit: Option<String>,
}

/// The HIL outputs (`hil.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HilOutputs {
    /// Each robot's record, by index (`None`: its process wrote none).
    pub robots: Vec<Option<RobotRtRecord>>,
    /// The fault, if one was asked for.
    pub fault: Option<FaultOutcome>,
}

/// Where a zero observed `d` ms after the robot's cause stands to it, in words.
pub fn relative_to_cause(d: f64) -> String {
    if d >= 0.0 {
        format!("{d:.2} ms after the robot's cause")
    } else {
        format!("{:.2} ms before the robot found its cause", -d)
    }
}

fn ms(us: i64) -> f64 {
    us as f64 / 1e3
}

/// Collects the HIL outputs from the logs folder (the robots' timing files, the rigs' and the
/// world's zero lines) and, for a fault, the events that name it, at world times.
pub fn collect(
    logs: &Path,
    robots: usize,
    fault: Option<(HilFault, Option<Injected>, Option<String>)>,
) -> Result<(HilOutputs, Vec<runlog::Event>)> {
    let mut records = Vec::with_capacity(robots);
    for i in 0..robots {
        let p = timing_file(logs, i);
        let r = match std::fs::read(&p) {
            Ok(b) => Some(
                serde_json::from_slice::<RobotRtRecord>(&b)
                    .with_context(|| format!("reading {}", p.display()))?,
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => bail!("reading {}: {e}", p.display()),
        };
        records.push(r);
    }
    let mut events = Vec::new();
    let fault = fault.map(|(f, injected, process_exit)| {
        let mut zeros: Vec<ZeroSeen> = Vec::new();
        for name in [format!("rig-{}.log", f.robot), "world.log".to_string()] {
            if let Ok(text) = std::fs::read_to_string(logs.join(name)) {
                zeros.extend(ZeroSeen::all_in(&text).into_iter().filter(|z| z.robot == f.robot));
            }
        }
        zeros.sort_by_key(|z| z.unix_us);
        let exit = records
            .get(f.robot)
            .and_then(|r| r.as_ref())
            .and_then(|r| r.exit.clone());
        let mut out = FaultOutcome {
            robot: f.robot,
            kind: f.kind.name(),
            injected,
            cause: exit.as_ref().map(|e| format!("{} ({})", e.cause, e.reason)),
            cause_after_injection_ms: None,
            robot_zeroed_after_cause_ms: exit
                .as_ref()
                .map(|e| ms(e.stopped_at_unix_us - e.at_unix_us)),
            zero: None,
            robot_process_exit: process_exit,
        };
        let Some(inj) = injected else {
            return out;
        };
        let t_of = |unix_us: i64| inj.world_t + (unix_us - inj.unix_us) as f64 / 1e6;
        events.push(runlog::Event {
            t: inj.world_t,
            robot: Some(f.robot),
            kind: runlog::EventKind::Fault {
                fault: format!(
                "--fault {}: {}",
                f.kind.name(),
                match f.kind {
                    FaultKind::RigLost => "its rig process killed (SIGKILL)".to_string(),
                    k => format!("its loop's fault hook fired ({}, SIGUSR1)", k.name()),
                }
            ),
            },
        });
        // The robot's cause, when it saw one after the injection; the zero that counts is the
        // first one after the injection even when it came before the cause (a dead rig's robot
        // is stopped by the world's watchdog before its loop finds the drive gone).
        match &exit {
            Some(e) if e.at_unix_us >= inj.unix_us => {
                out.cause_after_injection_ms = Some(ms(e.at_unix_us - inj.unix_us));
                events.push(runlog::Event {
                    t: t_of(e.at_unix_us),
                    robot: Some(f.robot),
                    kind: runlog::EventKind::Hil {
                    seen: format!(
                        "robot loop exit: {}; standstill {}; its zero wheel command {:.2} ms later{}",
                        e.cause,
                        e.reason,
                        ms(e.stopped_at_unix_us - e.at_unix_us),
                        if e.motors_stopped {
                            ""
                        } else {
                            " (REFUSED by the motors)"
                        }
                    ),
},
                });
            }
            _ => {
                events.push(runlog::Event {
                    t: inj.world_t,
                    robot: Some(f.robot),
                    kind: runlog::EventKind::Hil {
                    seen: "the robot recorded no loop exit after the fault".into(),
},
                });
            }
        }
        if let Some(z) = zeros.iter().find(|z| z.unix_us >= inj.unix_us) {
            let after_cause = exit
                .as_ref()
                .filter(|e| e.at_unix_us >= inj.unix_us)
                .map(|e| ms(z.unix_us - e.at_unix_us));
            out.zero = Some(ZeroAfterFault {
                by: format!("{:?}", z.by),
                after_injection_ms: ms(z.unix_us - inj.unix_us),
                after_cause_ms: after_cause,
            });
            events.push(runlog::Event {
                t: t_of(z.unix_us),
                robot: Some(f.robot),
                kind: runlog::EventKind::Hil {
                seen: format!(
                    "wheels commanded to zero: {}, {:.2} ms after the fault's injection{}",
                    z.by.describe(),
                    ms(z.unix_us - inj.unix_us),
                    after_cause.map_or(String::new(), |d| format!(", {}", relative_to_cause(d)))
                ),
},
            });
        } else {
            events.push(runlog::Event {
                t: inj.world_t,
                robot: Some(f.robot),
                kind: runlog::EventKind::Hil {
                seen: "no zero wheel command observed after the fault".into(),
},
            });
        }
        out
    });
    Ok((
        HilOutputs {
            robots: records,
            fault,
        },
        events,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::hil::{LoopExitRecord, ZeroBy};

    #[test]
    fn fault_options_parse_and_bad_ones_name_the_part() {
        assert_eq!(
            parse_fault("1:panic@push").unwrap(),
            HilFault {
                robot: 1,
                kind: FaultKind::Panic,
                at: None
            }
        );
        assert_eq!(
            parse_fault("3:rig-lost@12.5").unwrap(),
            HilFault {
                robot: 3,
                kind: FaultKind::RigLost,
                at: Some(12.5)
            }
        );
        for (bad, says) in [
            ("1panic@push", "ROBOT:KIND@PHASE"),
            ("x:panic@push", "no robot index"),
            ("1:melt@push", "no fault kind"),
            ("1:panic", "PHASE"),
            ("1:panic@soon", "no time"),
        ] {
            let e = parse_fault(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
        for k in [
            FaultKind::Panic,
            FaultKind::Error,
            FaultKind::Overrun,
            FaultKind::RigLost,
        ] {
            assert_eq!(FaultKind::from_name(k.name()), Some(k));
        }
        assert_eq!(FaultKind::RigLost.robot_option(), None);
    }

    #[test]
    fn ports_are_distinct() {
        let p = free_udp_ports(8).unwrap();
        let set: std::collections::BTreeSet<_> = p.iter().collect();
        assert_eq!(set.len(), 8);
    }

    /// The events from the files the processes write: the cause from the robot's record, the
    /// first zero line at or after the injection (an earlier one, from before the fault, is
    /// not it).
    #[test]
    fn the_fault_is_paired_with_the_first_zero_after_its_injection() {
        let dir = tempfile::tempdir().unwrap();
        let inj = Injected {
            world_t: 20.0,
            unix_us: 1_000_000_000,
        };
        let rec = RobotRtRecord {
            robot: 1,
            timing: None,
            exit: Some(LoopExitRecord {
                cause: "panic in the real-time loop".into(),
                reason: "LoopFailed { failure: Panic }".into(),
                at_unix_us: inj.unix_us + 4_000,
                stopped_at_unix_us: inj.unix_us + 4_100,
                motors_stopped: true,
            }),
            error: None,
        };
        std::fs::write(
            timing_file(dir.path(), 1),
            serde_json::to_vec(&rec).unwrap(),
        )
        .unwrap();
        let z = |dt, by| {
            ZeroSeen {
                robot: 1,
                unix_us: inj.unix_us + dt,
                by,
            }
            .line()
        };
        std::fs::write(
            dir.path().join("rig-1.log"),
            format!(
                "INFO start\n{}\n{}\n{}\n",
                z(-5_000_000, ZeroBy::RigCommand),
                z(9_000, ZeroBy::RigStop),
                z(4_600, ZeroBy::RigCommand)
            ),
        )
        .unwrap();
        let f = HilFault {
            robot: 1,
            kind: FaultKind::Panic,
            at: None,
        };
        let (out, events) = collect(dir.path(), 2, Some((f, Some(inj), None))).unwrap();
        assert!(out.robots[0].is_none());
        let fo = out.fault.unwrap();
        assert_eq!(fo.cause_after_injection_ms, Some(4.0));
        assert_eq!(fo.robot_zeroed_after_cause_ms, Some(0.1));
        let zero = fo.zero.unwrap();
        assert_eq!(zero.by, "RigCommand");
        assert_eq!(zero.after_injection_ms, 4.6);
        assert!((zero.after_cause_ms.unwrap() - 0.6).abs() < 1e-9);
        assert_eq!(events.len(), 3);
        assert!((events[2].t - 20.0046).abs() < 1e-9, "{events:?}");
        assert!(events[1].text().contains("panic in the real-time loop"));
        assert!(events[2].text().contains("all-zero wheel command"));
        // A zero before the robot's cause (its rig gone: the world's watchdog) is the one.
        let watchdog = ZeroSeen {
            robot: 1,
            unix_us: inj.unix_us + 2_500,
            by: ZeroBy::WorldWatchdog,
        };
        std::fs::write(dir.path().join("world.log"), watchdog.line()).unwrap();
        let (out, events) = collect(dir.path(), 2, Some((f, Some(inj), None))).unwrap();
        let zero = out.fault.unwrap().zero.unwrap();
        assert_eq!(zero.by, "WorldWatchdog");
        assert_eq!(zero.after_injection_ms, 2.5);
        assert!((zero.after_cause_ms.unwrap() + 1.5).abs() < 1e-9);
        assert!(
            events[2]
                .text()
                .contains("1.50 ms before the robot found its cause"),
            "{events:?}"
        );
    }

    #[test]
    fn without_an_exit_record_or_a_zero_line_the_events_say_so() {
        let dir = tempfile::tempdir().unwrap();
        let f = HilFault {
            robot: 0,
            kind: FaultKind::RigLost,
            at: Some(3.0),
        };
        let inj = Injected {
            world_t: 3.0,
            unix_us: 5,
        };
        let (out, events) = collect(dir.path(), 1, Some((f, Some(inj), None))).unwrap();
        assert!(out.fault.unwrap().zero.is_none());
        let texts: Vec<String> = events.iter().map(runlog::Event::text).collect();
        assert!(
            texts.iter().any(|t| t.contains("no loop exit")),
            "{texts:?}"
        );
        assert!(
            texts.iter().any(|t| t.contains("no zero wheel command")),
            "{texts:?}"
        );
    }
}
