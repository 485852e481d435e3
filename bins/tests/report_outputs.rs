//! The run folder: all three files written, the HTML holds every section and valid embedded JSON
//! and fetches nothing, the log reads back identical, and failures leave the folder as it was.

mod report_support;

use cotransport::report::animation::MAX_FRAMES;
use cotransport::report::{
    LOG_FILE, MCAP_FILE, METRICS_FILE, REPORT_FILE, ReportError, read_run_log, write_run_outputs,
};
use report_support::{blank_log, square_run};
use runlog::metrics::Metrics;
use std::fs;
use std::path::Path;

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The text of the element `<script type="application/json" id="run-data">`.
fn embedded_json(html: &str) -> &str {
    let open = "<script type=\"application/json\" id=\"run-data\">";
    let start = html.find(open).expect("run-data script") + open.len();
    let len = html[start..].find("</script>").expect("closing tag");
    &html[start..start + len]
}

/// The part of the page inside `<section id="ID">`.
fn section<'a>(html: &'a str, id: &str) -> &'a str {
    let open = format!("<section id=\"{id}\">");
    let start = html.find(&open).unwrap_or_else(|| panic!("section {id}"));
    let len = html[start..].find("</section>").expect("section end");
    &html[start..start + len]
}

#[test]
fn writes_metrics_log_and_report() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let log = square_run(1200);
    let metrics = write_run_outputs(&dir, &log).unwrap();
    assert_eq!(
        entries(&dir),
        vec![LOG_FILE, METRICS_FILE, REPORT_FILE, MCAP_FILE]
    );

    let on_disk: Metrics =
        serde_json::from_str(&fs::read_to_string(dir.join(METRICS_FILE)).unwrap()).unwrap();
    assert_eq!(on_disk, metrics);
    assert_eq!(metrics, Metrics::from_log(&log).unwrap());
    // The docs/architecture.md §10 contract names these keys.
    let raw: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join(METRICS_FILE)).unwrap()).unwrap();
    for key in [
        "path_error_max_m",
        "path_error_median_m",
        "success",
        "completion_time_s",
        "robots",
    ] {
        assert!(raw.get(key).is_some(), "metrics.json lacks {key}");
    }
    for key in [
        "force_rms_n",
        "orientation_error_p95_deg",
        "orientation_error_max_deg",
        "max_desired_force_n",
    ] {
        assert!(
            raw["robots"][0].get(key).is_some(),
            "robot entry lacks {key}"
        );
    }

    assert_eq!(read_run_log(&dir.join(LOG_FILE)).unwrap(), log);
}

#[test]
fn report_has_every_section_and_fetches_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let log = square_run(1200);
    write_run_outputs(tmp.path(), &log).unwrap();
    let html = fs::read_to_string(tmp.path().join(REPORT_FILE)).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));

    let summary = section(&html, "summary");
    for text in ["rect-square", "force", "success", ">7<"] {
        assert!(summary.contains(text), "header lacks {text}");
    }
    assert!(section(&html, "metrics").contains("path error max"));
    // Six snapshots, the path-error and heading-error charts, the mode timeline, one force
    // chart per robot, one animation canvas.
    assert_eq!(section(&html, "snapshots").matches("<svg").count(), 6);
    assert_eq!(section(&html, "path-error").matches("<svg").count(), 2);
    let modes = section(&html, "modes");
    assert_eq!(modes.matches("<svg").count(), 1);
    assert!(
        modes.contains("robot 3") && modes.contains("push"),
        "{modes}"
    );
    assert_eq!(section(&html, "forces").matches("<svg").count(), 4);
    let anim = section(&html, "animation");
    for id in ["id=\"anim\"", "id=\"play\"", "id=\"slider\""] {
        assert!(anim.contains(id), "animation lacks {id}");
    }
    // Event text is escaped, so a "</script>" in it cannot break the page.
    let events = section(&html, "events");
    assert!(events.contains("&lt;/script&gt;&lt;b&gt;x&lt;/b&gt;"));
    assert!(!events.contains("<b>x</b>"));

    // Self-contained: no external scripts, styles, images or fonts.
    let lower = html.to_lowercase();
    for bad in [
        "src=\"http",
        "href=\"http",
        "url(http",
        "<link",
        "@import",
        "src=\"//",
    ] {
        assert!(!lower.contains(bad), "report references {bad}");
    }
    // The only absolute URL is the SVG namespace, which browsers never fetch.
    let stripped = lower.replace("http://www.w3.org/2000/svg", "");
    assert!(!stripped.contains("http://") && !stripped.contains("https://"));
}

