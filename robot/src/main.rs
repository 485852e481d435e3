//! `cotransport-robot`: one robot's onboard controller and its replica of the control logic
//! over LCM; its HAL a simulated robot in the world process (`--hal lcm-sim`, default) or real
//! hardware in the real-time loop (`--hal can --iface can0`, `--hal rpi --pins pins.toml`; see
//! docs/cli.md).

use clap::Parser;
use robot::{HwArgs, run_robot};
use runtime::lcm::ProcessArgs;

/// One robot of a multi-process run.
#[derive(Debug, Parser)]
#[command(name = "cotransport-robot", version, about)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Robot index, 0 .. N-1.
    #[arg(long)]
    index: usize,
    #[command(flatten)]
    hw: HwArgs,
}

fn main() -> std::process::ExitCode {
    runtime::lcm::process::init_tracing();
    let a = Args::parse();
    match run_robot(&a.common, a.index, &a.hw) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
