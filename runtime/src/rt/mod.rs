//! The real-time driver (docs/runtime.md): the executor's plan on a thread of its own with
//! SCHED_FIFO priority, memory locked, optional CPU affinity and absolute-deadline sleeps,
//! gathering the timing distributions of its hard-deadline task without allocating in the loop.
//!
//! ```no_run
//! use runtime::executor::OverrunPolicy;
//! use runtime::rt::{RtConfig, RtDriver};
//! use std::time::Duration;
//! let run = RtDriver::new(RtConfig::default())?.run(
//!     |plan| {
//!         let control = plan.add("control", Duration::from_millis(10), |_t| { /* one tick */ })?;
//!         plan.set_overrun_policy(control, OverrunPolicy::Limit(10));
//!         Ok(control)
//!     },
//!     |_now| false,
//! )?;
//! runtime::rt::report_to_stderr(&run.report);
//! # Ok::<(), runtime::rt::RtError>(())
//! ```
//!
//! Each privilege that cannot be had (EPERM when not root and without capabilities) gives one
//! `tracing::warn!` naming it and the plan runs without it; [`RtReport::privileges`] says what
//! was in force.

pub mod bench;
pub use crate::histogram;
pub mod os;

pub use histogram::Histogram;
pub use os::Privilege;

use crate::executor::{
    Executor, ExecutorError, PlanEnd, Task, TaskError, TaskId, ThreadSleeper, TimingHandle,
};
use hal::{Clock, MonotonicClock};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::ControlFlow;
use std::time::Duration;
use thiserror::Error;

