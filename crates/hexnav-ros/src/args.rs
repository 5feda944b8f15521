//! The ROS 2 conventions `ros2-client` leaves to the application: the
//! `--ros-args` tail of a node's command line and the `ROS_*` environment.
//!
//! Pure: [`RosArgs::parse`] takes the words, [`RosEnv::from_vars`] a lookup
//! function, so both are tested without a process or an environment.

use std::path::PathBuf;

use thiserror::Error;

pub use hexnav_nav::names::Remap;

/// A `--ros-args` tail or a `ROS_*` variable that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RosArgsError {
    /// A flag that needs a value came last.
    #[error("--ros-args: {flag} needs a value")]
    MissingValue {
        /// The flag.
        flag: String,
    },
    /// A rule without `:=`.
    #[error("--ros-args: {flag} {rule:?}: expected NAME:=VALUE")]
    NotARule {
        /// The flag.
        flag: String,
        /// What followed it.
        rule: String,
    },
    /// A flag ROS 2 does not define.
    #[error("--ros-args: unknown argument {0:?} (known: -r/--remap, -p/--param, --params-file, --log-level, -e/--enclave, --log-config-file, --[enable|disable]-{{rosout|stdout|external-lib}}-logs)")]
    Unknown(String),
    /// A word outside `--ros-args ... [--]`.
    #[error("unexpected argument {0:?} (ROS arguments go after --ros-args)")]
    NotRos(String),
    /// A bad `ROS_*` environment variable.
    #[error("environment variable {name}={value:?}: {problem}")]
    Env {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        problem: String,
    },
}

/// One `-p [node:]name:=value` override.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamOverride {
    /// The node it is for; `None` = every node.
    pub node: Option<String>,
    /// The dotted parameter name.
    pub name: String,
    /// Its value, as YAML text (`1.5`, `true`, `[0.1, 0.2]`, `text`).
    pub value: String,
}

