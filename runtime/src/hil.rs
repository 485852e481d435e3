//! What the processes of a hardware-in-the-loop run (`cotransport launch --hil`) tell the
//! launcher besides their bus traffic: each robot's loop timing and exit ([`RobotRtRecord`],
//! a JSON file written at exit), and each observation that a robot's wheels were commanded
//! to zero ([`ZeroSeen`], one line on the observer's stdout: the rig when the robot's zero
//! command or stop frame arrives or its drive timeout fires, the world when its command
//! watchdog stops a robot). Times are the machine's real-time clock in µs, the one clock the
//! processes of a run on one machine share.

use serde::{Deserialize, Serialize};

/// Microseconds since the Unix epoch, now.
pub fn unix_us_now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64)
}

/// The word that starts a [`ZeroSeen`] line.
pub const ZERO_LINE: &str = "HIL_ZERO";

/// Who saw a robot's wheels commanded to zero, and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ZeroBy {
    /// The rig received an all-zero wheel command after a non-zero one.
    RigCommand,
    /// The rig received a stop frame while the wheels turned.
    RigStop,
    /// The rig's drive timeout stopped the wheels (no command or heartbeat).
    RigTimeout,
    /// The world's command watchdog stopped the robot (no wheel command at all).
    WorldWatchdog,
}

impl ZeroBy {
    fn name(self) -> &'static str {
        match self {
            Self::RigCommand => "rig-command",
            Self::RigStop => "rig-stop",
            Self::RigTimeout => "rig-timeout",
            Self::WorldWatchdog => "world-watchdog",
        }
    }

    fn from_name(s: &str) -> Option<Self> {
        [
            Self::RigCommand,
            Self::RigStop,
            Self::RigTimeout,
            Self::WorldWatchdog,
        ]
        .into_iter()
        .find(|b| b.name() == s)
    }

    /// What it means, for an event's text.
    pub fn describe(self) -> &'static str {
        match self {
            Self::RigCommand => "the rig received an all-zero wheel command",
            Self::RigStop => "the rig received a stop frame",
            Self::RigTimeout => "the rig's drive timeout stopped the wheels",
            Self::WorldWatchdog => "the world's command watchdog stopped the wheels",
        }
    }
}

/// One observation that robot `robot`'s wheels were commanded to zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ZeroSeen {
    /// Robot index.
    pub robot: usize,
    /// When, µs since the Unix epoch.
    pub unix_us: i64,
    /// Who saw it, how.
    pub by: ZeroBy,
}

impl ZeroSeen {
    /// The line the observer prints (no newline).
    pub fn line(&self) -> String {
        format!(
            "{ZERO_LINE} robot={} unix_us={} by={}",
            self.robot,
            self.unix_us,
            self.by.name()
        )
    }

    /// The observation a line holds; `None` for any other line (a log line, a torn write).
    pub fn parse(line: &str) -> Option<Self> {
        let mut words = line.split_whitespace();
        if words.next()? != ZERO_LINE {
            return None;
        }
        let (mut robot, mut unix_us, mut by) = (None, None, None);
        for w in words {
            let (k, v) = w.split_once('=')?;
            match k {
                "robot" => robot = Some(v.parse().ok()?),
                "unix_us" => unix_us = Some(v.parse().ok()?),
                "by" => by = Some(ZeroBy::from_name(v)?),
                _ => return None,
            }
        }
        Some(Self {
            robot: robot?,
            unix_us: unix_us?,
            by: by?,
        })
    }

    /// Every observation in `text` (an observer's log, other lines skipped).
    pub fn all_in(text: &str) -> Vec<Self> {
        text.lines().filter_map(Self::parse).collect()
    }
}

