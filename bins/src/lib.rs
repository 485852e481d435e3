#![warn(missing_docs)]
//! The binaries' shared code: command-line subcommands and the wiring of the crates into a
//! running system.

pub mod batch_summary;
pub mod cli;
pub mod interrupt;
#[cfg(feature = "lcm")]
pub mod lcm_run;
pub mod loss_table;
pub mod report;
pub mod sim_run;
pub mod team_size;
