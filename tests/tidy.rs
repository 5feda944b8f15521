//! Tidy: the house rules a reviewer would otherwise check by hand.
//!
//! - No source file holds more than [`MAX_FILE_LINES`] lines of code
//!   outside its `#[cfg(test)]` module (test files aside).
//! - No function is longer than [`MAX_FN_LINES`] lines, except those in
//!   [`LONG_FUNCTIONS`]: the ones left to cut, which may only shrink (a
//!   listed function that is short now must leave the list).

use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 600;
const MAX_FN_LINES: usize = 80;

/// Functions still over [`MAX_FN_LINES`]: (file under the workspace, name).
const LONG_FUNCTIONS: &[(&str, &str)] = &[
    ("crates/hexnav-bag/src/metadata_yaml.rs", "parse"),
    ("crates/hexnav-bag/src/reader/files.rs", "resolve_files"),
    ("crates/hexnav-bag/src/record_stream/chunk.rs", "decode"),
    ("crates/hexnav-bag/src/record_stream/mod.rs", "next_step"),
    (
        "crates/hexnav-core/src/capability/weights.rs",
        "from_safetensors",
    ),
    ("crates/hexnav-core/src/env/terrain.rs", "generate"),
    ("crates/hexnav-core/src/kernels/mod.rs", "from_model_except"),
    (
        "crates/hexnav-core/src/kernels/overrides.rs",
        "override_outcomes_keyed",
    ),
    ("crates/hexnav-core/src/value_iteration.rs", "prioritised"),
    ("crates/hexnav-formats/src/gppn.rs", "parse_split"),
    ("crates/hexnav-formats/src/map_server.rs", "parse_map_yaml"),
    ("crates/hexnav-formats/src/npy/read.rs", "read_npy_from"),
    ("crates/hexnav-formats/src/pcd/mod.rs", "parse_pcd"),
    (
        "crates/hexnav-formats/src/terrain_npz.rs",
        "parse_terrain_npz",
    ),
    ("crates/hexnav-replay/src/lib.rs", "replay"),
    ("crates/hexnav-ros/src/node/mod.rs", "run"),
    ("crates/hexnav-ros/src/peer.rs", "play"),
    ("crates/hexnav-train/src/from_bags.rs", "collect_bag"),
    ("crates/hexnav-train/src/imitation/mod.rs", "train"),
    (
        "crates/hexnav-train/src/supervised/mod.rs",
        "train_with_recorded",
    ),
    ("src/commands/eval.rs", "run"),
    ("src/commands/learning_curves.rs", "run"),
    ("src/commands/plan.rs", "run"),
    ("src/commands/sim.rs", "run"),
    ("src/commands/train.rs", "run"),
    ("src/plot.rs", "learning_curves_png"),
    ("src/render.rs", "render_run"),
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every source file of the workspace's crates and of the binary.
fn sources() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&root().join("src"), &mut out);
    for krate in std::fs::read_dir(root().join("crates")).unwrap().flatten() {
        walk(&krate.path().join("src"), &mut out);
    }
    out.sort();
    assert!(out.len() > 50, "found only {} sources", out.len());
    out
}

fn relative(p: &Path) -> String {
    p.strip_prefix(root()).unwrap().display().to_string()
}

/// The lines before the file's test module (all of them without one).
fn code_lines(text: &str) -> Vec<&str> {
    text.lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .collect()
}

fn is_test_file(p: &Path) -> bool {
    p.file_name().is_some_and(|n| n == "tests.rs")
}

