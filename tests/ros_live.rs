//! The live node over DDS, on loopback only: a bag played by `hexnav play`
//! into `hexnav run` (separate processes) gives the plans `hexnav replay`
//! gives; malformed CDR on every input topic is counted and skipped while
//! the node keeps planning; stopped odometry gives a stop and "stale input";
//! the physics world, as the robot over DDS, is walked to its goal.
//!
//! Every participant is on 127.0.0.1 (`--localhost-only`,
//! `Domain::loopback`), each test on its own domain id.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use futures::StreamExt;
use hexnav::bag::BagReader;
use hexnav::msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav::msgs::nav_msgs::Path as PathMsg;
use hexnav::msgs::{decode, RosMessage};
use hexnav::ros::dds::{self, Domain};
use ros2_client::{MessageTypeName, Name, NodeOptions};
use serde::Serialize;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-ros-live-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `hexnav ARGS` on `domain`, loopback only, in the background.
fn spawn(domain: u16, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hexnav"))
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start hexnav")
}

/// Waits for a background run: success, everything it said, its stdout.
fn finish(child: Child) -> (bool, String, String) {
    let out = child.wait_with_output().expect("wait for hexnav");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    (out.status.success(), common::text(&out), stdout)
}

fn read_all<T: RosMessage>(bag: &Path, topic: &str) -> Vec<T> {
    let reader = BagReader::open(bag).unwrap();
    let mut messages = reader.messages().unwrap();
    let out: Vec<T> = messages
        .by_ref()
        .filter(|m| m.topic.name == topic)
        .map(|m| decode::<T>(&m.data).unwrap())
        .collect();
    assert!(messages.damage().is_empty());
    out
}

/// What a gait plan commands: (direction, gait, cycles) per command.
fn commands(p: &GaitPlan) -> Vec<(u8, u8, u32)> {
    p.commands
        .iter()
        .map(|c| (c.direction, c.gait, c.cycles))
        .collect()
}

/// Collects what the node publishes on its plan and status topics, on a
/// loopback participant of `domain`, until `until` says stop or `limit`.
struct Seen {
    plans: Vec<(Instant, GaitPlan)>,
    paths: Vec<PathMsg>,
    statuses: Vec<(Instant, NavigatorStatus)>,
}

fn listen(domain: u16, limit: Duration, until: impl Fn(&Seen) -> bool) -> Seen {
    let runtime = dds::runtime().unwrap();
    runtime.block_on(async move {
        let mut node = dds::node(
            Domain::loopback(domain),
            "/",
            "hexnav_test_listener",
            NodeOptions::new(),
        )
        .unwrap();
        let spinning = dds::Spinning::start(&mut node).unwrap();
        let gait_t = dds::topic::<GaitPlan>(&node, "/hexnav/gait_plan", &dds::latched(1)).unwrap();
        let path_t = dds::topic::<PathMsg>(&node, "/hexnav/path", &dds::latched(1)).unwrap();
        let status_t =
            dds::topic::<NavigatorStatus>(&node, "/hexnav/status", &dds::reliable(100)).unwrap();
        let gait = node.create_subscription::<GaitPlan>(&gait_t, None).unwrap();
        let path = node.create_subscription::<PathMsg>(&path_t, None).unwrap();
        let status = node
            .create_subscription::<NavigatorStatus>(&status_t, None)
            .unwrap();
        let mut seen = Seen {
            plans: Vec::new(),
            paths: Vec::new(),
            statuses: Vec::new(),
        };
        {
            let g = gait.async_stream();
            let p = path.async_stream();
            let s = status.async_stream();
            futures::pin_mut!(g, p, s);
            let deadline = tokio::time::sleep(limit);
            tokio::pin!(deadline);
            loop {
                tokio::select! {
                    Some(Ok((m, _))) = g.next() => seen.plans.push((Instant::now(), m)),
                    Some(Ok((m, _))) = p.next() => seen.paths.push(m),
                    Some(Ok((m, _))) = s.next() => seen.statuses.push((Instant::now(), m)),
                    _ = &mut deadline => break,
                    _ = tokio::time::sleep(Duration::from_millis(50)) => {}
                }
                if until(&seen) {
                    break;
                }
            }
        }
        spinning.stop(&node).await;
        drop((gait, path, status));
        drop(node);
        seen
    })
}

