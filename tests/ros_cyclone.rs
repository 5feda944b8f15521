//! `hexnav run` beside an independent DDS implementation: the robot stack is
//! `tests/python/cyclone_peer.py` on Eclipse Cyclone DDS (Python
//! `cyclonedds`), which publishes `/tf_static`, odometry, a flat-ground cloud
//! and a goal 2 m east, and reads back `/hexnav/path` and
//! `/hexnav/gait_plan`.
//!
//! Everything stays on 127.0.0.1: the node runs with `--localhost-only` (and
//! ROS_LOCALHOST_ONLY=1), Cyclone with the shared loopback configuration
//! `../shared/dds/cyclone-loopback.xml`, both on their own domain.
//!
//! Needs a Python with `cyclonedds==11.0.1` in HEXNAV_PYTHON; without one
//! the test is skipped, unless HEXNAV_REQUIRE_PYTHON=1 (then it fails).
#![cfg(unix)]

use std::path::Path;
use std::process::{Command, ExitStatus};
use std::time::{Duration, Instant};

mod common;
use common::cyclone::*;

/// This test's DDS domain (no other test uses it).
const DOMAIN: &str = "61";
/// The goal the peer sends, in `odom`.
const GOAL: (f64, f64) = (2.0, 0.0);
/// How long the peer waits for a plan [s].
const PEER_TIMEOUT_S: &str = "20";

#[test]
fn hexnav_plans_for_a_cyclone_dds_robot_stack() {
    let Some(python) = python_with_cyclonedds() else {
        return;
    };
    let Some(uri) = cyclone_uri() else { return };
    let started = Instant::now();

    let mut node = hexnav_run(DOMAIN, &[], &[]);
    let node_io = capture(node.child());
    let node_pid = node.child().id();

    let (gx, gy) = (GOAL.0.to_string(), GOAL.1.to_string());
    let args = ["--timeout", PEER_TIMEOUT_S, "--goal", &gx, &gy];
    let mut peer = python_peer(&python, &uri, DOMAIN, "cyclone_peer.py", &args);
    let peer_io = capture(peer.child());
    let peer_status = peer.wait_for(Duration::from_secs(24));
    let peer_took = started.elapsed();
    drop(peer); // kills it if it overran
    let (peer_out, peer_err) = peer_io.join();

    // Stop the node as a launch system would: SIGTERM, then it must exit.
    let term = Command::new("kill")
        .args(["-TERM", &node_pid.to_string()])
        .status();
    let node_status = node.wait_for(Duration::from_secs(5));
    drop(node);
    let (node_out, node_err) = node_io.join();
    let context = format!(
        "peer: {peer_status:?} after {peer_took:.1?}\npeer stdout:\n{peer_out}\npeer stderr:\n{peer_err}\n\
         node: {node_status:?}\nnode stdout:\n{node_out}\nnode stderr:\n{node_err}"
    );
    eprintln!("{context}");

    assert!(
        peer_status.is_some_and(|s| s.success()),
        "the Cyclone peer got no plan\n{context}"
    );
    assert!(
        term.is_ok_and(|s| s.success()),
        "kill -TERM failed\n{context}"
    );
    assert!(
        node_status.is_some_and(|s| s.success()),
        "hexnav run did not exit cleanly within 5 s of SIGTERM\n{context}"
    );

    // What came back over Cyclone.
    let line = peer_out.lines().last().unwrap_or_default();
    let got: serde_json::Value =
        serde_json::from_str(line).unwrap_or_else(|e| panic!("peer JSON: {e}\n{context}"));
    let path = &got["path"];
    let gait = &got["gait_plan"];
    assert_eq!(path["frame_id"], "odom", "{context}");
    assert_eq!(gait["frame_id"], "odom", "{context}");
    assert!(path["poses"].as_u64().unwrap() >= 2, "{context}");
    let near = |(x, y): (f64, f64), (gx, gy): (f64, f64), tol: f64| (x - gx).hypot(y - gy) <= tol;
    assert!(
        near(xy(&path["first"]), (0.0, 0.0), 0.3),
        "the path starts away from the robot\n{context}"
    );
    assert!(
        near(xy(&path["last"]), GOAL, 0.3),
        "the path ends farther than 0.3 m from the goal\n{context}"
    );
    assert!(
        near(xy(&gait["last"]), GOAL, 0.3),
        "the gait plan's poses end farther than 0.3 m from the goal\n{context}"
    );
    let commands = gait["commands"].as_array().expect("commands");
    assert!(!commands.is_empty(), "{context}");
    let direction = |c: &serde_json::Value| c["direction"].as_u64().unwrap();
    assert!(
        commands.iter().any(|c| direction(c) == 0),
        "no command walks east (DIRECTION_E) on a straight walk east\n{context}"
    );
    assert!(
        commands.iter().all(|c| matches!(direction(c), 7 | 0 | 1)),
        "a command heads away from the goal over flat ground\n{context}"
    );
    assert!(
        commands.iter().all(|c| c["cycles"].as_u64().unwrap() >= 1),
        "{context}"
    );

    // What the node says it took in: everything decoded.
    let summary: serde_json::Value = serde_json::from_str(&node_out)
        .unwrap_or_else(|e| panic!("node summary JSON: {e}\n{context}"));
    assert_eq!(summary["malformed"], serde_json::json!({}), "{context}");
    for topic in ["/points", "/odom", "/goal_pose", "/tf_static"] {
        assert!(
            summary["received"][topic].as_u64().unwrap_or(0) >= 1,
            "hexnav run took nothing from {topic}\n{context}"
        );
    }
    assert!(summary["plans"].as_u64().unwrap() >= 1, "{context}");
    eprintln!("passed in {:.1?}", started.elapsed());
}

