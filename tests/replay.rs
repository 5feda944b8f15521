//! `hexnav replay` end to end: a synthetic recording in, a bag of plans out,
//! read back with the bag reader; damaged and unusable input counted and
//! skipped with exit status 3.

use std::path::{Path, PathBuf};
use std::process::Command;

use hexnav::bag::{BagReader, BagWriter, OfferedQos, WriteOptions};
use hexnav::demo;
use hexnav::msgs::grid_map_msgs::GridMap;
use hexnav::msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav::msgs::nav_msgs::{Odometry, Path as PathMsg};
use hexnav::msgs::sensor_msgs::PointCloud2;
use hexnav::msgs::{decode, encode, RosMessage};

mod common;
use common::{hexnav, text};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_dir_all(&p);
    let _ = std::fs::remove_file(&p);
    p
}

fn demo_bag(name: &str) -> PathBuf {
    let bag = scratch(name);
    let o = hexnav(&["demo-bag", bag.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    bag
}

/// All messages of `topic` in `bag`, decoded.
fn read_all<T: RosMessage>(bag: &Path, topic: &str) -> Vec<T> {
    let reader = BagReader::open(bag).unwrap();
    let mut out = Vec::new();
    let mut messages = reader.messages().unwrap();
    for m in messages.by_ref() {
        if m.topic.name == topic {
            assert_eq!(m.topic.type_name, T::TYPE_NAME);
            out.push(decode::<T>(&m.data).unwrap());
        }
    }
    assert!(messages.damage().is_empty(), "{:?}", messages.damage());
    out
}

/// Expands gait commands to one gait index per cell-to-cell move.
/// The gait of every move of a plan: later commands cover whole cells; the
/// first walks from wherever the base is, so it has the moves left over.
fn gait_per_move(plan: &GaitPlan, resolution: f64) -> Vec<u8> {
    let mut counts = Vec::new();
    for c in plan.commands.iter().skip(1) {
        let cell = if c.direction % 2 == 1 {
            resolution * 2f64.sqrt()
        } else {
            resolution
        };
        counts.push((c.distance_m as f64 / cell).round() as usize);
    }
    let first = (plan.poses.len() - 1).saturating_sub(counts.iter().sum());
    let mut out = Vec::new();
    for (c, n) in plan
        .commands
        .iter()
        .zip(std::iter::once(first).chain(counts))
    {
        out.extend(std::iter::repeat_n(c.gait, n));
    }
    out
}

#[test]
fn replay_plans_around_the_wall_with_the_high_gait_only_on_the_step() {
    let bag = demo_bag("wall_step");
    let out = scratch("wall_step_out");
    // The planner's own gaits: without the feet's reach, which walks the
    // moves beside an edge on the high step too (gait::reach_gaits).
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--with-inputs",
        "--json",
        "-p",
        "gaits.foot_reach_m:=0",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON summary");
    assert_eq!(summary["clouds"], 20);
    assert!(summary["plans"].as_u64().unwrap() >= 1);
    assert_eq!(summary["final_state"], "following");
    assert!(summary["skipped"].as_object().unwrap().is_empty());

    // With --with-inputs the inputs are copied through; every output topic
    // is there.
    let plans: Vec<GaitPlan> = read_all(&out, "/hexnav/gait_plan");
    let paths: Vec<PathMsg> = read_all(&out, "/hexnav/path");
    let maps: Vec<GridMap> = read_all(&out, "/hexnav/height_map");
    let statuses: Vec<NavigatorStatus> = read_all(&out, "/hexnav/status");
    let clouds: Vec<PointCloud2> = read_all(&out, "/points");
    let odom: Vec<Odometry> = read_all(&out, "/odom");
    assert_eq!(clouds.len(), 20);
    assert_eq!(odom.len(), 101);
    assert!(!maps.is_empty() && !statuses.is_empty() && !paths.is_empty());
    assert_eq!(maps[0].layers, ["elevation", "count", "value"]);
    assert_eq!(maps[0].data[0].data.len(), 200 * 200);

    let plan = plans.last().unwrap();
    let path = paths.last().unwrap();
    assert_eq!(plan.poses.len(), path.poses.len());
    let xy: Vec<(f64, f64)> = plan
        .poses
        .iter()
        .map(|p| (p.position.x, p.position.y))
        .collect();
    // Starts at the robot, ends at the goal's cell.
    assert!(xy[0].0.abs() < 0.2 && xy[0].1.abs() < 0.2, "{:?}", xy[0]);
    let (gx, gy) = *xy.last().unwrap();
    assert!(
        (gx - demo::GOAL_XY.0).abs() <= 0.15 && (gy - demo::GOAL_XY.1).abs() <= 0.15,
        "({gx}, {gy})"
    );
    // Around the wall, through the gap.
    for &(x, y) in &xy {
        assert_ne!(
            demo::height(x, y),
            Some(demo::WALL_M),
            "on the wall at ({x}, {y})"
        );
    }
    assert!(xy.iter().any(|&(x, y)| (3.0..3.4).contains(&x) && y >= 2.0));
    // The high-step gait exactly on the platform's edges.
    let gaits = gait_per_move(plan, 0.2);
    assert_eq!(gaits.len() + 1, xy.len(), "commands cover every move");
    let mut high = 0;
    for (i, &g) in gaits.iter().enumerate() {
        let h0 = demo::height(xy[i].0, xy[i].1).unwrap();
        let h1 = demo::height(xy[i + 1].0, xy[i + 1].1).unwrap();
        if (h1 - h0).abs() > 0.2 {
            assert_eq!(g, 0, "move {i} climbs {} m", h1 - h0);
            high += 1;
        } else {
            assert_ne!(g, 0, "move {i} on flat ground uses the high-step gait");
        }
    }
    assert_eq!(high, 2);
}

#[test]
fn damaged_bag_plays_up_to_the_damage_and_exits_3() {
    let bag = scratch("long.mcap");
    let o = hexnav(&["demo-bag", bag.to_str().unwrap(), "--seconds", "20"]);
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(&bag).unwrap();
    let cut = scratch("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = scratch("cut_out");
    let o = hexnav(&[
        "replay",
        cut.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON summary");
    let skipped = summary["skipped"].as_object().unwrap();
    assert!(skipped.contains_key("damaged bag"), "{skipped:?}");
    let clouds = summary["clouds"].as_u64().unwrap();
    assert!(
        clouds > 20 && clouds < 200,
        "{clouds} clouds before the damage"
    );
    // The output is a complete bag holding what was read; by default it
    // holds hexnav's outputs only.
    let plans: Vec<GaitPlan> = read_all(&out, "/hexnav/gait_plan");
    assert!(!plans.is_empty());
    let reader = BagReader::open(&out).unwrap();
    let names: Vec<&str> = reader.topics().iter().map(|t| t.name.as_str()).collect();
    assert!(names.iter().all(|n| n.starts_with("/hexnav/")), "{names:?}");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("skipped"),
        "{}",
        text(&o)
    );
}

#[test]
fn unusable_inputs_are_counted_and_skipped() {
    // The demo recording with damaged messages spliced in.
    let bag = scratch("bad_inputs");
    let mut w = BagWriter::create(&bag, &WriteOptions::default()).unwrap();
    let points = w
        .add_topic(
            "/points",
            PointCloud2::TYPE_NAME,
            &PointCloud2::schema_text(),
            &OfferedQos::sensor_data(),
        )
        .unwrap();
    let odom = w
        .add_topic(
            "/odom",
            Odometry::TYPE_NAME,
            &Odometry::schema_text(),
            &OfferedQos::reliable(10),
        )
        .unwrap();
    let tf = w
        .add_topic(
            "/tf_static",
            hexnav::msgs::tf2_msgs::TFMessage::TYPE_NAME,
            &hexnav::msgs::tf2_msgs::TFMessage::schema_text(),
            &OfferedQos::latched(),
        )
        .unwrap();
    let goal = w
        .add_topic(
            "/goal_pose",
            hexnav::msgs::geometry_msgs::PoseStamped::TYPE_NAME,
            &hexnav::msgs::geometry_msgs::PoseStamped::schema_text(),
            &OfferedQos::reliable(1),
        )
        .unwrap();
    let mut n_clouds = 0;
    for (t, _, msg) in demo::recording_with(2.0, 1_000_000_000, 0.2) {
        match msg {
            demo::DemoMessage::Cloud(mut c) => {
                n_clouds += 1;
                match n_clouds {
                    3 => c.data.truncate(c.data.len() / 2), // shorter than row_step x height
                    4 => c.point_step = 8,                  // smaller than its fields
                    5 => c.fields.retain(|f| f.name != "z"), // no z
                    6 => c.fields[0].datatype = 2,          // x as uint8
                    7 => c.width = 2_000_000_000,           // absurd size
                    _ => {}
                }
                w.write(points, t, t, &encode(&c)).unwrap();
                if n_clouds == 8 {
                    w.write(points, t, t, &[0, 1, 0, 0, 9, 9]).unwrap(); // undecodable CDR
                }
            }
            demo::DemoMessage::Odometry(mut o) => {
                if t == 1_000_000_000 + 20 * 20_000_000 {
                    o.pose.pose.orientation.w = 0.0; // zero-norm quaternion
                }
                if t == 1_000_000_000 + 30 * 20_000_000 {
                    o.pose.pose.position.x = f64::NAN;
                }
                w.write(odom, t, t, &encode(o.as_ref())).unwrap();
            }
            demo::DemoMessage::TfStatic(m) => w.write(tf, t, t, &encode(&m)).unwrap(),
            demo::DemoMessage::Goal(m) => w.write(goal, t, t, &encode(&m)).unwrap(),
        }
    }
    w.finish().unwrap();
    let out = scratch("bad_inputs_out");
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let skipped = &summary["skipped"];
    assert_eq!(skipped["bad point cloud"]["count"], 4, "{skipped}");
    // The absurd width is past filters.max_cloud_points before decoding.
    assert_eq!(
        skipped["cloud above the point cap"]["count"], 1,
        "{skipped}"
    );
    assert_eq!(skipped["undecodable message"]["count"], 1, "{skipped}");
    assert_eq!(skipped["bad odometry pose"]["count"], 2, "{skipped}");
    // The good clouds still planned.
    assert_eq!(summary["clouds"], 15);
    assert_eq!(summary["final_state"], "following");
}

#[test]
fn bad_command_lines_and_files_are_clear_errors() {
    let o = hexnav(&["replay", "/nonexistent/bag"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/bag"));
    let bag = demo_bag("for_bad_params");
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "-p",
        "grid.resolution_m:=-1",
    ]);
    assert_ne!(o.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("grid.resolution_m"),
        "{}",
        text(&o)
    );
    let o = hexnav(&["replay", bag.to_str().unwrap(), "--goal", "1,x"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn bundled_bag_is_what_demo_bag_writes() {
    let bundled = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/wall_step");
    let parent = scratch("regen");
    std::fs::create_dir_all(&parent).unwrap();
    let fresh = parent.join("wall_step");
    let o = hexnav(&["demo-bag", fresh.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let read = |dir: &Path, file: &str| std::fs::read(dir.join(file)).unwrap();
    assert!(
        read(&bundled, "wall_step_0.mcap") == read(&fresh, "wall_step_0.mcap"),
        "bags/wall_step is stale: regenerate it with `hexnav demo-bag bags/wall_step`"
    );
    assert_eq!(
        read(&bundled, "metadata.yaml"),
        read(&fresh, "metadata.yaml")
    );
}

/// The interpreter named by `HEXNAV_PYTHON`, or `None` (with a note) unless
/// `HEXNAV_REQUIRE_PYTHON=1`.
fn python() -> Option<PathBuf> {
    let required = std::env::var("HEXNAV_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    match std::env::var_os("HEXNAV_PYTHON") {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ if required => panic!("HEXNAV_REQUIRE_PYTHON=1 but HEXNAV_PYTHON is not set"),
        _ => {
            eprintln!(
                "skipped: set HEXNAV_PYTHON to a Python with rosbags, mcap and mcap-ros2-support"
            );
            None
        }
    }
}

/// Python's rosbags and mcap-ros2-support decode the whole output bag, and
/// read the same plan, path, map and status hexnav wrote.
#[test]
fn independent_readers_decode_the_replay_output() {
    let Some(python) = python() else { return };
    let bag = demo_bag("for_python");
    let out = scratch("for_python_out");
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--with-inputs",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/replay_check.py");
    let run = Command::new(&python)
        .arg(&script)
        .arg(&out)
        .output()
        .expect("run python");
    assert!(run.status.success(), "replay_check.py: {}", text(&run));
    let got: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();

    let plan = read_all::<GaitPlan>(&out, "/hexnav/gait_plan")
        .pop()
        .unwrap();
    let path = read_all::<PathMsg>(&out, "/hexnav/path").pop().unwrap();
    let map = read_all::<GridMap>(&out, "/hexnav/height_map")
        .pop()
        .unwrap();
    let status = read_all::<NavigatorStatus>(&out, "/hexnav/status")
        .pop()
        .unwrap();
    let last = path.poses.last().unwrap().pose.position;
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let want = serde_json::json!({
        "/hexnav/gait_plan": {
            "commands": plan.commands.iter().map(|c| [c.direction as u32, c.gait as u32, c.cycles]).collect::<Vec<_>>(),
            "poses": plan.poses.len(),
        },
        "/hexnav/path": { "poses": path.poses.len(), "last": [round(last.x), round(last.y)] },
        "/hexnav/height_map": {
            "layers": map.layers,
            "lengths": map.data.iter().map(|d| d.data.len()).collect::<Vec<_>>(),
            "resolution": map.info.resolution,
        },
        "/hexnav/status": {
            "state": status.state,
            "path_cells": status.path_cells,
            "cycles_to_goal": status.cycles_to_goal,
        },
    });
    let reader = BagReader::open(&out).unwrap();
    for name in ["rosbags", "mcap"] {
        assert_eq!(got[name]["last"], want, "{name}");
        for topic in reader.topics() {
            assert_eq!(
                got[name]["counts"][&topic.name].as_u64(),
                topic.message_count,
                "{name}: {}",
                topic.name
            );
        }
    }
}

/// The real VLP-16 frame of the rosbags-written bag goes through the whole
/// pipeline with nothing skipped. One 16-beam frame leaves the ground
/// between its rings unseen: planning over seen cells only there is no path
/// yet (the status says so); with the default `allow_unknown` (unknown
/// cells crossed on the high step) there is one.
#[test]
fn real_rosbags_bag_replays_without_skips() {
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/derived_realclouds_rosbags_mcap");
    let out = scratch("real_out");
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-p",
        "topics.points:=/velodyne_points",
        "-p",
        "planner.fill_unknown_m:=0",
        "-p",
        "planner.inpaint_m:=0",
        "-p",
        "planner.allow_unknown:=false",
        "--goal",
        "5,0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["clouds"], 1);
    assert_eq!(summary["plans"], 1);
    assert!(summary["planning_ms_p50"].is_number());
    assert_eq!(summary["final_state"], "no path");
    assert!(summary["final_reason"]
        .as_str()
        .unwrap()
        .contains("no path"));
    let maps: Vec<GridMap> = read_all(&out, "/hexnav/height_map");
    assert_eq!(maps.len(), 1, "the map the planner saw, without values");
    assert!(maps[0].data[2].data.iter().all(|v| v.is_nan()));
    assert!(maps[0].data[1].data.iter().any(|&c| c > 0.0));
    let statuses: Vec<NavigatorStatus> = read_all(&out, "/hexnav/status");
    assert_eq!(statuses.last().unwrap().state, NavigatorStatus::NO_PATH);

    let filled = scratch("real_out_filled");
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        filled.to_str().unwrap(),
        "-p",
        "topics.points:=/velodyne_points",
        "--goal",
        "5,0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["final_state"], "following", "{summary}");
    let plans: Vec<GaitPlan> = read_all(&filled, "/hexnav/gait_plan");
    assert!(!plans.last().unwrap().commands.is_empty());
}

/// A bag whose cloud topic is not the configured one: the summary says so,
/// names the bag's PointCloud2 topics and the `-p` to pick one; with the
/// right one, no hint. The odometry topic is there: no hint for it.
#[test]
fn a_bag_with_other_topic_names_says_which_to_pick() {
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/derived_realclouds_rosbags_mcap");
    let out = scratch("hint_out");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "replay",
            bag.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(&["--force", "--goal", "5,0"]);
        args.extend_from_slice(extra);
        hexnav(&args)
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(
            "hint       the bag has no /points but has /velodyne_points, /map_cloud \
             (sensor_msgs/msg/PointCloud2): pick one with -p topics.points:=..."
        ),
        "{}",
        text(&o)
    );
    assert_eq!(stdout.matches("hint ").count(), 1, "{}", text(&o));
    let o = run(&["-p", "topics.points:=/velodyne_points", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(summary.get("hints").is_none(), "{summary}");
}

/// An input topic recorded with a schema hexnav does not read (here /odom as
/// an unknown type): its messages are counted and skipped, the rest plays.
#[test]
fn input_topic_with_an_unknown_schema_is_skipped() {
    let bag = scratch("unknown_schema.mcap");
    let mut w = BagWriter::create(&bag, &WriteOptions::default()).unwrap();
    let odom = w
        .add_topic(
            "/odom",
            "acme_msgs/msg/Pose2D",
            "float64 x\nfloat64 y\n",
            &OfferedQos::reliable(10),
        )
        .unwrap();
    let points = w
        .add_topic(
            "/points",
            PointCloud2::TYPE_NAME,
            &PointCloud2::schema_text(),
            &OfferedQos::sensor_data(),
        )
        .unwrap();
    for (t, _, msg) in demo::recording_with(1.0, 1_000_000_000, 0.5) {
        match msg {
            demo::DemoMessage::Odometry(_) => {
                w.write(odom, t, t, &[0, 1, 0, 0, 0, 0, 0, 0]).unwrap()
            }
            demo::DemoMessage::Cloud(c) => w.write(points, t, t, &encode(&c)).unwrap(),
            _ => {}
        }
    }
    w.finish().unwrap();
    let out = scratch("unknown_schema_out");
    let o = hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--with-inputs",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let entry = &summary["skipped"]["input topic of another type"];
    assert_eq!(entry["count"], 51, "{summary}");
    assert!(entry["first_reason"]
        .as_str()
        .unwrap()
        .contains("acme_msgs/msg/Pose2D"));
    // Clouds without odometry cannot be placed: counted too, nothing fused.
    assert_eq!(summary["clouds"], 0);
    assert_eq!(
        summary["skipped"]["no odometry at the cloud's stamp"]["count"], 10,
        "{summary}"
    );
    // With --with-inputs the unknown topic is still copied through.
    let reader = BagReader::open(&out).unwrap();
    assert_eq!(
        reader.topic("/odom").unwrap().type_name,
        "acme_msgs/msg/Pose2D"
    );
}