#[test]
fn a_played_bag_is_planned_as_replay_plans_it() {
    let domain = 71;
    let bag = root().join("bags/wall_step");
    // What replay gives for the bag.
    let dir = scratch("replay");
    let out = dir.join("out");
    let r = common::hexnav(&[
        "replay",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(r.status.success(), "{}", common::text(&r));
    let replayed: Vec<GaitPlan> = read_all(&out, "/hexnav/gait_plan");
    let want = replayed
        .iter()
        .rev()
        .find(|p| !p.commands.is_empty())
        .expect("replay planned");

    // The node on bag time (/clock from the player), then the player.
    let node = spawn(
        domain,
        &[
            "run",
            "--localhost-only",
            "--duration",
            "10",
            "--json",
            "--ros-args",
            "-p",
            "use_sim_time:=true",
        ],
    );
    let player = spawn(
        domain,
        &[
            "play",
            bag.to_str().unwrap(),
            "--localhost-only",
            "--clock",
            "--delay",
            "2.5",
        ],
    );
    let seen = listen(domain, Duration::from_secs(12), |_| false);
    let (ok, text, _) = finish(player);
    assert!(ok, "player: {text}");
    let (ok, node_text, _) = finish(node);
    assert!(ok, "node: {node_text}");

    let got: Vec<&GaitPlan> = seen
        .plans
        .iter()
        .map(|(_, p)| p)
        .filter(|p| !p.commands.is_empty())
        .collect();
    assert!(!got.is_empty(), "no plan received; node said:\n{node_text}");
    let last = got.last().unwrap();
    assert_eq!(commands(last), commands(want), "node said:\n{node_text}");
    assert_eq!(last.poses.len(), want.poses.len());
    for (a, b) in last.poses.iter().zip(&want.poses) {
        assert!((a.position.x - b.position.x).abs() < 1e-6);
        assert!((a.position.y - b.position.y).abs() < 1e-6);
    }
    // Every plan the node published is one replay published.
    for p in &got {
        assert!(
            replayed.iter().any(|r| commands(r) == commands(p)),
            "a plan replay never made: {:?}",
            commands(p)
        );
    }
    let path_end = seen
        .paths
        .iter()
        .rev()
        .find(|p| !p.poses.is_empty())
        .expect("a path");
    let end = &path_end.poses.last().unwrap().pose.position;
    let want_end = &want.poses.last().unwrap().position;
    assert!((end.x - want_end.x).abs() < 1e-6 && (end.y - want_end.y).abs() < 1e-6);
    // The node left a stop behind when it shut down.
    assert!(seen
        .plans
        .last()
        .is_some_and(|(_, p)| p.commands.is_empty()));
    let _ = std::fs::remove_dir_all(dir);
}

/// A message of the wrong shape under a real type name.
#[derive(Serialize)]
struct Garbage {
    #[serde(with = "serde_bytes")]
    data: Vec<u8>,
}
impl ros2_client::Message for Garbage {}
impl<'de> serde::Deserialize<'de> for Garbage {
    fn deserialize<D: serde::Deserializer<'de>>(_: D) -> Result<Self, D::Error> {
        Err(serde::de::Error::custom("write only"))
    }
}

#[derive(Serialize)]
struct Truncated {
    sec: i32,
}
impl ros2_client::Message for Truncated {}
impl<'de> serde::Deserialize<'de> for Truncated {
    fn deserialize<D: serde::Deserializer<'de>>(_: D) -> Result<Self, D::Error> {
        Err(serde::de::Error::custom("write only"))
    }
}

