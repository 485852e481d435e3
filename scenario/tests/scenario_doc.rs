//! docs/scenario.md against the schema, so the reference cannot go stale:
//!
//! - every field a scenario serializes (the built-in scenarios, every file of `scenarios/`, a
//!   few minimal files, the optional fields set, the force-based organizer's own section) has a
//!   row, and every row is such a field;
//! - every default written as a value is the one loading a file without the field gives, and a
//!   field documented *unset* is absent from such a file;
//! - every range written with numeric bounds (`> 0`, `≥ 1`, `[0, 1]`, `(0, 0.01]`, …) is enforced:
//!   a value just outside each bound is refused, with the field or its section named.

use scenario::Scenario;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use toml::Value;

const DOC: &str = include_str!("../../docs/scenario.md");

/// Files that leave out every field that has a default, one per form of `[path]` and of the
/// object's shape.
const MINIMAL: [&str; 3] = [
    r#"name = "minimal"
[object]
shape = { preset = "rectangle" }
[robots]
count = 4
start = [[-0.9, -1.0, 1.5708], [-0.3, -1.0, 1.5708], [0.3, -1.0, 1.5708], [0.9, -1.0, 1.5708]]
[path]
waypoints = [[-0.2, -0.2, 0.0], [0.175, -0.2, 0.0]]
"#,
    r#"name = "minimal-sine"
[object]
shape = { vertices = [[-0.28, -0.16], [0.28, -0.16], [0.28, 0.16], [-0.28, 0.16]] }
mass = 0.48
[robots]
count = 4
start = [[-0.9, -1.0, 1.5708], [-0.3, -1.0, 1.5708], [0.3, -1.0, 1.5708], [0.9, -1.0, 1.5708]]
[path.sine]
start = [-0.585, 0.0]
extent = 1.17
amplitude = 0.1
"#,
    r#"name = "minimal-circle"
[object]
shape = { boxes = [{ x = 0.0, y = 0.0 }, { x = 0.28, y = 0.0 }] }
[robots]
count = 4
start = [[-0.9, -1.0, 1.5708], [-0.3, -1.0, 1.5708], [0.3, -1.0, 1.5708], [0.9, -1.0, 1.5708]]
[path.circle]
center = [0.0, 0.0]
radius = 0.4
"#,
];

/// The optional fields no scenario file sets, set (around the first minimal file).
const OPTIONAL_TOP: &str = "formation_min_hold = 10.0\n";
const OPTIONAL: &str = r#"
[robot.safety]
load_cell_stuck_after_s = 5.0
[[faults]]
kind = "load-cell-fault"
robot = 1
from = 20.0
mode = "offset"
offset = 0.5
"#;

/// One row of the reference.
#[derive(Debug)]
struct Row {
    field: String,
    default: String,
    range: String,
}

/// The rows of the field tables (those under the header `| field | unit | default | range |
/// meaning |`).
fn rows() -> Vec<Row> {
    let mut in_fields = false;
    DOC.lines()
        .filter(|l| {
            if !l.starts_with('|') {
                in_fields = false;
            } else if *l == "| field | unit | default | range | meaning |" {
                in_fields = true;
            }
            in_fields && l.starts_with("| `")
        })
        .map(|l| {
            let cells: Vec<&str> = l.trim_start_matches("| ").splitn(5, " | ").collect();
            assert_eq!(cells.len(), 5, "a field row has five cells: {l}");
            Row {
                field: cells[0].trim_matches('`').to_string(),
                default: cells[2].trim().to_string(),
                range: cells[3].trim().to_string(),
            }
        })
        .collect()
}

/// Dotted paths of the leaves of `v` (arrays of tables as `key[]`) with their first value.
fn leaves(v: &Value, prefix: &str, out: &mut BTreeMap<String, Value>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(x, &p, out);
            }
        }
        Value::Array(a) if a.iter().any(Value::is_table) => {
            for x in a {
                leaves(x, &format!("{prefix}[]"), out);
            }
        }
        _ => {
            out.entry(prefix.to_string()).or_insert_with(|| v.clone());
        }
    }
}

