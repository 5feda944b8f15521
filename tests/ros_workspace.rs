//! The ROS 2 workspace packages under `ros/`, linted without ROS.
//!
//! - every `package.xml` is well-formed XML (a small strict checker below)
//!   and follow package format 3 (REP 149): root `<package format="3">`;
//!   name, version, description once each, then maintainers (with an email)
//!   and licenses, in that order; known elements only; no redundant
//!   dependencies; the name is the directory's, the version `X.Y.Z`;
//! - `hexnav_msgs`: `msg` is the symlink `../../msg`; every `.msg` there is
//!   listed in `rosidl_generate_interfaces` and every listed file exists;
//!   every package the messages' field types use is a `<depend>`, a
//!   `DEPENDENCIES` entry and a `find_package`;
//! - `hexnav_bringup`: `config/hexnav.yaml` is the symlink to
//!   `params/hexnav.yaml`; the RViz2 config parses as YAML, fixes the frame
//!   the node plans in, and names only topics the node uses (resolved from
//!   `params/hexnav.yaml` as rcl resolves them), with QoS the node's
//!   publishers can serve; the Foxglove layout parses and names only such
//!   topics (and only fields `NavigatorStatus` has); the launch file starts
//!   `hexnav run --ros-args ... --params-file ...`.
//!
//! Every rule has a test that breaks a real input and expects the rule to
//! report it.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    let path = repo().join(rel);
    fs::read_to_string(&path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
}

fn assert_clean(what: &str, problems: &[String]) {
    assert!(problems.is_empty(), "{what}:\n  {}", problems.join("\n  "));
}

/// Asserts that one of `problems` contains `needle`.
fn assert_reports(problems: &[String], needle: &str) {
    assert!(
        problems.iter().any(|p| p.contains(needle)),
        "expected a problem containing {needle:?}, got {problems:#?}"
    );
}

/// `text` with `from` replaced once; panics if `from` is not there (so a
/// mutation test cannot silently test the unmodified input).
fn mutate(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} not in the input");
    text.replacen(from, to, 1)
}

// ---------------------------------------------------------------------------
// A small strict XML well-formedness checker: elements, attributes (quoted,
// unique), character and predefined entity references, comments, CDATA,
// processing instructions, the XML declaration only at the very start, one
// root element. No DTDs (a package.xml has none).

#[derive(Debug, Clone, PartialEq)]
enum XmlNode {
    Element(Element),
    Text(String),
}

#[derive(Debug, Clone, PartialEq)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<XmlNode>,
}

impl Element {
    fn elements(&self) -> impl Iterator<Item = &Element> {
        self.children.iter().filter_map(|c| match c {
            XmlNode::Element(e) => Some(e),
            XmlNode::Text(_) => None,
        })
    }

    fn text(&self) -> String {
        let mut s = String::new();
        for c in &self.children {
            match c {
                XmlNode::Text(t) => s.push_str(t),
                XmlNode::Element(e) => s.push_str(&e.text()),
            }
        }
        s.trim().to_string()
    }

    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

struct XmlParser<'a> {
    s: &'a str,
    pos: usize,
}

impl<'a> XmlParser<'a> {
    fn rest(&self) -> &'a str {
        &self.s[self.pos..]
    }

    fn err<T>(&self, what: impl std::fmt::Display) -> Result<T, String> {
        let line = self.s[..self.pos].matches('\n').count() + 1;
        Err(format!("XML line {line}: {what}"))
    }

    fn skip_ws(&mut self) -> bool {
        let n = self.rest().len()
            - self
                .rest()
                .trim_start_matches([' ', '\t', '\r', '\n'])
                .len();
        self.pos += n;
        n > 0
    }

    fn eat(&mut self, lit: &str) -> bool {
        if self.rest().starts_with(lit) {
            self.pos += lit.len();
            true
        } else {
            false
        }
    }

    /// Everything up to `end`, which is consumed.
    fn until(&mut self, end: &str, what: &str) -> Result<&'a str, String> {
        match self.rest().find(end) {
            Some(i) => {
                let body = &self.rest()[..i];
                self.pos += i + end.len();
                Ok(body)
            }
            None => self.err(format!("unterminated {what}")),
        }
    }

    fn name(&mut self) -> Result<String, String> {
        let rest = self.rest();
        let mut chars = rest.char_indices();
        match chars.next() {
            Some((_, c)) if c.is_ascii_alphabetic() || c == '_' || c == ':' => {}
            _ => return self.err("expected a name"),
        }
        let end = chars
            .find(|&(_, c)| !(c.is_ascii_alphanumeric() || "_:.-".contains(c)))
            .map_or(rest.len(), |(i, _)| i);
        self.pos += end;
        Ok(rest[..end].to_string())
    }

    /// Decodes character data, checking every `&` starts a reference.
    fn decode(&self, raw: &str) -> Result<String, String> {
        let mut out = String::new();
        let mut rest = raw;
        while let Some(i) = rest.find('&') {
            out.push_str(&rest[..i]);
            let Some(end) = rest[i..].find(';') else {
                return self.err("'&' without ';'");
            };
            let entity = &rest[i + 1..i + end];
            let c = match entity {
                "amp" => '&',
                "lt" => '<',
                "gt" => '>',
                "quot" => '"',
                "apos" => '\'',
                _ => {
                    let code = if let Some(hex) = entity.strip_prefix("#x") {
                        u32::from_str_radix(hex, 16).ok()
                    } else if let Some(dec) = entity.strip_prefix('#') {
                        dec.parse().ok()
                    } else {
                        None
                    };
                    match code.and_then(char::from_u32) {
                        Some(c) => c,
                        None => return self.err(format!("unknown entity &{entity};")),
                    }
                }
            };
            out.push(c);
            rest = &rest[i + end + 1..];
        }
        out.push_str(rest);
        Ok(out)
    }

    fn comment(&mut self) -> Result<(), String> {
        let body = self.until("-->", "comment")?;
        if body.contains("--") || body.ends_with('-') {
            return self.err("'--' inside a comment");
        }
        Ok(())
    }

    fn pi(&mut self) -> Result<(), String> {
        let target = self.name()?;
        if target.eq_ignore_ascii_case("xml") {
            return self.err("the XML declaration must be the very first thing");
        }
        self.until("?>", "processing instruction")?;
        Ok(())
    }

    /// Comments, processing instructions and whitespace outside the root.
    fn misc(&mut self) -> Result<(), String> {
        loop {
            self.skip_ws();
            if self.eat("<!--") {
                self.comment()?;
            } else if self.eat("<?") {
                self.pi()?;
            } else if self.rest().starts_with("<!") {
                return self.err("DOCTYPE and other declarations are not allowed");
            } else {
                return Ok(());
            }
        }
    }

    fn element(&mut self) -> Result<Element, String> {
        if !self.eat("<") {
            return self.err("expected '<'");
        }
        let name = self.name()?;
        let mut attrs: Vec<(String, String)> = Vec::new();
        loop {
            let had_ws = self.skip_ws();
            if self.eat("/>") {
                return Ok(Element {
                    name,
                    attrs,
                    children: Vec::new(),
                });
            }
            if self.eat(">") {
                break;
            }
            if !had_ws {
                return self.err(format!("expected whitespace, '>' or '/>' in <{name}>"));
            }
            let attr = self.name()?;
            self.skip_ws();
            if !self.eat("=") {
                return self.err(format!("attribute {attr} without '='"));
            }
            self.skip_ws();
            let quote = match self.rest().chars().next() {
                Some(q @ ('"' | '\'')) => q,
                _ => return self.err(format!("attribute {attr}: value not quoted")),
            };
            self.pos += 1;
            let raw = self.until(&quote.to_string(), "attribute value")?;
            if raw.contains('<') {
                return self.err(format!("attribute {attr}: '<' in the value"));
            }
            let value = self.decode(raw)?;
            if attrs.iter().any(|(n, _)| *n == attr) {
                return self.err(format!("attribute {attr} given twice in <{name}>"));
            }
            attrs.push((attr, value));
        }
        let mut children = Vec::new();
        loop {
            if self.rest().is_empty() {
                return self.err(format!("<{name}> is never closed"));
            }
            if self.eat("</") {
                let close = self.name()?;
                self.skip_ws();
                if !self.eat(">") {
                    return self.err(format!("expected '>' after </{close}"));
                }
                if close != name {
                    return self.err(format!("<{name}> closed by </{close}>"));
                }
                return Ok(Element {
                    name,
                    attrs,
                    children,
                });
            } else if self.eat("<!--") {
                self.comment()?;
            } else if self.eat("<![CDATA[") {
                let text = self.until("]]>", "CDATA section")?;
                children.push(XmlNode::Text(text.to_string()));
            } else if self.eat("<?") {
                self.pi()?;
            } else if self.rest().starts_with("<!") {
                return self.err("declaration inside an element");
            } else if self.rest().starts_with('<') {
                children.push(XmlNode::Element(self.element()?));
            } else {
                let end = self.rest().find('<').unwrap_or(self.rest().len());
                let raw = &self.rest()[..end];
                if raw.contains("]]>") {
                    return self.err("']]>' in character data");
                }
                let text = self.decode(raw)?;
                self.pos += end;
                children.push(XmlNode::Text(text));
            }
        }
    }
}

