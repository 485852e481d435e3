//! `cotransport`: the command-line front end (docs/architecture.md §10).

use clap::Parser;
use cotransport::cli::{Cli, exit_code, run};
use tracing_subscriber::EnvFilter;

fn main() -> std::process::ExitCode {
    // Like any Unix filter: `cotransport analyze … | head` ends quietly when the reader goes
    // away, instead of panicking in println! (Rust ignores SIGPIPE by default).
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    // Usage errors end inside `parse` with clap's status 2; every other outcome maps through
    // the one rule of `exit_code` (docs/cli.md, *Exit status*).
    exit_code(run(Cli::parse()))
}
