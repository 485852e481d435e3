//! What `launch` is asked to do, and everything in it that can be wrong, refused before a process
//! is started or a file touched.

use crate::lcm_run::common::{self, ProcessArgs};
use anyhow::{Context, Result, bail};
use runlog::recording::{RUN_HEADER, WORLD_TRUTH};
use std::path::PathBuf;

/// What `launch` needs beyond the per-process arguments.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Arguments passed to every process (scenario, seed, organizer, URL, prefix).
    pub process: ProcessArgs,
    /// Output folder.
    pub out: PathBuf,
    /// Stop after this much world time, s (default: the scenario's time limit).
    pub time_limit: Option<f64>,
    /// Folder of the `cotransport-{world,robot,organizer}` binaries (default: beside this one).
    pub bin_dir: Option<PathBuf>,
    /// Kill (SIGKILL) a robot process mid-run: the robustness test.
    pub kill_robot: Option<KillRobot>,
    /// No printing.
    pub quiet: bool,
    /// Authentication off (the run header records it); by default every packet carries a
    /// pair MAC for each participant, or a signature ([`crate::lcm_run::trust`]).
    pub no_auth: bool,
    /// The hardware-in-the-loop team ([`crate::lcm_run::hil`]): every robot on its CAN backend
    /// against its own rig process.
    pub hil: bool,
    /// A fault injected into one robot of the HIL team (needs `hil`).
    pub fault: Option<crate::lcm_run::hil::HilFault>,
    /// Serve the run to Foxglove while it goes on ([`crate::lcm_run::live`]).
    pub live: Option<runlog::live::LiveOptions>,
}

/// With [`KillRobot::at`] `None`, the kill comes this long after every robot is in Push, s.
pub const KILL_AFTER_PUSH_S: f64 = 0.2;

/// When to kill which robot process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KillRobot {
    /// Robot index.
    pub robot: usize,
    /// World time, s; `None` = [`KILL_AFTER_PUSH_S`] after the launcher first sees every robot
    /// in Push.
    pub at: Option<f64>,
}

/// liblcm's longest channel name, bytes (`LCM_MAX_CHANNEL_NAME_LENGTH` in lcm.h): a longer one
/// is refused by every publish, at run time.
pub const LCM_MAX_CHANNEL: usize = 63;

/// Every channel a launched run of `s` uses, without the prefix.
pub fn run_channels(s: &scenario::Scenario) -> Vec<String> {
    use runtime::channels;
    let mut names: Vec<String> = [
        RUN_HEADER,
        WORLD_TRUTH,
        common::TRACKING,
        channels::STATUS,
        channels::WRENCH,
        channels::STANDSTILL,
    ]
    .iter()
    .map(|c| c.to_string())
    .collect();
    names.push(s.negotiation.channel.clone());
    for i in 0..s.robots.count {
        names.extend([
            common::wheel_channel(i),
            common::sensors_channel(i),
            common::assignment_channel(i),
        ]);
    }
    names
}

/// Everything the options can get wrong, checked before a process is started or a file
/// touched: the time limit, the robot to kill, the URL and the prefix (its characters, and its
/// length against [`LCM_MAX_CHANNEL`] with the run's longest channel behind it).
pub fn check_options(opts: &LaunchOptions, s: &scenario::Scenario) -> Result<()> {
    if let Some(t) = opts.time_limit
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--time-limit {t}: must be a finite number of seconds > 0");
    }
    // `--kill-robot` and the scenario's `[[faults]]` under one rule, against the time this
    // launch stops at: a loss after it would never happen.
    let kill: Vec<scenario::RobotLoss> = opts
        .kill_robot
        .iter()
        .map(|k| scenario::RobotLoss {
            robot: k.robot,
            at: k
                .at
                .map_or(scenario::LossTime::Push, scenario::LossTime::Seconds),
        })
        .collect();
    let limit = match opts.time_limit {
        Some(seconds) => scenario::faults::RunLimit {
            seconds,
            name: "--time-limit",
        },
        None => scenario::faults::RunLimit {
            seconds: s.time_limit,
            name: "the scenario's time_limit",
        },
    };
    // An option's fault is no fault of the scenario file's.
    let option_error = |e| match e {
        scenario::ScenarioError::Invalid { field, message } if field.starts_with("--") => {
            anyhow::anyhow!("{field}: {message}")
        }
        other => other.into(),
    };
    s.check_faults_for_run(&kill, "--kill-robot", limit)
        .map_err(option_error)?;
    if let Some(f) = &opts.fault {
        if !opts.hil {
            bail!("--fault needs --hil (it tests the exit paths of the robots' hardware loop)");
        }
        let at =
            f.at.map_or(scenario::LossTime::Push, scenario::LossTime::Seconds);
        s.check_faults_for_run(
            &[scenario::RobotLoss { robot: f.robot, at }],
            "--fault",
            limit,
        )
        .map_err(option_error)?;
    }
    opts.process.lcm().validate().context("--url / --prefix")?;
    let prefix = &opts.process.prefix;
    if let Some(longest) = run_channels(s).iter().max_by_key(|c| c.len()) {
        check_prefix_room(prefix, longest)?;
    }
    Ok(())
}

/// Whether `prefix` in front of the run's longest channel stays within [`LCM_MAX_CHANNEL`]; a
/// channel that is too long on its own (the scenario's `negotiation.channel`) is named as the
/// cause, since no prefix could help.
fn check_prefix_room(prefix: &str, longest: &str) -> Result<()> {
    let Some(room) = LCM_MAX_CHANNEL.checked_sub(longest.len()) else {
        bail!(
            "the run's channel {longest:?} is {} bytes, beyond LCM's limit of {LCM_MAX_CHANNEL} bytes even without a prefix: shorten the scenario's negotiation.channel",
            longest.len()
        );
    };
    if prefix.len() > room {
        bail!(
            "--prefix {prefix:?} is {} bytes: with the run's longest channel {longest:?} ({} bytes) behind it, channel names would exceed LCM's limit of {LCM_MAX_CHANNEL} bytes; use a prefix of at most {room} bytes",
            prefix.len(),
            longest.len(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// A 100-byte channel once made the message offer a prefix of
        /// 18446744073709551579 bytes (an unsigned subtraction that wrapped). Against the
        /// rule itself: refused exactly when prefix and channel together exceed the limit, and
        /// no figure in the message beyond what was given.
        #[test]
        fn the_prefix_room_is_the_limit_minus_the_channel_or_none(
            prefix_len in 0usize..200, channel_len in 1usize..200,
        ) {
            let prefix = "p".repeat(prefix_len);
            let channel = "c".repeat(channel_len);
            let r = check_prefix_room(&prefix, &channel);
            prop_assert_eq!(r.is_ok(), prefix_len + channel_len <= LCM_MAX_CHANNEL);
            if let Err(e) = r {
                let e = e.to_string();
                let biggest = e
                    .split(|c: char| !c.is_ascii_digit())
                    .filter_map(|n| n.parse::<u64>().ok())
                    .max()
                    .unwrap_or(0);
                prop_assert!(biggest <= 200, "{}", e);
                if channel_len > LCM_MAX_CHANNEL {
                    prop_assert!(e.contains("negotiation.channel"), "{}", e);
                } else {
                    let room = LCM_MAX_CHANNEL - channel_len;
                    prop_assert!(e.contains(&format!("at most {room} bytes")), "{}", e);
                }
            }
        }
    }
}