/// `hexnav run` with `HEXNAV_FAULT=fault`, backtraces on (printing one
/// must not delay the stop).
fn node_with_fault(domain: &str, fault: &str, extra: &[&str]) -> Reaper {
    hexnav_run(
        domain,
        &[("HEXNAV_FAULT", fault), ("RUST_BACKTRACE", "1")],
        extra,
    )
}

/// The Cyclone peer on `domain`, waiting for a plan and then for a stop.
fn peer_until_stop(python: &Path, uri: &str, domain: &str) -> Reaper {
    let args = ["--timeout", PEER_TIMEOUT_S, "--until-stop"];
    python_peer(python, uri, domain, "cyclone_peer.py", &args)
}

/// The number after `marker` in `text` (the node's log of a fault's time).
fn unix_ns_after(text: &str, marker: &str) -> Option<u128> {
    let rest = &text[text.find(marker)? + marker.len()..];
    rest.split(|c: char| !c.is_ascii_digit())
        .find(|s| !s.is_empty())?
        .parse()
        .ok()
}

/// A fault run's end: the Cyclone peer's stop and how the node ended.
struct FaultRun {
    /// The stop the peer received: `unix_ns` and `status`.
    stop: serde_json::Value,
    node_status: Option<ExitStatus>,
    node_out: String,
    node_err: String,
    /// Everything both printed, for failure messages.
    context: String,
}

/// Runs `hexnav run` with `fault` (and `extra` node arguments) beside the
/// Cyclone peer on `domain` until the peer has a plan and then a stop,
/// which must carry a FAULT status; then `finish` ends the node (and may
/// look at it first). `None` when Cyclone is unavailable.
fn fault_run(
    domain: &str,
    fault: &str,
    extra: &[&str],
    finish: impl FnOnce(&mut Reaper) -> Option<ExitStatus>,
) -> Option<FaultRun> {
    let python = python_with_cyclonedds()?;
    let uri = cyclone_uri()?;
    let mut node = node_with_fault(domain, fault, extra);
    let node_io = capture(node.child());
    let mut peer = peer_until_stop(&python, &uri, domain);
    let peer_io = capture(peer.child());
    let peer_status = peer.wait_for(Duration::from_secs(24));
    drop(peer);
    let node_status = finish(&mut node);
    drop(node);
    let ((peer_out, peer_err), (node_out, node_err)) = (peer_io.join(), node_io.join());
    let context = format!(
        "peer: {peer_status:?}\n{peer_out}\n{peer_err}\nnode: {node_status:?}\n{node_out}\n{node_err}"
    );
    assert!(
        peer_status.is_some_and(|s| s.success()),
        "no stop\n{context}"
    );
    let got: serde_json::Value =
        serde_json::from_str(peer_out.lines().last().unwrap_or_default()).expect("peer JSON");
    let stop = got["stop"].clone();
    assert_eq!(stop["status"]["state"], "FAULT", "{context}");
    Some(FaultRun {
        stop,
        node_status,
        node_out,
        node_err,
        context,
    })
}

