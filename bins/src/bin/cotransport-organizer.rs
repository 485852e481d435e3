//! `cotransport-organizer`: one robot's organizer (formation synthesis, negotiation, path
//! planning) over LCM (see docs/cli.md).

use clap::Parser;
use cotransport::lcm_run::{ProcessArgs, organizer::run_organizer};

/// One robot's organizer in a multi-process run.
#[derive(Debug, Parser)]
#[command(name = "cotransport-organizer", version, about)]
struct Args {
    #[command(flatten)]
    common: ProcessArgs,
    /// Robot index, 0 .. N-1.
    #[arg(long)]
    index: usize,
}

fn main() -> std::process::ExitCode {
    cotransport::cli::init_tracing();
    let a = Args::parse();
    cotransport::cli::exit_code(run_organizer(&a.common, a.index))
}
