//! `robots-needed` ends with the number on its own line and `analyze` finds the built-in
//! scenarios feasible with their robots.

mod cli_support;

use cli_support::{builtin_names, cotransport, stderr, stdout};

#[test]
fn robots_needed_prints_a_number_last() {
    let dir = tempfile::tempdir().unwrap();
    for name in builtin_names() {
        let o = cotransport(dir.path(), &["robots-needed", name]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let out = stdout(&o);
        let last = out.lines().last().unwrap_or_default();
        let n: usize = last
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}: last line {last:?} is not a number"));
        let s = scenario::builtin::builtin(name).unwrap();
        // `analyze` finds the scenario's own team able to do the job, so no more are needed.
        assert!(
            (1..=s.robots.count).contains(&n),
            "{name}: {n} robots needed, the scenario has {}",
            s.robots.count
        );
    }
}

#[test]
fn analyze_finds_the_builtin_scenarios_feasible() {
    let dir = tempfile::tempdir().unwrap();
    for name in builtin_names() {
        let o = cotransport(dir.path(), &["analyze", name]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let out = stdout(&o);
        assert_eq!(out.lines().last(), Some("feasible: yes"), "{name}:\n{out}");
    }
}