fn serialized(s: &Scenario) -> Value {
    Value::try_from(s).expect("a loaded scenario serializes")
}

fn load(text: &str, origin: &str) -> Scenario {
    Scenario::from_toml_str(text, origin).unwrap_or_else(|e| panic!("{origin}: {e}"))
}

/// The force-based organizer's own section, at its defaults (the scenario keeps
/// `[organization]` as written, so a file shows only what it sets). Its `problem` is the shared
/// `[organization.problem]`.
fn force_section() -> BTreeMap<String, Value> {
    let mut out = BTreeMap::new();
    let v = Value::try_from(organization::force_based::ForceBasedConfig::default()).unwrap();
    leaves(&v, "organization.force", &mut out);
    out.retain(|k, _| !k.starts_with("organization.force.problem."));
    out
}

fn scenario_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            scenario_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

/// Every scenario the schema walk looks at, serialized.
fn every_scenario() -> Vec<(String, Value)> {
    let mut all = Vec::new();
    for name in ["rect-square", "plus-sine", "t-edgy", "l-circle"] {
        let s = scenario::builtin::builtin(name).unwrap();
        all.push((name.to_string(), serialized(&s)));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut files = Vec::new();
    scenario_files(&root, &mut files);
    files.sort();
    assert!(files.len() > 20, "only {} scenario files", files.len());
    for f in files {
        let s = Scenario::load(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        all.push((f.display().to_string(), serialized(&s)));
    }
    for (i, text) in MINIMAL.iter().enumerate() {
        all.push((format!("minimal {i}"), serialized(&load(text, "minimal"))));
    }
    let optional = format!("{OPTIONAL_TOP}{}{OPTIONAL}", MINIMAL[0]);
    all.push(("optional".into(), serialized(&load(&optional, "optional"))));
    all
}

#[test]
fn every_field_has_a_row_and_every_row_is_a_field() {
    let mut schema = BTreeMap::new();
    for (_, v) in every_scenario() {
        leaves(&v, "", &mut schema);
    }
    schema.extend(force_section());
    let schema: BTreeSet<String> = schema.into_keys().collect();
    let rows = rows();
    let documented: BTreeSet<String> = rows.iter().map(|r| r.field.clone()).collect();
    assert_eq!(rows.len(), documented.len(), "a field documented twice");
    let missing: Vec<_> = schema.difference(&documented).collect();
    assert!(
        missing.is_empty(),
        "fields of the scenario schema without a row in docs/scenario.md: {missing:?}"
    );
    let unknown: Vec<_> = documented.difference(&schema).collect();
    assert!(
        unknown.is_empty(),
        "rows of docs/scenario.md that are no field of the schema: {unknown:?}"
    );
}

/// Whether two values are equal, floats to 1e-12 relative.
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Float(x), Value::Float(y)) => (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        _ => a == b,
    }
}

fn literal(cell: &str) -> Option<Value> {
    let inner = cell.strip_prefix('`')?.strip_suffix('`')?;
    let t: toml::Table = toml::from_str(&format!("x = {inner}")).ok()?;
    t.get("x").cloned()
}

#[test]
fn every_default_is_the_one_loading_gives() {
    let mut defaults = BTreeMap::new();
    for text in MINIMAL {
        leaves(&serialized(&load(text, "minimal")), "", &mut defaults);
    }
    defaults.extend(force_section());
    let mut checked = 0;
    for r in rows() {
        if r.default == "unset" {
            assert!(
                !defaults.contains_key(&r.field),
                "{} is documented unset, but a file without it gets {}",
                r.field,
                defaults[&r.field]
            );
            continue;
        }
        let Some(doc) = literal(&r.default) else {
            continue;
        };
        let held = defaults.get(&r.field).unwrap_or_else(|| {
            panic!(
                "{}: documented default {}, but a file without it has no such field",
                r.field, r.default
            )
        });
        assert!(
            same(&doc, held),
            "{}: docs/scenario.md says the default is {}, loading gives {held}",
            r.field,
            r.default
        );
        checked += 1;
    }
    assert!(checked > 200, "only {checked} defaults checked");
}

