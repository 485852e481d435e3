//! A batch writes its summary even when a run errors: the errored run is listed with its error
//! in summary.json and summary.html, the other runs are complete, and the command exits 1.

mod cli_support;

use cli_support::{cotransport, short_variant, stderr, write};
use cotransport::batch_summary::Summary;

#[test]
fn an_errored_run_is_in_the_summary_with_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "short.toml", &short_variant("rect-square", 3.0));
    let out = dir.path().join("batch");
    std::fs::create_dir_all(&out).unwrap();
    // Seed 2's run folder cannot be created: a plain file has its name.
    std::fs::write(out.join("rect-square-force-seed2"), "in the way").unwrap();
    let o = cotransport(
        dir.path(),
        &[
            "batch",
            file.to_str().unwrap(),
            "--seeds",
            "3",
            "--jobs",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 of 3 runs"), "{}", stderr(&o));

    let summary: Summary =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let seeds: Vec<u64> = summary.runs.iter().map(|r| r.seed).collect();
    assert_eq!(seeds, [1, 3]);
    assert_eq!(summary.errors.len(), 1);
    let e = &summary.errors[0];
    assert_eq!(
        (e.scenario.as_str(), e.organizer.as_str(), e.seed),
        ("rect-square", "force", 2)
    );
    assert!(e.error.contains("rect-square-force-seed2"), "{}", e.error);
    for seed in [1, 3] {
        assert!(
            out.join(format!("rect-square-force-seed{seed}/metrics.json"))
                .is_file()
        );
    }
    let html = std::fs::read_to_string(out.join("summary.html")).unwrap();
    assert!(
        html.contains("id=\"errors\"") && html.contains("ERROR:"),
        "no error row"
    );
    // The file in the way is untouched.
    assert_eq!(
        std::fs::read_to_string(out.join("rect-square-force-seed2")).unwrap(),
        "in the way"
    );
}
