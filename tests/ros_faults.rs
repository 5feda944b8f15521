//! Faults injected over loopback DDS: `hexnav run` beside
//! `tests/python/fault_peer.py`, a robot stack on Eclipse Cyclone DDS that
//! drops, delays, reorders and duplicates messages, jumps odometry and the
//! clock, withholds and changes the lidar's transform, bursts clouds, sends
//! one huge cloud, floods goals and sends goals and poses no one can use.
//! Each test asserts the node's reaction as the peer saw it on the wire (a
//! stop, a status, a replan) and what the node counted, and that the node
//! is alive at the end (it exits 0 on SIGTERM). Each prints the time to the
//! reaction and the node's memory (the README's table).
//!
//! The tests take turns (one node and one peer at a time) so the times are
//! not the 2-core machine's contention. Same requirements as
//! `ros_cyclone.rs`: HEXNAV_PYTHON with `cyclonedds==11.0.1`, or skipped
//! (failed under HEXNAV_REQUIRE_PYTHON=1).
#![cfg(unix)]

use std::process::Command;
use std::sync::Mutex;
use std::time::Duration;

use serde_json::Value;

mod common;
use common::cyclone::*;

/// One scenario at a time.
static SERIAL: Mutex<()> = Mutex::new(());

const GOAL_A: (f64, f64) = (2.0, 0.0);
const GOAL_B: (f64, f64) = (0.0, 2.0);

/// What a fault run left: the peer's record, the node's summary.
struct Scenario {
    fault: String,
    /// Outputs the peer received, in order: `t` [s from the fault's
    /// start], `topic` (path, gait, status, map) and their fields.
    events: Vec<Value>,
    /// What the peer did, with `t`.
    sent: Vec<Value>,
    summary: Value,
    context: String,
}

/// Runs `fault` against `hexnav run` (with `extra` node arguments) on
/// `domain`; the node must be alive when the peer ends and exit 0 on
/// SIGTERM. `None` when Cyclone is unavailable.
fn scenario(domain: &str, fault: &str, extra: &[&str]) -> Option<Scenario> {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let python = python_with_cyclonedds()?;
    let uri = cyclone_uri()?;
    let mut node = hexnav_run(domain, &[], extra);
    let node_io = capture(node.child());
    let mut peer = python_peer(&python, &uri, domain, "fault_peer.py", &["--fault", fault]);
    let peer_io = capture(peer.child());
    let peer_status = peer.wait_for(Duration::from_secs(50));
    drop(peer);
    let alive = node.child().try_wait().expect("try_wait").is_none();
    let pid = node.child().id().to_string();
    let term = Command::new("kill").args(["-TERM", &pid]).status();
    let node_status = node.wait_for(Duration::from_secs(10));
    drop(node);
    let ((peer_out, peer_err), (node_out, node_err)) = (peer_io.join(), node_io.join());
    let context = format!(
        "fault {fault}\npeer: {peer_status:?}\n{peer_out}\n{peer_err}\nnode: {node_status:?}\n{node_out}\n{node_err}"
    );
    assert!(
        peer_status.is_some_and(|s| s.success()),
        "the peer failed\n{context}"
    );
    assert!(alive, "the node ended during the fault\n{context}");
    assert!(term.is_ok_and(|s| s.success()), "kill -TERM\n{context}");
    assert!(
        node_status.is_some_and(|s| s.success()),
        "the node did not exit 0 on SIGTERM after the fault\n{context}"
    );
    if std::env::var_os("HEXNAV_SHOW_EVENTS").is_some() {
        eprintln!("{context}");
    }
    let got: Value = serde_json::from_str(peer_out.lines().last().unwrap_or_default())
        .unwrap_or_else(|e| panic!("peer JSON: {e}\n{context}"));
    let summary: Value = serde_json::from_str(&node_out)
        .unwrap_or_else(|e| panic!("node summary JSON: {e}\n{context}"));
    let list = |v: &Value| v.as_array().cloned().unwrap_or_default();
    Some(Scenario {
        fault: fault.to_string(),
        events: list(&got["events"]),
        sent: list(&got["sent"]),
        summary,
        context,
    })
}

