//! Every input honoured or refused, for arrays: any array of a scenario, in any section, made
//! longer than it was is either taken whole (a list: the loaded scenario holds the longer
//! array) or refused with an error naming the array; never cut back silently. The arrays are
//! found by walking the fully serialized scenario (every field, defaults included, and each
//! organizer's section as its config holds it), so a field added later is covered without
//! editing this test.

use proptest::prelude::*;
use scenario::Scenario;
use toml::Value;

/// The scenario with every field written out, organizer sections included.
fn full(s: &Scenario) -> Value {
    let mut v = Value::try_from(s).unwrap();
    let Ok(config) = s.organizer_config() else {
        return v;
    };
    let mut force = Value::try_from(config).unwrap();
    // The shared problem lives in `[organization.problem]`, not in the organizer's section.
    force.as_table_mut().unwrap().remove("problem");
    v["organization"]
        .as_table_mut()
        .unwrap()
        .insert("force".into(), force);
    v
}

/// Dotted paths (`a.b[2].c`) of every non-empty array in `v`, nested ones included.
fn array_paths(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                array_paths(x, &p, out);
            }
        }
        Value::Array(a) => {
            if !a.is_empty() {
                out.push(prefix.to_string());
            }
            for (i, x) in a.iter().enumerate() {
                array_paths(x, &format!("{prefix}[{i}]"), out);
            }
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, path: &str) -> &'a mut Value {
    let mut cur = v;
    for part in path.split('.') {
        let (key, idx) = match part.split_once('[') {
            Some((k, rest)) => (k, Some(rest)),
            None => (part, None),
        };
        cur = cur.get_mut(key).expect("key from the walk");
        if let Some(rest) = idx {
            for i in rest.split('[') {
                let i: usize = i.trim_end_matches(']').parse().expect("index");
                cur = cur.get_mut(i).expect("index from the walk");
            }
        }
    }
    cur
}

fn get<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    let mut cur = v;
    for part in path.split('.') {
        let (key, idx) = match part.split_once('[') {
            Some((k, rest)) => (k, Some(rest)),
            None => (part, None),
        };
        cur = cur.get(key)?;
        if let Some(rest) = idx {
            for i in rest.split('[') {
                cur = cur.get(i.trim_end_matches(']').parse::<usize>().ok()?)?;
            }
        }
    }
    Some(cur)
}

/// What became of the array at `path` lengthened to `len` in `w`.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// Loaded, the array held at its new length.
    Whole,
    /// Loaded, the array held shorter: the failure this test exists for.
    Cut,
    /// Refused; `cut_by_parser`: the parser alone would have cut it (a fixed-size field).
    Refused { error: String, cut_by_parser: bool },
}

fn held_len(s: &Scenario, path: &str) -> Option<usize> {
    get(&full(s), path).and_then(Value::as_array).map(Vec::len)
}

fn outcome(w: &Value, path: &str, len: usize) -> Outcome {
    let text = toml::to_string(w).unwrap();
    // Independent of the check under test: what the parser alone keeps of the array.
    let cut_by_parser = toml::from_str::<Scenario>(&text)
        .ok()
        .and_then(|s| held_len(&s, path))
        .is_some_and(|held| held != len);
    match Scenario::from_toml_str(&text, "test") {
        Ok(s) if held_len(&s, path) == Some(len) => Outcome::Whole,
        Ok(_) => Outcome::Cut,
        Err(e) => Outcome::Refused {
            error: e.to_string(),
            cut_by_parser,
        },
    }
}

/// Builds a scenario with the array at `path` given `extra` more elements, copies of `fill`
/// (or of its last element).
fn lengthened(v: &Value, path: &str, extra: usize, fill: Option<Value>) -> (Value, usize) {
    let mut w = v.clone();
    let a = at(&mut w, path).as_array_mut().unwrap();
    let last = a.last().unwrap().clone();
    let fill = match (fill, &last) {
        (Some(f), Value::Float(_)) => f,
        _ => last,
    };
    for _ in 0..extra {
        a.push(fill.clone());
    }
    let len = a.len();
    (w, len)
}

