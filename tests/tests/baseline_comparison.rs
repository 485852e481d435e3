//! The geometric baseline runs on the same scenarios as the force-based organizer, and a batch
//! summary holds both organizers' figures for every scenario, the baseline's beside the
//! force-based ones. Short variants of the four scenarios keep this affordable.

use cotransport::batch_summary::{SUMMARY_HTML, SUMMARY_JSON, Summary};
use cotransport::cli::batch::{BatchOptions, OrganizerChoice, batch, run_dir};
use cotransport_tests::{builtin_names, organizer, short};
use std::fs;

#[test]
fn both_organizers_appear_for_every_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for name in builtin_names() {
        let s = short(name, 6.0);
        let text = toml_of(&s);
        let p = dir.path().join(format!("{name}.toml"));
        fs::write(&p, text).unwrap();
        files.push(p.to_str().unwrap().to_string());
    }
    let out = dir.path().join("batch");
    let summary = batch(&BatchOptions {
        scenarios: files,
        seeds: 1,
        organizers: OrganizerChoice::all(),
        out: out.clone(),
        jobs: 0,
        quiet: true,
        resume: false,
    })
    .unwrap();

    let on_disk: Summary =
        serde_json::from_slice(&fs::read(out.join(SUMMARY_JSON)).unwrap()).unwrap();
    assert_eq!(on_disk, summary);
    assert_eq!(summary.runs.len(), 8);
    let page = fs::read_to_string(out.join(SUMMARY_HTML)).unwrap();
    for name in builtin_names() {
        for organizer in [organizer("force"), organizer("geometric")] {
            let a = summary
                .aggregates
                .iter()
                .find(|a| a.scenario == name && a.organizer == organizer.name())
                .unwrap_or_else(|| panic!("no {} aggregate for {name}", organizer.name()));
            assert_eq!(a.runs, 1);
            assert!(
                run_dir(&out, name, organizer, 1)
                    .join("metrics.json")
                    .is_file()
            );
        }
        assert!(page.contains(name), "summary.html does not mention {name}");
    }
}

/// The scenario as a TOML file `cotransport batch` can read.
fn toml_of(s: &scenario::Scenario) -> String {
    // The scenario crate serializes what it parses, so a round trip through its own types
    // reproduces the short variant.
    let text = toml::to_string(s).expect("a validated scenario serializes");
    let back = scenario::Scenario::from_toml_str(&text, "round trip").expect("it parses back");
    assert_eq!(&back, s, "the TOML round trip changed {}", s.name);
    text
}
