//! The Navigator end to end on the synthetic wall-and-step recording: the
//! path goes around the wall, uses the high-step gait only on the step, and
//! ends at the goal.

use std::path::PathBuf;

use hexnav::core::capability::CapabilityModel;
use hexnav::demo::{self, DemoMessage};
use hexnav::msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav::nav::navigator::{Input, Navigator, Output};
use hexnav::nav::params::Params;

mod common;
use common::feed;

fn model() -> CapabilityModel {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap()
}

fn navigator() -> Navigator {
    Navigator::new(Params::default(), model()).unwrap()
}

#[test]
fn plan_goes_around_the_wall_and_climbs_only_the_step_with_the_high_gait() {
    let mut nav = navigator();
    let mut last_plan: Option<GaitPlan> = None;
    let mut last_status: Option<NavigatorStatus> = None;
    for (t, _, msg) in demo::recording(3.0, 1_000_000_000) {
        for out in feed(&mut nav, t, &msg) {
            match out {
                Output::GaitPlan(p) => last_plan = Some(p),
                Output::Status(s) => last_status = Some(s),
                Output::Skipped { kind, reason } => panic!("skipped {kind:?}: {reason}"),
                _ => {}
            }
        }
    }
    let status = last_status.expect("a status");
    assert_eq!(
        status.state,
        NavigatorStatus::FOLLOWING,
        "{}",
        status.reason
    );
    let plan = last_plan.expect("a gait plan");
    assert!(!plan.commands.is_empty());
    let current = nav.current_plan().expect("a plan");
    let grid = nav.grid().unwrap();
    let cells = &current.path_cells;
    // Ends at the goal.
    let goal = grid.cell_of(demo::GOAL_XY.0, demo::GOAL_XY.1).unwrap();
    assert_eq!(*cells.last().unwrap(), goal);
    // Around the wall: never on it, and through the gap (y >= 2 at the wall's x).
    let xy: Vec<(f64, f64)> = cells.iter().map(|&c| grid.cell_centre(c)).collect();
    for &(x, y) in &xy {
        assert_ne!(
            demo::height(x, y),
            Some(demo::WALL_M),
            "path on the wall at ({x}, {y})"
        );
    }
    assert!(
        xy.iter().any(|&(x, y)| (3.0..3.4).contains(&x) && y >= 2.0),
        "{xy:?}"
    );
    // The high-step gait exactly where the height changes by the step.
    let mut high = 0;
    for (i, &a) in current.path_actions.iter().enumerate() {
        let (h0, h1) = (current.map[cells[i]], current.map[cells[i + 1]]);
        let step = (h1 - h0).abs();
        let gait = a / 8;
        if step > 0.2 {
            assert_eq!(gait, 0, "move {i}: step {step} needs the high gait");
            high += 1;
        } else {
            assert_ne!(gait, 0, "move {i}: high gait on a {step} m step");
        }
    }
    assert_eq!(high, 2, "up onto the platform and down again");
    // The commands cover the path.
    let cycles: u32 = plan.commands.iter().map(|c| c.cycles).sum();
    assert_eq!(status.cycles_to_goal, cycles);
    assert_eq!(plan.poses.len(), cells.len());
}