/// The scenarios walked: the paper's four and the files with faults and generalization cases.
fn scenarios() -> Vec<Scenario> {
    let mut out: Vec<Scenario> = scenario::builtin::BUILTIN
        .iter()
        .map(|(n, _)| scenario::builtin::builtin(n).unwrap())
        .collect();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    for dir in ["faults", "generalization"] {
        let mut files: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        out.extend(files.iter().map(|p| Scenario::load(p).unwrap()));
    }
    out
}

#[test]
fn the_full_walk_round_trips() {
    // The test below is only as good as its rewriting: the unchanged full value loads again and
    // holds every array at its length.
    for s in scenarios() {
        let v = full(&s);
        let mut paths = Vec::new();
        array_paths(&v, "", &mut paths);
        for p in &paths {
            let len = get(&v, p).unwrap().as_array().unwrap().len();
            assert_eq!(outcome(&v, p, len), Outcome::Whole, "{}: {p}", s.name);
        }
    }
}

#[test]
fn every_array_one_longer_is_taken_whole_or_refused_by_name() {
    let mut fixed = Vec::new();
    for s in scenarios() {
        let v = full(&s);
        let mut paths = Vec::new();
        array_paths(&v, "", &mut paths);
        assert!(paths.len() > 5, "{}: only {} arrays", s.name, paths.len());
        for path in &paths {
            let (w, len) = lengthened(&v, path, 1, None);
            match outcome(&w, path, len) {
                Outcome::Whole => {}
                Outcome::Cut => panic!("{}: {path} one longer was cut back", s.name),
                // A fixed-size field: refused for its length, by its name.
                Outcome::Refused {
                    error,
                    cut_by_parser: true,
                } => {
                    assert!(
                        error.contains(&format!("{path}:"))
                            && error.contains("where the field holds"),
                        "{}: {path} one longer: not refused by name for its length: {error}",
                        s.name
                    );
                    fixed.push(path.clone());
                }
                // A list whose extra entry is refused for what it says (a repeated pose, a
                // fifth start pose for four robots): the section is named.
                Outcome::Refused {
                    error,
                    cut_by_parser: false,
                } => {
                    let section = path.split(['.', '[']).next().unwrap();
                    assert!(
                        error.contains(section),
                        "{}: {path} one longer: the error does not name [{section}]: {error}",
                        s.name
                    );
                }
            }
        }
    }
    // Arrays that were once cut back silently are among those refused for their length.
    for name in [
        "lab.min",
        "lab.max",
        "robots.start[0]",
        "robot.allocation.q",
        "object.shape.vertices[0]",
    ] {
        assert!(
            fixed.iter().any(|p| p == name),
            "{name} not refused for its length"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Any number of extra elements of any value, in any array of any of the scenarios: taken
    /// whole or refused, never cut.
    #[test]
    fn longer_arrays_are_never_cut(
        pick_scenario in 0usize..100,
        pick_path in 0usize..10_000,
        extra in 1usize..5,
        value in proptest::num::f64::ANY,
    ) {
        let all = scenarios();
        let s = &all[pick_scenario % all.len()];
        let v = full(s);
        let mut paths = Vec::new();
        array_paths(&v, "", &mut paths);
        let path = &paths[pick_path % paths.len()];
        let (w, len) = lengthened(&v, path, extra, Some(Value::Float(value)));
        match outcome(&w, path, len) {
            Outcome::Cut => prop_assert!(false, "{}: {} cut", s.name, path),
            Outcome::Refused { error, cut_by_parser: true } => {
                prop_assert!(error.contains(&format!("{path}:")), "{}: {}", path, error)
            }
            _ => {}
        }
    }
}