impl FaultRun {
    /// From the node's log of the fault (`marker` then unix ns) to the
    /// peer's receipt of the stop [ms].
    fn stop_after_ms(&self, marker: &str) -> f64 {
        let fault = unix_ns_after(&self.node_err, marker).expect("the fault's time");
        let received = self.stop["unix_ns"].as_u64().expect("stop time") as u128;
        (received as f64 - fault as f64) / 1e6
    }
}

/// A panic in the Navigator's thread: the Cyclone peer receives a stop (an
/// empty GaitPlan) and a FAULT status within 100 ms of the panic, whatever
/// the panic hook prints (the test runs with backtraces on), and the node
/// exits on its own, non-zero, so that `respawn` restarts it.
#[test]
fn a_planner_panic_stops_the_robot_within_100_ms_and_exits_non_zero() {
    // No SIGTERM: the node must end by itself.
    let Some(run) = fault_run("62", "panic-after-first-plan", &[], |node| {
        node.wait_for(Duration::from_secs(5))
    }) else {
        return;
    };
    let context = &run.context;
    assert!(
        run.node_status.is_some_and(|s| !s.success()),
        "the node did not exit non-zero by itself within 5 s\n{context}"
    );
    assert!(
        run.stop["status"]["reason"]
            .as_str()
            .is_some_and(|r| r.contains("panicked") && r.contains("injected fault")),
        "{context}"
    );
    let ms = run.stop_after_ms("a panic at unix ");
    eprintln!("panic -> stop received over Cyclone: {ms:.1} ms");
    assert!((0.0..100.0).contains(&ms), "{ms:.1} ms\n{context}");
}

/// A plan that overruns `timeouts.plan_s`: the watchdog stops the robot
/// (FAULT) within 100 ms of the limit, and the node lives on (it exits 0
/// on SIGTERM afterwards) with the fault in its summary.
#[test]
fn a_plan_past_the_watchdog_limit_stops_the_robot_and_the_node_lives_on() {
    let mut alive = false;
    let Some(run) = fault_run(
        "63",
        "stall-after-first-plan:2",
        &["-p", "timeouts.plan_s:=0.5"],
        |node| {
            // Past the stall, then stopped as a launch system stops it.
            std::thread::sleep(Duration::from_secs(2));
            alive = node.child().try_wait().expect("try_wait").is_none();
            let pid = node.child().id().to_string();
            let term = Command::new("kill").args(["-TERM", &pid]).status();
            assert!(term.is_ok_and(|s| s.success()), "kill -TERM failed");
            node.wait_for(Duration::from_secs(5))
        },
    ) else {
        return;
    };
    let context = &run.context;
    assert!(alive, "the node ended after the overrun\n{context}");
    assert!(run.node_status.is_some_and(|s| s.success()), "{context}");
    let ms = run.stop_after_ms("a stall of 2.00 s from unix ");
    eprintln!("stall began -> stop received over Cyclone: {ms:.1} ms (limit 500 ms)");
    assert!((500.0..600.0).contains(&ms), "{ms:.1} ms\n{context}");
    let summary: serde_json::Value = serde_json::from_str(&run.node_out).expect("summary");
    assert_eq!(
        summary["faults"].as_array().map(Vec::len),
        Some(1),
        "{context}"
    );
    assert_eq!(summary["panicked"], false, "{context}");
}

