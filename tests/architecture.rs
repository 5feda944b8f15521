//! The crate graph of ARCHITECTURE.md, held by `cargo metadata`: every
//! workspace crate depends only on the layers below it that the table here
//! allows (dev-dependencies included, so no test reaches up either), the
//! planning core stays free of wire types, parameters, candle, parry,
//! tokio and image even transitively, and the node-only build of `hexnav`
//! links neither training nor the simulator.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

/// Each workspace crate and the workspace crates it may depend on.
const LAYERS: &[(&str, &[&str])] = &[
    ("hexnav-core", &[]),
    ("hexnav-msgs", &[]),
    ("hexnav-bag", &[]),
    ("hexnav-formats", &["hexnav-core", "hexnav-msgs"]),
    ("hexnav-nav", &["hexnav-core", "hexnav-msgs"]),
    ("hexnav-physics", &["hexnav-msgs"]),
    (
        "hexnav-replay",
        &["hexnav-core", "hexnav-msgs", "hexnav-bag", "hexnav-nav"],
    ),
    (
        "hexnav-sim",
        &[
            "hexnav-core",
            "hexnav-msgs",
            "hexnav-bag",
            "hexnav-formats",
            "hexnav-nav",
            "hexnav-physics",
        ],
    ),
    (
        "hexnav-train",
        &["hexnav-core", "hexnav-msgs", "hexnav-bag", "hexnav-nav"],
    ),
    (
        "hexnav-ros",
        &["hexnav-core", "hexnav-msgs", "hexnav-bag", "hexnav-nav"],
    ),
    (
        "hexnav",
        &[
            "hexnav-core",
            "hexnav-msgs",
            "hexnav-bag",
            "hexnav-formats",
            "hexnav-nav",
            "hexnav-replay",
            "hexnav-physics",
            "hexnav-sim",
            "hexnav-train",
            "hexnav-ros",
        ],
    ),
];

/// What the planning core must never link, directly or not.
const CORE_FORBIDDEN: &[&str] = &[
    "hexnav-msgs",
    "hexnav-nav",
    "hexnav-bag",
    "candle-core",
    "candle-nn",
    "parry3d",
    "tokio",
    "image",
    "ros2-client",
    "rustdds",
    "mcap",
];

/// What the physics world must never link: its truth may not borrow the
/// planner's model of the robot (dynamics, climb limits, kernels) or the
/// Navigator's rules.
const PHYSICS_FORBIDDEN: &[&str] = &[
    "hexnav-core",
    "hexnav-nav",
    "hexnav-formats",
    "hexnav-sim",
    "hexnav-train",
];

/// What a robot's node-only build (`--no-default-features --features
/// node`) must not link.
const NODE_FORBIDDEN: &[&str] = &[
    "hexnav-train",
    "hexnav-sim",
    "hexnav-formats",
    "candle-core",
    "candle-nn",
    "parry3d",
    "image",
    "plotters",
    "csv",
    "zip",
    "hexnav-physics",
    "rapier3d",
];

fn host() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc).arg("-vV").output().expect("rustc -vV");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .expect("rustc -vV names its host")
        .trim()
        .to_string()
}

fn metadata(features: &[&str]) -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--filter-platform"])
        .arg(host())
        .args(features)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

/// The default build's metadata, read once for every test.
fn default_metadata() -> &'static Value {
    static META: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    META.get_or_init(|| metadata(&[]))
}

/// Package names of everything `root` links (normal and build
/// dependencies, resolved with the features `cargo metadata` was given).
fn linked(meta: &Value, root: &str) -> BTreeSet<String> {
    let name_of: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    let nodes: BTreeMap<&str, Vec<&str>> = meta["resolve"]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            let deps = n["deps"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| {
                    d["dep_kinds"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .any(|k| k["kind"].as_str() != Some("dev"))
                })
                .map(|d| d["pkg"].as_str().unwrap())
                .collect();
            (n["id"].as_str().unwrap(), deps)
        })
        .collect();
    let start = name_of
        .iter()
        .find(|(_, n)| **n == root)
        .map(|(id, _)| *id)
        .unwrap_or_else(|| panic!("{root} is not in the workspace"));
    let mut seen = BTreeSet::new();
    let mut stack = vec![start];
    while let Some(id) = stack.pop() {
        for dep in nodes.get(id).into_iter().flatten() {
            if seen.insert(*dep) {
                stack.push(dep);
            }
        }
    }
    seen.iter().map(|id| name_of[id].to_string()).collect()
}

#[test]
fn every_crate_depends_only_on_the_layers_below_it() {
    let meta = default_metadata();
    let members: BTreeSet<&str> = meta["workspace_members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    let mut found = BTreeSet::new();
    let mut wrong = Vec::new();
    for p in meta["packages"].as_array().unwrap() {
        if !members.contains(p["id"].as_str().unwrap()) {
            continue;
        }
        let name = p["name"].as_str().unwrap();
        found.insert(name.to_string());
        let Some((_, allowed)) = LAYERS.iter().find(|(n, _)| *n == name) else {
            wrong.push(format!("{name} is not in the layer table"));
            continue;
        };
        for d in p["dependencies"].as_array().unwrap() {
            let dep = d["name"].as_str().unwrap();
            if dep.starts_with("hexnav") && !allowed.contains(&dep) {
                let kind = d["kind"].as_str().unwrap_or("normal");
                wrong.push(format!("{name} -> {dep} ({kind})"));
            }
        }
    }
    let table: BTreeSet<String> = LAYERS.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(found, table, "the workspace's crates are the table's");
    assert!(
        wrong.is_empty(),
        "dependencies against the layering: {wrong:?}"
    );
}

#[test]
fn the_core_links_no_wire_types_parameters_or_heavy_edges() {
    let linked = linked(default_metadata(), "hexnav-core");
    let bad: Vec<&&str> = CORE_FORBIDDEN
        .iter()
        .filter(|f| linked.contains(**f))
        .collect();
    assert!(bad.is_empty(), "hexnav-core links {bad:?}");
    // The check sees real dependencies: the core does link its MLP's
    // matrix kernel.
    assert!(linked.contains("matrixmultiply"), "{linked:?}");
}

#[test]
fn the_physics_world_does_not_know_the_planner() {
    let linked = linked(default_metadata(), "hexnav-physics");
    let bad: Vec<&&str> = PHYSICS_FORBIDDEN
        .iter()
        .filter(|f| linked.contains(**f))
        .collect();
    assert!(bad.is_empty(), "hexnav-physics links {bad:?}");
    // The check sees real dependencies: it links the physics engine.
    assert!(linked.contains("rapier3d"), "{linked:?}");
}

#[test]
fn the_node_only_build_links_no_training_or_simulator() {
    let node = metadata(&["--no-default-features", "--features", "node"]);
    let linked_node = linked(&node, "hexnav");
    let bad: Vec<&&str> = NODE_FORBIDDEN
        .iter()
        .filter(|f| linked_node.contains(**f))
        .collect();
    assert!(bad.is_empty(), "the node-only hexnav links {bad:?}");
    assert!(linked_node.contains("ros2-client"), "{linked_node:?}");
    // ... while the default build does link them (the check can fail).
    let full = linked(default_metadata(), "hexnav");
    for f in ["candle-core", "parry3d", "image", "plotters", "csv"] {
        assert!(full.contains(f), "default hexnav without {f}");
    }
}
