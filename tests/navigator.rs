//! The Navigator end to end on the synthetic wall-and-step recording: the
//! path goes around the wall, uses the high-step gait only on the step, and
//! ends at the goal.

use std::path::PathBuf;

use hexnav::core::capability::CapabilityModel;
use hexnav::core::navigator::{Input, Navigator, Output};
use hexnav::demo::{self, DemoMessage};
use hexnav::msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav::params::Params;

fn navigator() -> Navigator {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap();
    Navigator::new(Params::default(), model).unwrap()
}

fn feed(nav: &mut Navigator, now: u64, msg: &DemoMessage) -> Vec<Output> {
    match msg {
        DemoMessage::Cloud(c) => nav.handle(now, Input::Cloud(c)),
        DemoMessage::Odometry(o) => nav.handle(now, Input::Odometry(o)),
        DemoMessage::Goal(g) => nav.handle(now, Input::Goal(g)),
        DemoMessage::TfStatic(t) => nav.handle(
            now,
            Input::Transforms {
                msg: t,
                is_static: true,
            },
        ),
    }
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