/// A bound of a range: the value, and whether the bound itself is allowed.
#[derive(Debug, Clone, Copy)]
struct Bound {
    at: f64,
    closed: bool,
}

/// The numeric bounds of a range cell (the part before `;`), if it is written with them.
fn bounds(range: &str) -> Option<(Option<Bound>, Option<Bound>)> {
    let head = range.split(';').next().unwrap_or("").trim();
    let num = |s: &str| s.trim().parse::<f64>().ok();
    for (op, lower, closed) in [
        ("≥ ", true, true),
        ("> ", true, false),
        ("≤ ", false, true),
        ("< ", false, false),
    ] {
        if let Some(rest) = head.strip_prefix(op) {
            let b = Bound {
                at: num(rest.split(' ').next()?)?,
                closed,
            };
            return Some(if lower {
                (Some(b), None)
            } else {
                (None, Some(b))
            });
        }
    }
    let open = head.chars().next()?;
    let close = head.chars().last()?;
    if !matches!(open, '[' | '(') || !matches!(close, ']' | ')') {
        return None;
    }
    let (a, b) = head[1..head.len() - 1].split_once(',')?;
    Some((
        Some(Bound {
            at: num(a)?,
            closed: open == '[',
        }),
        Some(Bound {
            at: num(b)?,
            closed: close == ']',
        }),
    ))
}

/// The value at a dotted path (`faults[]` is the first entry that has the rest), for setting.
fn slot<'a>(v: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    let (head, rest) = match path.split_once('.') {
        Some((h, r)) => (h, Some(r)),
        None => (path, None),
    };
    if let Some(key) = head.strip_suffix("[]") {
        let list = v.get_mut(key)?.as_array_mut()?;
        let i = list.iter().position(|e| {
            let mut e = e.clone();
            rest.is_some_and(|r| slot(&mut e, r).is_some())
        })?;
        return slot(&mut list[i], rest?);
    }
    let table = v.as_table_mut()?;
    match rest {
        None => table.get_mut(head),
        Some(r) => slot(table.get_mut(head)?, r),
    }
}

/// `v` with the field at `path` set to `x`, creating the tables on the way; `None` where the
/// field is not in `v` and cannot be added (an array of tables without it).
fn with(v: &Value, path: &str, x: Value) -> Option<Value> {
    let mut w = v.clone();
    if let Some(s) = slot(&mut w, path) {
        *s = x;
        return Some(w);
    }
    if path.contains("[]") {
        return None;
    }
    let mut cur = &mut w;
    let parts: Vec<&str> = path.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .as_table_mut()?
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(toml::Table::new()));
    }
    cur.as_table_mut()?
        .insert(parts[parts.len() - 1].to_string(), x);
    Some(w)
}