fn t(e: &Value) -> f64 {
    e["t"].as_f64().expect("event time")
}

fn near((x, y): (f64, f64), (gx, gy): (f64, f64)) -> bool {
    (x - gx).hypot(y - gy) <= 0.3
}

impl Scenario {
    /// When the peer did the first thing starting with `what` [s].
    fn sent_at(&self, what: &str) -> f64 {
        self.sent
            .iter()
            .find(|s| s["what"].as_str().is_some_and(|w| w.starts_with(what)))
            .map(t)
            .unwrap_or_else(|| panic!("the peer never did '{what}'\n{}", self.context))
    }

    fn topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
        self.events.iter().filter(move |e| e["topic"] == topic)
    }

    /// Non-empty paths received from `from` on.
    fn paths_from(&self, from: f64) -> impl Iterator<Item = &Value> + '_ {
        self.topic("path")
            .filter(move |e| t(e) >= from && e["n"].as_u64().unwrap_or(0) > 0)
    }

    /// The first path from `from` on that ends at `goal`: its time.
    fn plan_to(&self, goal: (f64, f64), from: f64) -> Option<f64> {
        self.paths_from(from)
            .find(|e| near(xy(&e["last"]), goal))
            .map(t)
    }

    /// Stops (empty gait plans) received from `from` on: their times.
    fn stops_from(&self, from: f64) -> Vec<f64> {
        self.topic("gait")
            .filter(|e| t(e) >= from && e["n"] == 0)
            .map(t)
            .collect()
    }

    /// The first status from `from` on whose reason holds `text`.
    fn status_with(&self, text: &str, from: f64) -> Option<&Value> {
        self.topic("status")
            .find(|e| t(e) >= from && e["reason"].as_str().is_some_and(|r| r.contains(text)))
    }

    /// How many inputs the node skipped as `kind`.
    fn skipped(&self, kind: &str) -> u64 {
        self.summary["skipped"][kind]["count"].as_u64().unwrap_or(0)
    }

    fn count(&self, field: &str) -> u64 {
        self.summary[field].as_u64().unwrap_or(0)
    }

    /// Prints the README row: the reaction and its time, and memory.
    fn report(&self, reaction: &str, ms: f64) {
        let mb = |k: &str| self.summary[k].as_f64().unwrap_or(f64::NAN);
        eprintln!(
            "fault {}: {reaction} after {ms:.0} ms; RSS {:.0} MB (peak {:.0} MB)",
            self.fault,
            mb("rss_mb"),
            mb("peak_rss_mb")
        );
    }

    /// A plan to goal B (sent at 1.5 s) under the fault, within `limit_s`;
    /// its delay [ms].
    fn replans_to_b(&self, limit_s: f64) -> f64 {
        let sent = self.sent_at("goal B");
        let got = self
            .plan_to(GOAL_B, sent)
            .unwrap_or_else(|| panic!("no plan to goal B under the fault\n{}", self.context));
        assert!(
            got - sent <= limit_s,
            "the plan to goal B came {:.2} s after it was sent (limit {limit_s} s)\n{}",
            got - sent,
            self.context
        );
        (got - sent) * 1e3
    }

    /// No stop and no STALE_INPUT status during the fault.
    fn never_stopped(&self) {
        assert_eq!(self.stops_from(0.0), Vec::<f64>::new(), "{}", self.context);
        assert!(
            !self.topic("status").any(|e| e["state"] == "STALE_INPUT"),
            "{}",
            self.context
        );
    }
}

/// 30% of clouds and 30% of odometry lost: a cloud whose odometry was lost
/// takes the newest pose (within `timeouts.odom_s`), so no cloud is lost
/// for want of a pose, the robot never stops, and a new goal is planned.
#[test]
fn dropped_clouds_and_odometry_lose_no_cloud_and_the_node_replans() {
    let Some(s) = scenario("101", "drop", &[]) else {
        return;
    };
    s.never_stopped();
    assert_eq!(
        s.skipped("no odometry at the cloud's stamp"),
        0,
        "{}",
        s.context
    );
    let ms = s.replans_to_b(2.0);
    s.report("plan to a new goal", ms);
}