/// The managed node driven from Cyclone DDS as `ros2 lifecycle set` would:
/// with `--autostart false` it waits unconfigured and publishes nothing
/// (nor while inactive); `activate` brings a plan; `deactivate` a stop and
/// silence; a transition not open is refused; `shutdown` ends the node,
/// exit 0, by itself. Each transition is reported on `~/transition_event`.
#[test]
fn lifecycle_transitions_from_cyclone_gate_the_outputs() {
    let Some(python) = python_with_cyclonedds() else {
        return;
    };
    let Some(uri) = cyclone_uri() else { return };
    let domain = "64";
    let mut node = hexnav_run_args(domain, &[], &["--autostart", "false"], &[]);
    let node_io = capture(node.child());
    let mut client = python_peer(&python, &uri, domain, "lifecycle_client.py", &[]);
    let client_io = capture(client.child());
    let client_status = client.wait_for(Duration::from_secs(40));
    drop(client);
    // No signal: the lifecycle's shutdown must end the node.
    let node_status = node.wait_for(Duration::from_secs(5));
    drop(node);
    let ((out, err), (node_out, node_err)) = (client_io.join(), node_io.join());
    let context = format!(
        "client: {client_status:?}\n{out}\n{err}\nnode: {node_status:?}\n{node_out}\n{node_err}"
    );
    assert!(client_status.is_some_and(|s| s.success()), "{context}");
    assert!(
        node_status.is_some_and(|s| s.success()),
        "the node did not exit 0 after the lifecycle shutdown\n{context}"
    );
    let got: serde_json::Value =
        serde_json::from_str(out.lines().last().unwrap_or_default()).expect("client JSON");
    let is = |k: &str, v: serde_json::Value| assert_eq!(got[k], v, "{k}\n{context}");
    use serde_json::json;
    is("state_0", json!("unconfigured"));
    is(
        "transitions_0",
        json!(["configure", "unconfigured_shutdown"]),
    );
    is(
        "unconfigured",
        json!({"outputs": 0, "plans": 0, "stops": 0}),
    );
    is("configure", json!(true));
    is("state_1", json!("inactive"));
    is("inactive", json!({"outputs": 0, "plans": 0, "stops": 0}));
    is("deactivate_from_inactive", json!(false));
    is("activate", json!(true));
    is("state_2", json!("active"));
    assert!(
        got["plan_after_activate_s"]
            .as_f64()
            .is_some_and(|s| s < 5.0),
        "no plan once active\n{context}"
    );
    is("deactivate", json!(true));
    is("stop_on_deactivate", json!(true));
    is("plans_after_deactivate", json!(0));
    is("state_3", json!("inactive"));
    is("cleanup", json!(true));
    is("state_4", json!("unconfigured"));
    is("shutdown", json!(true));
    let events: Vec<(String, String)> = got["events"]
        .as_array()
        .expect("events")
        .iter()
        .map(|e| {
            (
                e["from"].as_str().unwrap().into(),
                e["to"].as_str().unwrap().into(),
            )
        })
        .collect();
    let want = [
        ("unconfigured", "configuring"),
        ("configuring", "inactive"),
        ("inactive", "activating"),
        ("activating", "active"),
        ("active", "deactivating"),
        ("deactivating", "inactive"),
        ("inactive", "cleaningup"),
        ("cleaningup", "unconfigured"),
        ("unconfigured", "shuttingdown"),
        ("shuttingdown", "finalized"),
    ];
    let want: Vec<(String, String)> = want
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    assert_eq!(events, want, "{context}");
    let summary: serde_json::Value = serde_json::from_str(&node_out).expect("summary");
    assert_eq!(summary["lifecycle_state"], "finalized", "{context}");
    assert!(
        summary["ignored_inactive"].as_u64().unwrap_or(0) > 0,
        "{context}"
    );
    eprintln!(
        "lifecycle: plan {:.2} s after activate",
        got["plan_after_activate_s"].as_f64().unwrap_or(f64::NAN)
    );
}
