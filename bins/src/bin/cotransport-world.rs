//! `cotransport-world`: the simulated plant and motion capture on the wall clock, serving the
//! robot processes over LCM (started by `cotransport launch`; see docs/cli.md).

use clap::Parser;
use cotransport::lcm_run::{
    ProcessArgs,
    world::{WheelsFrom, run_world},
};

/// The simulated world of a multi-process run.
#[derive(Debug, Parser)]
#[command(name = "cotransport-world", version, about)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Stop after this much simulated (= wall) time, s (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    /// A hardware-in-the-loop run (`launch --hil`): robot i's wheel commands come from its rig
    /// (`cotransport-hil-bridge`, bus id 4000 + i), not from its robot process.
    #[arg(long)]
    hil: bool,
}

fn main() -> std::process::ExitCode {
    cotransport::cli::init_tracing();
    let a = Args::parse();
    cotransport::cli::exit_code(run_world(
        &a.common,
        a.duration,
        if a.hil {
            WheelsFrom::Rig
        } else {
            WheelsFrom::Robot
        },
    ))
}
