//! The launched processes as one team: started with their logs beside the run's outputs, watched
//! for exits, signalled, and stopped together (also when the launcher's stack unwinds).

use anyhow::{Context, Result, bail};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A started child process.
pub(super) struct Proc {
    pub(super) name: String,
    pub(super) child: Child,
}

/// The children; dropping it stops them all.
pub(super) struct Team(pub(super) Vec<Proc>);

impl Team {
    pub(super) fn signal_all(&mut self, sig: libc::c_int) {
        for p in &mut self.0 {
            if let Ok(None) = p.child.try_wait() {
                // SAFETY: kill(2) on our own child's pid; the pid is valid until we reap it.
                unsafe { libc::kill(p.child.id() as libc::pid_t, sig) };
            }
        }
    }

    /// SIGTERM, up to `grace` to exit, then SIGKILL; reaps all.
    pub(super) fn stop(&mut self, grace: Duration) {
        self.signal_all(libc::SIGTERM);
        let t0 = Instant::now();
        while t0.elapsed() < grace
            && self
                .0
                .iter_mut()
                .any(|p| matches!(p.child.try_wait(), Ok(None)))
        {
            std::thread::sleep(Duration::from_millis(10));
        }
        for p in &mut self.0 {
            if let Ok(None) = p.child.try_wait() {
                tracing::warn!(process = %p.name, "did not stop on SIGTERM: killed");
                let _ = p.child.kill();
            }
            let _ = p.child.wait();
        }
    }

    /// The first child that has exited, with its status.
    pub(super) fn exited(&mut self) -> Option<(String, std::process::ExitStatus)> {
        self.0.iter_mut().find_map(|p| match p.child.try_wait() {
            Ok(Some(st)) => Some((p.name.clone(), st)),
            _ => None,
        })
    }
}

impl Team {
    /// Removes the child `name` from the watch, when it has exited; its exit status.
    pub(super) fn take_exited(&mut self, name: &str) -> Option<std::process::ExitStatus> {
        let i = self.0.iter().position(|p| p.name == name)?;
        let st = self.0[i].child.try_wait().ok().flatten()?;
        self.0.remove(i);
        Some(st)
    }

    /// Removes the child `name` from the watch, running or not.
    pub(super) fn take(&mut self, name: &str) -> Option<Proc> {
        let i = self.0.iter().position(|p| p.name == name)?;
        Some(self.0.remove(i))
    }
}

/// Fires `f`: SIGUSR1 to the robot's process (its armed `--test-fault`), or SIGKILL to its rig.
pub(super) fn inject(team: &mut Team, f: crate::lcm_run::hil::HilFault) {
    let (name, sig) = match f.kind {
        crate::lcm_run::hil::FaultKind::RigLost => (format!("rig-{}", f.robot), libc::SIGKILL),
        _ => (format!("robot-{}", f.robot), libc::SIGUSR1),
    };
    let mut running = team.0.iter_mut().find(|p| p.name == name);
    if running
        .as_mut()
        .is_some_and(|p| !matches!(p.child.try_wait(), Ok(None)))
    {
        running = None;
    }
    match running {
        Some(p) => {
            // SAFETY: kill(2) on our own running child's pid.
            unsafe { libc::kill(p.child.id() as libc::pid_t, sig) };
        }
        None => tracing::error!(process = %name, "--fault: the process is not running"),
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(2));
    }
}

pub(super) fn spawn(bin: &Path, args: &[String], name: &str, logs: &Path) -> Result<Proc> {
    let log = std::fs::File::create(logs.join(format!("{name}.log")))
        .with_context(|| format!("creating the log of {name} in {}", logs.display()))?;
    let err = log.try_clone()?;
    let mut cmd = Command::new(bin);
    cmd.args(args).stdin(Stdio::null()).stdout(log).stderr(err);
    if std::env::var_os("RUST_LOG").is_none() {
        cmd.env("RUST_LOG", "info");
    }
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            // The child gets SIGTERM when the launcher's thread dies, however it dies.
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("starting {} ({name})", bin.display()))?;
    Ok(Proc {
        name: name.to_owned(),
        child,
    })
}

pub(super) fn bin_path(dir: &Path, name: &str) -> Result<PathBuf> {
    let p = dir.join(name);
    if !p.exists() {
        bail!(
            "{} not found: build the LCM binaries with `cargo build --release -p cotransport -p robot --features lcm`",
            p.display()
        );
    }
    Ok(p)
}

/// The last `lines` lines of a process log, for an error message (the log itself goes with the
/// failed launch's staging folder).
pub(super) fn log_tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}
