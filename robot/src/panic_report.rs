//! The robot binary's panic hook: the safe state first, the backtrace after.
//!
//! Rust's default hook writes a panic's backtrace before the stack unwinds when
//! `RUST_BACKTRACE` asks for one, and resolving its symbols in a binary with debug info took
//! about 200 ms here (`cotransport launch … --hil --fault 1:panic@push`: the rig's drive
//! timeout stopped the wheels 100 ms before the loop's drop guard could). A robot whose loop
//! panics must command zero within a period, so this hook prints one line (thread, place,
//! message) and captures the backtrace's frames without resolving them (`Backtrace::capture`
//! resolves lazily); [`print_deferred`] writes them out once the loop has ended in its safe
//! state.

use std::backtrace::{Backtrace, BacktraceStatus};
use std::sync::Mutex;

/// One panic whose backtrace waits for the safe state.
struct Deferred {
    thread: String,
    place: String,
    backtrace: Backtrace,
}

static DEFERRED: Mutex<Vec<Deferred>> = Mutex::new(Vec::new());

/// The message a panic was raised with (`panic!`'s text), or a placeholder for another payload.
fn message(payload: &(dyn std::any::Any + Send)) -> &str {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s
    } else {
        "(a payload that is not text)"
    }
}

/// Installs the hook for the whole process (the robot binary's `main`, before any thread).
pub fn install() {
    std::panic::set_hook(Box::new(|info| {
        let thread = std::thread::current()
            .name()
            .unwrap_or("<unnamed>")
            .to_string();
        let place = info
            .location()
            .map_or_else(|| "an unknown place".to_string(), ToString::to_string);
        let backtrace = Backtrace::capture();
        let later = match backtrace.status() {
            BacktraceStatus::Captured => "; its backtrace follows once the robot is stopped",
            _ => "",
        };
        eprintln!(
            "thread '{thread}' panicked at {place}: {}{later}",
            message(info.payload())
        );
        // A poisoned list still takes the entry: a panic while it was held lost nothing of it.
        let mut d = DEFERRED.lock().unwrap_or_else(|e| e.into_inner());
        d.push(Deferred {
            thread,
            place,
            backtrace,
        });
    }));
}

/// Writes the backtraces of the panics so far (those `RUST_BACKTRACE` asked for) to stderr,
/// and forgets them; the number of panics.
pub fn print_deferred() -> usize {
    let taken = std::mem::take(&mut *DEFERRED.lock().unwrap_or_else(|e| e.into_inner()));
    for d in &taken {
        if d.backtrace.status() == BacktraceStatus::Captured {
            eprintln!(
                "backtrace of the panic in thread '{}' at {}:\n{}",
                d.thread, d.place, d.backtrace
            );
        }
    }
    taken.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hook records the panic (the backtrace waits), and the deferred list empties once
    /// printed. One test, as the hook is the process's.
    #[test]
    fn a_panic_is_recorded_and_its_backtrace_printed_later() {
        install();
        let r = std::thread::Builder::new()
            .name("rt-test".into())
            .spawn(|| panic!("injected"))
            .unwrap()
            .join();
        let _ = std::panic::take_hook();
        assert!(r.is_err());
        {
            // Other tests of the binary may panic meanwhile: this one's entry is the thread's.
            let d = DEFERRED.lock().unwrap();
            let ours: Vec<&Deferred> = d.iter().filter(|d| d.thread == "rt-test").collect();
            assert_eq!(ours.len(), 1);
            assert!(
                ours[0].place.contains("panic_report.rs"),
                "{}",
                ours[0].place
            );
        }
        assert!(print_deferred() >= 1);
        assert_eq!(print_deferred(), 0);
    }
}
