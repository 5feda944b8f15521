//! ROS 2 topic names: validation, resolution against the node's namespace
//! (`name` -> `/ns/name`, `~/name` -> `/ns/node/name`, `{node}`/`{ns}`
//! substitutions) and `-r from:=to` remapping, as rcl does them.

use crate::NavError;

/// One `-r [node:]from:=to` rule.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// The node it is for (`node:from:=to`); `None` = every node.
    pub node: Option<String>,
    /// The name matched (resolved against the node's namespace first).
    pub from: String,
    /// Its replacement.
    pub to: String,
}

fn bad(name: &str, problem: &'static str) -> NavError {
    NavError::BadName {
        name: name.into(),
        problem,
    }
}

/// Checks a node name: letters, digits and `_`, not starting with a digit.
pub fn validate_node_name(name: &str) -> Result<(), NavError> {
    if name.is_empty() {
        return Err(bad(name, "a node name must not be empty"));
    }
    if name.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(bad(name, "a node name must not start with a digit"));
    }
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(bad(
            name,
            "a node name holds only letters, digits and underscores",
        ));
    }
    Ok(())
}

/// Checks a fully qualified name (`/a/b`): absolute, tokens of letters,
/// digits and `_` not starting with a digit, no empty token, no trailing
/// `/` except the root itself.
pub fn validate_absolute(name: &str) -> Result<(), NavError> {
    if !name.starts_with('/') {
        return Err(bad(name, "must start with '/'"));
    }
    if name == "/" {
        return Ok(());
    }
    for token in name[1..].split('/') {
        if token.is_empty() {
            return Err(bad(name, "empty name token (a repeated or trailing '/')"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad(name, "a token must not start with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad(
                name,
                "a token holds only letters, digits and underscores",
            ));
        }
        if token.contains("__") {
            return Err(bad(name, "a token must not hold a repeated '_'"));
        }
    }
    Ok(())
}

/// Normalises a namespace (`robot1` -> `/robot1`, `/a/` -> `/a`) and checks it.
pub fn normalise_namespace(ns: &str) -> Result<String, NavError> {
    let mut out = if ns.starts_with('/') {
        ns.to_string()
    } else {
        format!("/{ns}")
    };
    while out.len() > 1 && out.ends_with('/') {
        out.pop();
    }
    validate_absolute(&out)?;
    Ok(out)
}

/// Resolves `name` for node `node` in namespace `ns` (normalised): an
/// absolute name stays, `~` is the node's own name, a relative name goes
/// under the namespace; `{node}` and `{ns}` (or `{namespace}`) are
/// substituted first. The result is checked.
pub fn resolve(name: &str, ns: &str, node: &str) -> Result<String, NavError> {
    let ns_trimmed = ns.trim_end_matches('/');
    let substituted = name
        .replace("{node}", node)
        .replace("{namespace}", ns_trimmed)
        .replace("{ns}", ns_trimmed);
    let full = if substituted.starts_with('/') {
        substituted
    } else if substituted == "~" {
        format!("{ns_trimmed}/{node}")
    } else if let Some(rest) = substituted.strip_prefix("~/") {
        format!("{ns_trimmed}/{node}/{rest}")
    } else if substituted.starts_with('~') {
        return Err(bad(name, "'~' must be followed by '/'"));
    } else {
        format!("{ns_trimmed}/{substituted}")
    };
    validate_absolute(&full).map_err(|e| match e {
        NavError::BadName { problem, .. } => bad(name, problem),
        other => other,
    })?;
    Ok(full)
}

/// Resolves `name`, then applies the first remap rule (for this node or
/// every node) whose resolved `from` equals it; the rule's `to` is resolved
/// the same way.
pub fn resolve_and_remap(
    name: &str,
    ns: &str,
    node: &str,
    remaps: &[Remap],
) -> Result<String, NavError> {
    let resolved = resolve(name, ns, node)?;
    for rule in remaps {
        if rule.node.as_deref().is_some_and(|n| n != node) {
            continue;
        }
        if resolve(&rule.from, ns, node)? == resolved {
            return resolve(&rule.to, ns, node);
        }
    }
    Ok(resolved)
}

/// The DDS topic name of a resolved ROS topic name (`/a/b` -> `rt/a/b`).
pub fn dds_topic(resolved: &str) -> String {
    format!("rt{resolved}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_resolve_as_rcl_resolves_them() {
        assert_eq!(resolve("points", "/", "hexnav").unwrap(), "/points");
        assert_eq!(
            resolve("points", "/robot1", "hexnav").unwrap(),
            "/robot1/points"
        );
        assert_eq!(resolve("/points", "/robot1", "hexnav").unwrap(), "/points");
        assert_eq!(resolve("~/path", "/", "hexnav").unwrap(), "/hexnav/path");
        assert_eq!(resolve("~/path", "/r1", "nav").unwrap(), "/r1/nav/path");
        assert_eq!(resolve("~", "/r1", "nav").unwrap(), "/r1/nav");
        assert_eq!(resolve("{node}/x", "/r1", "nav").unwrap(), "/r1/nav/x");
        assert_eq!(
            resolve("/{ns}/x", "/r1", "nav").unwrap_err(),
            NavError::BadName {
                name: "/{ns}/x".into(),
                problem: "empty name token (a repeated or trailing '/')"
            }
        );
        assert!(resolve("~path", "/", "n").is_err());
        assert!(resolve("a//b", "/", "n").is_err());
        assert!(resolve("a/", "/", "n").is_err());
        assert!(resolve("1a", "/", "n").is_err());
        assert!(resolve("a-b", "/", "n").is_err());
        assert!(resolve("a__b", "/", "n").is_err());
    }

    #[test]
    fn remaps_match_resolved_names_and_the_first_rule_wins() {
        let rules = vec![
            Remap {
                node: Some("other".into()),
                from: "points".into(),
                to: "/nope".into(),
            },
            Remap {
                node: None,
                from: "/r1/points".into(),
                to: "velodyne_points".into(),
            },
            Remap {
                node: None,
                from: "points".into(),
                to: "/second".into(),
            },
            Remap {
                node: Some("nav".into()),
                from: "~/path".into(),
                to: "/plan".into(),
            },
        ];
        let r = |n: &str| resolve_and_remap(n, "/r1", "nav", &rules).unwrap();
        assert_eq!(r("points"), "/r1/velodyne_points");
        assert_eq!(r("~/path"), "/plan");
        assert_eq!(r("odom"), "/r1/odom");
        assert_eq!(dds_topic(&r("odom")), "rt/r1/odom");
    }

    #[test]
    fn namespaces_and_node_names_are_checked() {
        assert_eq!(normalise_namespace("robot1").unwrap(), "/robot1");
        assert_eq!(normalise_namespace("/a/b/").unwrap(), "/a/b");
        assert_eq!(normalise_namespace("/").unwrap(), "/");
        assert!(normalise_namespace("/a b").is_err());
        assert!(validate_node_name("hexnav").is_ok());
        assert!(validate_node_name("hex-nav").is_err());
        assert!(validate_node_name("9nav").is_err());
        assert!(validate_node_name("").is_err());
    }
}
