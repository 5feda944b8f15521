//! The physics world seen from outside: the robot's URDF loads in an
//! independent parser (yourdfpy) and puts its feet where the robot's own
//! kinematics do; a run's bag replays through `hexnav replay` and decodes
//! with the independent Python readers (`/joint_states` included).

use std::path::{Path, PathBuf};
use std::process::Command;

use hexnav::physics::robot::{RobotSpec, JOINT_NAMES, LEGS, LEG_NAMES};

fn python() -> Option<PathBuf> {
    let required = std::env::var("HEXNAV_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    match std::env::var_os("HEXNAV_PYTHON") {
        Some(python) if !python.is_empty() => Some(PathBuf::from(python)),
        _ if required => panic!("HEXNAV_REQUIRE_PYTHON=1 but HEXNAV_PYTHON is not set"),
        _ => {
            eprintln!("skipped: set HEXNAV_PYTHON to a Python with yourdfpy, rosbags and mcap");
            None
        }
    }
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_urdf_loads_in_yourdfpy_with_the_robots_kinematics() {
    let Some(python) = python() else { return };
    let spec = RobotSpec::default();
    // Angles away from the standing pose, different for every leg.
    let angles: Vec<[f64; 3]> = (0..LEGS)
        .map(|l| {
            [
                0.1 * l as f64 - 0.25,
                -0.4 + 0.07 * l as f64,
                1.2 + 0.1 * l as f64,
            ]
        })
        .collect();
    let mut cfg = serde_json::Map::new();
    for (l, q) in angles.iter().enumerate() {
        for (j, a) in q.iter().enumerate() {
            cfg.insert(
                format!("{}_{}_joint", LEG_NAMES[l], JOINT_NAMES[j]),
                (*a).into(),
            );
        }
    }
    let urdf = repo().join("ros/hexnav_description/urdf/hexapod.urdf");
    let out = Command::new(&python)
        .arg(repo().join("tests/python/urdf_check.py"))
        .arg(&urdf)
        .arg(serde_json::Value::Object(cfg).to_string())
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "urdf_check.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let found: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(found["links"].as_array().unwrap().len(), 1 + LEGS * 4);
    for (l, q) in angles.iter().enumerate() {
        let name = LEG_NAMES[l];
        let femur = &found["joints"][format!("{name}_femur_joint")];
        assert_eq!(femur["type"], "revolute");
        assert_eq!(femur["axis"], serde_json::json!([0.0, 1.0, 0.0]));
        let foot = &found["feet"][format!("{name}_foot_link")];
        let want = spec.leg_fk(l, *q);
        for i in 0..3 {
            let got = foot[i].as_f64().unwrap();
            assert!(
                (got - want[i]).abs() < 1e-3,
                "leg {name}: {foot} vs {want:?}"
            );
        }
    }
}

fn hexnav(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hexnav"))
        .args(args)
        .output()
        .expect("run hexnav")
}

fn text(o: &std::process::Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Per-topic counts of a bag by hexnav's reader.
fn counts(bag: &Path) -> std::collections::BTreeMap<String, u64> {
    let reader = hexnav::bag::BagReader::open(bag).expect("open bag");
    let mut out = std::collections::BTreeMap::new();
    for m in reader.messages().expect("messages") {
        *out.entry(m.topic.name.clone()).or_insert(0) += 1;
    }
    out
}

#[test]
fn a_physics_run_records_a_bag_that_replays_and_decodes_independently() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let o = hexnav(&[
        "sim",
        "--family",
        "hills",
        "--seed",
        "3",
        "--time-limit",
        "4",
        "--out",
        run.to_str().unwrap(),
        "--json",
        "-q",
    ]);
    // Four seconds do not reach the goal: exit 4, a summary all the same.
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON summary");
    assert_eq!(summary["outcome"], "time_limit");
    assert!(summary["clouds"].as_u64().unwrap() >= 30, "{summary}");
    assert!(run.with_extension("png").is_file());
    let ours = counts(&run);
    for topic in [
        "/points",
        "/odom",
        "/tf",
        "/tf_static",
        "/goal_pose",
        "/joint_states",
        "/sim/foot_contacts",
        "/sim/ground_truth",
        "/hexnav/gait_plan",
    ] {
        assert!(
            ours.get(topic).copied().unwrap_or(0) > 0,
            "no {topic} in {ours:?}"
        );
    }
    // 4 s at 24 Hz of joint states, 10 Hz of clouds.
    assert_eq!(ours["/joint_states"], 96, "{ours:?}");
    assert_eq!(ours["/sim/foot_contacts"], 96, "{ours:?}");
    assert_eq!(ours["/points"], 40, "{ours:?}");

    let replayed = dir.path().join("replayed");
    let o = hexnav(&[
        "replay",
        run.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
        "--json",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON summary");
    assert_eq!(summary["clouds"], 40, "{summary}");
    assert!(summary["plans"].as_u64().unwrap() >= 1, "{summary}");

    let Some(python) = python() else { return };
    for bag in [&run, &replayed] {
        let out = Command::new(&python)
            .arg(repo().join("tests/python/bag_counts.py"))
            .arg(bag)
            .output()
            .expect("run python");
        assert!(
            out.status.success(),
            "bag_counts.py: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let ours = counts(bag);
        for reader in ["rosbags", "mcap"] {
            let theirs: std::collections::BTreeMap<String, u64> =
                serde_json::from_value(json[reader].clone()).unwrap();
            assert_eq!(theirs, ours, "{reader} on {}", bag.display());
        }
    }
}