/// Real-time loop parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RtConfig {
    /// Loop rate, Hz (the robot's control loop: 100 Hz).
    pub rate_hz: f64,
    /// SCHED_FIFO priority 1..=99; `None` keeps the normal scheduler.
    pub priority: Option<u8>,
    /// Pin the loop's thread to this CPU (0-based); `None` lets the kernel choose.
    pub cpu: Option<usize>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` before the loop starts.
    pub lock_memory: bool,
    /// Sleep until this long before each deadline, then busy-wait to it, µs (0: sleep only).
    /// Cuts the wake-up latency of an idle (halted) CPU, notably in a virtual machine, at the
    /// cost of that much CPU time per period.
    pub spin_us: u32,
}

impl Default for RtConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            priority: Some(80),
            cpu: None,
            lock_memory: true,
            spin_us: 0,
        }
    }
}

/// A bad real-time loop configuration value, or a loop that could not be started.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RtError {
    /// `rate_hz` is not usable.
    #[error("RtConfig.rate_hz = {0}: must be finite and in (0, 100000] Hz")]
    Rate(f64),
    /// `priority` is outside SCHED_FIFO's range.
    #[error("RtConfig.priority = {0}: SCHED_FIFO priorities are 1..=99")]
    Priority(u8),
    /// `cpu` does not exist.
    #[error("RtConfig.cpu = {cpu}: this machine has CPUs 0..{count}")]
    Cpu {
        /// The requested CPU.
        cpu: usize,
        /// CPUs online.
        count: usize,
    },
    /// `spin_us` is not shorter than the period.
    #[error("RtConfig.spin_us = {spin_us}: must be shorter than the period ({period_us} µs)")]
    Spin {
        /// The requested spin.
        spin_us: u32,
        /// The period, µs.
        period_us: u64,
    },
    /// The loop's thread could not be spawned or panicked.
    #[error("real-time thread: {0}")]
    Thread(String),
    /// The plan could not be built.
    #[error("real-time plan: {0}")]
    Plan(#[from] ExecutorError),
    /// The plan's builder failed.
    #[error("real-time plan: {0}")]
    Build(String),
}

impl RtConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), RtError> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 100_000.0) {
            return Err(RtError::Rate(self.rate_hz));
        }
        if let Some(p) = self.priority
            && !(1..=99).contains(&p)
        {
            return Err(RtError::Priority(p));
        }
        if u64::from(self.spin_us) * 1000 >= self.period_ns() {
            return Err(RtError::Spin {
                spin_us: self.spin_us,
                period_us: self.period_ns() / 1000,
            });
        }
        let count = os::cpu_count();
        if let Some(cpu) = self.cpu
            && cpu >= count
        {
            return Err(RtError::Cpu { cpu, count });
        }
        Ok(())
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round().max(1.0) as u64
    }
}

/// What one run of a single-task real-time loop ([`RtLoop`]) knows about its own timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// 0 for the first run.
    pub index: u64,
    /// The release time (`CLOCK_MONOTONIC` since the driver's clock origin), ns.
    pub deadline_ns: u64,
    /// Start minus release time, ns (≥ 0).
    pub lateness_ns: u64,
    /// Runs that ended after their deadline, so far.
    pub overruns: u64,
    /// Overruns in a row up to the previous run (0 after an on-time one).
    pub consecutive_overruns: u32,
}

impl Tick {
    /// The view safety's loop watchdog takes (`RobotController::set_loop_timing`).
    pub fn loop_timing(&self) -> safety::LoopTiming {
        safety::LoopTiming {
            consecutive_overruns: self.consecutive_overruns,
            total_overruns: self.overruns,
            last_lateness: Duration::from_nanos(self.lateness_ns),
        }
    }
}

/// Which privileges the loop ran with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Privileges {
    /// SCHED_FIFO.
    pub fifo: Privilege,
    /// Memory locked.
    pub memory_locked: Privilege,
    /// CPU affinity.
    pub affinity: Privilege,
}

/// Timing of a finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct RtReport {
    /// The configuration run.
    pub config: RtConfig,
    /// What was in force.
    pub privileges: Privileges,
    /// Runs of the hard-deadline task.
    pub ticks: u64,
    /// Its runs that ended after their deadline (the executor's one rule).
    pub overruns: u64,
    /// Its releases skipped because a run ran past them.
    pub skipped: u64,
    /// |actual period − nominal period| between consecutive wake-ups.
    pub period_jitter: Histogram,
    /// Wake-up time minus deadline.
    pub wake_latency: Histogram,
    /// Body execution time.
    pub execution: Histogram,
    /// CPU time the hypervisor took from the loop's CPU (all CPUs when not pinned) during the
    /// run ([`os::steal_time`]); `None` where the kernel does not say.
    pub host_steal: Option<Duration>,
}

fn us(d: Option<Duration>) -> f64 {
    d.map_or(f64::NAN, |d| d.as_secs_f64() * 1e6)
}

impl RtReport {
    /// Period jitter p50, µs.
    pub fn jitter_p50_us(&self) -> f64 {
        us(self.period_jitter.quantile(0.5))
    }
    /// Period jitter p99, µs.
    pub fn jitter_p99_us(&self) -> f64 {
        us(self.period_jitter.quantile(0.99))
    }
    /// Period jitter p99.9, µs.
    pub fn jitter_p999_us(&self) -> f64 {
        us(self.period_jitter.quantile(0.999))
    }
    /// Period jitter maximum, µs.
    pub fn jitter_max_us(&self) -> f64 {
        us(Some(self.period_jitter.max()))
    }
}

impl fmt::Display for RtReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = &self.config;
        writeln!(
            f,
            "rt loop: {} Hz ({} µs period), {} ticks, {} overruns, {} skipped releases",
            c.rate_hz,
            c.period_ns() as f64 / 1e3,
            self.ticks,
            self.overruns,
            self.skipped
        )?;
        writeln!(
            f,
            "  SCHED_FIFO {}: {} · mlockall: {} · cpu {}: {} · spin {} µs",
            c.priority.map_or("-".to_string(), |p| p.to_string()),
            self.privileges.fifo,
            self.privileges.memory_locked,
            c.cpu.map_or("-".to_string(), |p| p.to_string()),
            self.privileges.affinity,
            c.spin_us
        )?;
        writeln!(
            f,
            "  period jitter  p50 {:.0} µs  p99 {:.0} µs  p99.9 {:.0} µs  max {:.0} µs",
            self.jitter_p50_us(),
            self.jitter_p99_us(),
            self.jitter_p999_us(),
            self.jitter_max_us()
        )?;
        let h = &self.wake_latency;
        writeln!(
            f,
            "  wake latency   p50 {:.0} µs  p99 {:.0} µs  p99.9 {:.0} µs  max {:.0} µs",
            us(h.quantile(0.5)),
            us(h.quantile(0.99)),
            us(h.quantile(0.999)),
            us(Some(h.max()))
        )?;
        let h = &self.execution;
        writeln!(
            f,
            "  tick body      mean {:.1} µs  p99 {:.0} µs  max {:.0} µs",
            us(Some(h.mean())),
            us(h.quantile(0.99)),
            us(Some(h.max()))
        )?;
        let run_s = self.ticks as f64 * c.period_ns() as f64 * 1e-9;
        match self.host_steal {
            Some(st) => write!(
                f,
                "  host steal     {:.1} ms of {} in {:.1} s ({:.2} %): time the hypervisor ran \
                 something else",
                st.as_secs_f64() * 1e3,
                c.cpu.map_or("all CPUs".to_string(), |c| format!("cpu {c}")),
                run_s,
                100.0 * st.as_secs_f64() / run_s.max(1e-9)
            ),
            None => write!(f, "  host steal     not accounted by this kernel"),
        }
    }
}

/// Writes the report to stderr (the robot binary's `--rt-report`).
pub fn report_to_stderr(report: &RtReport) {
    use std::io::Write;
    // Nothing to do if stderr is gone.
    let _ = writeln!(std::io::stderr(), "{report}");
}

/// What a real-time run ended with.
#[derive(Debug)]
pub struct RtRun {
    /// Why the plan ended.
    pub end: PlanEnd,
    /// The hard-deadline task's timing.
    pub report: RtReport,
}

/// The real-time driver; see the module documentation.
#[derive(Debug, Clone)]
pub struct RtDriver {
    cfg: RtConfig,
}

impl RtDriver {
    /// A driver with a validated configuration.
    pub fn new(cfg: RtConfig) -> Result<Self, RtError> {
        cfg.validate()?;
        Ok(Self { cfg })
    }

    /// The configuration.
    pub fn config(&self) -> &RtConfig {
        &self.cfg
    }

    /// Builds the plan on a new real-time thread (so its tasks need not be `Send`; they may
    /// borrow from the caller) and runs it until `stop(now)` or the plan ends; returns the end and
    /// the timing of the task `build` returns (the hard-deadline one, whose histograms are
    /// recorded). The plan's first releases are one period of the configuration's rate after
    /// the thread is ready.
    pub fn run<'env, B, S>(&self, build: B, stop: S) -> Result<RtRun, RtError>
    where
        B: FnOnce(&mut Executor<'env>) -> Result<TaskId, ExecutorError> + Send + 'env,
        S: FnMut(hal::Time) -> bool + Send + 'env,
    {
        let cfg = self.cfg.clone();
        std::thread::scope(|s| {
            std::thread::Builder::new()
                .name("rt-plan".into())
                .spawn_scoped(s, move || run_here(cfg, build, stop))
                .map_err(|e| RtError::Thread(e.to_string()))?
                .join()
                .map_err(|_| RtError::Thread("a task of the plan panicked".into()))?
        })
    }
}

/// A plan of one task at the configuration's rate on the [`RtDriver`]: the body gets its
/// [`Tick`] and ends the plan with `Break`. For a process whose whole real-time work is one
/// periodic body (the robot's 100 Hz tick, the HIL rig's plant step).
#[derive(Debug, Clone)]
pub struct RtLoop {
    driver: RtDriver,
}

/// The body of an [`RtLoop`] as a task.
struct TickTask<F> {
    body: F,
    timing: TimingHandle,
    index: u64,
}

impl<F: FnMut(Tick) -> ControlFlow<()>> Task for TickTask<F> {
    fn run(&mut self, now: hal::Time) -> Result<(), TaskError> {
        let s = self.timing.snapshot();
        let tick = Tick {
            index: self.index,
            deadline_ns: now.as_nanos(),
            lateness_ns: duration_ns(s.last_lateness),
            overruns: s.overruns,
            consecutive_overruns: s.consecutive_overruns,
        };
        self.index += 1;
        match (self.body)(tick) {
            ControlFlow::Continue(()) => Ok(()),
            ControlFlow::Break(()) => Err(TaskError::Finished("the loop body")),
        }
    }
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl RtLoop {
    /// A loop with a validated configuration.
    pub fn new(cfg: RtConfig) -> Result<Self, RtError> {
        Ok(Self {
            driver: RtDriver::new(cfg)?,
        })
    }

    /// Runs `body` once per period on a new real-time thread until it returns `Break`; returns
    /// the timing. The body may borrow from the caller.
    pub fn run<F>(&self, body: F) -> Result<RtReport, RtError>
    where
        F: FnMut(Tick) -> ControlFlow<()> + Send,
    {
        let period = Duration::from_nanos(self.driver.config().period_ns());
        let run = self.driver.run(
            move |plan| {
                plan.add_with_timing("rt-loop", period, Duration::ZERO, |timing| TickTask {
                    body,
                    timing,
                    index: 0,
                })
            },
            |_| false,
        )?;
        Ok(run.report)
    }
}

/// Locks memory, pins and raises the calling thread as `cfg` asks, warning about each
/// privilege refused.
pub(crate) fn apply_privileges(cfg: &RtConfig) -> Privileges {
    let memory_locked = if cfg.lock_memory {
        os::lock_memory()
    } else {
        Privilege::NotRequested
    };
    if let Privilege::Failed(why) = &memory_locked {
        tracing::warn!("mlockall refused, running with pageable memory: {why}");
    }
    os::prefault_stack();
    let affinity = match cfg.cpu {
        Some(cpu) => os::set_affinity(cpu),
        None => Privilege::NotRequested,
    };
    if let Privilege::Failed(why) = &affinity {
        tracing::warn!("CPU affinity refused, running on any CPU: {why}");
    }
    let fifo = match cfg.priority {
        Some(p) => os::set_fifo(p),
        None => Privilege::NotRequested,
    };
    if let Privilege::Failed(why) = &fifo {
        tracing::warn!(
            "SCHED_FIFO refused, running under the normal scheduler (expect ms of jitter under load): {why}"
        );
    }
    Privileges {
        fifo,
        memory_locked,
        affinity,
    }
}

/// The plan, on the calling thread (which it re-prioritises).
fn run_here<'env, B, S>(cfg: RtConfig, build: B, stop: S) -> Result<RtRun, RtError>
where
    B: FnOnce(&mut Executor<'env>) -> Result<TaskId, ExecutorError>,
    S: FnMut(hal::Time) -> bool,
{
    let privileges = apply_privileges(&cfg);
    let clock = MonotonicClock::new();
    let mut plan = Executor::new(clock.now() + Duration::from_nanos(cfg.period_ns()));
    let hard = build(&mut plan)?;
    plan.record_histograms(hard);
    let steal_before = os::steal_time(cfg.cpu);
    let mut sleeper = ThreadSleeper {
        spin: Duration::from_micros(u64::from(cfg.spin_us)),
    };
    let end = plan.run_realtime(&clock, &mut sleeper, stop);
    let stats = plan.stats(hard).unwrap_or_default();
    let h = plan.histograms(hard);
    let report = RtReport {
        host_steal: os::steal_since(cfg.cpu, steal_before),
        config: cfg,
        privileges,
        ticks: stats.runs,
        overruns: stats.overruns,
        skipped: stats.skipped_releases,
        period_jitter: h.map_or_else(Histogram::new, |h| h.period_jitter.clone()),
        wake_latency: h.map_or_else(Histogram::new, |h| h.wake_latency.clone()),
        execution: h.map_or_else(Histogram::new, |h| h.execution.clone()),
    };
    Ok(RtRun { end, report })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_validation_names_the_field() {
        assert!(RtConfig::default().validate().is_ok());
        let bad = RtConfig {
            rate_hz: 0.0,
            ..Default::default()
        };
        assert_eq!(bad.validate(), Err(RtError::Rate(0.0)));
        let bad = RtConfig {
            priority: Some(0),
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("priority"));
        let bad = RtConfig {
            cpu: Some(4096),
            ..Default::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(RtError::Cpu { cpu: 4096, .. })
        ));
        assert_eq!(
            RtConfig {
                rate_hz: 1000.0,
                ..Default::default()
            }
            .period_ns(),
            1_000_000
        );
    }

    #[test]
    fn a_short_real_run_counts_ticks_and_overruns() {
        // No timing assertions (timing targets belong to `cotransport rt-report`): the counts
        // and the overrun bookkeeping only, with one deliberate overrun of many periods.
        let cfg = RtConfig {
            rate_hz: 500.0,
            priority: None,
            cpu: None,
            lock_memory: false,
            spin_us: 100,
        };
        let run = RtDriver::new(cfg)
            .unwrap()
            .run(
                |plan| {
                    let mut k = 0u32;
                    plan.add("control", Duration::from_millis(2), move |_t: hal::Time| {
                        if k == 50 {
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        k += 1;
                    })
                },
                {
                    let mut n = 0u32;
                    move |_| {
                        n += 1;
                        n > 200
                    }
                },
            )
            .unwrap();
        let report = run.report;
        assert!(matches!(run.end, PlanEnd::Stopped));
        assert!(report.ticks >= 100, "{report}");
        assert!(report.overruns >= 1, "{report}");
        assert!(
            report.skipped >= 5,
            "a 20 ms run skips at least 9 releases minus lateness: {report}"
        );
        assert_eq!(report.wake_latency.total(), report.ticks);
        assert_eq!(report.execution.total(), report.ticks);
        let text = report.to_string();
        for needle in ["p50", "p99", "p99.9", "max", "overruns"] {
            assert!(text.contains(needle), "{text}");
        }
        assert_eq!(report.privileges.fifo, Privilege::NotRequested);
    }
}