/// Parses a whole document; its root element.
fn parse_xml(text: &str) -> Result<Element, String> {
    let mut p = XmlParser {
        s: text.strip_prefix('\u{feff}').unwrap_or(text),
        pos: 0,
    };
    if p.eat("<?xml") {
        if !p.skip_ws() {
            return p.err("malformed XML declaration");
        }
        let decl = p.until("?>", "XML declaration")?;
        if !decl.trim_start().starts_with("version") {
            return p.err("the XML declaration must give the version first");
        }
    }
    p.misc()?;
    let root = p.element()?;
    p.misc()?;
    if !p.rest().is_empty() {
        return p.err("content after the root element");
    }
    Ok(root)
}

// ---------------------------------------------------------------------------
// package.xml, format 3 (REP 149).

/// The package format 3 elements under `<package>`, with their rank in the
/// order REP 149 gives them (dependencies and groups may interleave).
const PACKAGE_ELEMENTS: &[(&str, u8)] = &[
    ("name", 0),
    ("version", 1),
    ("description", 2),
    ("maintainer", 3),
    ("license", 4),
    ("url", 5),
    ("author", 6),
    ("buildtool_depend", 7),
    ("buildtool_export_depend", 7),
    ("build_depend", 7),
    ("build_export_depend", 7),
    ("depend", 7),
    ("exec_depend", 7),
    ("test_depend", 7),
    ("doc_depend", 7),
    ("conflict", 7),
    ("replace", 7),
    ("group_depend", 7),
    ("member_of_group", 7),
    ("export", 8),
];

/// What the lint needs from a package.xml.
#[derive(Debug, Default)]
struct Manifest {
    name: String,
    /// Dependency element name -> packages.
    deps: BTreeMap<String, BTreeSet<String>>,
    groups: BTreeSet<String>,
    build_type: Option<String>,
}

impl Manifest {
    fn has(&self, kind: &str, pkg: &str) -> bool {
        self.deps.get(kind).is_some_and(|s| s.contains(pkg))
    }

    /// Needed to build against `pkg` and to use it at run time.
    fn depends_on(&self, pkg: &str) -> bool {
        self.has("depend", pkg) || (self.has("build_depend", pkg) && self.has("exec_depend", pkg))
    }

    /// Available at run time.
    fn runs_with(&self, pkg: &str) -> bool {
        self.has("depend", pkg) || self.has("exec_depend", pkg)
    }
}

fn is_package_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !s.contains("__")
        && !s.ends_with('_')
}

fn is_version(s: &str) -> bool {
    let parts: Vec<&str> = s.split('.').collect();
    parts.len() == 3
        && parts.iter().all(|p| {
            !p.is_empty()
                && p.chars().all(|c| c.is_ascii_digit())
                && (p.len() == 1 || !p.starts_with('0'))
        })
}

fn is_email(s: &str) -> bool {
    match s.split_once('@') {
        Some((local, domain)) => {
            !local.is_empty()
                && !local.contains(char::is_whitespace)
                && domain.contains('.')
                && !domain.starts_with('.')
                && !domain.ends_with('.')
                && !domain.contains(['@', ' '])
        }
        None => false,
    }
}

/// Lints a package.xml for a package in directory `dir_name`.
fn lint_manifest(text: &str, dir_name: &str) -> (Manifest, Vec<String>) {
    let mut problems = Vec::new();
    let mut m = Manifest::default();
    let root = match parse_xml(text) {
        Ok(r) => r,
        Err(e) => return (m, vec![format!("not well-formed: {e}")]),
    };
    if root.name != "package" {
        problems.push(format!("root element is <{}>, not <package>", root.name));
    }
    if root.attr("format") != Some("3") {
        problems.push(format!(
            "<package format=\"3\"> required, format is {:?}",
            root.attr("format")
        ));
    }
    let rank = |name: &str| {
        PACKAGE_ELEMENTS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, r)| r)
    };
    let mut last: Option<(&str, u8)> = None;
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    for e in root.elements() {
        let Some(r) = rank(&e.name) else {
            problems.push(format!("unknown element <{}> in <package>", e.name));
            continue;
        };
        *count.entry(e.name.as_str()).or_default() += 1;
        if let Some((prev, prev_rank)) = last {
            if r < prev_rank {
                problems.push(format!(
                    "<{}> after <{prev}>: REP 149 order is name, version, description, \
                     maintainer, license, url, author, dependencies, export",
                    e.name
                ));
            }
        }
        last = Some((e.name.as_str(), r));
        let text = e.text();
        match e.name.as_str() {
            "name" => m.name = text.clone(),
            "version" if !is_version(&text) => {
                problems.push(format!("version {text:?} is not X.Y.Z"));
            }
            "maintainer" => match e.attr("email") {
                Some(mail) if is_email(mail) => {}
                Some(mail) => problems.push(format!("maintainer email {mail:?} is not an address")),
                None => problems.push(format!("maintainer {text:?} has no email attribute")),
            },
            "member_of_group" => {
                m.groups.insert(text.clone());
            }
            "export" => {
                m.build_type = e
                    .elements()
                    .find(|c| c.name == "build_type")
                    .map(|c| c.text());
            }
            _ => {}
        }
        if rank(&e.name) == Some(7) && e.name != "member_of_group" && e.name != "group_depend" {
            if !is_package_name(&text) {
                problems.push(format!("<{}> names {text:?}, not a package", e.name));
            }
            if !m
                .deps
                .entry(e.name.clone())
                .or_default()
                .insert(text.clone())
            {
                problems.push(format!("<{}>{text}</{}> given twice", e.name, e.name));
            }
        }
        if text.is_empty() && e.name != "export" {
            problems.push(format!("<{}> is empty", e.name));
        }
    }
    for required in ["name", "version", "description"] {
        match count.get(required).copied().unwrap_or(0) {
            1 => {}
            0 => problems.push(format!("<{required}> is missing")),
            n => problems.push(format!("<{required}> given {n} times, once required")),
        }
    }
    for required in ["maintainer", "license"] {
        if count.get(required).copied().unwrap_or(0) == 0 {
            problems.push(format!("<{required}> is missing (at least one required)"));
        }
    }
    if !m.name.is_empty() {
        if !is_package_name(&m.name) {
            problems.push(format!("name {:?} is not a valid package name", m.name));
        }
        if m.name != dir_name {
            problems.push(format!(
                "name {:?} is not the directory's {dir_name:?}",
                m.name
            ));
        }
    }
    // catkin_pkg refuses a <depend> repeated by a narrower kind.
    if let Some(generic) = m.deps.get("depend") {
        for kind in ["build_depend", "build_export_depend", "exec_depend"] {
            for pkg in generic.intersection(m.deps.get(kind).unwrap_or(&BTreeSet::new())) {
                problems.push(format!(
                    "<depend>{pkg}</depend> is redundant with <{kind}>{pkg}</{kind}>"
                ));
            }
        }
    }
    match m.build_type.as_deref() {
        Some("ament_cmake" | "ament_python" | "cmake") => {}
        other => problems.push(format!("<export><build_type> is {other:?}")),
    }
    (m, problems)
}

// ---------------------------------------------------------------------------
// CMakeLists.txt: commands and their arguments.

/// The commands of a CMakeLists.txt in order: lowercased name, arguments
/// (quotes removed). Line comments are dropped.
fn cmake_commands(text: &str) -> Result<Vec<(String, Vec<String>)>, String> {
    let mut code = String::new();
    for line in text.lines() {
        let mut in_quote = false;
        for c in line.chars() {
            match c {
                '"' => in_quote = !in_quote,
                '#' if !in_quote => break,
                _ => {}
            }
            code.push(c);
        }
        code.push('\n');
    }
    let mut out = Vec::new();
    let mut rest = code.as_str();
    loop {
        rest = rest.trim_start();
        if rest.is_empty() {
            return Ok(out);
        }
        let open = rest
            .find('(')
            .ok_or_else(|| format!("expected a command at {:?}", rest.lines().next()))?;
        let name = rest[..open].trim();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("bad command name {name:?}"));
        }
        let mut args = Vec::new();
        let mut depth = 1;
        let mut token = String::new();
        let mut in_quote = false;
        let mut end = None;
        for (i, c) in rest[open + 1..].char_indices() {
            match c {
                '"' => in_quote = !in_quote,
                c if in_quote => token.push(c),
                '(' => {
                    depth += 1;
                    token.push(c);
                }
                ')' => {
                    depth -= 1;
                    if depth == 0 {
                        end = Some(open + 1 + i);
                        break;
                    }
                    token.push(c);
                }
                c if c.is_whitespace() => {
                    if !token.is_empty() {
                        args.push(std::mem::take(&mut token));
                    }
                }
                c => token.push(c),
            }
        }
        let Some(end) = end else {
            return Err(format!("{name}( is never closed"));
        };
        if !token.is_empty() {
            args.push(token);
        }
        out.push((name.to_ascii_lowercase(), args));
        rest = &rest[end + 1..];
    }
}

