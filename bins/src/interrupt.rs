//! SIGINT and SIGTERM during `run` and `batch`: the first one sets a flag that the simulation
//! loop looks at once per control-logic step (`crate::sim_run::simulate_until`), so the run
//! ends its step and its outputs are written, marked interrupted (reason `interrupted`), and
//! the command exits 130 (docs/cli.md, *Exit status*). A second signal while the flag is set
//! ends the process at once, with the same status, for a user who will not wait for the write.
//! (`launch` has its own handler, which its child processes share: `runtime::lcm::process`.)

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// The stop reason of a run ended by a signal (the same word as `launch`'s).
pub const INTERRUPTED: &str = "interrupted";

/// Exit status of a run ended by SIGINT or SIGTERM (128 + SIGINT, as a shell reports it).
pub const EXIT_INTERRUPTED: u8 = 130;

/// A run ended early by SIGINT or SIGTERM: its outputs were written, but it is no success
/// ([`crate::cli::exit_code`] gives [`EXIT_INTERRUPTED`]).
#[derive(Debug, thiserror::Error)]
#[error("interrupted by a signal (SIGINT or SIGTERM); {what}")]
pub struct Interrupted {
    /// What was kept of the run.
    pub what: String,
}

fn flag() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Makes SIGINT and SIGTERM set the flag instead of killing the process (a second one kills it
/// with status 130). Idempotent.
pub fn install() -> std::io::Result<()> {
    static DONE: OnceLock<()> = OnceLock::new();
    if DONE.get().is_some() {
        return Ok(());
    }
    let exit = i32::from(EXIT_INTERRUPTED);
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registered first, so it sees the flag as it was before this signal: set by an
        // earlier one.
        signal_hook::flag::register_conditional_shutdown(sig, exit, flag().clone())?;
        signal_hook::flag::register(sig, flag().clone())?;
    }
    let _ = DONE.set(());
    Ok(())
}

/// The flag the simulation loop watches.
pub fn stop_flag() -> &'static AtomicBool {
    flag()
}

/// Whether SIGINT or SIGTERM arrived since [`install`].
pub fn requested() -> bool {
    flag().load(Ordering::SeqCst)
}
