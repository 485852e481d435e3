//! docs/runtime.md's table of the plan's tasks says what `TaskPlan::new` builds: a row per
//! task (by its name), with the plan's period, offset and overrun policy, and a safe state for
//! the hard-deadline task only; no row for a task the plan does not have.

use runtime::executor::OverrunPolicy;
use runtime::plan::{Role, TaskPlan, TaskSpec};
use std::collections::BTreeMap;
use std::time::Duration;

/// The table's rows by task name: (period, offset, policy, safe state) cells.
fn doc_rows() -> BTreeMap<String, [String; 4]> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/runtime.md");
    let text = std::fs::read_to_string(path).unwrap();
    let header = "| task | role | period | offset | overrun policy | safe state |";
    let start = text
        .find(header)
        .expect("the plan's table in docs/runtime.md");
    let mut rows = BTreeMap::new();
    for line in text[start..].lines().skip(2) {
        if !line.starts_with('|') {
            break;
        }
        let cells: Vec<String> = line
            .trim_matches('|')
            .split(" | ")
            .map(|c| c.trim().to_string())
            .collect();
        let name = cells[0].trim_matches('`').to_string();
        rows.insert(
            name,
            [
                cells[2].clone(),
                cells[3].clone(),
                cells[4].clone(),
                cells[5].clone(),
            ],
        );
    }
    rows
}

fn ms(d: Duration) -> String {
    format!("{} ms", d.as_millis())
}

/// An offset as the table writes it: `0` or `N ms`.
fn offset(d: Duration) -> String {
    if d.is_zero() { "0".into() } else { ms(d) }
}

/// The cell the doc must show for `spec` of a plan with planning period `t` and `n` robots
/// (robot 0's entry: the others differ only in the planning stagger, written symbolically).
fn expected(spec: &TaskSpec, t: Duration, approach: Duration) -> [String; 4] {
    let policy = match spec.policy {
        OverrunPolicy::Limit(n) => format!("`Limit({n})`"),
        OverrunPolicy::Tolerate => "`Tolerate`".to_string(),
    };
    let (period, offset) = match spec.role {
        Role::Planning(_) => {
            assert_eq!(spec.period, t);
            (
                "`organizer_period`".to_string(),
                "200 ms + T·i/N".to_string(),
            )
        }
        Role::Approach(_) => {
            assert_eq!(spec.period, approach);
            (
                format!("`[robot.approach.mpc] dt` ({})", ms(approach)),
                offset(spec.offset),
            )
        }
        _ => (ms(spec.period), offset(spec.offset)),
    };
    let safe = match spec.role {
        Role::Control(_) => "wheels zeroed, standstill latched and sent in the last status",
        _ => "none",
    };
    [period, offset, policy, safe.to_string()]
}

#[test]
fn the_docs_table_is_the_plan() {
    let rows = doc_rows();
    let (n, t, approach) = (4, Duration::from_millis(500), Duration::from_millis(100));
    let plan = TaskPlan::new(n, t, Some(approach));
    let mut names = std::collections::BTreeSet::new();
    for spec in plan.tasks() {
        let name = spec.role.name();
        names.insert(name.to_string());
        let row = rows
            .get(name)
            .unwrap_or_else(|| panic!("docs/runtime.md has no row for the plan's task {name}"));
        if spec.role.robot() == 0 {
            assert_eq!(row, &expected(spec, t, approach), "{name}");
        }
        if let Role::Planning(i) = spec.role {
            // "200 ms + T·i/N".
            let stagger = t.mul_f64(i as f64 / n as f64);
            assert_eq!(spec.offset, Duration::from_millis(200) + stagger);
        }
    }
    let extra: Vec<_> = rows.keys().filter(|k| !names.contains(*k)).collect();
    assert!(
        extra.is_empty(),
        "rows for tasks the plan does not have: {extra:?}"
    );
}