fn has_command(cmds: &[(String, Vec<String>)], name: &str, args: &[&str]) -> bool {
    cmds.iter()
        .any(|(n, a)| n == name && a.iter().map(String::as_str).eq(args.iter().copied()))
}

fn lint_cmake_common(cmds: &[(String, Vec<String>)], m: &Manifest) -> Vec<String> {
    let mut problems = Vec::new();
    match cmds.iter().find(|(n, _)| n == "project") {
        Some((_, a)) if a.first() == Some(&m.name) => {}
        Some((_, a)) => problems.push(format!(
            "project({}) is not the package name {:?}",
            a.join(" "),
            m.name
        )),
        None => problems.push("no project()".into()),
    }
    if !has_command(cmds, "find_package", &["ament_cmake", "REQUIRED"]) {
        problems.push("no find_package(ament_cmake REQUIRED)".into());
    }
    if cmds.last().map(|(n, _)| n.as_str()) != Some("ament_package") {
        problems.push("ament_package() must be the last command".into());
    }
    problems
}

// ---------------------------------------------------------------------------
// .msg files.

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// A `.msg` file's fields (type, name) and constants (type, name), in order.
fn msg_entries(text: &str) -> Result<Vec<(String, String, bool)>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(ty), Some(rest)) = (words.next(), words.next()) else {
            return Err(format!("line {}: {line:?} is not `type name`", i + 1));
        };
        let (name, constant) = match rest.split_once('=') {
            Some((n, _)) => (n, true),
            None => (
                rest,
                line[ty.len()..].trim_start()[rest.len()..]
                    .trim_start()
                    .starts_with('='),
            ),
        };
        out.push((ty.to_string(), name.to_string(), constant));
    }
    Ok(out)
}

/// The base type of a field type: `geometry_msgs/Pose[]` -> `geometry_msgs/Pose`.
fn base_type(ty: &str) -> &str {
    let ty = ty.split('[').next().unwrap_or(ty);
    ty.split("<=").next().unwrap_or(ty)
}

/// Lints the messages of package `own` (file stem -> text): names, and the
/// types they use. Returns the packages their fields depend on.
fn msg_dependencies(own: &str, msgs: &BTreeMap<String, String>) -> (BTreeSet<String>, Vec<String>) {
    let mut deps = BTreeSet::new();
    let mut problems = Vec::new();
    for (stem, text) in msgs {
        let entries = match msg_entries(text) {
            Ok(e) => e,
            Err(e) => {
                problems.push(format!("{stem}.msg: {e}"));
                continue;
            }
        };
        for (ty, name, constant) in entries {
            let ok_name = if constant {
                name.chars()
                    .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
            } else {
                is_package_name(&name)
            };
            if !ok_name {
                problems.push(format!(
                    "{stem}.msg: bad {} name {name:?}",
                    if constant { "constant" } else { "field" }
                ));
            }
            let base = base_type(&ty);
            if PRIMITIVES.contains(&base) {
                continue;
            }
            if constant {
                problems.push(format!(
                    "{stem}.msg: constant {name} of non-primitive type {ty}"
                ));
            }
            let parts: Vec<&str> = base.split('/').collect();
            match parts.as_slice() {
                [pkg, _] | [pkg, "msg", _] => {
                    if *pkg != own {
                        deps.insert(pkg.to_string());
                    }
                }
                ["Header"] => {
                    deps.insert("std_msgs".to_string());
                }
                [local] if msgs.contains_key(*local) => {}
                _ => problems.push(format!(
                    "{stem}.msg: type {ty} is neither primitive, qualified \
                     nor one of this package's"
                )),
            }
        }
    }
    (deps, problems)
}

/// The interface files and dependencies `rosidl_generate_interfaces` is given.
fn rosidl_call(cmds: &[(String, Vec<String>)]) -> Result<(Vec<String>, Vec<String>), String> {
    const KEYWORDS: &[&str] = &[
        "DEPENDENCIES",
        "LIBRARY_NAME",
        "ADD_LINTER_TESTS",
        "SKIP_INSTALL",
        "SKIP_GROUP_MEMBERSHIP_CHECK",
    ];
    let calls: Vec<&Vec<String>> = cmds
        .iter()
        .filter(|(n, _)| n == "rosidl_generate_interfaces")
        .map(|(_, a)| a)
        .collect();
    let [args] = calls.as_slice() else {
        return Err(format!(
            "{} rosidl_generate_interfaces calls, one expected",
            calls.len()
        ));
    };
    let mut files = Vec::new();
    let mut deps = Vec::new();
    let mut section = "files";
    for a in args.iter().skip(1) {
        if KEYWORDS.contains(&a.as_str()) {
            section = a.as_str();
        } else if section == "files" {
            files.push(a.clone());
        } else if section == "DEPENDENCIES" {
            deps.push(a.clone());
        }
    }
    Ok((files, deps))
}

/// Lints an interface package: manifest `m`, its CMakeLists, its msg files.
fn lint_interfaces(m: &Manifest, cmake: &str, msgs: &BTreeMap<String, String>) -> Vec<String> {
    let mut problems = Vec::new();
    for (kind, pkg) in [
        ("buildtool_depend", "ament_cmake"),
        ("buildtool_depend", "rosidl_default_generators"),
        ("exec_depend", "rosidl_default_runtime"),
    ] {
        if !m.has(kind, pkg) {
            problems.push(format!("package.xml: <{kind}>{pkg}</{kind}> is missing"));
        }
    }
    if !m.groups.contains("rosidl_interface_packages") {
        problems.push(
            "package.xml: <member_of_group>rosidl_interface_packages</member_of_group> is missing"
                .into(),
        );
    }
    let cmds = match cmake_commands(cmake) {
        Ok(c) => c,
        Err(e) => {
            problems.push(format!("CMakeLists.txt: {e}"));
            return problems;
        }
    };
    problems.extend(
        lint_cmake_common(&cmds, m)
            .into_iter()
            .map(|p| format!("CMakeLists.txt: {p}")),
    );
    if !has_command(
        &cmds,
        "find_package",
        &["rosidl_default_generators", "REQUIRED"],
    ) {
        problems.push("CMakeLists.txt: no find_package(rosidl_default_generators REQUIRED)".into());
    }
    if !has_command(
        &cmds,
        "ament_export_dependencies",
        &["rosidl_default_runtime"],
    ) {
        problems
            .push("CMakeLists.txt: no ament_export_dependencies(rosidl_default_runtime)".into());
    }
    let (files, deps) = match rosidl_call(&cmds) {
        Ok(x) => x,
        Err(e) => {
            problems.push(format!("CMakeLists.txt: {e}"));
            return problems;
        }
    };
    let target = cmds
        .iter()
        .find(|(n, _)| n == "rosidl_generate_interfaces")
        .and_then(|(_, a)| a.first());
    if target.map(String::as_str) != Some("${PROJECT_NAME}") && target != Some(&m.name) {
        problems.push(format!(
            "rosidl_generate_interfaces target {target:?} is not the package"
        ));
    }
    let mut listed = BTreeSet::new();
    for f in &files {
        match f.strip_prefix("msg/").and_then(|s| s.strip_suffix(".msg")) {
            Some(stem) if msgs.contains_key(stem) => {
                if !listed.insert(stem.to_string()) {
                    problems.push(format!("rosidl_generate_interfaces lists {f} twice"));
                }
            }
            Some(_) => problems.push(format!(
                "rosidl_generate_interfaces lists {f}, which is not in msg/"
            )),
            None => problems.push(format!(
                "rosidl_generate_interfaces lists {f}, not a msg/*.msg file"
            )),
        }
    }
    for stem in msgs.keys() {
        if !listed.contains(stem) {
            problems.push(format!(
                "msg/{stem}.msg is not listed in rosidl_generate_interfaces"
            ));
        }
    }
    let (used, msg_problems) = msg_dependencies(&m.name, msgs);
    problems.extend(msg_problems);
    for pkg in &used {
        if !deps.contains(pkg) {
            problems.push(format!(
                "the messages use {pkg}, which is not in DEPENDENCIES"
            ));
        }
        if !m.depends_on(pkg) {
            problems.push(format!(
                "the messages use {pkg}, which package.xml does not <depend> on"
            ));
        }
    }
    for pkg in &deps {
        if !m.depends_on(pkg) {
            problems.push(format!(
                "DEPENDENCIES has {pkg}, which package.xml does not <depend> on"
            ));
        }
        if !has_command(&cmds, "find_package", &[pkg.as_str(), "REQUIRED"]) {
            problems.push(format!(
                "DEPENDENCIES has {pkg} without find_package({pkg} REQUIRED)"
            ));
        }
    }
    problems
}

/// The messages in a directory: file stem -> text.
fn read_msgs(dir: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for entry in fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "msg") {
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            out.insert(stem, fs::read_to_string(&path).unwrap());
        }
    }
    out
}

