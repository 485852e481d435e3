//! No crate of the workspace (the members of the root `Cargo.toml`) has a circle among its
//! top-level modules: module `a` using module `b` while `b` uses `a`, directly or through a chain. A circle makes a newcomer read every module on
//! it to change any one of them; what two modules share belongs in a lower module both use.
//!
//! The graph is read from the source text, not from the compiler, so it stays simple:
//!
//! - a *module* is a top-level module of a crate, `src/x.rs` or `src/x/` (with its submodules);
//!   `src/bin/` holds other crates and is left out;
//! - an *edge* `a → b` is a file of `a` naming `crate::b` (in a `use`, a `use crate::{b, …}` group
//!   or any path), or `super::b` from a file (or inline module) directly under the crate root;
//!   `super::` deeper down stays inside `a`;
//! - comments, string and character literals and `#[cfg(test)]` items are skipped: a module's
//!   tests may use anything (a `mod tests` with `use super::*` is no circle), and an out-of-line
//!   `#[cfg(test)] mod tests;` leaves its file out too;
//! - a name re-exported at the crate root (`crate::Thing`) is no edge: only module names count.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

#[path = "support/workspace.rs"]
mod workspace;
use workspace::{members, workspace_root};

/// Edges of a crate's module graph: from a module to the modules it uses, each with the files
/// (relative to `src/`) that make the edge, so a failure says where to look.
type Graph = BTreeMap<String, BTreeMap<String, BTreeSet<String>>>;

/// Every `.rs` file under `dir`, as (path relative to `dir` with `/` separators, text).
fn rust_files(dir: &Path) -> Vec<(String, String)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
        let mut entries: Vec<PathBuf> = fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.expect("a directory entry").path())
            .collect();
        entries.sort();
        for path in entries {
            if path.is_dir() {
                walk(root, &path, out);
            } else if path.extension().is_some_and(|x| x == "rs") {
                let relative = path.strip_prefix(root).expect("under the root");
                let relative: Vec<String> = relative
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                let text =
                    fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                out.push((relative.join("/"), text));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out
}

/// The module path of a file relative to `src/`: `lib.rs` is the root (empty), `a.rs` and
/// `a/mod.rs` are `[a]`, `a/b.rs` is `[a, b]`. `None` for `bin/`, whose files are other crates.
fn module_path(file: &str) -> Option<Vec<String>> {
    let mut parts: Vec<String> = file.split('/').map(str::to_string).collect();
    if parts.len() > 1 && parts[0] == "bin" {
        return None;
    }
    let last = parts.pop().expect("a file name");
    let stem = last.strip_suffix(".rs").expect("a .rs file");
    if parts.is_empty() && (stem == "lib" || stem == "main") {
        return Some(Vec::new());
    }
    if stem != "mod" {
        parts.push(stem.to_string());
    }
    Some(parts)
}

/// `src` with comments and string and character literals blanked out, so a path in a doc
/// comment or a message is no dependency. Line breaks stay.
fn strip(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push(' ');
        } else if c[i] == 'r'
            && (i == 0 || !ident(c[i - 1]) || (c[i - 1] == 'b' && (i == 1 || !ident(c[i - 2]))))
            && {
                let mut j = i + 1;
                while j < c.len() && c[j] == '#' {
                    j += 1;
                }
                c.get(j) == Some(&'"')
            }
        {
            let mut hashes = 0;
            i += 1;
            while c[i] == '#' {
                hashes += 1;
                i += 1;
            }
            i += 1;
            loop {
                if i >= c.len() {
                    break;
                }
                if c[i] == '"' && (1..=hashes).all(|k| c.get(i + k) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                i += 1;
            }
            out.push(' ');
        } else if c[i] == '\'' && next == Some('\\') {
            i += 2;
            while i < c.len() && c[i] != '\'' {
                i += 1;
            }
            i += 1;
            out.push(' ');
        } else if c[i] == '\'' && c.get(i + 2) == Some(&'\'') {
            i += 3;
            out.push(' ');
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Identifiers, `::` and single punctuation characters of stripped source.
fn tokens(code: &str) -> Vec<String> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if c[i].is_alphabetic() || c[i] == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(c[start..i].iter().collect());
        } else if c[i] == ':' && c.get(i + 1) == Some(&':') {
            out.push("::".to_string());
            i += 2;
        } else if c[i].is_whitespace() {
            i += 1;
        } else {
            out.push(c[i].to_string());
            i += 1;
        }
    }
    out
}

