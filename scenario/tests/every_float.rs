//! NaN never switches a check off: every number of a scenario, in every section, set to NaN or
//! to ±∞ makes loading fail with the field's section named — found by walking the serialized
//! scenario, so a field added later is covered without editing this test; and no value at all,
//! float or integer, makes loading panic.

use scenario::Scenario;
use toml::Value;

/// Dotted paths of every float in `v` (array elements as `key[i]`).
fn float_paths(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Float(_) => out.push(prefix.to_string()),
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                float_paths(x, &p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                float_paths(x, &format!("{prefix}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// The value at a path produced by [`float_paths`].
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

fn every_float_of(name: &str) -> (Value, Vec<String>) {
    let s = scenario::builtin::builtin(name).unwrap();
    let v = Value::try_from(&s).unwrap();
    let mut paths = Vec::new();
    float_paths(&v, "", &mut paths);
    (v, paths)
}

#[test]
fn every_float_set_to_nan_or_infinity_is_refused() {
    for name in ["rect-square", "l-circle", "plus-sine"] {
        let (v, paths) = every_float_of(name);
        assert!(paths.len() > 100, "{name}: only {} floats", paths.len());
        let mut passed = Vec::new();
        for path in &paths {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut w = v.clone();
                *at(&mut w, path) = Value::Float(bad);
                let text = toml::to_string(&w).unwrap();
                match Scenario::from_toml_str(&text, "test") {
                    Ok(_) => passed.push(format!("{path} = {bad}")),
                    Err(e) => {
                        let section = path.split(['.', '[']).next().unwrap();
                        let msg = e.to_string();
                        assert!(
                            msg.contains(section) || msg.contains("path pose"),
                            "{name}: {path} = {bad}: the error does not name [{section}]: {msg}"
                        );
                    }
                }
            }
        }
        assert!(passed.is_empty(), "{name}: accepted {passed:#?}");
    }
}

#[test]
fn the_walk_round_trips() {
    // The test above is only as good as its rewriting: an unchanged value loads again.
    let (v, _) = every_float_of("rect-square");
    Scenario::from_toml_str(&toml::to_string(&v).unwrap(), "test").unwrap();
}

proptest::proptest! {
    /// Any value at all — huge, tiny, negative, subnormal, NaN — in any float of a scenario is
    /// either accepted or refused with an error: loading never panics.
    #[test]
    fn any_value_in_any_float_never_panics(
        pick in 0usize..10_000,
        value in proptest::num::f64::ANY,
    ) {
        let (v, paths) = every_float_of("l-circle");
        let path = &paths[pick % paths.len()];
        let mut w = v.clone();
        *at(&mut w, path) = Value::Float(value);
        let text = toml::to_string(&w).unwrap();
        let _ = Scenario::from_toml_str(&text, "test");
    }
}

/// Dotted paths of every integer in `v`.
fn integer_paths(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Integer(_) => out.push(prefix.to_string()),
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                integer_paths(x, &p, out);
            }
        }
        _ => {}
    }
}

/// Loading builds the run's parts once: an integer that would make one of them overflow or
/// allocate without bound aborts the test here.
#[test]
fn extreme_integers_never_panic() {
    let s = scenario::builtin::builtin("l-circle").unwrap();
    let v = Value::try_from(&s).unwrap();
    let mut paths = Vec::new();
    integer_paths(&v, "", &mut paths);
    assert!(paths.len() > 5, "{paths:?}");
    for path in &paths {
        for value in [0, 1, i64::from(u32::MAX), i64::MAX] {
            let mut w = v.clone();
            *at(&mut w, path) = Value::Integer(value);
            let text = toml::to_string(&w).unwrap();
            let _ = Scenario::from_toml_str(&text, "test");
        }
    }
}
