//! `launch` checks its options before it starts a process or touches a file, writes into a
//! staging folder that replaces the destination only when the run is complete, and exits 130
//! when interrupted (feature `lcm`).
#![cfg(feature = "lcm")]

mod cli_support;

use cli_support::{cotransport, stderr};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const SCENARIO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/scenarios/lcm-short.toml"
);

/// Whether LCM multicast works here; under CI it must.
fn lcm_available() -> bool {
    let ok = comms::lcm::LcmBus::new(4243, &comms::lcm::LcmConfig::default()).is_ok();
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "LCM multicast does not work on CI"
        );
        eprintln!("SKIPPED: LCM multicast does not work here");
    }
    ok
}

/// Command lines of running processes that mention `needle`.
fn processes_with(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(c) = std::fs::read(e.path().join("cmdline")) {
            let c = String::from_utf8_lossy(&c).replace('\0', " ");
            if c.contains(needle) && !c.contains("launch_all_or_nothing") {
                found.push(c);
            }
        }
    }
    found
}

/// Everything in `dir` (names).
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn bad_options_are_refused_before_any_process_or_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let prefix = format!("AON{}/", std::process::id());
    let long_prefix = format!("{}/", "p".repeat(49));
    for (extra, words) in [
        (vec!["--time-limit", "0"], vec!["--time-limit"]),
        (vec!["--time-limit", "nan"], vec!["--time-limit"]),
        (vec!["--time-limit=-3"], vec!["--time-limit"]),
        (
            vec!["--kill-robot", "9@push"],
            vec!["--kill-robot", "4 robots"],
        ),
        (
            vec!["--kill-robot", "4@1"],
            vec!["--kill-robot", "4 robots"],
        ),
        // One rule with `[[faults]]`: a loss after the run's end would never happen.
        (
            vec!["--kill-robot", "0@1000", "--time-limit", "10"],
            vec!["--kill-robot", "--time-limit", "never happen"],
        ),
        (
            vec!["--kill-robot", "0@nan"],
            vec!["--kill-robot", "finite"],
        ),
        (vec!["--kill-robot=0@-1"], vec!["--kill-robot", "≥ 0"]),
        (
            vec!["--prefix", long_prefix.as_str()],
            vec!["--prefix", "63"],
        ),
        (vec!["--prefix", "has space/"], vec!["--prefix"]),
    ] {
        let mut args = vec!["launch", SCENARIO, "--out", out.to_str().unwrap()];
        if !extra.contains(&"--prefix") {
            args.extend(["--prefix", prefix.as_str()]);
        }
        args.extend(extra.iter().copied());
        let t0 = Instant::now();
        let o = cotransport(dir.path(), &args);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", stderr(&o));
        for w in words {
            assert!(
                stderr(&o).contains(w),
                "{extra:?}: lacks {w:?}: {}",
                stderr(&o)
            );
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "{extra:?}: took {:?}",
            t0.elapsed()
        );
        assert!(
            entries(dir.path()).is_empty(),
            "{extra:?}: left {:?}",
            entries(dir.path())
        );
    }
    assert!(processes_with(&prefix).is_empty(), "processes were started");
}

/// A folder of stand-in process binaries that exit at once with status 3.
fn failing_bins(dir: &Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let bins = dir.join("bins");
    std::fs::create_dir(&bins).unwrap();
    for name in [
        "cotransport-world",
        "cotransport-robot",
        "cotransport-organizer",
    ] {
        let p = bins.join(name);
        std::fs::write(
            &p,
            "#!/bin/sh\necho 'stand-in failing at once' >&2\nexit 3\n",
        )
        .unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    bins
}

#[test]
fn a_failing_launch_leaves_an_existing_run_folder_as_it_was() {
    if !lcm_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    std::fs::create_dir_all(out.join("logs")).unwrap();
    let before = [
        ("run.lcmlog", vec![0xA5u8; 64 * 1024]),
        ("metrics.json", b"{\"old\": true}".to_vec()),
        ("report.html", b"<p>old</p>".to_vec()),
        ("logs/world.log", b"old log".to_vec()),
    ];
    for (f, bytes) in &before {
        std::fs::write(out.join(f), bytes).unwrap();
    }
    let bins = failing_bins(dir.path());
    let prefix = format!("AONF{}/", std::process::id());
    let o = cotransport(
        dir.path(),
        &[
            "launch",
            SCENARIO,
            "--out",
            out.to_str().unwrap(),
            "--prefix",
            &prefix,
            "--bin-dir",
            bins.to_str().unwrap(),
        ],
    );
    // The world stand-in exits before publishing: the recording holds no samples, so no
    // metrics can be computed and the launch fails after its processes ran.
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    for (f, bytes) in &before {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), bytes, "{f} changed");
    }
    assert_eq!(
        entries(&out),
        ["logs", "metrics.json", "report.html", "run.lcmlog"]
    );
    // No staging folder is left beside it.
    assert_eq!(entries(dir.path()), ["bins", "run"]);
}

#[test]
fn an_interrupted_launch_exits_130_with_its_outputs_written() {
    if !lcm_available() {
        return;
    }
    // SIGINT (Ctrl-C) and SIGTERM (a service manager's stop) alike.
    for (name, signal) in [("SIGINT", libc::SIGINT), ("SIGTERM", libc::SIGTERM)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let prefix = format!("AONI{}{name}/", std::process::id());
        let child = Command::new(env!("CARGO_BIN_EXE_cotransport"))
            .args([
                "launch",
                SCENARIO,
                "--out",
                out.to_str().unwrap(),
                "--prefix",
                &prefix,
            ])
            .env("RUST_LOG", "error")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Long enough for the world and the robots to be running and recorded.
        std::thread::sleep(Duration::from_secs(8));
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        let o = child.wait_with_output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(130),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(String::from_utf8_lossy(&o.stderr).contains("interrupted"));
        for f in ["metrics.json", "log.json", "report.html", "run.lcmlog"] {
            assert!(out.join(f).is_file(), "{name}: {f} missing");
        }
        let log: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("log.json")).unwrap()).unwrap();
        assert_eq!(log["outcome"]["reason"], "interrupted", "{name}");
        assert!(
            processes_with(&prefix).is_empty(),
            "{name}: processes outlived the launcher"
        );
    }
}
