//! The batch summary: per-run rows and per (scenario, organizer) aggregates checked by hand,
//! both files written, force-based and geometric side by side, one overlay plot per scenario.

mod report_support;

use cotransport::batch_summary::{
    BatchRun, SUMMARY_HTML, SUMMARY_JSON, Summary, render_summary, write_batch_summary,
};
use report_support::square_run;
use runlog::metrics::Metrics;
use std::fs;

fn run(scenario: &str, seed: u64, organizer: &str, max: f64, median: f64, ok: bool) -> BatchRun {
    let log = square_run(200);
    let mut metrics = Metrics::from_log(&log).unwrap();
    metrics.path_error_max_m = max;
    metrics.path_error_median_m = median;
    metrics.success = ok;
    metrics.completion_time_s = ok.then_some(10.0 + seed as f64);
    BatchRun {
        scenario: scenario.into(),
        seed,
        organizer: organizer.into(),
        metrics,
        object_path: log
            .samples
            .iter()
            .map(|s| [s.object[0], s.object[1]])
            .collect(),
        desired_path: log.header.path.iter().map(|p| [p[0], p[1]]).collect(),
        reason: if ok {
            "path completed"
        } else {
            "time limit of 500 s reached"
        }
        .into(),
        end: if ok {
            runlog::RunEnd::Completed
        } else {
            runlog::RunEnd::TimeLimit
        },
        loses_robot: false,
        robot_lost_at_s: None,
    }
}

fn runs() -> Vec<BatchRun> {
    vec![
        run("l-circle", 1, "force", 0.02, 0.005, true),
        run("l-circle", 2, "force", 0.04, 0.007, true),
        run("l-circle", 1, "geometric", 0.10, 0.03, false),
        run("rect-square", 1, "geometric", 0.05, 0.01, true),
        run("rect-square", 1, "force", 0.03, 0.009, true),
    ]
}

#[test]
fn aggregates_by_scenario_and_organizer() {
    let s = Summary::from_runs(&runs());
    assert_eq!(s.runs.len(), 5);
    let keys: Vec<(&str, &str)> = s
        .aggregates
        .iter()
        .map(|a| (a.scenario.as_str(), a.organizer.as_str()))
        .collect();
    assert_eq!(
        keys,
        vec![
            ("l-circle", "force"),
            ("l-circle", "geometric"),
            ("rect-square", "force"),
            ("rect-square", "geometric")
        ]
    );
    let a = &s.aggregates[0];
    assert_eq!((a.runs, a.successes), (2, 2));
    assert!((a.path_error_max_mean_m - 0.03).abs() < 1e-12);
    assert_eq!(a.path_error_max_max_m, 0.04);
    assert!((a.path_error_median_mean_m - 0.006).abs() < 1e-12);
    assert_eq!(a.path_error_median_max_m, 0.007);
    assert_eq!(a.completion_time_mean_s, Some(11.5));
    let g = &s.aggregates[1];
    assert_eq!((g.runs, g.successes), (1, 0));
    assert_eq!(g.completion_time_mean_s, None);
}

#[test]
fn writes_both_files_with_organizers_side_by_side() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("batch");
    let summary = write_batch_summary(&dir, &runs(), &[]).unwrap();
    let back: Summary =
        serde_json::from_str(&fs::read_to_string(dir.join(SUMMARY_JSON)).unwrap()).unwrap();
    assert_eq!(back, summary);

    let html = fs::read_to_string(dir.join(SUMMARY_HTML)).unwrap();
    let cmp_start = html.find("<section id=\"comparison\">").unwrap();
    let cmp = &html[cmp_start..cmp_start + html[cmp_start..].find("</section>").unwrap()];
    // Force-based columns come first, geometric second, in one row per scenario.
    let (f, g) = (
        cmp.find(">force<").unwrap(),
        cmp.find(">geometric<").unwrap(),
    );
    assert!(f < g);
    assert_eq!(cmp.matches("<tr><td class=\"l\">").count(), 2);
    // One overlay plot per scenario.
    let paths_start = html.find("<section id=\"paths\">").unwrap();
    let paths = &html[paths_start..paths_start + html[paths_start..].find("</section>").unwrap()];
    assert_eq!(paths.matches("<svg").count(), 2);
    assert!(!html.contains("<script src") && !html.contains("<link"));
}

#[test]
fn a_batch_with_one_organizer_still_renders() {
    let only: Vec<BatchRun> = runs()
        .into_iter()
        .filter(|r| r.organizer == "force")
        .collect();
    let html = render_summary(&Summary::from_runs(&only), &only).unwrap();
    assert!(html.contains(">force<") && !html.contains(">geometric<"));
}

#[test]
fn an_unwritable_batch_folder_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("f");
    fs::write(&file, "x").unwrap();
    assert!(write_batch_summary(&file.join("batch"), &runs(), &[]).is_err());
    assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);
}