#[test]
fn malformed_cdr_is_counted_and_skipped_and_planning_goes_on() {
    let domain = 72;
    // The bag's stamps are its recording's and the node is on wall time:
    // no age check (timeouts.cloud_age_s 0).
    let node = spawn(
        domain,
        &[
            "run",
            "--localhost-only",
            "--duration",
            "12",
            "--json",
            "--ros-args",
            "-p",
            "timeouts.cloud_age_s:=0.0",
        ],
    );
    // Garbage on every input topic first, from a participant of our own.
    let runtime = dds::runtime().unwrap();
    runtime.block_on(async {
        let mut n = dds::node(
            Domain::loopback(domain),
            "/",
            "hexnav_test_garbage",
            NodeOptions::new(),
        )
        .unwrap();
        let spinning = dds::Spinning::start(&mut n).unwrap();
        let mut publishers = Vec::new();
        for (topic, pkg, ty, qos) in [
            ("/points", "sensor_msgs", "PointCloud2", dds::best_effort(5)),
            ("/odom", "nav_msgs", "Odometry", dds::reliable(10)),
            (
                "/goal_pose",
                "geometry_msgs",
                "PoseStamped",
                dds::reliable(10),
            ),
            ("/tf", "tf2_msgs", "TFMessage", dds::reliable(10)),
            ("/tf_static", "tf2_msgs", "TFMessage", dds::latched(10)),
        ] {
            let t = n
                .create_topic(
                    &Name::parse(topic).unwrap(),
                    MessageTypeName::new(pkg, ty),
                    &qos,
                )
                .unwrap();
            let g = n.create_publisher::<Garbage>(&t, None).unwrap();
            let tr = n.create_publisher::<Truncated>(&t, None).unwrap();
            publishers.push((g, tr));
        }
        tokio::time::sleep(Duration::from_millis(2500)).await;
        for round in 0..5u8 {
            for (g, tr) in &publishers {
                // A sequence length far beyond the payload, random bytes, a
                // message cut after four bytes.
                let _ = g.publish(Garbage {
                    data: vec![0xff; 3 + round as usize],
                });
                let _ = g.publish(Garbage {
                    data: (0..40u8)
                        .map(|i| i.wrapping_mul(37).wrapping_add(round))
                        .collect(),
                });
                let _ = tr.publish(Truncated { sec: 7 });
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
        spinning.stop(&n).await;
        drop(publishers);
        drop(n);
    });
    // Then a good recording: the node must still plan from it.
    let bag = root().join("bags/wall_step");
    let player = spawn(
        domain,
        &[
            "play",
            bag.to_str().unwrap(),
            "--localhost-only",
            "--delay",
            "1.0",
        ],
    );
    let seen = listen(domain, Duration::from_secs(8), |s| {
        s.plans.iter().any(|(_, p)| !p.commands.is_empty())
    });
    let (ok, text, _) = finish(player);
    assert!(ok, "player: {text}");
    let (ok, node_text, node_stdout) = finish(node);
    assert!(ok, "node: {node_text}");
    assert!(
        seen.plans.iter().any(|(_, p)| !p.commands.is_empty()),
        "no plan after the garbage; node said:\n{node_text}"
    );
    let summary: serde_json::Value = serde_json::from_str(&node_stdout).unwrap();
    let malformed = summary["malformed"].as_object().unwrap();
    for topic in ["/points", "/odom", "/goal_pose", "/tf", "/tf_static"] {
        let count = malformed
            .get(topic)
            .and_then(|e| e["count"].as_u64())
            .unwrap_or(0);
        assert!(
            count > 0,
            "no malformed message counted on {topic}: {summary}"
        );
    }
}

#[test]
fn stopped_odometry_gives_a_stop_and_stale_input() {
    let domain = 73;
    // On wall time (the clock must run on after the bag ends), so the
    // recording's stamps get no age check.
    let node = spawn(
        domain,
        &[
            "run",
            "--localhost-only",
            "--duration",
            "10",
            "--json",
            "--ros-args",
            "-p",
            "timeouts.cloud_age_s:=0.0",
        ],
    );
    let bag = root().join("bags/wall_step");
    let player = spawn(
        domain,
        &[
            "play",
            bag.to_str().unwrap(),
            "--localhost-only",
            "--delay",
            "2.0",
        ],
    );
    // The 2 s bag ends: odometry and clouds stop; wait for the stale status
    // and the stop (an empty gait plan after a real one).
    let stopped_after_plan = |s: &Seen| {
        s.plans
            .iter()
            .position(|(_, p)| !p.commands.is_empty())
            .is_some_and(|i| s.plans[i..].iter().any(|(_, p)| p.commands.is_empty()))
    };
    let seen = listen(domain, Duration::from_secs(9), |s| {
        stopped_after_plan(s)
            && s.statuses
                .iter()
                .any(|(_, m)| m.state == NavigatorStatus::STALE_INPUT)
    });
    let (ok, text, _) = finish(player);
    assert!(ok, "player: {text}");
    let (ok, node_text, _) = finish(node);
    assert!(ok, "node: {node_text}");
    let (_, stale) = seen
        .statuses
        .iter()
        .find(|(_, m)| m.state == NavigatorStatus::STALE_INPUT)
        .expect("a stale-input status");
    assert!(stale.reason.contains("odometry"), "{}", stale.reason);
    assert!(
        stopped_after_plan(&seen),
        "no stop after the plan; node said:\n{node_text}"
    );
}

#[test]
fn the_simulator_is_the_robot_for_a_node_over_dds() {
    let domain = 74;
    // The node on the simulator's clock; the simulator twice as fast as
    // real time, so the test is short.
    // The node outlives the run (it is stopped with SIGTERM below).
    let base_height = common::physics_base_height();
    let node = spawn(
        domain,
        &[
            "run",
            "--localhost-only",
            "--duration",
            "600",
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            &base_height,
        ],
    );
    let dir = scratch("sim-live");
    let out = dir.join("hills");
    let sim = Command::new(env!("CARGO_BIN_EXE_hexnav"))
        .args([
            "sim",
            "--family",
            "hills",
            "--live",
            "--localhost-only",
            "--rate",
            "2",
            "--wait",
            "20",
            "--png",
            "none",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .output()
        .expect("run the simulator");
    let mut node = node;
    let _ = Command::new("kill")
        .args(["-TERM", &node.id().to_string()])
        .status();
    let stopped = node.wait().expect("node exits");
    let said = common::text(&sim);
    assert!(sim.status.success(), "{said}");
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&sim.stdout).trim()).unwrap();
    assert_eq!(summary["outcome"], "reached", "{summary}");
    assert!(
        stopped.success(),
        "the node did not stop cleanly on SIGTERM"
    );
    // The recording holds what came back over DDS.
    let plans: Vec<GaitPlan> = read_all(&out, "/hexnav/gait_plan");
    assert!(plans.iter().any(|p| !p.commands.is_empty()));
    // And the robot's joints, as it published them.
    let joints: Vec<hexnav::msgs::sensor_msgs::JointState> = read_all(&out, "/joint_states");
    assert!(
        joints.iter().any(|j| j.name.len() == 18),
        "{}",
        joints.len()
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn parameters_are_served_and_a_bad_set_is_refused_with_the_reason() {
    use ros2_client::rcl_interfaces::{
        GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
    };
    use ros2_client::{Parameter, ParameterValue, ServiceMapping, ServiceTypeName};
    let domain = 75;
    let node = spawn(domain, &["run", "--localhost-only", "--duration", "15"]);
    let runtime = dds::runtime().unwrap();
    let (got, sets) = runtime.block_on(async {
        let mut n = dds::node(
            Domain::loopback(domain),
            "/",
            "hexnav_test_param_client",
            NodeOptions::new(),
        )
        .unwrap();
        let spinning = dds::Spinning::start(&mut n).unwrap();
        let qos = dds::reliable(1);
        let get = n
            .create_client::<GetParametersRequest, GetParametersResponse>(
                ServiceMapping::Enhanced,
                &Name::new("/hexnav", "get_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
                qos.clone(),
                qos.clone(),
            )
            .unwrap();
        let set = n
            .create_client::<SetParametersRequest, SetParametersResponse>(
                ServiceMapping::Enhanced,
                &Name::new("/hexnav", "set_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                qos.clone(),
                qos,
            )
            .unwrap();
        let limit = Duration::from_secs(10);
        tokio::time::timeout(limit, get.wait_for_service(&n))
            .await
            .expect("the node's get_parameters service");
        tokio::time::timeout(limit, set.wait_for_service(&n))
            .await
            .expect("the node's set_parameters service");
        tokio::time::sleep(Duration::from_millis(300)).await;
        let mut sets = Vec::new();
        for (name, value) in [
            ("planner.goal_tolerance_m", ParameterValue::Double(-1.0)),
            ("grid.size_cells", ParameterValue::Integer(100)),
            ("planner.goal_tolerance_m", ParameterValue::Double(0.5)),
        ] {
            let id = set
                .async_send_request(SetParametersRequest {
                    parameter: vec![Parameter {
                        name: name.into(),
                        value,
                    }
                    .into()],
                })
                .await
                .unwrap();
            let r = tokio::time::timeout(limit, set.async_receive_response(id))
                .await
                .expect("a set_parameters response")
                .unwrap();
            sets.push((r.results[0].successful, r.results[0].reason.clone()));
        }
        let id = get
            .async_send_request(GetParametersRequest {
                names: vec!["planner.goal_tolerance_m".into(), "grid.size_cells".into()],
            })
            .await
            .unwrap();
        let got = tokio::time::timeout(limit, get.async_receive_response(id))
            .await
            .expect("a get_parameters response")
            .unwrap();
        let got: Vec<ParameterValue> = got.values.into_iter().map(ParameterValue::from).collect();
        spinning.stop(&n).await;
        drop((get, set));
        drop(n);
        (got, sets)
    });
    let mut node = node;
    let _ = Command::new("kill")
        .args(["-TERM", &node.id().to_string()])
        .status();
    let _ = node.wait();
    assert!(!sets[0].0, "a negative tolerance was accepted");
    assert!(
        sets[0].1.contains("planner.goal_tolerance_m"),
        "{}",
        sets[0].1
    );
    assert!(!sets[1].0, "a read-only parameter changed");
    assert!(sets[1].1.contains("read-only"), "{}", sets[1].1);
    assert!(sets[2].0, "a good value was refused: {}", sets[2].1);
    assert_eq!(
        got,
        vec![ParameterValue::Double(0.5), ParameterValue::Integer(200)]
    );
}
