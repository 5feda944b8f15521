//! [`Params`] as ROS 2 parameters: every key of `params/hexnav.yaml` under
//! its dotted name (`grid.size_cells`), with the value types `ros2 param`
//! shows, and a set checked by the same [`Params::validate`] a file is.
//!
//! Some parameters shape state the node built at start (its subscriptions,
//! the grid's size, the loaded weights): a set of one of those is refused
//! with the reason, as a read-only parameter is in rclcpp.

use ros2_client::ParameterValue;
use serde_yaml_ng::Value;

use hexnav_nav::params::Params;

/// Parameter name prefixes a running node cannot change.
pub const READ_ONLY: &[&str] = &[
    "topics.",
    "frames.",
    "grid.size_cells",
    "grid.resolution_m",
    "gaits.",
    "planner.weights",
];

/// True if `name` cannot change while the node runs.
pub fn is_read_only(name: &str) -> bool {
    READ_ONLY.iter().any(|p| {
        if p.ends_with('.') {
            name.starts_with(p)
        } else {
            name == *p
        }
    })
}

fn to_parameter(value: &Value) -> Option<ParameterValue> {
    Some(match value {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64()?),
        Value::Number(n) => ParameterValue::Double(n.as_f64()?),
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.iter().all(|v| v.as_f64().is_some()) && !items.is_empty() {
                // A YAML list of numbers is a double array when any is not an
                // integer (`[0.1, 0.2]`), else an integer array.
                if items.iter().all(|v| v.is_i64()) {
                    ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
                } else {
                    ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
                }
            } else if items.iter().all(Value::is_bool) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(Value::is_string) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|v| v.as_str().map(str::to_string))
                        .collect(),
                )
            } else {
                return None;
            }
        }
        _ => return None,
    })
}

fn collect(prefix: &str, value: &Value, out: &mut Vec<(String, ParameterValue)>) {
    if let Value::Mapping(m) = value {
        for (k, v) in m {
            let Some(k) = k.as_str() else { continue };
            let name = if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            };
            collect(&name, v, out);
        }
    } else if let Some(p) = to_parameter(value) {
        out.push((prefix.to_string(), p));
    }
}

/// Every parameter, by dotted name, in the file's order.
pub fn flatten(params: &Params) -> Vec<(String, ParameterValue)> {
    let value = serde_yaml_ng::to_value(params).unwrap_or(Value::Null);
    let mut out = Vec::new();
    collect("", &value, &mut out);
    out
}

/// A parameter value as the YAML text a `-p name:=value` override holds.
pub fn to_yaml(value: &ParameterValue) -> Result<String, String> {
    fn list<T: ToString>(items: &[T]) -> String {
        let items: Vec<String> = items.iter().map(T::to_string).collect();
        format!("[{}]", items.join(", "))
    }
    fn float(x: f64) -> String {
        // Keep a double a double in YAML (`1` would read as an integer).
        if x.is_finite() && x.fract() == 0.0 {
            format!("{x:.1}")
        } else {
            x.to_string()
        }
    }
    Ok(match value {
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(x) => float(*x),
        ParameterValue::String(s) => {
            serde_yaml_ng::to_string(&Value::String(s.clone())).map_err(|e| e.to_string())?
        }
        ParameterValue::BooleanArray(v) => list(v),
        ParameterValue::IntegerArray(v) => list(v),
        ParameterValue::DoubleArray(v) => {
            format!(
                "[{}]",
                v.iter().map(|x| float(*x)).collect::<Vec<_>>().join(", ")
            )
        }
        ParameterValue::StringArray(v) => serde_yaml_ng::to_string(&Value::Sequence(
            v.iter().map(|s| Value::String(s.clone())).collect(),
        ))
        .map_err(|e| e.to_string())?,
        ParameterValue::NotSet => return Err("a parameter cannot be unset".into()),
        ParameterValue::ByteArray(_) => return Err("no hexnav parameter is a byte array".into()),
    })
}

