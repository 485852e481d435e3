//! `cotransport rt-report`: the real-time loop's period jitter on this machine.

use anyhow::Result;
use runtime::rt::bench::{BenchOptions, measure};
use runtime::rt::{RtConfig, os};

/// The options of `cotransport rt-report` (docs/cli.md).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct RtReportArgs {
    /// Loop rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Duration, s.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Keep every other CPU busy meanwhile.
    #[arg(long)]
    pub load: bool,
    /// SCHED_FIFO priority (0: normal scheduler).
    #[arg(long, default_value_t = 80)]
    pub priority: u8,
    /// CPU to pin the loop on (default with --load: the last one).
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Busy-wait this long before each deadline, µs (0: sleep only).
    #[arg(long, default_value_t = 0)]
    pub spin_us: u32,
    /// First spin this long on the loop's CPU and count the stalls no loop could avoid
    /// (vCPU preemption, interrupts), s (0: skip).
    #[arg(long, default_value_t = 2.0)]
    pub probe_seconds: f64,
}

/// Longest measurement, s: a jitter figure needs seconds to minutes, and a typo must not run
/// "practically forever".
pub const MAX_SECONDS: f64 = 3600.0;

/// Runs the measurement and prints the report. Every option is checked before the loop starts.
pub fn rt_report(args: &RtReportArgs) -> Result<()> {
    let RtReportArgs {
        rate,
        seconds,
        load,
        priority,
        cpu,
        spin_us,
        probe_seconds,
    } = *args;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_SECONDS) {
        anyhow::bail!("--seconds {seconds}: must be in (0, {MAX_SECONDS}]");
    }
    if !(probe_seconds.is_finite() && (0.0..=60.0).contains(&probe_seconds)) {
        anyhow::bail!("--probe-seconds {probe_seconds}: must be in [0, 60]");
    }
    // With a load, the loop gets the last CPU and the busy threads the others.
    let cpu = cpu.or_else(|| (load && os::cpu_count() > 1).then(|| os::cpu_count() - 1));
    let opts = BenchOptions {
        rt: RtConfig {
            rate_hz: rate,
            priority: (priority > 0).then_some(priority),
            cpu,
            lock_memory: true,
            spin_us,
        },
        seconds,
        load,
        probe_seconds,
    };
    opts.rt
        .validate()
        .map_err(|e| anyhow::anyhow!("--rate / --priority / --cpu / --spin-us: {e}"))?;
    println!(
        "measuring {seconds} s at {rate} Hz{} (tick: RobotController on the mock HAL + 5-robot allocation QP)",
        if load { ", other CPUs busy" } else { "" }
    );
    let (report, probe) = measure(&opts)?;
    println!("{report}");
    if let Some(p) = probe {
        println!("{p}");
    }
    Ok(())
}