/// `tokens` without the items marked `#[cfg(test)]`, and the names of the out-of-line modules
/// among them (`#[cfg(test)] mod tests;`), whose files are tests too.
fn without_test_items(tokens: &[String]) -> (Vec<String>, Vec<String>) {
    const MARK: [&str; 7] = ["#", "[", "cfg", "(", "test", ")", "]"];
    let mut kept = Vec::new();
    let mut test_modules = Vec::new();
    let mut i = 0;
    while i < tokens.len() {
        if !tokens[i..].iter().take(MARK.len()).eq(MARK.iter()) {
            kept.push(tokens[i].clone());
            i += 1;
            continue;
        }
        // Skip the item: up to a `;` outside brackets, or through its `{ … }` body.
        let start = i + MARK.len();
        let mut depth = 0i32;
        let mut j = start;
        while j < tokens.len() {
            match tokens[j].as_str() {
                "(" | "[" => depth += 1,
                ")" | "]" => depth -= 1,
                ";" if depth == 0 => break,
                "{" if depth == 0 => {
                    let mut braces = 0;
                    while j < tokens.len() {
                        match tokens[j].as_str() {
                            "{" => braces += 1,
                            "}" => {
                                braces -= 1;
                                if braces == 0 {
                                    break;
                                }
                            }
                            _ => {}
                        }
                        j += 1;
                    }
                    break;
                }
                _ => {}
            }
            j += 1;
        }
        let item = &tokens[start..j.min(tokens.len())];
        if let Some(m) = item.iter().position(|t| t == "mod")
            && tokens.get(j).is_some_and(|t| t == ";")
            && let Some(name) = item.get(m + 1)
        {
            test_modules.push(name.clone());
        }
        i = j + 1;
    }
    (kept, test_modules)
}

/// The first segments of the paths that leave the module at `depth` (1 for a file directly under
/// `src/`) for the crate root: `crate::x`, each entry of `crate::{x, y::z}`, and `super::x` when
/// the `super`s climb to the root. Inline `mod m { … }` blocks count one level deeper.
fn root_mentions(tokens: &[String], depth: usize) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    // Brace depths at which the open inline modules began.
    let mut inline: Vec<usize> = Vec::new();
    let mut braces = 0;
    let mut i = 0;
    while i < tokens.len() {
        let t = tokens[i].as_str();
        match t {
            "{" => {
                if i >= 2 && tokens[i - 2] == "mod" {
                    inline.push(braces);
                }
                braces += 1;
            }
            "}" => {
                braces -= 1;
                if inline.last() == Some(&braces) {
                    inline.pop();
                }
            }
            _ => {}
        }
        let after_path = i > 0 && tokens[i - 1] == "::";
        if (t == "crate" || t == "super") && !after_path {
            let mut supers = 0;
            let mut j = i;
            while tokens.get(j).is_some_and(|x| x == "super")
                && tokens.get(j + 1).is_some_and(|x| x == "::")
            {
                supers += 1;
                j += 2;
            }
            let to_root = if t == "crate" {
                tokens
                    .get(i + 1)
                    .is_some_and(|x| x == "::")
                    .then_some(i + 2)
            } else if supers > 0 && supers == depth + inline.len() {
                Some(j)
            } else {
                None
            };
            if let Some(k) = to_root {
                found.extend(path_heads(tokens, k));
            }
        }
        i += 1;
    }
    found
}

/// The first identifiers of the path at `tokens[k]`: the identifier itself, or each entry of a
/// `{ … }` group.
fn path_heads(tokens: &[String], k: usize) -> Vec<String> {
    let is_ident = |t: &str| t.starts_with(|c: char| c.is_alphabetic() || c == '_');
    match tokens.get(k).map(String::as_str) {
        Some("{") => {
            let mut heads = Vec::new();
            let mut depth = 0;
            let mut expect_head = false;
            for t in &tokens[k..] {
                match t.as_str() {
                    "{" => {
                        depth += 1;
                        expect_head = depth == 1;
                    }
                    "}" => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    "," if depth == 1 => expect_head = true,
                    t if expect_head => {
                        if is_ident(t) {
                            heads.push(t.to_string());
                        }
                        expect_head = false;
                    }
                    _ => {}
                }
            }
            heads
        }
        Some(t) if is_ident(t) => vec![t.to_string()],
        _ => Vec::new(),
    }
}

/// One file of a crate, read: where it sits in the module tree and its code.
struct Parsed<'a> {
    /// Path relative to `src/`.
    file: &'a str,
    /// Module path ([`module_path`]).
    path: Vec<String>,
    /// Tokens, test items left out.
    code: Vec<String>,
    /// Its out-of-line test modules' names.
    test_modules: Vec<String>,
}