// ---------------------------------------------------------------------------
// The node's topics, from params/hexnav.yaml.

const NODE_NAME: &str = "hexnav";
/// The height map's layers (the Navigator's grid_map output).
const HEIGHT_MAP_LAYERS: &[&str] = &["elevation", "count", "value"];

/// Resolves a topic name as rcl does: absolute stays, `~/x` goes under the
/// node's name, relative under the namespace.
fn resolve(name: &str, ns: &str, node: &str) -> String {
    let ns = ns.trim_end_matches('/');
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else {
        format!("{ns}/{name}")
    }
}

/// Offered QoS of what the node publishes: (reliable, transient local).
fn offered_qos(key: &str) -> Option<(bool, bool)> {
    match key {
        "path" | "gait_plan" | "height_map" => Some((true, true)),
        "status" | "cmd_vel" => Some((true, false)),
        _ => None,
    }
}

struct Node {
    /// Parameter key (`points`, `path`, ...) -> resolved topic, root namespace.
    topics: BTreeMap<String, String>,
    odom_frame: String,
    base_frame: String,
}

impl Node {
    fn from_params(text: &str) -> Node {
        let doc: serde_yaml_ng::Value = serde_yaml_ng::from_str(text).expect("params/hexnav.yaml");
        let p = &doc[NODE_NAME]["ros__parameters"];
        let mut topics = BTreeMap::new();
        for (k, v) in p["topics"].as_mapping().expect("topics") {
            let (k, v) = (k.as_str().unwrap(), v.as_str().unwrap());
            if !v.is_empty() {
                topics.insert(k.to_string(), resolve(v, "/", NODE_NAME));
            }
        }
        Node {
            topics,
            odom_frame: p["frames"]["odom"].as_str().unwrap().to_string(),
            base_frame: p["frames"]["base"].as_str().unwrap().to_string(),
        }
    }

    fn topic(&self, key: &str) -> &str {
        &self.topics[key]
    }

    fn key_of(&self, topic: &str) -> Option<&str> {
        self.topics
            .iter()
            .find(|(_, t)| *t == topic)
            .map(|(k, _)| k.as_str())
    }
}

fn node() -> Node {
    Node::from_params(&read("params/hexnav.yaml"))
}

// ---------------------------------------------------------------------------
// RViz2 configuration.

/// A topic property: the name and, if given, reliability and durability.
struct RvizTopic {
    name: String,
    reliable: Option<bool>,
    transient_local: Option<bool>,
}

fn rviz_topic(v: &serde_yaml_ng::Value) -> Option<RvizTopic> {
    if let Some(s) = v.as_str() {
        return Some(RvizTopic {
            name: s.to_string(),
            reliable: None,
            transient_local: None,
        });
    }
    let name = v.get("Value")?.as_str()?.to_string();
    let policy = |key: &str| v.get(key).and_then(|p| p.as_str()).map(str::to_string);
    Some(RvizTopic {
        name,
        reliable: policy("Reliability Policy").map(|p| p == "Reliable"),
        transient_local: policy("Durability Policy").map(|p| p == "Transient Local"),
    })
}

/// Displays (recursing into groups) and tools, each flattened to a mapping.
fn rviz_items(vm: &serde_yaml_ng::Value) -> Vec<&serde_yaml_ng::Value> {
    fn displays<'a>(list: &'a serde_yaml_ng::Value, out: &mut Vec<&'a serde_yaml_ng::Value>) {
        for d in list.as_sequence().into_iter().flatten() {
            out.push(d);
            if let Some(inner) = d.get("Displays") {
                displays(inner, out);
            }
        }
    }
    let mut out = Vec::new();
    if let Some(list) = vm.get("Displays") {
        displays(list, &mut out);
    }
    out.extend(
        vm.get("Tools")
            .and_then(|t| t.as_sequence())
            .into_iter()
            .flatten(),
    );
    out
}

fn lint_rviz(text: &str, node: &Node) -> Vec<String> {
    let mut problems = Vec::new();
    let doc: serde_yaml_ng::Value = match serde_yaml_ng::from_str(text) {
        Ok(d) => d,
        Err(e) => return vec![format!("not YAML: {e}")],
    };
    let Some(vm) = doc.get("Visualization Manager") else {
        return vec!["no Visualization Manager".into()];
    };
    let fixed = vm["Global Options"]["Fixed Frame"].as_str();
    if fixed != Some(node.odom_frame.as_str()) {
        problems.push(format!(
            "Fixed Frame is {fixed:?}, not the node's odom frame {:?}",
            node.odom_frame
        ));
    }
    // Which topic each class is found on, for the required-display checks.
    let mut found: BTreeMap<String, Vec<(String, bool, &serde_yaml_ng::Value)>> = BTreeMap::new();
    for item in rviz_items(vm) {
        let class = item.get("Class").and_then(|c| c.as_str()).unwrap_or("");
        let name = item.get("Name").and_then(|c| c.as_str()).unwrap_or(class);
        if class.split('/').count() != 2 {
            problems.push(format!("{name}: class {class:?} is not package/Name"));
        }
        let enabled = item
            .get("Enabled")
            .and_then(|e| e.as_bool())
            .unwrap_or(true);
        let mut topics = Vec::new();
        for (k, v) in item.as_mapping().into_iter().flatten() {
            let k = k.as_str().unwrap_or("");
            if k == "Topic" || k.ends_with(" Topic") {
                match rviz_topic(v) {
                    Some(t) => topics.push(t),
                    None => problems.push(format!("{name}: {k} has no topic name")),
                }
            }
        }
        for t in &topics {
            // A disabled robot model may point at robot_state_publisher's
            // topic: it is off, for robots that have one.
            if class == "rviz_default_plugins/RobotModel"
                && !enabled
                && t.name == "robot_description"
            {
                continue;
            }
            // RViz2 resolves relative names in its own namespace, which the
            // launch file makes the node's; in the root namespace:
            let resolved = resolve(&t.name, "/", "rviz2");
            let Some(key) = node.key_of(&resolved) else {
                problems.push(format!(
                    "{name}: topic {} ({resolved}) is not one hexnav uses",
                    t.name
                ));
                continue;
            };
            if let Some((reliable, transient_local)) = offered_qos(key) {
                if t.reliable == Some(true) && !reliable {
                    problems.push(format!(
                        "{name}: asks {resolved} for reliable, hexnav offers best effort"
                    ));
                }
                if t.transient_local.unwrap_or(false) && !transient_local {
                    problems.push(format!(
                        "{name}: asks {resolved} for transient local, hexnav offers volatile"
                    ));
                }
            }
            found
                .entry(class.to_string())
                .or_default()
                .push((resolved, enabled, item));
        }
        if class == "rviz_default_plugins/RobotModel" && enabled {
            problems.push("RobotModel is enabled: hexnav has no robot description".into());
        }
        if class == "rviz_default_plugins/TF" {
            found
                .entry(class.to_string())
                .or_default()
                .push((String::new(), enabled, item));
        }
    }
    let mut require = |class: &str, topic: &str, what: &str| {
        let hit = found
            .get(class)
            .and_then(|v| v.iter().find(|(t, enabled, _)| t == topic && *enabled));
        if hit.is_none() {
            problems.push(format!("no enabled {class} display {what}"));
        }
        hit.map(|&(_, _, item)| item)
    };
    require("rviz_default_plugins/TF", "", "");
    let points = require(
        "rviz_default_plugins/PointCloud2",
        node.topic("points"),
        &format!("on {}", node.topic("points")),
    );
    let path = require(
        "rviz_default_plugins/Path",
        node.topic("path"),
        &format!("on {}", node.topic("path")),
    );
    let map = require(
        "grid_map_rviz_plugin/GridMap",
        node.topic("height_map"),
        &format!("on {}", node.topic("height_map")),
    );
    require(
        "rviz_default_plugins/SetGoal",
        node.topic("goal"),
        &format!("(2D Goal Pose tool) on {}", node.topic("goal")),
    );
    let topic_of = |item: &serde_yaml_ng::Value| rviz_topic(&item["Topic"]);
    if let Some(t) = points.and_then(topic_of) {
        if t.reliable != Some(false) {
            problems.push(
                "the PointCloud2 display must subscribe best effort, as hexnav \
                 does (lidar drivers publish best effort)"
                    .into(),
            );
        }
    }
    for (what, item) in [("Path", path), ("GridMap", map)] {
        if let Some(t) = item.and_then(topic_of) {
            if t.transient_local != Some(true) {
                problems.push(format!(
                    "the {what} display must subscribe transient local \
                     (Durability Policy: Transient Local) to get the latched output"
                ));
            }
        }
    }
    if let Some(item) = map {
        for (key, want) in [("Height Layer", "elevation"), ("Color Layer", "value")] {
            let layer = item.get(key).and_then(|l| l.as_str()).unwrap_or("");
            if !HEIGHT_MAP_LAYERS.contains(&layer) {
                problems.push(format!(
                    "GridMap {key} {layer:?} is not a layer hexnav publishes \
                     ({HEIGHT_MAP_LAYERS:?})"
                ));
            } else if layer != want {
                problems.push(format!("GridMap {key} is {layer:?}, {want:?} intended"));
            }
        }
    }
    problems
}

