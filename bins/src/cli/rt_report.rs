//! `cotransport rt-report`: the real-time loop's period jitter on this machine.

use crate::rt::bench::{BenchOptions, measure};
use crate::rt::{RtConfig, os};
use anyhow::Result;

/// The options of `cotransport rt-report` (docs/cli.md).
#[derive(Debug, Clone, Copy)]
pub struct RtReportArgs {
    /// Loop rate, Hz.
    pub rate: f64,
    /// Duration, s.
    pub seconds: f64,
    /// Keep every other CPU busy meanwhile.
    pub load: bool,
    /// SCHED_FIFO priority (0: normal scheduler).
    pub priority: u8,
    /// CPU to pin the loop on.
    pub cpu: Option<usize>,
    /// Busy-wait before each deadline, µs.
    pub spin_us: u32,
    /// Host probe first, s (0: skip).
    pub probe_seconds: f64,
}

/// Runs the measurement and prints the report.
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
    if !(seconds.is_finite() && seconds > 0.0) {
        anyhow::bail!("--seconds {seconds}: must be finite and > 0");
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