/// Braces of one line outside comments, strings and char literals: (+1
/// for `{`, -1 for `}`), and whether a block comment is still open.
fn braces(line: &str, mut in_block_comment: bool) -> (i64, bool) {
    let b = line.as_bytes();
    let (mut i, mut depth) = (0, 0i64);
    let mut in_string = false;
    while i < b.len() {
        let c = b[i];
        if in_block_comment {
            if c == b'*' && b.get(i + 1) == Some(&b'/') {
                in_block_comment = false;
                i += 1;
            }
        } else if in_string {
            if c == b'\\' {
                i += 1;
            } else if c == b'"' {
                in_string = false;
            }
        } else if c == b'/' && b.get(i + 1) == Some(&b'/') {
            break;
        } else if c == b'/' && b.get(i + 1) == Some(&b'*') {
            in_block_comment = true;
            i += 1;
        } else if c == b'"' {
            in_string = true;
        } else if c == b'\'' {
            // A char literal ('x', '\n', '\''), not a lifetime.
            if b.get(i + 1) == Some(&b'\\') {
                if let Some(end) = b[i + 2..].iter().position(|&x| x == b'\'') {
                    i += 2 + end;
                }
            } else if b.get(i + 2) == Some(&b'\'') {
                i += 2;
            }
        } else if c == b'{' {
            depth += 1;
        } else if c == b'}' {
            depth -= 1;
        }
        i += 1;
    }
    (depth, in_block_comment)
}

/// (name, first line, length in lines) of every function with a body in
/// `lines`.
fn functions(lines: &[&str]) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let t = lines[i].trim_start();
        let t = t
            .strip_prefix("pub(crate) ")
            .or_else(|| t.strip_prefix("pub(super) "))
            .or_else(|| t.strip_prefix("pub "))
            .unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        let t = t.strip_prefix("async ").unwrap_or(t);
        let Some(rest) = t.strip_prefix("fn ") else {
            i += 1;
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let (mut depth, mut comment, mut opened) = (0i64, false, false);
        let mut j = i;
        while j < lines.len() {
            let (d, c) = braces(lines[j], comment);
            comment = c;
            if d != 0 || lines[j].contains('{') {
                opened |= lines[j].contains('{');
            }
            depth += d;
            if opened && depth <= 0 {
                break;
            }
            if !opened && lines[j].trim_end().ends_with(';') {
                break;
            }
            j += 1;
        }
        if opened {
            out.push((name, i + 1, j - i + 1));
            i = j + 1;
        } else {
            i += 1;
        }
    }
    out
}

#[test]
fn no_source_file_is_over_600_lines_of_code() {
    let long: Vec<String> = sources()
        .iter()
        .filter(|p| !is_test_file(p))
        .filter_map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            let n = code_lines(&text).len();
            (n > MAX_FILE_LINES).then(|| format!("{} ({n} lines)", relative(p)))
        })
        .collect();
    assert!(
        long.is_empty(),
        "over {MAX_FILE_LINES} lines outside tests: {long:#?}"
    );
}

#[test]
fn no_function_is_over_80_lines_but_the_listed_ones() {
    let mut new_long = Vec::new();
    let mut listed_found = Vec::new();
    for p in sources().iter().filter(|p| !is_test_file(p)) {
        let text = std::fs::read_to_string(p).unwrap();
        let rel = relative(p);
        for (name, line, len) in functions(&code_lines(&text)) {
            let listed = LONG_FUNCTIONS.contains(&(rel.as_str(), name.as_str()));
            if len > MAX_FN_LINES {
                if listed {
                    listed_found.push((rel.clone(), name.clone()));
                } else {
                    new_long.push(format!("{rel}:{line} {name} ({len} lines)"));
                }
            }
        }
    }
    assert!(
        new_long.is_empty(),
        "functions over {MAX_FN_LINES} lines: {new_long:#?}"
    );
    let stale: Vec<_> = LONG_FUNCTIONS
        .iter()
        .filter(|(f, n)| !listed_found.iter().any(|(lf, ln)| lf == f && ln == n))
        .collect();
    assert!(
        stale.is_empty(),
        "listed as long but now short (or gone): take them off LONG_FUNCTIONS: {stale:?}"
    );
}

#[test]
fn the_function_finder_sees_bodies_not_strings_or_comments() {
    let src = [
        "fn one() {",
        "    let s = \"}}}\"; // }",
        "    let c = '}';",
        "    /* } */",
        "}",
        "pub(super) fn two(x: &'static str) -> u8 {",
        "    0",
        "}",
        "fn declared();",
    ];
    let found = functions(&src);
    assert_eq!(
        found,
        vec![("one".to_string(), 1, 5), ("two".to_string(), 6, 3)]
    );
}
