//! Fuzzes the parameter surfaces: a ROS 2 parameter file and `-p`
//! overrides (`NAME:=VALUE` lines after a `---` line), then, for a file
//! that loads, every parameter set back through the live `ros2 param set`
//! check and one mutated set. A loaded file is always valid, and setting a
//! parameter to its own value gives the same parameters back.

#![no_main]

use hexnav::nav::params::Params;
use hexnav::ros::parameters::{check_set, flatten};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| {
    let Ok(text) = std::str::from_utf8(input) else {
        return;
    };
    let (file, overrides) = text.split_once("\n---\n").unwrap_or((text, ""));
    let overrides: Vec<(String, String)> = overrides
        .lines()
        .filter_map(|l| l.split_once(":="))
        .map(|(n, v)| (n.to_string(), v.to_string()))
        .collect();
    let Ok(params) = Params::from_ros_yaml_with(file, "hexnav", &overrides) else {
        return;
    };
    assert!(params.validate().is_ok(), "a loaded file is valid");
    let flat = flatten(&params);
    for (name, value) in &flat {
        assert_eq!(check_set(&params, name, value).as_ref(), Ok(&params), "{name}");
    }
    // One set of another parameter's value: accepted or refused, never a
    // panic, and what is accepted is valid.
    if let (Some((name, _)), Some((_, value))) = (
        flat.get(input.len() % flat.len().max(1)),
        flat.get(input.first().copied().unwrap_or(0) as usize % flat.len().max(1)),
    ) {
        if let Ok(next) = check_set(&params, name, value) {
            assert!(next.validate().is_ok(), "{name}");
        }
    }
});