/// The module graph of a crate from its files under `src/`, as (relative path, text).
fn module_graph(files: &[(String, String)]) -> Graph {
    let parsed: Vec<Parsed> = files
        .iter()
        .filter_map(|(file, text)| {
            let path = module_path(file)?;
            let (code, test_modules) = without_test_items(&tokens(&strip(text)));
            Some(Parsed {
                file,
                path,
                code,
                test_modules,
            })
        })
        .collect();
    let test_paths: Vec<Vec<String>> = parsed
        .iter()
        .flat_map(|p| {
            p.test_modules.iter().map(|t| {
                let mut test = p.path.clone();
                test.push(t.clone());
                test
            })
        })
        .collect();
    let modules: BTreeSet<&str> = parsed
        .iter()
        .filter_map(|p| p.path.first().map(String::as_str))
        .collect();
    let mut graph = Graph::new();
    for Parsed {
        file, path, code, ..
    } in &parsed
    {
        let Some(module) = path.first() else { continue };
        if test_paths.iter().any(|t| path.starts_with(t)) {
            continue;
        }
        graph.entry(module.clone()).or_default();
        for used in root_mentions(code, path.len()) {
            if used != *module && modules.contains(used.as_str()) {
                graph
                    .entry(module.clone())
                    .or_default()
                    .entry(used)
                    .or_default()
                    .insert(file.to_string());
            }
        }
    }
    graph
}

/// The modules reachable from `from`, following edges.
fn reachable(graph: &Graph, from: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![from.to_string()];
    while let Some(m) = stack.pop() {
        for next in graph.get(&m).into_iter().flat_map(|e| e.keys()) {
            if seen.insert(next.clone()) {
                stack.push(next.clone());
            }
        }
    }
    seen
}

/// The modules on a circle with `module` (its strongly connected component), `module` among them
/// when there is one.
fn group_of(graph: &Graph, module: &str) -> BTreeSet<String> {
    reachable(graph, module)
        .into_iter()
        .filter(|m| reachable(graph, m).contains(module))
        .collect()
}

/// One circle for each group of modules that reach one another: the shortest one through the
/// group's first module, closed (that module again at the end).
fn cycles(graph: &Graph) -> Vec<Vec<String>> {
    let mut grouped = BTreeSet::new();
    let mut found = Vec::new();
    for start in graph.keys() {
        if grouped.contains(start) {
            continue;
        }
        let group = group_of(graph, start);
        if group.is_empty() {
            continue;
        }
        grouped.extend(group.iter().cloned());
        // Breadth-first from `start` inside the group, back to `start`.
        let mut previous: BTreeMap<String, String> = BTreeMap::new();
        let mut queue = std::collections::VecDeque::from([start.clone()]);
        'search: while let Some(m) = queue.pop_front() {
            for next in graph[&m].keys() {
                if next == start {
                    let mut circle = vec![m.clone()];
                    while let Some(p) = previous.get(circle.last().expect("not empty")) {
                        circle.push(p.clone());
                    }
                    circle.reverse();
                    circle.push(start.clone());
                    found.push(circle);
                    break 'search;
                }
                if group.contains(next) && !previous.contains_key(next) {
                    previous.insert(next.clone(), m.clone());
                    queue.push_back(next.clone());
                }
            }
        }
    }
    found
}

/// A circle as `a → b → a`, each edge with the files that make it.
fn describe(graph: &Graph, circle: &[String]) -> String {
    let mut text = circle.join(" → ");
    for pair in circle.windows(2) {
        let files: Vec<&str> = graph[&pair[0]][&pair[1]]
            .iter()
            .map(String::as_str)
            .collect();
        text.push_str(&format!(
            "\n    {} → {}: {}",
            pair[0],
            pair[1],
            files.join(", ")
        ));
    }
    text
}

#[test]
fn no_crate_has_a_module_circle() {
    let root = workspace_root();
    let manifest = fs::read_to_string(root.join("Cargo.toml")).expect("the root Cargo.toml");
    let members = members(&manifest);
    assert!(members.len() > 1, "the workspace lists its members");
    let mut circles = Vec::new();
    let mut edges = 0;
    for member in &members {
        let src = root.join(member).join("src");
        if !src.is_dir() {
            continue;
        }
        let graph = module_graph(&rust_files(&src));
        edges += graph.values().map(BTreeMap::len).sum::<usize>();
        for circle in cycles(&graph) {
            let group = group_of(&graph, &circle[0]);
            let group: Vec<&str> = group.iter().map(String::as_str).collect();
            circles.push(format!(
                "{member}: {{{}}} reach one another, as in {}",
                group.join(", "),
                describe(&graph, &circle)
            ));
        }
    }
    // A reader that sees no use at all would pass every crate.
    assert!(
        edges > 0,
        "no module of any crate uses another: the reader is broken"
    );
    assert!(
        circles.is_empty(),
        "module circles; move what the modules share into a lower module both use:\n{}",
        circles.join("\n")
    );
}