/// The packages an RViz config's classes come from.
fn rviz_packages(text: &str) -> BTreeSet<String> {
    let doc: serde_yaml_ng::Value = serde_yaml_ng::from_str(text).unwrap();
    let mut out = BTreeSet::new();
    fn walk(v: &serde_yaml_ng::Value, out: &mut BTreeSet<String>) {
        match v {
            serde_yaml_ng::Value::Mapping(m) => {
                for (k, v) in m {
                    if k.as_str() == Some("Class") {
                        if let Some((pkg, _)) = v.as_str().and_then(|c| c.split_once('/')) {
                            out.insert(pkg.to_string());
                        }
                    }
                    walk(v, out);
                }
            }
            serde_yaml_ng::Value::Sequence(s) => s.iter().for_each(|v| walk(v, out)),
            _ => {}
        }
    }
    walk(&doc, &mut out);
    out
}

// ---------------------------------------------------------------------------
// Foxglove layout.

/// The topic of a message path: `/hexnav/status.state` -> `/hexnav/status`.
fn path_topic(path: &str) -> (&str, Option<&str>) {
    let end = path.find(['.', '[', '{']).unwrap_or(path.len());
    let field = path[end..]
        .strip_prefix('.')
        .map(|f| f.split(['.', '[', '{']).next().unwrap_or(f));
    (&path[..end], field)
}

/// Every topic (with the first field, for message paths) a layout names.
fn foxglove_topics(v: &serde_json::Value, out: &mut Vec<(String, Option<String>)>) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                match v {
                    serde_json::Value::String(s)
                        if !s.is_empty()
                            && (k == "topic"
                                || k == "topicPath"
                                || k.ends_with("Topic")
                                || k.ends_with("TopicPath")) =>
                    {
                        let (t, f) = path_topic(s);
                        out.push((t.to_string(), f.map(str::to_string)));
                    }
                    serde_json::Value::Object(topics) if k == "topics" => {
                        out.extend(topics.keys().map(|t| (t.clone(), None)));
                    }
                    serde_json::Value::Array(paths) if k == "paths" => {
                        for p in paths {
                            if let Some(s) = p.get("value").and_then(|s| s.as_str()) {
                                let (t, f) = path_topic(s);
                                out.push((t.to_string(), f.map(str::to_string)));
                            }
                        }
                    }
                    _ => foxglove_topics(v, out),
                }
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|v| foxglove_topics(v, out)),
        _ => {}
    }
}

fn layout_panels(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Object(m) => {
            for key in ["first", "second"] {
                match m.get(key) {
                    Some(child) => layout_panels(child, out),
                    None => out.push(format!("<split without {key}>")),
                }
            }
        }
        _ => out.push(format!("<bad layout node {v}>")),
    }
}

/// The configurations of the panels of type `ty` (ids `ty!...`).
fn panels_of<'a>(
    panels: &'a serde_json::Map<String, serde_json::Value>,
    ty: &'a str,
) -> impl Iterator<Item = &'a serde_json::Value> + 'a {
    panels
        .iter()
        .filter(move |(id, _)| id.split('!').next() == Some(ty))
        .map(|(_, c)| c)
}

/// Lints a Foxglove layout; `status_fields` are NavigatorStatus's fields.
fn lint_foxglove(text: &str, node: &Node, status_fields: &BTreeSet<String>) -> Vec<String> {
    let mut problems = Vec::new();
    let doc: serde_json::Value = match serde_json::from_str(text) {
        Ok(d) => d,
        Err(e) => return vec![format!("not JSON: {e}")],
    };
    let Some(panels) = doc.get("configById").and_then(|c| c.as_object()) else {
        return vec!["no configById object".into()];
    };
    let mut shown = Vec::new();
    match doc.get("layout") {
        Some(l) => layout_panels(l, &mut shown),
        None => problems.push("no layout".into()),
    }
    for id in &shown {
        if !panels.contains_key(id) {
            problems.push(format!(
                "layout shows {id}, which configById does not configure"
            ));
        }
    }
    for id in panels.keys() {
        if !shown.contains(id) {
            problems.push(format!("panel {id} is not in the layout"));
        }
        if !id.contains('!') {
            problems.push(format!("panel id {id:?} is not Type!id"));
        }
    }
    let mut named = Vec::new();
    foxglove_topics(&doc, &mut named);
    for (topic, field) in &named {
        let Some(key) = node.key_of(topic) else {
            problems.push(format!(
                "topic {topic} is not one hexnav uses (in the root namespace)"
            ));
            continue;
        };
        if let Some(f) = field {
            if key == "status" && !status_fields.contains(f) {
                problems.push(format!("{topic}.{f}: NavigatorStatus has no field {f}"));
            }
        }
    }
    let of_type = |ty| panels_of(panels, ty);
    let three_d: Vec<&serde_json::Value> = of_type("3D").collect();
    match three_d.as_slice() {
        [] => problems.push("no 3D panel".into()),
        panels3d => {
            let p = panels3d[0];
            for key in ["points", "path", "height_map", "tf"] {
                let topic = node.topic(key);
                if p["topics"][topic]["visible"].as_bool() != Some(true) {
                    problems.push(format!("the 3D panel does not show {topic}"));
                }
            }
            if p["followTf"].as_str() != Some(node.base_frame.as_str()) {
                problems.push(format!(
                    "the 3D panel follows {:?}, not the robot's {:?}",
                    p["followTf"], node.base_frame
                ));
            }
            if p["fixedFrame"].as_str() != Some(node.odom_frame.as_str()) {
                problems.push(format!(
                    "the 3D panel's fixed frame is {:?}, not {:?}",
                    p["fixedFrame"], node.odom_frame
                ));
            }
            if let Some(t) = p["publish"]["poseTopic"].as_str() {
                if t != node.topic("goal") {
                    problems.push(format!(
                        "the 3D panel publishes poses on {t}, hexnav takes goals on {}",
                        node.topic("goal")
                    ));
                }
            }
        }
    }
    let status = node.topic("status");
    let raw = of_type("RawMessages").any(|c| c["topicPath"].as_str() == Some(status));
    let transitions = of_type("StateTransitions").any(|c| {
        c["paths"].as_array().into_iter().flatten().any(|p| {
            p["value"]
                .as_str()
                .is_some_and(|v| path_topic(v).0 == status)
        })
    });
    if !raw && !transitions {
        problems.push(format!(
            "no Raw Messages or State Transitions panel on {status}"
        ));
    }
    for field in ["planning_time_ms", "distance_to_goal_m"] {
        let want = format!("{status}.{field}");
        let plotted = of_type("Plot").any(|c| {
            c["paths"]
                .as_array()
                .into_iter()
                .flatten()
                .any(|p| p["value"].as_str() == Some(want.as_str()))
        });
        if !plotted {
            problems.push(format!("no Plot of {want}"));
        }
    }
    problems
}

// ---------------------------------------------------------------------------
// The launch file.

const LAUNCH_ARGUMENTS: &[&str] = &[
    "namespace",
    "params_file",
    "use_sim_time",
    "rviz",
    "hexnav_bin",
    "autostart",
    "respawn",
];

fn lint_launch(text: &str) -> Vec<String> {
    let mut problems = Vec::new();
    for needle in [
        "def generate_launch_description(",
        "ExecuteProcess(",
        "'run'",
        "'--ros-args'",
        "'--params-file'",
        "hexnav run",
    ] {
        if !text.contains(needle) {
            problems.push(format!("the launch file does not contain {needle}"));
        }
    }
    let compact: String = text.split_whitespace().collect();
    for arg in LAUNCH_ARGUMENTS {
        if !compact.contains(&format!("DeclareLaunchArgument('{arg}'")) {
            problems.push(format!(
                "the launch file does not declare the argument {arg}"
            ));
        }
        if !text.contains(&format!("LaunchConfiguration('{arg}')")) {
            problems.push(format!("the launch file never uses the argument {arg}"));
        }
    }
    problems
}

/// The packages a launch file starts nodes from (`package='x'`).
fn launch_packages(text: &str) -> BTreeSet<String> {
    text.split("package='")
        .skip(1)
        .filter_map(|s| s.split('\'').next())
        .map(str::to_string)
        .collect()
}

// ---------------------------------------------------------------------------
// The real files.

const MSGS_DIR: &str = "ros/hexnav_msgs";
const BRINGUP_DIR: &str = "ros/hexnav_bringup";
const DESCRIPTION_DIR: &str = "ros/hexnav_description";

fn manifest(dir: &str) -> Manifest {
    let name = Path::new(dir).file_name().unwrap().to_str().unwrap();
    let (m, problems) = lint_manifest(&read(&format!("{dir}/package.xml")), name);
    assert_clean(&format!("{dir}/package.xml"), &problems);
    m
}