#[test]
fn every_numeric_range_is_enforced_at_its_bounds() {
    let all = every_scenario();
    let mut checked = 0;
    let mut wrong = Vec::new();
    for r in rows() {
        let Some((lower, upper)) = bounds(&r.range) else {
            continue;
        };
        // The first scenario that has the field (or, for a plain field, rect-square).
        let (origin, base, current) = all
            .iter()
            .find_map(|(name, v)| {
                let mut w = v.clone();
                slot(&mut w, &r.field).map(|x| (name.clone(), v.clone(), x.clone()))
            })
            .or_else(|| {
                let v = all[0].1.clone();
                let d = literal(&r.default)?;
                Some((all[0].0.clone(), v, d))
            })
            .unwrap_or_else(|| panic!("{}: no scenario to try its range on", r.field));
        let integer = current.is_integer();
        let outside = |b: Bound, below: bool| -> Value {
            let step = if integer {
                1.0
            } else {
                1e-6 * b.at.abs().max(1.0)
            };
            let x = match (b.closed, below) {
                (true, true) => b.at - step,
                (true, false) => b.at + step,
                (false, _) => b.at,
            };
            if integer {
                Value::Integer(x as i64)
            } else {
                Value::Float(x)
            }
        };
        let inside = |b: Bound, below: bool| -> Value {
            let step = if integer {
                1.0
            } else {
                1e-6 * b.at.abs().max(1.0)
            };
            let x = match (b.closed, below) {
                (true, _) => b.at,
                (false, true) => b.at + step,
                (false, false) => b.at - step,
            };
            if integer {
                Value::Integer(x as i64)
            } else {
                Value::Float(x)
            }
        };
        // Just inside each bound the field's own check passes: without conditions on other
        // fields (after a `;`) the value loads; with them, a refusal must be another one than
        // just outside the bound (digits aside), so a range written too wide fails too.
        let refusal = |x: &Value| -> Option<String> {
            let w = with(&base, &r.field, x.clone())
                .unwrap_or_else(|| panic!("{}: cannot set it in {origin}", r.field));
            Scenario::from_toml_str(&toml::to_string(&w).unwrap(), "range")
                .err()
                .map(|e| e.to_string().replace(|c: char| c.is_ascii_digit(), ""))
        };
        for (b, below) in [(lower, true), (upper, false)] {
            let Some(b) = b else { continue };
            let (x, out) = (inside(b, below), outside(b, below));
            match refusal(&x) {
                None => {}
                Some(e) if !r.range.contains(';') => wrong.push(format!(
                    "{} = {x} is inside the documented range {}, but {origin} refuses it: {e}",
                    r.field, r.range
                )),
                Some(e) if Some(&e) == refusal(&out).as_ref() => wrong.push(format!(
                    "{} = {x} is inside the documented range {}, but {origin} refuses it as it refuses {out}: {e}",
                    r.field, r.range
                )),
                Some(_) => {}
            }
            checked += 1;
        }
        let mut tries = Vec::new();
        if let Some(b) = lower {
            tries.push(outside(b, true));
        }
        if let Some(b) = upper {
            tries.push(outside(b, false));
        }
        for x in tries {
            // An unsigned field cannot even hold a negative number: the parser refuses it.
            let w = with(&base, &r.field, x.clone())
                .unwrap_or_else(|| panic!("{}: cannot set it in {origin}", r.field));
            let text = toml::to_string(&w).unwrap();
            match Scenario::from_toml_str(&text, "range") {
                Ok(_) => wrong.push(format!(
                    "{} = {x} is outside the documented range {}, but {origin} loads with it",
                    r.field, r.range
                )),
                Err(e) => {
                    let msg = e.to_string();
                    let leaf = r.field.rsplit('.').next().unwrap();
                    let section = r.field.split(['.', '[']).next().unwrap();
                    assert!(
                        msg.contains(leaf) || msg.contains(section),
                        "{} = {x}: the refusal names neither the field nor [{section}]: {msg}",
                        r.field
                    );
                }
            }
            checked += 1;
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert!(checked > 150, "only {checked} bounds checked");
}

#[test]
fn the_range_reader_reads_the_forms_used() {
    let b = |s| bounds(s).map(|(l, u)| (l.map(|b| (b.at, b.closed)), u.map(|b| (b.at, b.closed))));
    assert_eq!(b("> 0"), Some((Some((0.0, false)), None)));
    assert_eq!(b("≥ 1; ≤ x"), Some((Some((1.0, true)), None)));
    assert_eq!(
        b("(0, 0.01]; stable"),
        Some((Some((0.0, false)), Some((0.01, true))))
    );
    assert_eq!(b("[3, 16]"), Some((Some((3.0, true)), Some((16.0, true)))));
    assert_eq!(
        b("≤ 10; ≥ sample_period_s"),
        Some((None, Some((10.0, true))))
    );
    assert_eq!(b("finite"), None);
    assert_eq!(b("[0.01, time_limit]"), None);
}
