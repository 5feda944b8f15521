//! Tidy: the house rules a reviewer would otherwise check by hand.
//!
//! - No source file holds more than [`MAX_FILE_LINES`] lines of code
//!   outside its `#[cfg(test)]` module (test files aside).
//! - No function is longer than [`MAX_FN_LINES`] lines.
//! - Each crate (and the binary) has one public error type: an enum of
//!   kinds, not a family of types.

use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 600;
const MAX_FN_LINES: usize = 80;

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

/// The file's lines outside its `#[cfg(test)]` items (wherever they are).
fn code_lines(text: &str) -> Vec<&str> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim_start().starts_with("#[cfg(test)]") {
            // The attribute and the item it guards, to its closing brace (or
            // its `;` for `mod tests;`).
            i = item_end(&lines, i + 1).1 + 1;
            continue;
        }
        out.push(lines[i]);
        i += 1;
    }
    out
}

/// Where the item starting at line `start` ends: (true, its closing brace's
/// line) for one with a body, (false, the line of its `;`) for one without.
fn item_end(lines: &[&str], start: usize) -> (bool, usize) {
    let (mut depth, mut comment, mut opened) = (0i64, false, false);
    let mut j = start;
    while j < lines.len() {
        let (d, c) = braces(lines[j], comment);
        comment = c;
        opened |= lines[j].contains('{');
        depth += d;
        if opened && depth <= 0 {
            return (true, j);
        }
        if !opened && lines[j].trim_end().ends_with(';') {
            return (false, j);
        }
        j += 1;
    }
    (opened, lines.len().saturating_sub(1))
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
        match item_end(lines, i) {
            (true, end) => {
                out.push((name, i + 1, end - i + 1));
                i = end + 1;
            }
            (false, _) => i += 1,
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
fn no_function_is_over_80_lines() {
    let mut long = Vec::new();
    let mut seen = 0;
    for p in sources().iter().filter(|p| !is_test_file(p)) {
        let text = std::fs::read_to_string(p).unwrap();
        let rel = relative(p);
        for (name, line, len) in functions(&code_lines(&text)) {
            seen += 1;
            if len > MAX_FN_LINES {
                long.push(format!("{rel}:{line} {name} ({len} lines)"));
            }
        }
    }
    assert!(seen > 500, "found only {seen} functions");
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines: {long:#?}"
    );
}

/// The public error types declared in `lines` (`pub enum|struct ...Error`
/// that derive or implement an error: a name ending in `Error`).
fn error_types(lines: &[&str]) -> Vec<String> {
    lines
        .iter()
        .filter_map(|l| {
            let rest = l.trim_start().strip_prefix("pub ")?;
            let rest = rest
                .strip_prefix("enum ")
                .or_else(|| rest.strip_prefix("struct "))?;
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            name.ends_with("Error").then_some(name)
        })
        .collect()
}

#[test]
fn each_crate_has_one_error_type() {
    let mut by_crate: std::collections::BTreeMap<String, Vec<String>> = Default::default();
    for path in sources() {
        let rel = relative(&path);
        // The package at the top has two crates: the binary (`main.rs` and
        // its commands) and the library beside it.
        let krate = match rel.strip_prefix("crates/") {
            Some(rest) => rest.split('/').next().unwrap_or_default().to_string(),
            None if rel == "src/main.rs" || rel.starts_with("src/commands/") => {
                "hexnav (binary)".to_string()
            }
            None => "hexnav (library)".to_string(),
        };
        let text = std::fs::read_to_string(&path).unwrap();
        let names = error_types(&code_lines(&text));
        by_crate.entry(krate).or_default().extend(names);
    }
    assert!(
        by_crate.values().any(|v| v.len() == 1),
        "no error types found at all: {by_crate:?}"
    );
    let many: Vec<_> = by_crate.iter().filter(|(_, v)| v.len() > 1).collect();
    assert!(
        many.is_empty(),
        "crates with more than one error type: {many:?}"
    );
}

#[test]
fn the_error_type_finder_sees_declarations() {
    let lines = [
        "pub enum BagError {",
        "    pub struct ErrorLog;",
        "pub(crate) enum HiddenError {",
        "pub struct NameError {",
        "// pub enum CommentError",
    ];
    assert_eq!(error_types(&lines), ["BagError", "NameError"]);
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

#[test]
fn no_code_outside_tests_looks_into_the_checkout() {
    // An installed binary has no checkout: its files are bundled
    // (`src/bundled.rs`) or named by the user.
    let found: Vec<String> = sources()
        .iter()
        .filter(|p| !is_test_file(p))
        .filter(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            code_lines(&text)
                .iter()
                .any(|l| l.contains("env!(\"CARGO_MANIFEST_DIR\")"))
        })
        .map(|p| relative(p))
        .collect();
    assert!(
        found.is_empty(),
        "CARGO_MANIFEST_DIR outside tests: {found:?}"
    );
}

#[test]
fn code_lines_leave_out_every_test_module_wherever_it_stands() {
    let src = "fn a() {}\n#[cfg(test)]\nmod tests {\n    fn t() { let s = \"}\"; }\n}\nfn b() {}\n#[cfg(test)]\nmod more;\nfn c() {}\n";
    assert_eq!(code_lines(src), vec!["fn a() {}", "fn b() {}", "fn c() {}"]);
}