/// `link` is a relative symlink `target` that resolves to `real`.
fn assert_symlink(link: &str, target: &str, real: &str) {
    let path = repo().join(link);
    let meta = fs::symlink_metadata(&path).unwrap_or_else(|e| panic!("{link}: {e}"));
    assert!(
        meta.file_type().is_symlink(),
        "{link} must be a symlink (to {target}), not a copy"
    );
    assert_eq!(
        fs::read_link(&path).unwrap(),
        PathBuf::from(target),
        "{link}"
    );
    assert_eq!(
        fs::canonicalize(&path).unwrap(),
        fs::canonicalize(repo().join(real)).unwrap(),
        "{link} must resolve to {real}"
    );
}

#[test]
fn every_manifest_is_format_3() {
    for dir in [MSGS_DIR, BRINGUP_DIR, DESCRIPTION_DIR] {
        let m = manifest(dir);
        if m.build_type.as_deref() == Some("ament_cmake") {
            assert!(
                repo().join(dir).join("CMakeLists.txt").is_file(),
                "{dir}: ament_cmake without CMakeLists.txt"
            );
        }
    }
}

#[test]
fn hexnav_msgs_builds_the_crates_msg_files() {
    assert_symlink(&format!("{MSGS_DIR}/msg"), "../../msg", "msg");
    let m = manifest(MSGS_DIR);
    let msgs = read_msgs(&repo().join(MSGS_DIR).join("msg"));
    assert_eq!(
        msgs.keys().map(String::as_str).collect::<Vec<_>>(),
        ["GaitCommand", "GaitPlan", "NavigatorStatus"]
    );
    let problems = lint_interfaces(&m, &read(&format!("{MSGS_DIR}/CMakeLists.txt")), &msgs);
    assert_clean("hexnav_msgs", &problems);
    let (used, _) = msg_dependencies("hexnav_msgs", &msgs);
    assert_eq!(
        used,
        BTreeSet::from(["geometry_msgs".to_string(), "std_msgs".to_string()])
    );
}

#[test]
fn hexnav_description_installs_the_urdf() {
    let m = manifest(DESCRIPTION_DIR);
    assert!(m.runs_with("robot_state_publisher"), "{m:?}");
    assert!(repo()
        .join(DESCRIPTION_DIR)
        .join("urdf/hexapod.urdf")
        .is_file());
    let cmds = cmake_commands(&read(&format!("{DESCRIPTION_DIR}/CMakeLists.txt"))).unwrap();
    assert_clean(
        "hexnav_description CMakeLists.txt",
        &lint_cmake_common(&cmds, &m),
    );
    let cmake = read(&format!("{DESCRIPTION_DIR}/CMakeLists.txt"));
    assert!(cmake.contains("install(DIRECTORY urdf DESTINATION share/${PROJECT_NAME})"));
}

#[test]
fn hexnav_bringup_installs_its_launch_and_config() {
    assert_symlink(
        &format!("{BRINGUP_DIR}/config/hexnav.yaml"),
        "../../../params/hexnav.yaml",
        "params/hexnav.yaml",
    );
    let m = manifest(BRINGUP_DIR);
    for pkg in ["rviz2", "foxglove_bridge", "hexnav_msgs"] {
        assert!(m.runs_with(pkg), "hexnav_bringup must exec_depend on {pkg}");
    }
    let launch = read(&format!("{BRINGUP_DIR}/launch/hexnav.launch.py"));
    for pkg in launch_packages(&launch) {
        assert!(
            m.runs_with(&pkg),
            "the launch file starts a node of {pkg}: exec_depend on it"
        );
    }
    // rviz_common comes with rviz2 itself.
    for pkg in rviz_packages(&read(&format!("{BRINGUP_DIR}/config/hexnav.rviz"))) {
        assert!(
            pkg == "rviz_common" || m.runs_with(&pkg),
            "hexnav.rviz uses {pkg}: exec_depend on it"
        );
    }
    let cmds = cmake_commands(&read(&format!("{BRINGUP_DIR}/CMakeLists.txt"))).unwrap();
    assert_clean(
        "hexnav_bringup CMakeLists.txt",
        &lint_cmake_common(&cmds, &m),
    );
    let installs: Vec<&Vec<String>> = cmds
        .iter()
        .filter(|(n, _)| n == "install")
        .map(|(_, a)| a)
        .collect();
    for dir in ["launch", "config"] {
        assert!(
            installs.iter().any(|a| a.len() > 1
                && a[0] == "DIRECTORY"
                && a[1] == dir
                && a.iter().any(|x| x == "share/${PROJECT_NAME}")),
            "{dir}/ is not installed into share/${{PROJECT_NAME}}"
        );
    }
    // The symlinked parameter file is installed as the file it points to.
    assert!(installs
        .iter()
        .any(|a| a[0] == "FILES" && a.iter().any(|x| x == "hexnav.yaml")));
    for file in ["hexnav.yaml", "hexnav.rviz", "hexnav.foxglove.json"] {
        assert!(
            repo().join(BRINGUP_DIR).join("config").join(file).is_file(),
            "config/{file}"
        );
    }
}

#[test]
fn launch_file_starts_hexnav_run_with_a_params_file() {
    let text = read(&format!("{BRINGUP_DIR}/launch/hexnav.launch.py"));
    assert_clean("hexnav.launch.py", &lint_launch(&text));
    for file in ["'hexnav.yaml'", "'hexnav.rviz'"] {
        assert!(text.contains(file), "the launch file's default {file}");
    }
    // It must at least be Python: compiled (not run, nothing imported) when
    // an interpreter is at hand.
    let python = std::env::var("HEXNAV_PYTHON").unwrap_or_else(|_| "python3".into());
    let path = repo().join(BRINGUP_DIR).join("launch/hexnav.launch.py");
    match std::process::Command::new(&python)
        .args([
            "-c",
            "import ast, sys; ast.parse(open(sys.argv[1]).read(), sys.argv[1])",
        ])
        .arg(&path)
        .output()
    {
        Ok(out) => assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) => eprintln!("skipped the Python syntax check ({python}: {e})"),
    }
}

#[test]
fn rviz_config_shows_the_nodes_topics() {
    assert_clean(
        "hexnav.rviz",
        &lint_rviz(&read(&format!("{BRINGUP_DIR}/config/hexnav.rviz")), &node()),
    );
}

fn status_fields() -> BTreeSet<String> {
    msg_entries(&read("msg/NavigatorStatus.msg"))
        .unwrap()
        .into_iter()
        .filter(|(_, _, constant)| !constant)
        .map(|(_, name, _)| name)
        .collect()
}

#[test]
fn foxglove_layout_shows_the_nodes_topics() {
    let text = read(&format!("{BRINGUP_DIR}/config/hexnav.foxglove.json"));
    assert_clean(
        "hexnav.foxglove.json",
        &lint_foxglove(&text, &node(), &status_fields()),
    );
}

#[test]
fn ros_readme_explains_the_workspace() {
    let text = read("ros/README.md");
    for needle in [
        "src/",
        "colcon build --packages-select hexnav_msgs",
        "ros2 launch hexnav_bringup hexnav.launch.py",
    ] {
        assert!(
            text.contains(needle),
            "ros/README.md does not mention {needle:?}"
        );
    }
}

// ---------------------------------------------------------------------------
// The rules catch what they are for.

#[test]
fn node_topics_resolve_as_rcl_and_the_crate_resolve_them() {
    assert_eq!(resolve("points", "/", "hexnav"), "/points");
    assert_eq!(resolve("~/path", "/", "hexnav"), "/hexnav/path");
    assert_eq!(resolve("/tf", "/robot1", "hexnav"), "/tf");
    assert_eq!(resolve("points", "/robot1", "hexnav"), "/robot1/points");
    assert_eq!(resolve("~/path", "/robot1/", "nav"), "/robot1/nav/path");
    let n = node();
    assert_eq!(n.topic("points"), "/points");
    assert_eq!(n.topic("goal"), "/goal_pose");
    assert_eq!(n.topic("path"), "/hexnav/path");
    assert_eq!(n.topic("height_map"), "/hexnav/height_map");
    assert_eq!(n.topic("status"), "/hexnav/status");
    assert!(
        !n.topics.contains_key("cmd_vel"),
        "cmd_vel is off by default"
    );
    let doc: serde_yaml_ng::Value = serde_yaml_ng::from_str(&read("params/hexnav.yaml")).unwrap();
    for (key, name) in doc["hexnav"]["ros__parameters"]["topics"]
        .as_mapping()
        .unwrap()
    {
        let name = name.as_str().unwrap();
        if name.is_empty() {
            continue;
        }
        for ns in ["/", "/robot1"] {
            assert_eq!(
                resolve(name, ns, "hexnav"),
                hexnav::nav::names::resolve(name, ns, "hexnav").unwrap(),
                "{key:?} in {ns}"
            );
        }
    }
}

