//! The operating-system side of the real-time loop (Linux): SCHED_FIFO through `thread-priority`,
//! `mlockall`, CPU affinity, `CLOCK_MONOTONIC` reads and absolute-deadline sleeps. Every
//! privilege that cannot be had is reported, never fatal: the loop runs anyway.

use std::fmt;
use std::time::Duration;

/// What became of one requested privilege.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Privilege {
    /// Not asked for.
    NotRequested,
    /// In force.
    Applied,
    /// Asked for and refused; the text says why (e.g. EPERM without CAP_SYS_NICE).
    Failed(String),
}

impl Privilege {
    /// True when in force.
    pub fn is_applied(&self) -> bool {
        matches!(self, Privilege::Applied)
    }
}

impl fmt::Display for Privilege {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Privilege::NotRequested => f.write_str("not requested"),
            Privilege::Applied => f.write_str("applied"),
            Privilege::Failed(why) => write!(f, "FAILED ({why})"),
        }
    }
}

fn errno_text(code: i32) -> String {
    let e = std::io::Error::from_raw_os_error(code);
    let hint = if code == libc::EPERM {
        " — run as root or grant CAP_SYS_NICE / CAP_IPC_LOCK (e.g. `setcap cap_sys_nice,cap_ipc_lock+ep BINARY`) or raise RLIMIT_RTPRIO / RLIMIT_MEMLOCK"
    } else {
        ""
    };
    format!("{e}{hint}")
}

/// Sets SCHED_FIFO at `priority` (1..=99) for the calling thread.
pub fn set_fifo(priority: u8) -> Privilege {
    use thread_priority::unix::{
        RealtimeThreadSchedulePolicy, ScheduleParams, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let prio = thread_priority::ThreadPriority::from_posix(ScheduleParams {
        sched_priority: i32::from(priority),
    });
    match set_thread_priority_and_policy(
        thread_native_id(),
        prio,
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    ) {
        Ok(()) => Privilege::Applied,
        Err(thread_priority::Error::OS(code)) => Privilege::Failed(errno_text(code)),
        Err(e) => Privilege::Failed(e.to_string()),
    }
}

/// Locks all current and future pages of the process in RAM (no page faults in the loop).
pub fn lock_memory() -> Privilege {
    // SAFETY: mlockall takes flags only and touches no Rust-managed memory.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Privilege::Applied
    } else {
        Privilege::Failed(errno_text(
            std::io::Error::last_os_error().raw_os_error().unwrap_or(0),
        ))
    }
}

/// Touches `bytes` of stack so that the pages the loop will use are mapped (and, after
/// `mlockall`, locked) before the first deadline.
#[inline(never)]
pub fn prefault_stack() {
    const BYTES: usize = 256 * 1024;
    let mut buf = [0u8; BYTES];
    for i in (0..BYTES).step_by(4096) {
        // Volatile so the writes are not optimised away.
        // SAFETY: `i < BYTES`, the pointer is in bounds of `buf`.
        unsafe { std::ptr::write_volatile(buf.as_mut_ptr().add(i), 1) };
    }
    std::hint::black_box(&buf);
}

/// Number of CPUs the kernel reports online.
pub fn cpu_count() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Pins the calling thread to `cpu`.
pub fn set_affinity(cpu: usize) -> Privilege {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Privilege::Failed(format!("cpu {cpu} beyond CPU_SETSIZE"));
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET indexes within CPU_SETSIZE
    // (checked above); sched_setaffinity(0, …) applies to the calling thread.
    let r = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if r == 0 {
        Privilege::Applied
    } else {
        let code = std::io::Error::last_os_error().raw_os_error().unwrap_or(0);
        Privilege::Failed(format!("cpu {cpu}: {}", errno_text(code)))
    }
}

/// `CLOCK_MONOTONIC` now, ns.
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until `CLOCK_MONOTONIC` reads `deadline_ns` (absolute, so lateness never
/// accumulates); restarts after signals.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with
        // TIMER_ABSTIME.
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            return;
        }
    }
}

/// CPU time the hypervisor gave to something else while `cpu` (`None`: all CPUs together)
/// had work, as the kernel accounts it (the `steal` column of `/proc/stat`); `None` where it
/// cannot be read. On bare metal it stays 0; in a virtual machine it is the part of any
/// latency that no scheduling inside the guest can remove.
pub fn steal_time(cpu: Option<usize>) -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    steal_from_proc_stat(&stat, cpu, clock_ticks_per_s()?)
}

/// Steal time of `cpu` since a reading `before` of [`steal_time`] (`None` if either is missing).
pub fn steal_since(cpu: Option<usize>, before: Option<Duration>) -> Option<Duration> {
    before
        .zip(steal_time(cpu))
        .map(|(a, b)| b.saturating_sub(a))
}

/// The `steal` column of `cpu`'s line of a `/proc/stat` text, at `hz` ticks per second.
pub fn steal_from_proc_stat(stat: &str, cpu: Option<usize>, hz: u64) -> Option<Duration> {
    let label = match cpu {
        Some(c) => format!("cpu{c}"),
        None => "cpu".to_string(),
    };
    let line = stat
        .lines()
        .find(|l| l.split_whitespace().next() == Some(label.as_str()))?;
    // label user nice system idle iowait irq softirq steal …
    let ticks: u64 = line.split_whitespace().nth(8)?.parse().ok()?;
    (hz > 0).then(|| Duration::from_nanos(ticks.saturating_mul(1_000_000_000) / hz))
}

/// `sysconf(_SC_CLK_TCK)`: the unit of `/proc/stat`.
fn clock_ticks_per_s() -> Option<u64> {
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    u64::try_from(hz).ok().filter(|h| *h > 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_sleep_reaches_its_deadline() {
        let t0 = now_ns();
        sleep_until_ns(t0 + 2_000_000);
        assert!(now_ns() >= t0 + 2_000_000);
        // A deadline in the past returns at once.
        sleep_until_ns(t0);
    }

    #[test]
    fn privileges_are_reported_not_fatal() {
        // Whether they apply depends on the machine (root here, EPERM elsewhere); both are
        // fine, neither panics. Run on a scratch thread so the test runner's threads keep
        // their policy.
        std::thread::spawn(|| {
            let p = set_fifo(10);
            assert!(
                matches!(p, Privilege::Applied | Privilege::Failed(_)),
                "{p}"
            );
            let a = set_affinity(0);
            assert!(a.is_applied(), "cpu 0 always exists: {a}");
            assert!(!set_affinity(1 << 20).is_applied());
        })
        .join()
        .unwrap();
        assert!(cpu_count() >= 1);
    }

    #[test]
    fn steal_is_read_from_the_cpus_line() {
        let stat = "cpu  48314 0 4070 15726 898 0 121 1129 0 0\n\
                    cpu0 23738 0 1764 8847 131 0 43 556 0 0\n\
                    cpu1 24576 0 2305 6878 767 0 78 573 0 0\n\
                    intr 1 2 3\n";
        let ms = |d: Option<Duration>| d.map(|d| d.as_millis());
        assert_eq!(ms(steal_from_proc_stat(stat, None, 100)), Some(11_290));
        assert_eq!(ms(steal_from_proc_stat(stat, Some(1), 100)), Some(5_730));
        assert_eq!(steal_from_proc_stat(stat, Some(2), 100), None);
        assert_eq!(steal_from_proc_stat("cpu0 1 2\n", Some(0), 100), None);
        assert_eq!(steal_from_proc_stat(stat, Some(0), 0), None);
        // This machine's own file parses (Linux always has it).
        assert!(steal_time(None).is_some());
    }
}
