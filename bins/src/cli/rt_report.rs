//! `cotransport rt-report`: the real-time loop's period jitter on this machine.

use crate::rt::bench::{BenchOptions, measure};
use crate::rt::{RtConfig, os};
use anyhow::Result;

/// Runs the measurement and prints the report.
pub fn rt_report(
    rate: f64,
    seconds: f64,
    load: bool,
    priority: u8,
    cpu: Option<usize>,
    spin_us: u32,
) -> Result<()> {
    if !(seconds.is_finite() && seconds > 0.0) {
        anyhow::bail!("--seconds {seconds}: must be finite and > 0");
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
    };
    println!(
        "measuring {seconds} s at {rate} Hz{} (tick: RobotController on the mock HAL + 5-robot allocation QP)",
        if load { ", other CPUs busy" } else { "" }
    );
    let report = measure(&opts)?;
    println!("{report}");
    Ok(())
}
