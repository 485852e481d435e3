//! `batch` and `report` end to end on short variants of the built-in scenarios: the folders and
//! summary a batch writes, the same figures whatever the number of jobs and as `run` gives, the
//! geometric baseline beside the force-based organizer, and a report rebuilt from `log.json`
//! that matches the one the run wrote.

mod cli_support;

use cli_support::{cotransport, short_variant, stderr, stdout, write};
use cotransport::batch_summary::Summary;
use std::fs;
use std::path::Path;

/// Simulated seconds per run: enough for the organizer to adopt a formation and the robots to
/// start moving, short enough for CI.
const SHORT: f64 = 6.0;

fn read(p: &Path) -> Vec<u8> {
    fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn summary(dir: &Path) -> Summary {
    serde_json::from_slice(&read(&dir.join("summary.json"))).unwrap()
}

#[test]
fn batch_writes_every_run_and_a_summary_independent_of_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "short.toml",
        &short_variant("rect-square", SHORT),
    );
    let file = file.to_str().unwrap();
    let mut summaries = Vec::new();
    for jobs in ["1", "2"] {
        let out = dir.path().join(format!("batch-j{jobs}"));
        let o = cotransport(
            dir.path(),
            &[
                "batch",
                file,
                "--seeds",
                "2",
                "--organizer",
                "both",
                "--jobs",
                jobs,
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "jobs {jobs}: {}", stderr(&o));
        let text = stdout(&o);
        assert!(
            text.contains("rect-square") && text.contains("geometric"),
            "{text}"
        );
        for organizer in ["force", "geometric"] {
            for seed in 1..=2 {
                let run = out.join(format!("rect-square-{organizer}-seed{seed}"));
                for f in ["metrics.json", "log.json", "report.html", "run.mcap"] {
                    assert!(run.join(f).is_file(), "missing {}/{f}", run.display());
                }
            }
        }
        assert!(out.join("summary.html").is_file());
        let s = summary(&out);
        assert_eq!(s.runs.len(), 4);
        let organizers: Vec<&str> = s.aggregates.iter().map(|a| a.organizer.as_str()).collect();
        assert_eq!(organizers, ["force", "geometric"]);
        let page = String::from_utf8(read(&out.join("summary.html"))).unwrap();
        assert!(page.contains("geometric") && page.contains("force"));
        // Each run's row links its report, and every link leads to one.
        let links: Vec<&str> = page
            .split("href=\"")
            .skip(1)
            .filter_map(|rest| rest.split('"').next())
            .filter(|href| href.ends_with("/report.html"))
            .collect();
        assert_eq!(links.len(), 4, "{links:?}");
        for href in &links {
            assert!(
                out.join(href).is_file(),
                "summary.html links {href}: no such report"
            );
        }
        summaries.push((out, s));
    }
    // Runs are independent and deterministic: the thread count changes nothing.
    assert_eq!(summaries[0].1, summaries[1].1);
    for organizer in ["force", "geometric"] {
        let m = |out: &Path| read(&out.join(format!("rect-square-{organizer}-seed2/metrics.json")));
        assert_eq!(m(&summaries[0].0), m(&summaries[1].0), "{organizer}");
    }

    // `batch` and `run` are one code path: the same seed gives the same metrics.json.
    let single = dir.path().join("single");
    let o = cotransport(
        dir.path(),
        &[
            "run",
            file,
            "--seed",
            "2",
            "--organizer",
            "geometric",
            "--out",
            single.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        read(&single.join("metrics.json")),
        read(
            &summaries[0]
                .0
                .join("rect-square-geometric-seed2/metrics.json")
        )
    );
}

#[test]
fn batch_refuses_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let o = cotransport(dir.path(), &["batch", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success(), "a batch without scenarios ran");
    let o = cotransport(
        dir.path(),
        &["batch", "no-such-scenario", "--out", out.to_str().unwrap()],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no-such-scenario"), "{}", stderr(&o));
    let o = cotransport(
        dir.path(),
        &[
            "batch",
            "l-circle",
            "l-circle",
            "--seeds",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("collide"), "{}", stderr(&o));
    assert!(!out.exists(), "a refused batch wrote {}", out.display());
}

#[test]
fn report_rebuilds_the_run_outputs_from_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "short.toml", &short_variant("l-circle", SHORT));
    let run = dir.path().join("run");
    let o = cotransport(
        dir.path(),
        &[
            "run",
            file.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let metrics = read(&run.join("metrics.json"));
    let log = read(&run.join("log.json"));
    let page = read(&run.join("report.html"));

    // Into another folder: the same three files.
    let other = dir.path().join("rebuilt");
    let o = cotransport(
        dir.path(),
        &[
            "report",
            run.join("log.json").to_str().unwrap(),
            "--out",
            other.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("l-circle"), "{}", stdout(&o));
    assert_eq!(read(&other.join("metrics.json")), metrics);
    assert_eq!(read(&other.join("log.json")), log);
    assert_eq!(read(&other.join("report.html")), page);

    // In place, naming the folder: nothing changes.
    fs::remove_file(run.join("report.html")).unwrap();
    let o = cotransport(dir.path(), &["report", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&run.join("metrics.json")), metrics);
    assert_eq!(read(&run.join("log.json")), log);
    assert_eq!(read(&run.join("report.html")), page);
}

#[test]
fn report_refuses_a_bad_log_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    // The version this program reads, and nothing else: the reading names what is missing.
    let bad = write(
        dir.path(),
        "log.json",
        &format!(
            "{{\"header\": {{\"version\": {}}}}}",
            runlog::RUNLOG_VERSION
        ),
    );
    let out = dir.path().join("out");
    let o = cotransport(
        dir.path(),
        &[
            "report",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a valid run log"), "{}", stderr(&o));
    assert!(!out.exists());
    let newer = write(dir.path(), "newer.json", "{\"header\": {\"version\": 99}}");
    let o = cotransport(dir.path(), &["report", newer.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("version 99"), "{}", stderr(&o));
    let o = cotransport(dir.path(), &["report", "missing/log.json"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing/log.json"), "{}", stderr(&o));
}
