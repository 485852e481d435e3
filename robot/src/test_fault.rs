//! Faults injected into a hardware robot's running loop, for testing its exit paths in a whole
//! team (`cotransport launch --hil --fault ROBOT:KIND@PHASE`): the robot binary's hidden
//! `--test-fault KIND` arms the loop's [`crate::FaultHook`], and the launcher fires it with
//! SIGUSR1 at the phase it chose (as it would SIGKILL a process for `--kill-robot`).

use runtime::executor::TaskError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What the fault does, from the run after SIGUSR1 on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TestFault {
    /// The loop's task panics.
    Panic,
    /// The loop's task returns an error.
    Error,
    /// Every run takes [`OVERRUN_SLEEP`], past its 10 ms period, until the plan's overrun
    /// limit ends the loop.
    Overrun,
}

/// How long a run sleeps once an `overrun` fault fired.
pub const OVERRUN_SLEEP: Duration = Duration::from_millis(15);

static FIRED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigusr1(_: libc::c_int) {
    FIRED.store(true, Ordering::SeqCst);
}

/// Makes SIGUSR1 fire the fault (instead of ending the process, its default).
pub fn arm_on_sigusr1() {
    let handler = on_sigusr1 as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGUSR1, handler);
    }
}

/// Fires the fault now (what SIGUSR1 does).
pub fn fire() {
    FIRED.store(true, Ordering::SeqCst);
}

/// The loop's fault hook for `kind`: nothing until the fault fired (one atomic load a run, no
/// allocation), then the fault at every run.
pub fn hook(kind: TestFault) -> impl FnMut(u64) -> Result<(), TaskError> + Send {
    move |_run| {
        if !FIRED.load(Ordering::Relaxed) {
            return Ok(());
        }
        match kind {
            TestFault::Panic => panic!("injected fault: panic (--test-fault panic, SIGUSR1)"),
            TestFault::Error => Err(TaskError::Failed(
                "injected fault: task error (--test-fault error, SIGUSR1)".into(),
            )),
            TestFault::Overrun => {
                std::thread::sleep(OVERRUN_SLEEP);
                Ok(())
            }
        }
    }
}
