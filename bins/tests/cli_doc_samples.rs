//! The samples of docs/cli.md are what the commands print. A ```` ```console ```` block under a
//! `<!-- sample -->` line is run here, command by command (`$ …` lines, in one shell from the
//! repository root, with the built binaries first on `PATH`), and compared with the text below
//! each command; blocks marked `<!-- sample: slow -->` (whole runs) are run only when
//! `COTRANSPORT_SAMPLES_SLOW=1`, those marked `<!-- sample: lcm -->` (real-time launches over
//! LCM, the robot binary: feature `lcm`) only when `COTRANSPORT_SAMPLES_LCM=1`. With `COTRANSPORT_BLESS=1` the
//! file is rewritten with what the commands printed instead: `scripts/cli-samples.sh` does both.

use std::path::{Path, PathBuf};
use std::process::Command;

const DOC: &str = "docs/cli.md";
const MARK: &str = "<!-- sample -->";
const MARK_SLOW: &str = "<!-- sample: slow -->";
const MARK_LCM: &str = "<!-- sample: lcm -->";
/// Separates the outputs of a block's commands in the shell's output.
const SEPARATOR: &str = "\u{1e}cli-sample\u{1e}";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn flag(name: &str) -> bool {
    std::env::var(name).is_ok_and(|v| v == "1")
}

/// One marked block: where its lines are in the file, and its commands.
#[derive(Debug)]
struct Block {
    slow: bool,
    lcm: bool,
    /// Index of the first line after ```` ```console ````.
    first: usize,
    /// Index of the closing ```` ``` ````.
    end: usize,
    commands: Vec<String>,
}

fn blocks(lines: &[&str]) -> Vec<Block> {
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let (slow, lcm) = match l.trim() {
            MARK => (false, false),
            MARK_SLOW => (true, false),
            MARK_LCM => (false, true),
            _ => continue,
        };
        assert_eq!(
            lines.get(i + 1).map(|l| l.trim()),
            Some("```console"),
            "{DOC}:{}: a sample mark stands right above a ```console block",
            i + 1
        );
        let first = i + 2;
        let end = first
            + lines[first..]
                .iter()
                .position(|l| l.trim() == "```")
                .unwrap_or_else(|| panic!("{DOC}:{}: the sample block is not closed", i + 1));
        let commands: Vec<String> = lines[first..end]
            .iter()
            .filter_map(|l| l.strip_prefix("$ ").map(str::to_string))
            .collect();
        assert!(
            lines.get(first).is_some_and(|l| l.starts_with("$ ")),
            "{DOC}:{}: a sample block starts with a command",
            first + 1
        );
        out.push(Block {
            slow,
            lcm,
            first,
            end,
            commands,
        });
    }
    out
}

/// The block's text as the commands print it now.
fn run(block: &Block) -> Vec<String> {
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_cotransport"))
        .parent()
        .expect("the binary is in a folder")
        .to_path_buf();
    let path = std::env::join_paths(std::iter::once(bin_dir).chain(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    )))
    .unwrap();
    // One shell, so `echo $?` sees the status of the command before it.
    let mut script = String::new();
    for c in &block.commands {
        script.push_str(&format!(
            "{c} 2>&1; __status=$?; printf '{SEPARATOR}\\n'; (exit $__status)\n"
        ));
    }
    let out = Command::new("sh")
        .arg("-c")
        .arg(&script)
        .current_dir(root())
        .env("PATH", path)
        .env_remove("RUST_LOG")
        .env("NO_COLOR", "1")
        .output()
        .expect("sh runs");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let outputs: Vec<&str> = text.split(&format!("{SEPARATOR}\n")).collect();
    assert_eq!(
        outputs.len(),
        block.commands.len() + 1,
        "the shell did not run every command of the block: {text}"
    );
    let mut lines = Vec::new();
    for (c, o) in block.commands.iter().zip(&outputs) {
        lines.push(format!("$ {c}"));
        lines.extend(o.lines().map(|l| l.trim_end().to_string()));
    }
    lines
}

#[test]
fn the_samples_are_what_the_commands_print() {
    let path = root().join(DOC);
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let blocks = blocks(&lines);
    assert!(
        blocks.iter().filter(|b| !b.slow && !b.lcm).count() >= 3,
        "{blocks:?}"
    );
    let bless = flag("COTRANSPORT_BLESS");
    let (slow, lcm) = (
        flag("COTRANSPORT_SAMPLES_SLOW"),
        flag("COTRANSPORT_SAMPLES_LCM"),
    );
    let mut rewritten: Vec<String> = Vec::new();
    let mut next = 0;
    let mut stale = Vec::new();
    for b in &blocks {
        rewritten.extend(lines[next..b.first].iter().map(|l| l.to_string()));
        let written: Vec<String> = lines[b.first..b.end]
            .iter()
            .map(|l| l.to_string())
            .collect();
        let now = if (b.slow && !slow) || (b.lcm && !lcm) {
            written.clone()
        } else {
            run(b)
        };
        if now != written {
            stale.push(format!(
                "{DOC}:{}: `{}`\n--- written\n{}\n--- printed now\n{}",
                b.first + 1,
                b.commands[0],
                written.join("\n"),
                now.join("\n")
            ));
        }
        rewritten.extend(now);
        next = b.end;
    }
    rewritten.extend(lines[next..].iter().map(|l| l.to_string()));
    if bless {
        std::fs::write(&path, rewritten.join("\n") + "\n").unwrap();
    } else {
        assert!(
            stale.is_empty(),
            "samples of {DOC} differ from what the commands print (regenerate them with scripts/cli-samples.sh):\n{}",
            stale.join("\n\n")
        );
    }
}

#[test]
fn the_block_reader_finds_marked_blocks_only() {
    let doc = "text\n<!-- sample -->\n```console\n$ a\nout\n$ b\n```\n```console\n$ c\n```\n<!-- sample: slow -->\n```console\n$ d\n```\n<!-- sample: lcm -->\n```console\n$ e\n```\n";
    let lines: Vec<&str> = doc.lines().collect();
    let b = blocks(&lines);
    assert_eq!(b.len(), 3);
    assert_eq!(b[0].commands, ["a", "b"]);
    assert!(!b[0].slow && b[1].slow && b[2].lcm && !b[2].slow);
    assert_eq!(lines[b[0].end], "```");
    assert_eq!(b[1].commands, ["d"]);
}