/// Hand-made crate sources: (file under `src/`, text).
fn crate_of(files: &[(&str, &str)]) -> Vec<(String, String)> {
    files
        .iter()
        .map(|(f, t)| (f.to_string(), t.to_string()))
        .collect()
}

#[test]
fn a_two_module_circle_is_found() {
    let files = crate_of(&[
        ("lib.rs", "pub mod a;\npub mod b;\n"),
        ("a.rs", "use crate::b::B;\npub struct A;\n"),
        ("b/mod.rs", "mod inner;\n"),
        ("b/inner.rs", "pub fn f() -> crate::a::A { crate::a::A }\n"),
    ]);
    let graph = module_graph(&files);
    assert_eq!(cycles(&graph), vec![vec!["a", "b", "a"]]);
    assert!(describe(&graph, &["a".into(), "b".into(), "a".into()]).contains("b/inner.rs"));
}

#[test]
fn a_circle_through_a_chain_and_a_group_import_is_found() {
    let files = crate_of(&[
        ("a.rs", "use crate::{b::B, c};\n"),
        ("b.rs", "use crate::c::C;\n"),
        ("c.rs", "pub(crate) use super::a::A;\n"),
        ("d.rs", "use crate::a;\n"),
    ]);
    let graph = module_graph(&files);
    assert_eq!(cycles(&graph), vec![vec!["a", "c", "a"]]);
    let members: BTreeSet<&str> = graph.keys().map(String::as_str).collect();
    assert_eq!(members, BTreeSet::from(["a", "b", "c", "d"]));
}

#[test]
fn a_layered_crate_passes() {
    let files = crate_of(&[
        (
            "lib.rs",
            "pub mod grid;\npub mod escape;\npub mod navigation;\n",
        ),
        ("grid.rs", "pub struct Grid;\n"),
        ("escape.rs", "use crate::grid::Grid;\n"),
        (
            "navigation/mod.rs",
            "pub use crate::grid::Grid;\nuse crate::escape;\nmod plan;\n",
        ),
        // `super::` below the top level stays inside the module.
        (
            "navigation/plan.rs",
            "use super::Grid;\nuse super::super::grid;\n",
        ),
    ]);
    let graph = module_graph(&files);
    assert!(cycles(&graph).is_empty(), "{graph:?}");
    assert_eq!(graph["navigation"].len(), 2, "{graph:?}");
}

#[test]
fn comments_strings_and_tests_are_no_edges() {
    let files = crate_of(&[
        ("a.rs", "use crate::b;\n"),
        (
            "b.rs",
            concat!(
                "//! Used by [`crate::a`].\n",
                "/* crate::a /* nested */ crate::a */\n",
                "const S: &str = \"crate::a\";\n",
                "const R: &str = r#\"crate::a \"quoted\"\"#;\n",
                "const C: char = '\"';\n",
                "fn f<'a>(x: &'a str) -> &'a str { x }\n",
                "#[cfg(test)]\nmod tests {\n    use super::*;\n    use crate::a;\n}\n",
                "#[cfg(test)]\nmod more;\n",
            ),
        ),
        ("b/more.rs", "use crate::a;\n"),
    ]);
    let graph = module_graph(&files);
    assert!(cycles(&graph).is_empty(), "{graph:?}");
    assert!(graph["b"].is_empty(), "{graph:?}");
}

#[test]
fn super_from_an_inline_module_climbs_one_level_more() {
    let files = crate_of(&[
        (
            "a.rs",
            "use crate::b;\npub mod inner {\n    use super::super::b;\n}\n",
        ),
        (
            "b.rs",
            "pub mod inner {\n    use super::a;\n}\nuse super::a::A;\n",
        ),
    ]);
    let graph = module_graph(&files);
    // `super::a` inside `b::inner` is `b::a`, no module; `super::a` in `b` is the crate's `a`.
    assert_eq!(cycles(&graph), vec![vec!["a", "b", "a"]]);
    assert_eq!(graph["b"]["a"].len(), 1);
}

#[test]
fn the_root_manifest_members_are_read() {
    let names = members("[workspace]\nmembers = [\n    \"geometry\",\n    \"bins\",\n]\n");
    assert_eq!(names, vec!["geometry", "bins"]);
}