/// A robot's real-time loop timing, from its [`crate::rt::RtReport`] (`None`: no runs to
/// measure).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopTiming {
    /// Runs of the 100 Hz task.
    pub ticks: u64,
    /// Runs that ended after their deadline.
    pub overruns: u64,
    /// Releases skipped because a run ran past them.
    pub skipped: u64,
    /// Period jitter p50, µs.
    pub jitter_p50_us: Option<f64>,
    /// Period jitter p99, µs.
    pub jitter_p99_us: Option<f64>,
    /// Period jitter p99.9, µs.
    pub jitter_p999_us: Option<f64>,
    /// Period jitter maximum, µs.
    pub jitter_max_us: Option<f64>,
    /// Tick body p99, µs.
    pub execution_p99_us: Option<f64>,
    /// SCHED_FIFO: applied, not requested, or why it failed.
    pub fifo: String,
}

impl LoopTiming {
    /// The figures of `r`.
    pub fn of(r: &crate::rt::RtReport) -> Self {
        let us = |d: Option<std::time::Duration>| d.map(|d| d.as_secs_f64() * 1e6);
        let h = &r.period_jitter;
        Self {
            ticks: r.ticks,
            overruns: r.overruns,
            skipped: r.skipped,
            jitter_p50_us: us(h.quantile(0.5)),
            jitter_p99_us: us(h.quantile(0.99)),
            jitter_p999_us: us(h.quantile(0.999)),
            jitter_max_us: (h.total() > 0).then(|| h.max().as_secs_f64() * 1e6),
            execution_p99_us: us(r.execution.quantile(0.99)),
            fifo: r.privileges.fifo.to_string(),
        }
    }
}

/// How a robot's real-time loop ended: its safe state's record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopExitRecord {
    /// Why the loop ended (`ExitCause`'s text).
    pub cause: String,
    /// The standstill latched and sent to the team (its debug form, typed fields included).
    pub reason: String,
    /// When the cause was seen, µs since the Unix epoch.
    pub at_unix_us: i64,
    /// When the zero wheel command had been sent, µs since the Unix epoch.
    pub stopped_at_unix_us: i64,
    /// False when the motors refused the zero command.
    pub motors_stopped: bool,
}

/// What a hardware robot process writes at exit (`cotransport-robot --timing-file`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotRtRecord {
    /// Robot index.
    pub robot: usize,
    /// The loop's timing (`None` when the loop's thread panicked before it could report).
    pub timing: Option<LoopTiming>,
    /// Its safe state's record (`None`: the loop ended without one).
    pub exit: Option<LoopExitRecord>,
    /// The error the process ends with, if any.
    pub error: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_zero_line_reads_back_and_other_lines_do_not() {
        let z = ZeroSeen {
            robot: 3,
            unix_us: 1_766_000_000_123_456,
            by: ZeroBy::RigStop,
        };
        assert_eq!(
            z.line(),
            "HIL_ZERO robot=3 unix_us=1766000000123456 by=rig-stop"
        );
        assert_eq!(ZeroSeen::parse(&z.line()), Some(z));
        for bad in [
            "",
            "HIL_ZERO",
            "HIL_ZERO robot=3 unix_us=12",
            "HIL_ZERO robot=x unix_us=12 by=rig-stop",
            "HIL_ZERO robot=3 unix_us=12 by=nobody",
            "HIL_ZERO robot=3 unix_us=12 by=rig-stop extra=1",
            "2026-12-23T20:00:00Z INFO HIL_ZERO robot=3 unix_us=12 by=rig-stop",
        ] {
            assert_eq!(ZeroSeen::parse(bad), None, "{bad:?}");
        }
        let log = format!(
            "INFO serving\n{}\nHIL_ZERO robot=1 unix_us=5 by=rig-t",
            z.line()
        );
        assert_eq!(ZeroSeen::all_in(&log), vec![z]);
    }

    proptest! {
        #[test]
        fn every_observation_round_trips(robot in 0usize..64, unix_us in any::<i64>(), k in 0usize..4) {
            let by = [ZeroBy::RigCommand, ZeroBy::RigStop, ZeroBy::RigTimeout, ZeroBy::WorldWatchdog][k];
            let z = ZeroSeen { robot, unix_us, by };
            prop_assert_eq!(ZeroSeen::parse(&z.line()), Some(z));
        }

        #[test]
        fn arbitrary_text_never_panics(s in ".{0,80}") {
            let _ = ZeroSeen::parse(&s);
        }
    }
}