/// Clouds and odometry 150-250 ms late (jitter reorders them): within
/// `timeouts.cloud_age_s` the node plans on as before, and a cloud that
/// comes before its odometry is not lost.
#[test]
fn delayed_inputs_within_the_age_limit_are_planned_on() {
    let Some(s) = scenario("102", "delay", &[]) else {
        return;
    };
    s.never_stopped();
    assert_eq!(s.skipped("cloud too old"), 0, "{}", s.context);
    // A cloud the jitter brings before its odometry takes the newest pose.
    assert_eq!(
        s.skipped("no odometry at the cloud's stamp"),
        0,
        "{}",
        s.context
    );
    let ms = s.replans_to_b(2.0);
    s.report("plan to a new goal", ms);
}

/// The same delay past a 0.1 s `timeouts.cloud_age_s`: every cloud is too
/// old, counted, and the robot is stopped (STALE_INPUT) once `cloud_s`
/// passes without a fresh one; no plan to the new goal.
#[test]
fn delayed_inputs_past_the_age_limit_stop_the_robot() {
    let Some(s) = scenario("103", "delay", &["-p", "timeouts.cloud_age_s:=0.1"]) else {
        return;
    };
    assert!(s.skipped("cloud too old") >= 10, "{}", s.context);
    let stop = *s
        .stops_from(0.0)
        .first()
        .unwrap_or_else(|| panic!("no stop\n{}", s.context));
    assert!(
        s.status_with("no point cloud", 0.0).is_some(),
        "{}",
        s.context
    );
    // The last fresh cloud came at most 0.25 s before the fault; then
    // timeouts.cloud_s (1 s) and a tick (0.1 s).
    assert!(
        stop <= 1.5,
        "stopped {stop:.2} s into the delay\n{}",
        s.context
    );
    assert_eq!(s.plan_to(GOAL_B, 0.0), None, "{}", s.context);
    s.report("stop (STALE_INPUT)", stop * 1e3);
}

/// Every cloud twice and every pair of ticks reversed: duplicates and
/// clouds older than the newest fused are skipped and counted (never fused
/// twice or out of order), and the node plans on.
#[test]
fn reordered_and_duplicated_messages_are_skipped_and_counted() {
    let Some(s) = scenario("104", "reorder-dup", &[]) else {
        return;
    };
    s.never_stopped();
    assert!(s.skipped("duplicate cloud") >= 10, "{}", s.context);
    assert!(
        s.skipped("cloud stamp went backwards") >= 5,
        "{}",
        s.context
    );
    assert!(
        s.skipped("odometry stamp went backwards") >= 5,
        "{}",
        s.context
    );
    let ms = s.replans_to_b(2.0);
    s.report("plan to a new goal; duplicates and old ones skipped", ms);
}

/// Odometry jumps 5 m, then resets to the origin: each time the robot is
/// stopped (the map is of the old frame) within 0.5 s, and planned again
/// from where odometry now puts it.
#[test]
fn an_odometry_jump_and_a_reset_stop_the_robot_and_it_replans_from_there() {
    let Some(s) = scenario("105", "odom-jump", &[]) else {
        return;
    };
    let mut worst: f64 = 0.0;
    for (what, robot) in [
        ("odometry jumps", (5.0, 0.0)),
        ("odometry reset", (0.0, 0.0)),
    ] {
        let at = s.sent_at(what);
        let stop = s
            .status_with("odometry jumped", at)
            .map(t)
            .unwrap_or_else(|| panic!("no stop after '{what}'\n{}", s.context));
        assert!(stop - at <= 0.5, "{what}: stop after {:.2} s", stop - at);
        assert!(s.stops_from(at).first().is_some_and(|&g| g - at <= 0.5));
        let plan = s
            .paths_from(stop)
            .find(|e| near(xy(&e["first"]), robot) && near(xy(&e["last"]), GOAL_A))
            .map(t)
            .unwrap_or_else(|| panic!("{what}: no plan from {robot:?}\n{}", s.context));
        assert!(
            plan - at <= 2.0,
            "{what}: replanned after {:.2} s",
            plan - at
        );
        worst = worst.max(stop - at);
    }
    assert_eq!(s.count("resets"), 2, "{}", s.context);
    s.report("stop; then a plan from the new pose", worst * 1e3);
}

