//! `batch --resume` goes on with an interrupted sweep: the runs already finished in the output
//! folder are read back, the missing, interrupted or foreign ones are run, and the summary is the
//! one a sweep from scratch writes.

use cotransport::batch_summary::Summary;
use cotransport::cli::batch::{BatchOptions, OrganizerChoice, batch, run_dir};
use cotransport_tests::{organizer, short};
use std::fs;

fn options(files: &[String], out: &std::path::Path, resume: bool) -> BatchOptions {
    BatchOptions {
        scenarios: files.to_vec(),
        seeds: 3,
        organizers: OrganizerChoice::of([organizer("force")]),
        out: out.to_path_buf(),
        jobs: 0,
        quiet: true,
        resume,
    }
}

/// The summary's rows, every figure of every run.
fn rows(s: &Summary) -> String {
    format!("{:?}", s.runs)
}

#[test]
fn a_resumed_sweep_reads_finished_runs_and_runs_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = short("rect-square", 4.0);
    let file = dir.path().join("rect-square.toml");
    fs::write(&file, toml::to_string(&scenario).unwrap()).unwrap();
    let files = vec![file.to_str().unwrap().to_string()];
    let out = dir.path().join("batch");
    let whole = batch(&options(&files, &out, false)).unwrap();

    let force = organizer("force");
    let seed = |k| run_dir(&out, &scenario.name, force, k);
    // Seed 1 stays as it was, seed 2's folder is gone (never finished), and seed 3's log is of
    // another scenario (a folder left from an earlier sweep under the same name).
    let before = fs::metadata(seed(1).join("log.json"))
        .unwrap()
        .modified()
        .unwrap();
    fs::remove_dir_all(seed(2)).unwrap();
    let log3 = seed(3).join("log.json");
    let text = fs::read_to_string(&log3).unwrap();
    fs::write(&log3, text.replacen("\"seed\":3", "\"seed\":33", 1)).unwrap();

    let resumed = batch(&options(&files, &out, true)).unwrap();
    assert_eq!(rows(&resumed), rows(&whole));
    let after = fs::metadata(seed(1).join("log.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(
        before, after,
        "seed 1 was finished: it is read, not run again"
    );
    assert!(seed(2).join("log.json").exists(), "seed 2 was run again");
    let rerun = fs::read_to_string(&log3).unwrap();
    assert!(
        rerun.contains("\"seed\":3,"),
        "seed 3's foreign log was replaced by a run of seed 3"
    );
}