#[test]
fn embedded_animation_json_is_valid_and_complete() {
    let tmp = tempfile::tempdir().unwrap();
    let log = square_run(800);
    write_run_outputs(tmp.path(), &log).unwrap();
    let html = fs::read_to_string(tmp.path().join(REPORT_FILE)).unwrap();
    let data: serde_json::Value = serde_json::from_str(embedded_json(&html)).unwrap();
    let frames = data["frames"].as_array().unwrap();
    // Short runs keep every sample; each frame is [t, x, y, θ, e, 6 numbers per robot].
    assert_eq!(frames.len(), 800);
    assert!(
        frames
            .iter()
            .all(|f| f.as_array().unwrap().len() == 5 + 6 * 4)
    );
    let last = frames.last().unwrap();
    let s = log.samples.last().unwrap();
    assert!((last[0].as_f64().unwrap() - s.t).abs() < 1e-3);
    assert!((last[1].as_f64().unwrap() - s.object[0]).abs() < 1e-4);
    assert_eq!(
        last[5 + 6 * 2 + 3].as_f64().unwrap(),
        f64::from(s.robots[2].mode.code())
    );
    assert_eq!(data["shape"].as_array().unwrap().len(), 4);
    assert_eq!(
        data["path"].as_array().unwrap().len(),
        log.header.path.len()
    );
    assert_eq!(data["colors"].as_array().unwrap().len(), 4);
}

#[test]
fn long_runs_are_thinned_to_the_frame_limit_keeping_the_end() {
    let tmp = tempfile::tempdir().unwrap();
    let log = square_run(12_345);
    write_run_outputs(tmp.path(), &log).unwrap();
    let html = fs::read_to_string(tmp.path().join(REPORT_FILE)).unwrap();
    let data: serde_json::Value = serde_json::from_str(embedded_json(&html)).unwrap();
    let frames = data["frames"].as_array().unwrap();
    assert!(
        frames.len() <= MAX_FRAMES && frames.len() > MAX_FRAMES / 2,
        "{}",
        frames.len()
    );
    let t_end = frames.last().unwrap()[0].as_f64().unwrap();
    assert!((t_end - log.samples.last().unwrap().t).abs() < 1e-3);
}

#[test]
fn a_folder_under_a_file_is_an_error_and_creates_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("plain-file");
    fs::write(&file, "x").unwrap();
    let err = write_run_outputs(&file.join("run"), &square_run(300)).unwrap_err();
    assert!(matches!(err, ReportError::Write { .. }), "{err}");
    assert!(err.to_string().contains("plain-file"));
    assert_eq!(entries(tmp.path()), vec!["plain-file"]);
}

#[test]
fn a_failed_swap_restores_the_old_files_and_leaves_no_temporaries() {
    // An old run's metrics.json is there, and a folder sits where report.html must go, so the
    // last rename fails after the first two succeeded: everything must be rolled back.
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join(METRICS_FILE), "old metrics").unwrap();
    fs::create_dir(tmp.path().join(REPORT_FILE)).unwrap();
    fs::write(tmp.path().join(REPORT_FILE).join("keep"), "x").unwrap();
    let err = write_run_outputs(tmp.path(), &square_run(300)).unwrap_err();
    assert!(matches!(err, ReportError::Write { .. }), "{err}");
    assert_eq!(entries(tmp.path()), vec![METRICS_FILE, REPORT_FILE]);
    assert_eq!(
        fs::read_to_string(tmp.path().join(METRICS_FILE)).unwrap(),
        "old metrics"
    );
}

#[test]
fn a_log_without_samples_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let err = write_run_outputs(&dir, &blank_log(0, 4)).unwrap_err();
    assert!(matches!(err, ReportError::Metrics(_)), "{err}");
    assert!(!dir.exists());
}

#[test]
fn rewriting_a_folder_replaces_the_files_and_keeps_no_backups() {
    let tmp = tempfile::tempdir().unwrap();
    write_run_outputs(tmp.path(), &square_run(300)).unwrap();
    let mut other = square_run(400);
    other.header.seed = 99;
    write_run_outputs(tmp.path(), &other).unwrap();
    assert_eq!(
        entries(tmp.path()),
        vec![LOG_FILE, METRICS_FILE, REPORT_FILE, MCAP_FILE]
    );
    assert_eq!(
        read_run_log(&tmp.path().join(LOG_FILE))
            .unwrap()
            .header
            .seed,
        99
    );
}

#[test]
fn reading_bad_logs_names_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nope.json");
    assert!(matches!(
        read_run_log(&missing),
        Err(ReportError::Read { .. })
    ));

    let garbage = tmp.path().join("garbage.json");
    fs::write(&garbage, "{\"header\": 3}").unwrap();
    let err = read_run_log(&garbage).unwrap_err();
    assert!(matches!(err, ReportError::Parse { .. }), "{err}");
    assert!(err.to_string().contains("garbage.json"));

    let mut future = square_run(50);
    future.header.version = 99;
    let newer = tmp.path().join("newer.json");
    fs::write(&newer, serde_json::to_string(&future).unwrap()).unwrap();
    assert!(matches!(
        read_run_log(&newer),
        Err(ReportError::Version { found: 99, .. })
    ));
}