#[test]
fn xml_checker_refuses_what_is_not_well_formed() {
    assert!(
        parse_xml("<?xml version=\"1.0\"?>\n<!-- c --><a x='1'><b/>t&amp;<![CDATA[<]]></a>\n")
            .is_ok()
    );
    let root = parse_xml("<a><b k=\"&lt;v&#x41;\">x &gt; y</b></a>").unwrap();
    let b = root.elements().next().unwrap();
    assert_eq!((b.attr("k"), b.text().as_str()), (Some("<vA"), "x > y"));
    for (bad, why) in [
        ("<a><b></a>", "closed by"),
        ("<a><b>", "never closed"),
        ("<a></a><b/>", "after the root"),
        ("<a>text", "never closed"),
        ("text<a/>", "expected '<'"),
        ("<a x=1/>", "not quoted"),
        ("<a x='1' x='2'/>", "twice"),
        ("<a x='<'/>", "'<' in the value"),
        ("<a>AT&T</a>", "'&' without ';'"),
        ("<a>&nbsp;</a>", "unknown entity"),
        ("<a><!-- a -- b --></a>", "'--' inside"),
        ("<a></A>", "closed by"),
        ("<a/><?xml version='1.0'?>", "very first"),
        ("<!DOCTYPE a><a/>", "DOCTYPE"),
        ("<a x='1'y='2'/>", "expected whitespace"),
        ("<1a/>", "expected a name"),
        ("", "expected '<'"),
    ] {
        match parse_xml(bad) {
            Ok(_) => panic!("{bad:?} accepted"),
            Err(e) => assert!(e.contains(why), "{bad:?}: {e} (expected {why:?})"),
        }
    }
}

#[test]
fn manifest_rules_catch_broken_package_xml() {
    let good = read(&format!("{MSGS_DIR}/package.xml"));
    let check = |text: &str| lint_manifest(text, "hexnav_msgs").1;
    assert_clean("unmodified", &check(&good));
    for (from, to, expect) in [
        (
            "<package format=\"3\">",
            "<package format=\"2\">",
            "format=\"3\"",
        ),
        ("<package format=\"3\">", "<package>", "format=\"3\""),
        ("</package>", "</packages>", "not well-formed"),
        ("<license>Apache-2.0</license>", "", "<license> is missing"),
        ("<name>hexnav_msgs</name>", "", "<name> is missing"),
        (
            "<version>0.1.0</version>",
            "<version>0.1.0</version><version>0.1.0</version>",
            "given 2 times",
        ),
        (
            "<version>0.1.0</version>",
            "<version>0.1</version>",
            "not X.Y.Z",
        ),
        (
            "<version>0.1.0</version>",
            "<version>0.01.0</version>",
            "not X.Y.Z",
        ),
        (
            "<name>hexnav_msgs</name>",
            "<name>hexnav_messages</name>",
            "not the directory",
        ),
        (
            "<name>hexnav_msgs</name>",
            "<name>Hexnav_msgs</name>",
            "not a valid package name",
        ),
        (
            " email=\"hexnav-maintainers@example.com\"",
            "",
            "no email attribute",
        ),
        ("hexnav-maintainers@example.com", "nobody", "not an address"),
        ("<member_of_group>", "<member_of_groups>", "not well-formed"),
        (
            "<exec_depend>rosidl_default_runtime</exec_depend>",
            "<exec_depends>rosidl_default_runtime</exec_depends>",
            "unknown element <exec_depends>",
        ),
        (
            "<depend>std_msgs</depend>",
            "<depend>std_msgs</depend><exec_depend>std_msgs</exec_depend>",
            "redundant",
        ),
        (
            "<depend>std_msgs</depend>",
            "<depend>std_msgs</depend><depend>std_msgs</depend>",
            "given twice",
        ),
        ("<build_type>ament_cmake</build_type>", "", "build_type"),
    ] {
        assert_reports(&check(&mutate(&good, from, to)), expect);
    }
    // Order: version before name, license before maintainer, a dependency
    // before the description, export not last.
    let version = "  <version>0.1.0</version>\n";
    let swapped = mutate(
        &mutate(&good, version, ""),
        "  <name>",
        &format!("{version}  <name>"),
    );
    assert_reports(&check(&swapped), "<name> after <version>");
    let license = "  <license>Apache-2.0</license>\n";
    let swapped = mutate(
        &mutate(&good, license, ""),
        "  <maintainer",
        &format!("{license}  <maintainer"),
    );
    assert_reports(&check(&swapped), "<maintainer> after <license>");
    let dep = "  <depend>std_msgs</depend>\n";
    let swapped = mutate(
        &mutate(&good, dep, ""),
        "  <description>",
        &format!("{dep}  <description>"),
    );
    assert_reports(&check(&swapped), "<description> after <depend>");
    let late = mutate(
        &good,
        "</package>",
        "  <exec_depend>launch</exec_depend>\n</package>",
    );
    assert_reports(&check(&late), "<exec_depend> after <export>");
}

#[test]
fn interface_rules_catch_unlisted_msgs_and_missing_dependencies() {
    let xml = read(&format!("{MSGS_DIR}/package.xml"));
    let cmake = read(&format!("{MSGS_DIR}/CMakeLists.txt"));
    let msgs = read_msgs(&repo().join("msg"));
    let check = |xml: &str, cmake: &str, msgs: &BTreeMap<String, String>| {
        let (m, mut problems) = lint_manifest(xml, "hexnav_msgs");
        problems.extend(lint_interfaces(&m, cmake, msgs));
        problems
    };
    assert_clean("unmodified", &check(&xml, &cmake, &msgs));
    for (from, to, expect) in [
        (
            "  \"msg/GaitPlan.msg\"\n",
            "",
            "msg/GaitPlan.msg is not listed",
        ),
        (
            "\"msg/GaitPlan.msg\"",
            "\"msg/GaitPlan.msg\" \"msg/Odometry.msg\"",
            "msg/Odometry.msg, which is not in msg/",
        ),
        (
            "\"msg/GaitPlan.msg\"",
            "\"msg/GaitPlan.msg\" \"msg/GaitPlan.msg\"",
            "twice",
        ),
        (
            "\"msg/GaitPlan.msg\"",
            "\"GaitPlan.msg\"",
            "not a msg/*.msg file",
        ),
        (
            "DEPENDENCIES std_msgs geometry_msgs",
            "DEPENDENCIES std_msgs",
            "geometry_msgs, which is not in DEPENDENCIES",
        ),
        (
            "DEPENDENCIES std_msgs geometry_msgs",
            "DEPENDENCIES std_msgs geometry_msgs nav_msgs",
            "nav_msgs without find_package",
        ),
        (
            "find_package(geometry_msgs REQUIRED)\n",
            "",
            "geometry_msgs without find_package",
        ),
        (
            "ament_export_dependencies(rosidl_default_runtime)",
            "",
            "ament_export_dependencies",
        ),
        (
            "find_package(rosidl_default_generators REQUIRED)\n",
            "",
            "find_package(rosidl_default_generators",
        ),
        (
            "project(hexnav_msgs)",
            "project(hexnav_interfaces)",
            "not the package name",
        ),
        ("ament_package()", "", "ament_package() must be the last"),
        (
            "rosidl_generate_interfaces(${PROJECT_NAME}",
            "rosidl_generate_interfaces(hexnav_msgs_rust",
            "target",
        ),
        ("ament_package()", "ament_package(", "never closed"),
    ] {
        assert_reports(&check(&xml, &mutate(&cmake, from, to), &msgs), expect);
    }
    for (from, to, expect) in [
        (
            "  <depend>geometry_msgs</depend>\n",
            "",
            "package.xml does not <depend> on",
        ),
        (
            "<buildtool_depend>rosidl_default_generators</buildtool_depend>",
            "",
            "rosidl_default_generators</buildtool_depend> is missing",
        ),
        (
            "<exec_depend>rosidl_default_runtime</exec_depend>",
            "",
            "rosidl_default_runtime</exec_depend> is missing",
        ),
        (
            "<member_of_group>rosidl_interface_packages</member_of_group>",
            "",
            "rosidl_interface_packages",
        ),
    ] {
        assert_reports(&check(&mutate(&xml, from, to), &cmake, &msgs), expect);
    }
    // A message that starts using another package, or a type nobody defines.
    let mut more = msgs.clone();
    more.insert("Extra".into(), "nav_msgs/Path path\n".into());
    let cmake_more = mutate(
        &cmake,
        "\"msg/GaitPlan.msg\"",
        "\"msg/GaitPlan.msg\" \"msg/Extra.msg\"",
    );
    let problems = check(&xml, &cmake_more, &more);
    assert_reports(
        &problems,
        "the messages use nav_msgs, which is not in DEPENDENCIES",
    );
    assert_reports(
        &problems,
        "the messages use nav_msgs, which package.xml does not <depend> on",
    );
    let mut typo = msgs.clone();
    let plan = mutate(
        &typo["GaitPlan"],
        "GaitCommand[] commands",
        "GaitComand[] commands",
    );
    typo.insert("GaitPlan".into(), plan);
    assert_reports(&check(&xml, &cmake, &typo), "type GaitComand[]");
    let mut bad_name = msgs;
    let status = mutate(&bad_name["NavigatorStatus"], "uint8 state ", "uint8 State ");
    bad_name.insert("NavigatorStatus".into(), status);
    assert_reports(&check(&xml, &cmake, &bad_name), "bad field name \"State\"");
}

