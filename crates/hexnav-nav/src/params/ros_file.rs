//! The ROS 2 parameter file: `node: ros__parameters: {...}` (or `/**`),
//! several files merged in order, then `-p name:=value` overrides, read into
//! [`Params`] and validated.

use super::*;

impl Params {
    /// Parses a ROS 2 parameter file for node `node` (`node:` or `/node:` or
    /// `/**:` at the top, then `ros__parameters:`); values in the node's own
    /// block override the wildcard block. Validates the result.
    pub fn from_ros_yaml(text: &str, node: &str) -> Result<Self, NavError> {
        Self::from_ros_yaml_with(text, node, &[])
    }

    /// [`from_ros_yaml`](Self::from_ros_yaml), then `overrides` of dotted
    /// names (`grid.size_cells`) with YAML values (`100`, `[0.1, 0.2]`), as
    /// `--ros-args -p name:=value` gives them.
    pub fn from_ros_yaml_with(
        text: &str,
        node: &str,
        overrides: &[(String, String)],
    ) -> Result<Self, NavError> {
        Self::from_ros_files(&[text], node, overrides).map(|(p, _)| p)
    }

    /// [`from_ros_yaml_with`](Self::from_ros_yaml_with) over several
    /// parameter files (`--params-file` may be given more than once; a
    /// later file wins). ROS 2's own `use_sim_time` may be in them or in
    /// the overrides: it is returned beside the parameters.
    pub fn from_ros_files(
        texts: &[&str],
        node: &str,
        overrides: &[(String, String)],
    ) -> Result<(Self, Option<bool>), NavError> {
        let node = node.trim_start_matches('/');
        let mut merged = serde_yaml_ng::Value::Mapping(Default::default());
        let mut found = false;
        for text in texts {
            let doc: serde_yaml_ng::Value =
                serde_yaml_ng::from_str(text).map_err(|e| NavError::ParamFile(e.to_string()))?;
            let top = doc
                .as_mapping()
                .ok_or_else(|| NavError::ParamFile("the top level must be a mapping".into()))?;
            // The wildcard first, then the node's own block on top of it.
            for wanted in ["**", node] {
                for (key, value) in top {
                    let Some(key) = key.as_str() else { continue };
                    let key = key.trim_start_matches('/');
                    let matches =
                        key == wanted || (wanted != "**" && key.ends_with(&format!("/{wanted}")));
                    if !matches {
                        continue;
                    }
                    let Some(block) = value.get("ros__parameters") else {
                        continue;
                    };
                    merge(&mut merged, block);
                    found = true;
                }
            }
        }
        if !found {
            return Err(NavError::NoNodeBlock { node: node.into() });
        }
        for (name, value) in overrides {
            let value: serde_yaml_ng::Value = serde_yaml_ng::from_str(value)
                .map_err(|e| invalid(name, format!("value {value:?} is not YAML: {e}")))?;
            let mut nested = value;
            for part in name.split('.').rev() {
                if part.is_empty() {
                    return Err(invalid(name, "empty name component"));
                }
                let mut m = serde_yaml_ng::Mapping::new();
                m.insert(part.into(), nested);
                nested = serde_yaml_ng::Value::Mapping(m);
            }
            merge(&mut merged, &nested);
        }
        let use_sim_time = match merged
            .as_mapping_mut()
            .and_then(|m| m.remove("use_sim_time"))
        {
            None => None,
            Some(serde_yaml_ng::Value::Bool(b)) => Some(b),
            Some(other) => {
                return Err(invalid(
                    "use_sim_time",
                    format!("must be true or false, got {other:?}"),
                ))
            }
        };
        let params: Params =
            serde_yaml_ng::from_value(merged).map_err(|e| NavError::ParamFile(e.to_string()))?;
        params.validate()?;
        Ok((params, use_sim_time))
    }
}

/// Deep-merges mapping `over` into `base`.
fn merge(base: &mut serde_yaml_ng::Value, over: &serde_yaml_ng::Value) {
    match (base, over) {
        (serde_yaml_ng::Value::Mapping(b), serde_yaml_ng::Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(k) {
                    Some(existing) if existing.is_mapping() && v.is_mapping() => merge(existing, v),
                    _ => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}
