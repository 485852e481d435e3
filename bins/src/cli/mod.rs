//! The `cotransport` command line (DESIGN.md §10).

pub mod check;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

/// Cooperative non-prehensile transport: organize, simulate and analyze.
#[derive(Debug, Parser)]
#[command(name = "cotransport", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a scenario file; exit status ≠ 0 with a clear message on error.
    Check {
        /// Scenario file, or the name of a built-in scenario (rect-square, plus-sine, t-edgy, l-circle).
        scenario: String,
    },
}

/// Loads a scenario from a file path, or a built-in one by name.
pub fn load_scenario(arg: &str) -> Result<scenario::Scenario> {
    let path = Path::new(arg);
    if path.exists() {
        return Ok(scenario::Scenario::load(path)?);
    }
    if arg.ends_with(".toml") || arg.contains('/') {
        // Looks like a path: report it as a missing file rather than an unknown name.
        return Ok(scenario::Scenario::load(&PathBuf::from(arg))?);
    }
    Ok(scenario::builtin::builtin(arg)?)
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check { scenario } => check::check(&scenario),
    }
}