/// `current` with parameter `name` set to `value`, validated as a file
/// would be; the error says why not.
pub fn with_value(current: &Params, name: &str, value: &ParameterValue) -> Result<Params, String> {
    let yaml = to_yaml(value)?;
    let mut text = String::from("hexnav:\n  ros__parameters:\n");
    let body = serde_yaml_ng::to_string(current).map_err(|e| e.to_string())?;
    for line in body.lines() {
        text.push_str("    ");
        text.push_str(line);
        text.push('\n');
    }
    Params::from_ros_yaml_with(&text, "hexnav", &[(name.to_string(), yaml)])
        .map_err(|e| e.to_string())
}

/// Checks a `ros2 param set` of `name` to `value` on a node running with
/// `current`: the new parameters, or the reason it is refused.
pub fn check_set(current: &Params, name: &str, value: &ParameterValue) -> Result<Params, String> {
    let next = with_value(current, name, value)?;
    if is_read_only(name) && next != *current {
        return Err(format!(
            "parameter {name} is read-only while the node runs (restart it with -p {name}:=...)"
        ));
    }
    Ok(next)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_flattened_with_its_ros_type() {
        let p = Params::default();
        let flat = flatten(&p);
        let get = |n: &str| {
            flat.iter()
                .find(|(k, _)| k == n)
                .map(|(_, v)| v.clone())
                .unwrap_or_else(|| panic!("{n} missing"))
        };
        assert_eq!(get("grid.size_cells"), ParameterValue::Integer(200));
        assert_eq!(get("grid.resolution_m"), ParameterValue::Double(0.2));
        assert_eq!(get("planner.allow_unknown"), ParameterValue::Boolean(true));
        assert_eq!(
            get("gaits.step_length_m"),
            ParameterValue::DoubleArray(vec![0.1, 0.2, 0.3])
        );
        assert_eq!(get("frames.odom"), ParameterValue::String("odom".into()));
        // One entry per leaf of the parameter file.
        let file = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/hexnav.yaml"),
        )
        .unwrap();
        let leaves = file
            .lines()
            .filter(|l| {
                let t = l.trim_start();
                !t.starts_with('#')
                    && t.contains(": ")
                    && !t.trim_end().ends_with(':')
                    && t.split(':')
                        .nth(1)
                        .is_some_and(|v| !v.split('#').next().unwrap().trim().is_empty())
            })
            .count();
        assert_eq!(flat.len(), leaves);
    }

    #[test]
    fn values_round_trip_through_a_set() {
        let p = Params::default();
        for (name, value) in flatten(&p) {
            let again = with_value(&p, &name, &value).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(again, p, "{name}");
        }
        let p2 = check_set(&p, "planner.living_cost", &ParameterValue::Double(-1.0)).unwrap();
        assert_eq!(p2.planner.living_cost, -1.0);
        let p3 = check_set(&p, "planner.max_sweeps", &ParameterValue::Integer(500)).unwrap();
        assert_eq!(p3.planner.max_sweeps, 500);
    }

    #[test]
    fn bad_sets_are_refused_with_the_reason() {
        let p = Params::default();
        let e = check_set(
            &p,
            "planner.goal_tolerance_m",
            &ParameterValue::Double(-1.0),
        )
        .unwrap_err();
        assert!(e.contains("planner.goal_tolerance_m"), "{e}");
        let e = check_set(&p, "grid.size_cells", &ParameterValue::Integer(100)).unwrap_err();
        assert!(e.contains("read-only"), "{e}");
        let e = check_set(&p, "planner.nope", &ParameterValue::Double(1.0)).unwrap_err();
        assert!(e.contains("nope"), "{e}");
        // Setting a read-only parameter to its current value is not a change.
        assert!(check_set(&p, "grid.size_cells", &ParameterValue::Integer(200)).is_ok());
        // The ranges hold for a live set too: a huge distance would loop
        // over millions of cells, a huge timeout never fire.
        for (name, v) in [
            ("planner.inflation_m", 1e9),
            ("planner.fill_unknown_m", 1e6),
            ("timeouts.plan_s", 1e300),
        ] {
            let e = check_set(&p, name, &ParameterValue::Double(v)).unwrap_err();
            assert!(e.contains(name) && e.contains("must be in"), "{e}");
        }
    }
}
