#![warn(missing_docs)]
//! The binaries' shared code: command-line subcommands and the wiring of the crates into a
//! running system.

pub mod cli;
pub mod runlog;