#[test]
fn msg_entries_tell_fields_from_constants() {
    let e = msg_entries(
        "# c\nuint8 A = 1\nuint8 B=2\nstring s  # x\ngeometry_msgs/Pose[] poses\nstring<=5 t\n",
    )
    .unwrap();
    let got: Vec<(&str, &str, bool)> = e
        .iter()
        .map(|(t, n, c)| (t.as_str(), n.as_str(), *c))
        .collect();
    assert_eq!(
        got,
        [
            ("uint8", "A", true),
            ("uint8", "B", true),
            ("string", "s", false),
            ("geometry_msgs/Pose[]", "poses", false),
            ("string<=5", "t", false),
        ]
    );
    assert_eq!(base_type("geometry_msgs/Pose[10]"), "geometry_msgs/Pose");
    assert_eq!(base_type("string<=5"), "string");
    assert!(msg_entries("justatype\n").is_err());
}

#[test]
fn rviz_rules_catch_foreign_topics_frames_and_qos() {
    let good = read(&format!("{BRINGUP_DIR}/config/hexnav.rviz"));
    let n = node();
    assert_clean("unmodified", &lint_rviz(&good, &n));
    for (from, to, expect) in [
        (
            "Value: hexnav/path",
            "Value: plan",
            "topic plan (/plan) is not one hexnav uses",
        ),
        ("Value: hexnav/path", "Value: /hexnav/path", ""),
        (
            "Value: points",
            "Value: /velodyne_points",
            "/velodyne_points",
        ),
        (
            "Value: goal_pose",
            "Value: /move_base_simple/goal",
            "is not one hexnav uses",
        ),
        ("Value: goal_pose", "Value: /goal_pose", ""),
        (
            "Fixed Frame: odom",
            "Fixed Frame: map",
            "Fixed Frame is Some(\"map\")",
        ),
        (
            "Color Layer: value",
            "Color Layer: intensity",
            "not a layer hexnav publishes",
        ),
        (
            "Height Layer: elevation",
            "Height Layer: count",
            "\"elevation\" intended",
        ),
        (
            "Reliability Policy: Best Effort",
            "Reliability Policy: Reliable",
            "best effort",
        ),
        (
            "Class: rviz_default_plugins/TF\n      Enabled: true",
            "Class: rviz_default_plugins/TF\n      Enabled: false",
            "no enabled rviz_default_plugins/TF",
        ),
        (
            "      Enabled: false\n      Links:",
            "      Enabled: true\n      Links:",
            "RobotModel is enabled",
        ),
        (
            "Class: grid_map_rviz_plugin/GridMap",
            "Class: grid_map_rviz_plugin",
            "not package/Name",
        ),
        (
            "Class: rviz_default_plugins/SetGoal",
            "Class: rviz_default_plugins/SetInitialPose",
            "2D Goal Pose",
        ),
        (
            "Visualization Manager:",
            "Visualization Manager:\n  - [",
            "not YAML",
        ),
        (
            "Visualization Manager:",
            "Visualisation Manager:",
            "no Visualization Manager",
        ),
    ] {
        let problems = lint_rviz(&mutate(&good, from, to), &n);
        if expect.is_empty() {
            assert_clean(&format!("{from} -> {to}"), &problems);
        } else {
            assert_reports(&problems, expect);
        }
    }
    // Durability: the path and height map displays must be transient local,
    // and nobody may ask the volatile status topic for it.
    let path_block = "Durability Policy: Transient Local\n        Filter size: 10\n        History Policy: Keep Last\n        Reliability Policy: Reliable\n        Value: hexnav/path";
    assert_reports(
        &lint_rviz(
            &mutate(
                &good,
                path_block,
                &path_block.replace("Transient Local", "Volatile"),
            ),
            &n,
        ),
        "the Path display must subscribe transient local",
    );
    let map_block = path_block.replace("hexnav/path", "hexnav/height_map");
    assert_reports(
        &lint_rviz(
            &mutate(
                &good,
                &map_block,
                &map_block.replace("Transient Local", "Volatile"),
            ),
            &n,
        ),
        "the GridMap display must subscribe transient local",
    );
    assert_reports(
        &lint_rviz(
            &mutate(&good, "Value: hexnav/path", "Value: hexnav/status"),
            &n,
        ),
        "asks /hexnav/status for transient local",
    );
    // An extra tool that publishes where hexnav does not listen.
    let extra = "  Tools:\n    - Class: rviz_default_plugins/PublishPoint\n      Topic:\n        Value: /clicked_point\n";
    assert_reports(
        &lint_rviz(&mutate(&good, "  Tools:\n", extra), &n),
        "/clicked_point",
    );
}

#[test]
fn foxglove_rules_catch_foreign_topics_frames_and_fields() {
    let good = read(&format!("{BRINGUP_DIR}/config/hexnav.foxglove.json"));
    let (n, fields) = (node(), status_fields());
    assert_clean("unmodified", &lint_foxglove(&good, &n, &fields));
    for (from, to, expect) in [
        (
            "\"/hexnav/path\": {",
            "\"/plan\": {",
            "topic /plan is not one hexnav uses",
        ),
        (
            "\"/hexnav/path\": {",
            "\"/hexnav/path2\": {",
            "does not show /hexnav/path",
        ),
        (
            "\"poseTopic\": \"/goal_pose\"",
            "\"poseTopic\": \"/move_base_simple/goal\"",
            "/move_base_simple/goal",
        ),
        (
            "\"poseTopic\": \"/goal_pose\"",
            "\"poseTopic\": \"/hexnav/status\"",
            "hexnav takes goals on /goal_pose",
        ),
        (
            "\"topicPath\": \"/hexnav/status\"",
            "\"topicPath\": \"/status\"",
            "topic /status is not one",
        ),
        (
            "/hexnav/status.planning_time_ms",
            "/hexnav/status.planning_ms",
            "NavigatorStatus has no field planning_ms",
        ),
        (
            "/hexnav/status.distance_to_goal_m",
            "/hexnav/status.cycles_to_goal",
            "no Plot of /hexnav/status.distance_to_goal_m",
        ),
        (
            "\"followTf\": \"base_link\"",
            "\"followTf\": \"map\"",
            "not the robot's",
        ),
        (
            "\"fixedFrame\": \"odom\"",
            "\"fixedFrame\": \"map\"",
            "fixed frame",
        ),
        (
            "\"first\": \"3D!hexnav\"",
            "\"first\": \"3D!other\"",
            "which configById does not configure",
        ),
        (
            "\"second\": \"Plot!hexnavplanning\"",
            "\"second\": \"RawMessages!hexnavstatus\"",
            "panel Plot!hexnavplanning is not in the layout",
        ),
        ("\"configById\": {", "\"configById\": {,", "not JSON"),
        ("\"layout\": {", "\"layouts\": {", "no layout"),
    ] {
        assert_reports(
            &lint_foxglove(&mutate(&good, from, to), &n, &fields),
            expect,
        );
    }
    // Neither a Raw Messages nor a State Transitions panel on the status.
    let none = mutate(
        &mutate(
            &good,
            "\"topicPath\": \"/hexnav/status\"",
            "\"topicPath\": \"\"",
        ),
        "\"value\": \"/hexnav/status.state\"",
        "\"value\": \"/goal_pose.pose\"",
    );
    assert_reports(
        &lint_foxglove(&none, &n, &fields),
        "no Raw Messages or State Transitions panel",
    );
    assert_eq!(
        path_topic("/hexnav/status.goal.x"),
        ("/hexnav/status", Some("goal"))
    );
    assert_eq!(path_topic("/points"), ("/points", None));
}

#[test]
fn launch_rules_catch_a_launch_file_that_does_not_run_hexnav() {
    let good = read(&format!("{BRINGUP_DIR}/launch/hexnav.launch.py"));
    assert_clean("unmodified", &lint_launch(&good));
    for (from, to, expect) in [
        (
            "'--params-file', params_file",
            "params_file",
            "'--params-file'",
        ),
        (
            "hexnav_bin, 'run', '--autostart'",
            "hexnav_bin, '--autostart'",
            "'run'",
        ),
        ("ExecuteProcess(\n", "Node(\n", "ExecuteProcess("),
        (
            "'rviz', default_value",
            "'show_rviz', default_value",
            "declare the argument rviz",
        ),
        (
            "LaunchConfiguration('rviz')",
            "LaunchConfiguration('show_rviz')",
            "never uses the argument rviz",
        ),
    ] {
        assert_reports(&lint_launch(&mutate(&good, from, to)), expect);
    }
    assert_eq!(
        launch_packages(&good),
        BTreeSet::from(["foxglove_bridge".to_string(), "rviz2".to_string()])
    );
}