/// What a `--ros-args` tail says.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RosArgs {
    /// Name remapping rules (not `__ns`/`__node`), in order.
    pub remaps: Vec<Remap>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name` (or `__name`).
    pub node_name: Option<String>,
    /// `-p` overrides, in order (later wins).
    pub params: Vec<ParamOverride>,
    /// `--params-file` files, in order (later wins).
    pub params_files: Vec<PathBuf>,
    /// `--log-level [logger:=]level`, the last one for all loggers.
    pub log_level: Option<String>,
}

/// Splits `[node:]name:=value`; a `:` before the `:=` separates a node
/// name (ROS 2 rule syntax; a name itself never holds a single `:`).
fn split_rule(flag: &str, rule: &str) -> Result<(Option<String>, String, String), RosArgsError> {
    let Some((lhs, value)) = rule.split_once(":=") else {
        return Err(RosArgsError::NotARule {
            flag: flag.into(),
            rule: rule.into(),
        });
    };
    let (node, name) = match lhs.split_once(':') {
        Some((node, name)) => (Some(node.to_string()), name),
        None => (None, lhs),
    };
    if name.is_empty() {
        return Err(RosArgsError::NotARule {
            flag: flag.into(),
            rule: rule.into(),
        });
    }
    Ok((node, name.to_string(), value.to_string()))
}

impl RosArgs {
    /// Parses a command line's words after the program's own arguments:
    /// every `--ros-args ... [--]` block (there may be several). A word
    /// outside a block is an error.
    pub fn parse<I, S>(words: I) -> Result<Self, RosArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut words = words.into_iter().map(Into::into);
        let mut in_block = false;
        while let Some(word) = words.next() {
            if word == "--ros-args" {
                in_block = true;
                continue;
            }
            if !in_block {
                return Err(RosArgsError::NotRos(word));
            }
            let mut value = |flag: &str| {
                words.next().ok_or_else(|| RosArgsError::MissingValue {
                    flag: flag.to_string(),
                })
            };
            match word.as_str() {
                "--" => in_block = false,
                "-r" | "--remap" => {
                    let rule = value(&word)?;
                    let (node, from, to) = split_rule(&word, &rule)?;
                    match from.as_str() {
                        "__ns" => out.namespace = Some(to),
                        "__node" | "__name" => out.node_name = Some(to),
                        _ => out.remaps.push(Remap { node, from, to }),
                    }
                }
                "-p" | "--param" => {
                    let rule = value(&word)?;
                    let (node, name, value) = split_rule(&word, &rule)?;
                    out.params.push(ParamOverride { node, name, value });
                }
                "--params-file" => out.params_files.push(PathBuf::from(value(&word)?)),
                "--log-level" => {
                    let level = value(&word)?;
                    // `logger:=level` sets one logger; hexnav has one.
                    let level = level
                        .rsplit_once(":=")
                        .map_or(level.as_str(), |(_, l)| l)
                        .to_string();
                    out.log_level = Some(level);
                }
                "-e" | "--enclave" | "--log-config-file" => {
                    value(&word)?;
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                _ => return Err(RosArgsError::Unknown(word)),
            }
        }
        Ok(out)
    }

    /// The `-p` overrides for node `node` (those without a node prefix and
    /// those naming it), as `(name, value)` pairs.
    pub fn params_for(&self, node: &str) -> Vec<(String, String)> {
        self.params
            .iter()
            .filter(|p| p.node.as_deref().is_none_or(|n| n == node))
            .map(|p| (p.name.clone(), p.value.clone()))
            .collect()
    }
}

/// The `ROS_*` environment a node reads at start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosEnv {
    /// `ROS_DOMAIN_ID` (default 0).
    pub domain_id: u16,
    /// `ROS_LOCALHOST_ONLY=1` or `ROS_AUTOMATIC_DISCOVERY_RANGE` of
    /// `LOCALHOST` (or `OFF`): DDS on 127.0.0.1 only.
    pub localhost_only: bool,
}

/// The largest domain id ROS 2 allows on Linux (ports stay below 65535).
pub const MAX_DOMAIN_ID: u16 = 232;

impl RosEnv {
    /// Reads the process environment.
    pub fn from_env() -> Result<Self, RosArgsError> {
        Self::from_vars(|name| std::env::var(name).ok())
    }

    /// Reads the variables through `get` (`None` = unset).
    pub fn from_vars(get: impl Fn(&str) -> Option<String>) -> Result<Self, RosArgsError> {
        let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
            None => 0,
            Some(s) if s.is_empty() => 0,
            Some(s) => match s.parse::<u16>() {
                Ok(id) if id <= MAX_DOMAIN_ID => id,
                _ => {
                    return Err(RosArgsError::Env {
                        name: "ROS_DOMAIN_ID",
                        value: s,
                        problem: format!("expected an integer 0..={MAX_DOMAIN_ID}"),
                    })
                }
            },
        };
        let localhost_env = match get("ROS_LOCALHOST_ONLY").as_deref().map(str::trim) {
            None | Some("") | Some("0") => false,
            Some("1") => true,
            Some(other) => {
                return Err(RosArgsError::Env {
                    name: "ROS_LOCALHOST_ONLY",
                    value: other.into(),
                    problem: "expected 0 or 1".into(),
                })
            }
        };
        let range = get("ROS_AUTOMATIC_DISCOVERY_RANGE");
        let range_local = match range.as_deref().map(str::trim) {
            None | Some("") | Some("SUBNET") | Some("SYSTEM_DEFAULT") => false,
            Some("LOCALHOST") | Some("OFF") => true,
            Some(other) => {
                return Err(RosArgsError::Env {
                    name: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                    value: other.into(),
                    problem: "expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT".into(),
                })
            }
        };
        Ok(RosEnv {
            domain_id,
            localhost_only: localhost_env || range_local,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_tail_parses() {
        let a = RosArgs::parse([
            "--ros-args",
            "-r",
            "__ns:=/robot1",
            "--remap",
            "__node:=nav",
            "-r",
            "points:=/velodyne_points",
            "-r",
            "nav:odom:=/odometry/filtered",
            "-p",
            "grid.size_cells:=100",
            "--param",
            "other:planner.gamma:=0.9",
            "--params-file",
            "params/hexnav.yaml",
            "--log-level",
            "hexnav:=debug",
            "--disable-rosout-logs",
            "--",
        ])
        .unwrap();
        assert_eq!(a.namespace.as_deref(), Some("/robot1"));
        assert_eq!(a.node_name.as_deref(), Some("nav"));
        assert_eq!(
            a.remaps,
            vec![
                Remap {
                    node: None,
                    from: "points".into(),
                    to: "/velodyne_points".into()
                },
                Remap {
                    node: Some("nav".into()),
                    from: "odom".into(),
                    to: "/odometry/filtered".into()
                },
            ]
        );
        assert_eq!(
            a.params_for("nav"),
            vec![("grid.size_cells".to_string(), "100".to_string())]
        );
        assert_eq!(a.params_for("other").len(), 2);
        assert_eq!(a.params_files, vec![PathBuf::from("params/hexnav.yaml")]);
        assert_eq!(a.log_level.as_deref(), Some("debug"));
    }

    #[test]
    fn bad_tails_are_refused_with_the_reason() {
        assert_eq!(
            RosArgs::parse(["--ros-args", "-p"]),
            Err(RosArgsError::MissingValue { flag: "-p".into() })
        );
        assert!(matches!(
            RosArgs::parse(["--ros-args", "-r", "points"]),
            Err(RosArgsError::NotARule { .. })
        ));
        assert!(matches!(
            RosArgs::parse(["--ros-args", "-p", ":=3"]),
            Err(RosArgsError::NotARule { .. })
        ));
        assert_eq!(
            RosArgs::parse(["--ros-args", "--frobnicate"]),
            Err(RosArgsError::Unknown("--frobnicate".into()))
        );
        assert_eq!(
            RosArgs::parse(["stray"]),
            Err(RosArgsError::NotRos("stray".into()))
        );
        assert_eq!(
            RosArgs::parse(["--ros-args", "--", "stray"]),
            Err(RosArgsError::NotRos("stray".into()))
        );
        assert_eq!(RosArgs::parse(Vec::<String>::new()), Ok(RosArgs::default()));
    }

    fn env(vars: &[(&str, &str)]) -> Result<RosEnv, RosArgsError> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        RosEnv::from_vars(move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone()))
    }

    #[test]
    fn the_environment_gives_the_domain_and_the_localhost_mode() {
        assert_eq!(
            env(&[]),
            Ok(RosEnv {
                domain_id: 0,
                localhost_only: false
            })
        );
        let e = env(&[("ROS_DOMAIN_ID", "42"), ("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!((e.domain_id, e.localhost_only), (42, true));
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")]).unwrap();
        assert!(e.localhost_only);
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")]).unwrap();
        assert!(!e.localhost_only);
        for bad in [
            ("ROS_DOMAIN_ID", "233"),
            ("ROS_DOMAIN_ID", "x"),
            ("ROS_LOCALHOST_ONLY", "yes"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "everywhere"),
        ] {
            let err = env(&[bad]).unwrap_err();
            assert!(err.to_string().contains(bad.0), "{err}");
        }
    }
}