/// No `base_link -> lidar` at all: clouds are skipped and counted, no
/// plan. The transform on `/tf`: a plan, the ground at 0. The mounting
/// changes (0.5 m to 0.3 m) and the lidar sees farther: the new transform
/// is used, the ground stays at 0 (with the old one it would read 0.2 m).
#[test]
fn a_missing_then_changing_lidar_transform_is_skipped_then_followed() {
    let Some(s) = scenario("106", "tf", &[]) else {
        return;
    };
    let tf_at = s.sent_at("/tf base_link -> lidar at 0.5");
    assert_eq!(s.paths_from(0.0).find(|e| t(e) < tf_at).map(t), None);
    assert!(
        s.skipped("no transform for the cloud's frame") >= 10,
        "{}",
        s.context
    );
    let plan = s
        .plan_to(GOAL_A, tf_at)
        .unwrap_or_else(|| panic!("no plan once the transform came\n{}", s.context));
    assert!(plan - tf_at <= 2.0, "{}", s.context);
    let ground = |from: f64, to: f64| {
        s.topic("map")
            .filter(|e| (from..to).contains(&t(e)))
            .filter_map(|e| e["median"].as_f64())
            .last()
            .unwrap_or_else(|| panic!("no height map in [{from}, {to}) s\n{}", s.context))
    };
    let changed = s.sent_at("clouds pause");
    let back = s.sent_at("clouds from a lidar 0.3");
    for (from, to) in [(tf_at + 0.5, changed), (back + 1.0, 99.0)] {
        let g = ground(from, to);
        assert!(
            g.abs() < 0.1,
            "ground at {g:.3} m in [{from:.1}, {to:.1}) s\n{}",
            s.context
        );
    }
    s.report("plan once the transform arrives", (plan - tf_at) * 1e3);
}

/// `/clock` (use_sim_time) jumps back 10 s, as a bag played in a loop:
/// the robot is stopped within 0.5 s (every stamp held is from the future
/// now), the pose history and map are rebuilt, and a new goal is planned.
#[test]
fn the_clock_jumping_back_stops_the_robot_and_the_node_plans_again() {
    let Some(s) = scenario("107", "clock", &["-p", "use_sim_time:=true"]) else {
        return;
    };
    let at = s.sent_at("the clock jumps back");
    let stop = s
        .status_with("clock jumped back", at)
        .map(t)
        .unwrap_or_else(|| panic!("no stop after the jump\n{}", s.context));
    assert!(
        stop - at <= 0.5,
        "stopped {:.2} s after the jump",
        stop - at
    );
    assert!(
        s.stops_from(at).first().is_some_and(|&g| g - at <= 0.5),
        "no empty gait plan after the jump\n{}",
        s.context
    );
    assert!(s.count("resets") >= 1, "{}", s.context);
    s.replans_to_b(2.5);
    s.report("stop; then plans again", (stop - at) * 1e3);
}

/// Clouds at 100 Hz for 3 s, each one planned on
/// (`planner.replan_period_s` 0), more than the node can plan: the newest
/// cloud wins (older ones not yet planned on are dropped, counted), every
/// cloud is accounted for, and a new goal is still planned within a
/// second.
#[test]
fn a_burst_of_clouds_is_thinned_to_the_newest_and_goals_are_still_planned() {
    let extra = ["-p", "planner.replan_period_s:=0.0"];
    let Some(s) = scenario("108", "burst", &extra) else {
        return;
    };
    s.never_stopped();
    let skipped: u64 = s.summary["skipped"]
        .as_object()
        .map(|m| m.values().filter_map(|e| e["count"].as_u64()).sum())
        .unwrap_or(0);
    assert_eq!(
        s.count("clouds_fused") + s.count("clouds_superseded") + skipped,
        s.summary["received"]["/points"].as_u64().unwrap_or(0),
        "a cloud neither fused, superseded nor skipped\n{}",
        s.context
    );
    assert!(s.count("clouds_superseded") > 0, "{}", s.context);
    let ms = s.replans_to_b(1.0);
    s.report("plan to a new goal mid-burst", ms);
}