fn run(nav: &mut Navigator, msgs: &[(u64, &'static str, DemoMessage)]) -> Vec<Output> {
    msgs.iter().flat_map(|(t, _, m)| feed(nav, *t, m)).collect()
}

fn last_status(outputs: &[Output]) -> Option<&NavigatorStatus> {
    outputs.iter().rev().find_map(|o| match o {
        Output::Status(s) => Some(s),
        _ => None,
    })
}

/// Odometry stops arriving while clouds still do (and then clouds stop):
/// an empty plan (stop) and a STALE_INPUT status with the reason, once.
#[test]
fn stale_odometry_or_clouds_stop_the_robot_with_the_reason() {
    let mut nav = navigator();
    let rec = demo::recording(2.0, 1_000_000_000);
    run(&mut nav, &rec);
    assert_eq!(nav.state(), NavigatorStatus::FOLLOWING);
    // Only clouds from here on, 0.1 s apart: odometry goes stale after 0.5 s.
    let last = rec.last().unwrap().0;
    let cloud = rec
        .iter()
        .find(|(_, topic, _)| *topic == "/points")
        .unwrap()
        .2
        .clone();
    let mut stops = 0;
    let mut reason = String::new();
    for k in 1..=10u64 {
        for o in feed(&mut nav, last + k * 100_000_000, &cloud) {
            match o {
                Output::GaitPlan(p) if p.commands.is_empty() => stops += 1,
                Output::Status(s) if s.state == NavigatorStatus::STALE_INPUT => reason = s.reason,
                _ => {}
            }
        }
    }
    // A stop when odometry goes stale, another when the clouds (which
    // cannot be placed without a pose) go stale too; not one per cloud.
    assert_eq!(stops, 2, "{reason}");
    assert!(
        reason.contains("odometry") && reason.contains("point cloud"),
        "{reason}"
    );
    assert_eq!(nav.state(), NavigatorStatus::STALE_INPUT);
    // Nothing new is stale: no new stop.
    let out = nav.handle(last + 5_000_000_000, hexnav::nav::navigator::Input::Tick);
    assert!(last_status(&out).is_none());
}

/// A goal outside the 40 m window: the plan heads for the window cell
/// nearest to it and the status says the goal was clipped.
#[test]
fn goal_outside_the_window_is_clipped_and_reported() {
    let mut nav = navigator();
    let mut rec = demo::recording(1.0, 1_000_000_000);
    for (_, _, m) in &mut rec {
        if let DemoMessage::Goal(g) = m {
            g.pose.position.x = 500.0;
            g.pose.position.y = 0.0;
        }
    }
    let out = run(&mut nav, &rec);
    let status = last_status(&out).unwrap();
    assert_eq!(
        status.state,
        NavigatorStatus::GOAL_CLIPPED,
        "{}",
        status.reason
    );
    assert!(status.reason.contains("outside"), "{}", status.reason);
    let plan = nav.current_plan().unwrap();
    let grid = nav.grid().unwrap();
    // The known cell nearest to the goal: the scene ends at x = 8 m.
    let (x, _) = grid.cell_centre(*plan.path_cells.last().unwrap());
    assert!(x > 7.5, "ends at x = {x}");
}

/// The recording's first odometry message.
fn first_odometry(rec: &[(u64, &'static str, DemoMessage)]) -> hexnav::msgs::nav_msgs::Odometry {
    rec.iter()
        .find_map(|(_, _, m)| match m {
            DemoMessage::Odometry(o) => Some(o.as_ref().clone()),
            _ => None,
        })
        .expect("the recording holds odometry")
}

/// Bad poses and frames are skipped with a reason, and nothing breaks.
#[test]
fn bad_odometry_and_goal_frames_are_skipped() {
    let mut nav = navigator();
    let rec = demo::recording(0.5, 1_000_000_000);
    run(&mut nav, &rec);
    let mut odom = first_odometry(&rec);
    odom.pose.pose.orientation.w = 0.0;
    let out = nav.handle(2_000_000_000, Input::Odometry(&odom));
    assert!(out.iter().any(|o| matches!(
        o,
        Output::Skipped {
            kind: hexnav::nav::navigator::SkipKind::BadOdometry,
            ..
        }
    )));
    // Older than the newest odometry: skipped.
    let mut old = odom.clone();
    old.pose.pose.orientation.w = 1.0;
    old.header.stamp = hexnav::msgs::builtin_interfaces::Time::from_nanos(1_000_000_000);
    let out = nav.handle(2_000_000_000, Input::Odometry(&old));
    assert!(out.iter().any(|o| matches!(
        o,
        Output::Skipped {
            kind: hexnav::nav::navigator::SkipKind::OdometryStampBackwards,
            ..
        }
    )));
    let mut goal = hexnav::msgs::geometry_msgs::PoseStamped::default();
    goal.header.frame_id = "map".into();
    let out = nav.handle(2_000_000_000, Input::Goal(&goal));
    match out.iter().find(|o| matches!(o, Output::Skipped { .. })) {
        Some(Output::Skipped { reason, .. }) => assert!(reason.contains("'map'"), "{reason}"),
        other => panic!("{other:?}"),
    }
}

/// Finite but huge poses (as a broken localiser sends) are skipped, and a
/// cloud above the point cap is skipped, counted and not fused; the
/// Navigator goes on with the next good input.
#[test]
fn huge_poses_and_clouds_above_the_cap_are_skipped() {
    use hexnav::nav::navigator::SkipKind;
    let mut params = Params::default();
    params.filters.max_cloud_points = 40_000;
    let mut nav = Navigator::new(params, model()).unwrap();
    let rec = demo::recording(0.5, 1_000_000_000);
    let skipped = |out: &[Output], want: SkipKind| {
        out.iter()
            .any(|o| matches!(o, Output::Skipped { kind, .. } if *kind == want))
    };
    let mut clouds = 0;
    let (mut fused_before, mut too_large) = (0, 0);
    for (t, _, m) in &rec {
        if let DemoMessage::Cloud(c) = m {
            clouds += 1;
            let points = c.width as u64 * c.height as u64;
            assert!(points > 0 && points < 40_000, "{points}");
            if clouds == 2 {
                // The same cloud with more rows than the cap allows.
                let mut big = c.clone();
                big.height = 40_001u32.div_ceil(big.width.max(1)).max(2);
                let out = nav.handle(*t, Input::Cloud(&big));
                assert!(skipped(&out, SkipKind::CloudTooLarge), "{out:?}");
                too_large += 1;
                continue;
            }
        }
        let before = nav.counters().clouds;
        feed(&mut nav, *t, m);
        fused_before += nav.counters().clouds - before;
    }
    assert_eq!(too_large, 1);
    assert!(
        fused_before + 1 >= clouds && fused_before > 0,
        "{fused_before} of {clouds}"
    );
    assert_eq!(
        nav.counters().clouds,
        fused_before,
        "the big cloud was fused"
    );
    let mut odom = first_odometry(&rec);
    odom.header.stamp = hexnav::msgs::builtin_interfaces::Time::from_nanos(60_000_000_000);
    odom.pose.pose.position.x = -1e300;
    let out = nav.handle(60_000_000_000, Input::Odometry(&odom));
    assert!(skipped(&out, SkipKind::BadOdometry), "{out:?}");
    let mut goal = hexnav::msgs::geometry_msgs::PoseStamped::default();
    goal.pose.orientation.w = 1.0;
    goal.pose.position.y = 1e300;
    let out = nav.handle(60_000_000_000, Input::Goal(&goal));
    assert!(skipped(&out, SkipKind::BadGoal), "{out:?}");
}

#[test]
fn a_raised_cancel_flag_gives_the_plan_up_and_the_next_input_plans() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let flag = Arc::new(AtomicBool::new(true));
    let mut nav = navigator().with_cancel(Arc::clone(&flag));
    let recording = demo::recording(3.0, 1_000_000_000);
    let half = recording.len() / 2;
    let mut planned = false;
    for (t, _, msg) in &recording[..half] {
        for out in feed(&mut nav, *t, msg) {
            planned |= matches!(out, Output::GaitPlan(ref p) if !p.commands.is_empty());
        }
    }
    assert!(!planned, "a plan went out while cancelled");
    assert!(nav.counters().cancelled > 0);
    assert_eq!(nav.counters().plans, 0);
    flag.store(false, Ordering::Relaxed);
    for (t, _, msg) in &recording[half..] {
        for out in feed(&mut nav, *t, msg) {
            planned |= matches!(out, Output::GaitPlan(ref p) if !p.commands.is_empty());
        }
    }
    assert!(planned, "no plan once the flag was lowered");
}

/// A robot that never moves (the recording stands still) stalls on every
/// step it is given; once the stalls leave no path, the Navigator forgets
/// them and plans again (`planner.forget_stalls_on_no_path`), where
/// without that it stops with no path.
#[test]
fn stalls_that_leave_no_path_are_forgotten_and_planned_again() {
    let model = model();
    let recording = demo::recording(40.0, 1_000_000_000);
    let run = |forget: bool| {
        let mut params = Params::default();
        params.planner.forget_stalls_on_no_path = forget;
        let mut nav = Navigator::new(params, model.clone()).unwrap();
        let mut states = Vec::new();
        for (t, _, msg) in &recording {
            for out in feed(&mut nav, *t, msg) {
                if let Output::Status(s) = out {
                    states.push(s.state);
                }
            }
        }
        (nav.counters(), states)
    };
    let (kept, states) = run(false);
    assert!(kept.stalls > 0, "{kept:?}");
    assert_eq!(kept.stall_resets, 0);
    assert!(states.contains(&NavigatorStatus::NO_PATH), "{kept:?}");
    let (forgot, states) = run(true);
    assert!(forgot.stall_resets > 0, "{forgot:?}");
    assert!(!states.contains(&NavigatorStatus::NO_PATH), "{forgot:?}");
    assert!(
        forgot.stalls > kept.stalls,
        "it kept trying: {forgot:?} vs {kept:?}"
    );
}

/// A robot that stalls standing on a cell boundary, its odometry noise
/// moving it across and back every message: each flip gives the plan a new
/// first step (from the other cell), and neither is ever commanded for the
/// whole stall timeout. It is still found stalled, with both steps blamed.
/// The demo recording for 6 s with the base swaying across x = 0, the
/// boundary between two cells, at every odometry message: 8 mm apart, far
/// less than the 5 cm that counts as moving.
fn swaying_on_a_border() -> Vec<(u64, &'static str, DemoMessage)> {
    let mut recording = demo::recording(6.0, 1_000_000_000);
    let mut flip = false;
    for (_, _, msg) in recording.iter_mut() {
        if let DemoMessage::Odometry(o) = msg {
            o.pose.pose.position.x = if flip { 0.004 } else { -0.004 };
            flip = !flip;
        }
    }
    recording
}

#[test]
fn a_stall_on_a_cell_boundary_is_still_a_stall() {
    // Without the start cell's hysteresis, so that the plan flips.
    let mut params = Params::default();
    params.planner.cell_hysteresis_m = 0.0;
    let mut nav = Navigator::new(params, model()).unwrap();
    let recording = swaying_on_a_border();
    let mut first_cells = std::collections::BTreeSet::new();
    for (t, _, msg) in &recording {
        for out in feed(&mut nav, *t, msg) {
            if let Output::Skipped { kind, reason } = out {
                panic!("skipped {kind:?}: {reason}");
            }
        }
        if let Some(p) = nav.current_plan() {
            if let Some(&c) = p.path_cells.first() {
                first_cells.insert((p.origin.0 + c.col as i64, p.origin.1 + c.row as i64));
            }
        }
    }
    assert!(
        first_cells.len() >= 2,
        "the plan started from {first_cells:?}"
    );
    let stalls = nav.counters().stalls;
    // Each blamed step counts: the first 1.5 s window alone blames the
    // steps from both cells.
    assert!(stalls >= 2, "{:?}", nav.counters());
}

/// The plan's first cell as the base sways across the border at x = 0
/// (4 mm either side) for 6 s: how often it changes, and over which cells.
fn start_cell_changes(hysteresis_m: f64) -> (usize, usize) {
    let mut params = Params::default();
    params.planner.cell_hysteresis_m = hysteresis_m;
    params.planner.stall_timeout_s = 0.0;
    let mut nav = Navigator::new(params, model()).unwrap();
    let recording = swaying_on_a_border();
    let (mut changes, mut last, mut cells) = (0, None, std::collections::BTreeSet::new());
    for (t, _, msg) in &recording {
        feed(&mut nav, *t, msg);
        let first = nav.current_plan().and_then(|p| {
            let c = p.path_cells.first()?;
            Some((p.origin.0 + c.col as i64, p.origin.1 + c.row as i64))
        });
        if first.is_some() && last.is_some() && first != last {
            changes += 1;
        }
        cells.extend(first);
        last = first.or(last);
    }
    (changes, cells.len())
}

/// `planner.cell_hysteresis_m`: a base swaying across a cell border flips
/// the plan's first cell at every odometry message without it, and at
/// most once (into the path's next cell, progress) with it.
#[test]
fn a_base_swaying_on_a_cell_border_keeps_its_plan_with_hysteresis() {
    let (flips, cells) = start_cell_changes(0.0);
    assert!(
        cells == 2 && flips >= 10,
        "{flips} changes over {cells} cells"
    );
    let (flips, cells) = start_cell_changes(0.05);
    assert!(
        cells >= 1 && flips <= 1,
        "{flips} changes over {cells} cells"
    );
}

/// A global cell of a path, and whether the plan knew it.
type PathCell = ((i64, i64), bool);

/// A robot that never moves stalls on its first step, the high step into
/// a cell its lidar never saw: with `planner.refuse_unknown_after_stall`
/// no later path enters that cell (while it stays unknown), from any side;
/// without, the cell is only closed to the step that stalled.
#[test]
fn a_stall_into_an_unknown_cell_refuses_the_cell() {
    let model = model();
    let recording = demo::recording(20.0, 1_000_000_000);
    let run = |refuse: bool| {
        let mut params = Params::default();
        params.planner.refuse_unknown_after_stall = refuse;
        params.planner.forget_stalls_on_no_path = false;
        // The cells around the robot unseen, as a real lidar's blind ring.
        params.filters.min_range_m = 1.0;
        let mut nav = Navigator::new(params, model.clone()).unwrap();
        // The global cells of each plan's path, and which were unknown,
        // with the stalls found before it was planned.
        let mut paths: Vec<(usize, Vec<PathCell>)> = Vec::new();
        let mut planned = 0;
        for (t, _, msg) in &recording {
            feed(&mut nav, *t, msg);
            if let Some(p) = nav.current_plan() {
                if p.planned_ns != planned {
                    planned = p.planned_ns;
                    let cells = p
                        .path_cells
                        .iter()
                        .map(|c| {
                            let g = (p.origin.0 + c.col as i64, p.origin.1 + c.row as i64);
                            (g, p.unknown[p.map.index(*c)])
                        })
                        .collect();
                    paths.push((nav.counters().stalls, cells));
                }
            }
        }
        (nav.counters(), paths)
    };
    for refuse in [true, false] {
        let (counters, paths) = run(refuse);
        assert!(counters.stalls > 0, "{counters:?}");
        let (_, first) = paths.first().expect("a plan");
        let (target, unknown) = first[1];
        assert!(unknown, "the first step goes into the blind ring");
        // Plans after the first stall (on that first step: the robot never
        // moved).
        assert!(
            paths.iter().any(|(stalls, _)| *stalls > 0),
            "no plan after the first stall"
        );
        let later = paths
            .iter()
            .filter(|(stalls, p)| *stalls > 0 && p.iter().any(|&(g, u)| g == target && u))
            .count();
        if refuse {
            assert_eq!(later, 0, "{target:?} entered again");
        } else {
            assert!(later > 0, "without refusing, {target:?} stays on paths");
        }
    }
}

/// A stall timeout shorter than a tripod cycle: no step is commanded for a
/// whole cycle within it, so the longest commanded is blamed, and a robot
/// that never moves is still found stalled.
#[test]
fn a_stall_timeout_shorter_than_a_cycle_still_finds_stalls() {
    let mut params = Params::default();
    params.planner.stall_timeout_s = 0.3;
    let mut nav = Navigator::new(params, model()).unwrap();
    for (t, _, msg) in demo::recording(4.0, 1_000_000_000) {
        feed(&mut nav, t, &msg);
    }
    assert!(nav.counters().stalls > 0, "{:?}", nav.counters());
}
