//! `cotransport-robot`: one robot's onboard controller (and, with `--logic`, the control logic)
//! over LCM, its HAL a simulated robot in the world process (see docs/cli.md).

use clap::Parser;
use cotransport::lcm_run::{ProcessArgs, robot::run_robot};

/// One robot of a multi-process run.
#[derive(Debug, Parser)]
#[command(name = "cotransport-robot", version, about)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Robot index, 0 .. N-1.
    #[arg(long)]
    index: usize,
    /// Also run the control logic (one robot of the team does).
    #[arg(long)]
    logic: bool,
}

fn main() -> std::process::ExitCode {
    cotransport::cli::init_tracing();
    let a = Args::parse();
    cotransport::cli::exit_code(run_robot(&a.common, a.index, a.logic))
}