/// One cloud of 2,000,000 points: skipped and counted
/// (`filters.max_cloud_points`), nothing else disturbed.
#[test]
fn a_two_million_point_cloud_is_skipped_and_counted() {
    let Some(s) = scenario("109", "huge-cloud", &[]) else {
        return;
    };
    s.never_stopped();
    assert_eq!(s.skipped("cloud above the point cap"), 1, "{}", s.context);
    let ms = s.replans_to_b(2.0);
    s.report("skipped; plan to a new goal", ms);
}

/// 200 goals at 100 Hz: each new goal gives up the plan in flight, only
/// the last goal of each batch is planned (the others counted), and the
/// last goal is planned within a second of the flood's end; no plan for an
/// older goal comes after it.
#[test]
fn a_flood_of_goals_ends_in_a_plan_to_the_last_one() {
    let Some(s) = scenario("110", "goal-flood", &[]) else {
        return;
    };
    let end = s.sent_at("flood ends");
    let plan = s
        .plan_to(GOAL_B, s.sent_at("200 goals"))
        .unwrap_or_else(|| panic!("no plan to the last goal\n{}", s.context));
    assert!(plan - end <= 1.0, "{:.2} s after the flood", plan - end);
    for e in s.paths_from(plan) {
        assert!(near(xy(&e["last"]), GOAL_B), "{e}\n{}", s.context);
    }
    assert!(s.summary["received"]["/goal_pose"].as_u64().unwrap_or(0) >= 100);
    assert!(s.count("goals_superseded") > 0, "{}", s.context);
    s.report("plan to the last goal", (plan - end).max(0.0) * 1e3);
}

/// A goal in `map`, which has no transform to `odom`: rejected with a
/// status naming the frame, counted, and the goal in hand is kept (no
/// stop, every plan still ends at goal A).
#[test]
fn a_goal_in_a_frame_with_no_transform_is_rejected_and_the_plan_kept() {
    let Some(s) = scenario("111", "bad-goal-frame", &[]) else {
        return;
    };
    s.never_stopped();
    let at = s.sent_at("goal B in frame map");
    let status = s
        .status_with("'map'", at)
        .map(t)
        .unwrap_or_else(|| panic!("no status rejecting the goal\n{}", s.context));
    assert_eq!(s.skipped("unusable goal"), 1, "{}", s.context);
    for e in s.paths_from(0.0) {
        assert!(near(xy(&e["last"]), GOAL_A), "{e}\n{}", s.context);
    }
    s.report("rejected (status)", (status - at) * 1e3);
}

/// Odometry with NaN and at x = -1e300, goals with NaN and at x = 1e300:
/// each skipped and counted; the robot keeps its plan (no stop) and a new
/// goal is planned.
#[test]
fn nan_and_huge_poses_are_skipped_and_the_plan_kept() {
    let Some(s) = scenario("112", "bad-poses", &[]) else {
        return;
    };
    s.never_stopped();
    assert_eq!(s.skipped("bad odometry pose"), 2, "{}", s.context);
    assert_eq!(s.skipped("unusable goal"), 2, "{}", s.context);
    let at = s.sent_at("goal at x = 1e+300");
    let status = s
        .status_with("goal rejected", at)
        .map(t)
        .unwrap_or_else(|| panic!("no status rejecting the goal\n{}", s.context));
    let ms = s.replans_to_b(2.0);
    s.report("skipped; plan to a new goal", ms.max((status - at) * 1e3));
}
