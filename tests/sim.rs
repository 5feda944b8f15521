//! The simulator in closed loop: a world reached with no infeasible step
//! taken, determinism, recorded bags that replay to the same plans, and
//! clear errors for bad worlds, goals and maps.

use hexnav::sim::closed_loop::block_robot_params;
use std::path::{Path, PathBuf};
use std::process::Output;

use hexnav::bag::BagReader;
use hexnav::core::capability::CapabilityModel;
use hexnav::msgs::decode;
use hexnav::msgs::hexnav_msgs::GaitPlan;
use hexnav::sim::closed_loop::{Outcome, Sim, SimParams};
use hexnav::sim::world::{true_dynamics, World, WORLD_NAMES};

mod common;
use common::{hexnav, text};

/// Every world (README, simulator results: each finishes seeds 0-4; CI
/// runs seeds 0 and 1).
const CLOSED_LOOP_WORLDS: &[&str] = &WORLD_NAMES;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn model() -> CapabilityModel {
    let bytes = std::fs::read(root().join("params/capability-hexapod.safetensors")).unwrap();
    CapabilityModel::from_safetensors(&bytes).unwrap()
}

/// The block world's loop on `world` with its robot's parameters, seed 0.
fn block_sim(world: World) -> Sim {
    Sim::new(
        world,
        SimParams::default(),
        block_robot_params(),
        model(),
        0,
    )
    .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_dir_all(&p);
    let _ = std::fs::remove_file(&p);
    p
}

/// The stairs are climbed and descended in closed loop within the time
/// limit; every cycle the robot walked is one the true capability allows
/// (checked here cell by cell against the core's hexapod environment), and
/// the 0.25 m risers were crossed on the high step.
#[test]
fn stairs_are_climbed_with_only_feasible_steps() {
    let world = World::stairs();
    let limit = world.time_limit_s;
    let mut sim = block_sim(world);
    let summary = sim.run(|_, _| {});
    assert_eq!(summary.outcome, Some(Outcome::Reached), "{summary:?}");
    assert!(summary.sim_time_s < limit);
    assert!(summary.distance_to_goal_m < 0.5, "{summary:?}");
    let (moves, high_risers) = executed_cycles_are_feasible(&sim);
    assert!(moves > 20);
    assert_eq!(high_risers, 2, "up and down the 0.25 m riser");
}

/// The baselines of the planners' table plan through the same door: the
/// rule's exact kernels (`planner.kind: rule`) climb the stairs, every
/// cycle feasible, the risers on the high step; the Nav2-style costmap
/// planner (`costmap`) crosses the uneven world's steps (its slope filter
/// closes a staircase, as a classical costmap tuned for slopes does).
#[test]
fn the_baseline_planners_plan_through_the_same_door() {
    for (kind, name) in [("rule", "stairs"), ("costmap", "uneven")] {
        let mut params = block_robot_params();
        params.planner.kind = kind.into();
        let world = World::named(name, 0, None).unwrap();
        let mut sim = Sim::new(world, SimParams::default(), params, model(), 0).unwrap();
        let summary = sim.run(|_, _| {});
        assert_eq!(
            summary.outcome,
            Some(Outcome::Reached),
            "{kind}: {summary:?}"
        );
        let (moves, high_risers) = executed_cycles_are_feasible(&sim);
        assert!(moves > 20, "{kind}");
        if name == "stairs" {
            assert_eq!(high_risers, 2, "{kind}: up and down the 0.25 m riser");
        }
    }
}

/// Checks every cycle the robot made against the true capability; returns
/// the cycles made and how many crossed a 0.25 m riser (all on gait 0).
fn executed_cycles_are_feasible(sim: &Sim) -> (usize, usize) {
    let terrain = &sim.world().terrain;
    let dynamics = true_dynamics();
    let (mut moves, mut high_risers) = (0, 0);
    for c in sim.cycles().iter().filter(|c| c.moved) {
        let cells =
            hexnav::sim::hexapod::crossed_cells(terrain, c.from, c.to).expect("inside the world");
        let limit = dynamics
            .actions
            .actions
            .iter()
            .find(|act| act.gait == Some(c.gait as usize))
            .unwrap()
            .max_climb_m;
        for w in cells.windows(2) {
            let (ha, hb) = (terrain.ground(w[0]).unwrap(), terrain.ground(w[1]).unwrap());
            assert!(
                (hb - ha).abs() <= limit + 1e-4,
                "cycle at {:.1} s crossed {:.2} m on gait {}",
                c.start_s,
                hb - ha,
                c.gait
            );
            if ((hb - ha).abs() - 0.25).abs() < 1e-3 {
                assert_eq!(c.gait, 0, "a 0.25 m riser on gait {}", c.gait);
                high_risers += 1;
            }
        }
        moves += 1;
    }
    (moves, high_risers)
}

#[test]
fn worlds_are_finished_within_their_time_limits() {
    let pcd = std::fs::read(root().join("../shared/data/hdl_localization_map2.pcd")).unwrap();
    let model = model();
    // Two at a time (the machine's cores); every world, seeds 0 and 1.
    let runs: Vec<(&str, u64)> = CLOSED_LOOP_WORLDS
        .iter()
        .flat_map(|&w| [(w, 0), (w, 1)])
        .collect();
    let failures: Vec<String> = std::thread::scope(|scope| {
        runs.chunks(runs.len().div_ceil(2))
            .map(|chunk| {
                let (pcd, model) = (&pcd, &model);
                scope.spawn(move || {
                    let mut failures = Vec::new();
                    for &(name, seed) in chunk {
                        let world = World::named(name, seed, Some(pcd)).unwrap();
                        let limit = world.time_limit_s;
                        let mut sim = Sim::new(
                            world,
                            SimParams::default(),
                            block_robot_params(),
                            model.clone(),
                            seed,
                        )
                        .unwrap();
                        let summary = sim.run(|_, _| {});
                        let (moves, _) = executed_cycles_are_feasible(&sim);
                        if summary.outcome != Some(Outcome::Reached)
                            || summary.sim_time_s >= limit
                            || moves <= 10
                        {
                            failures.push(format!("{name} seed {seed}: {summary:?}"));
                        }
                    }
                    failures
                })
            })
            .collect::<Vec<_>>()
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert!(failures.is_empty(), "{failures:#?}");
}

fn sim_bag(world: &str, seed: &str, out: &Path, limit: &str) -> Output {
    hexnav(&[
        "sim",
        "--world",
        world,
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
        "--time-limit",
        limit,
        "--png",
        "none",
        "--json",
    ])
}

fn mcap_of(bag: &Path) -> PathBuf {
    std::fs::read_dir(bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .unwrap()
}

fn read_plans(bag: &Path) -> Vec<(u64, GaitPlan)> {
    let reader = BagReader::open(bag).unwrap();
    reader
        .messages()
        .unwrap()
        .filter(|m| m.topic.name == "/hexnav/gait_plan")
        .map(|m| (m.log_time_ns, decode::<GaitPlan>(&m.data).unwrap()))
        .collect()
}

/// The same world and seed give the same bag, byte for byte; and replaying
/// that bag through `hexnav replay` gives the plans the closed loop
/// published, at the same times.
#[test]
fn runs_are_deterministic_and_replay_to_the_same_plans() {
    let a = scratch("det_a");
    let b = scratch("det_b");
    for out in [&a, &b] {
        let o = sim_bag("left_turn", "3", out, "8");
        // Not reached in 8 s: exit 4, but the bag is complete.
        assert_eq!(o.status.code(), Some(4), "{}", text(&o));
        let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(summary["outcome"], "time_limit");
    }
    let (ma, mb) = (mcap_of(&a), mcap_of(&b));
    assert_eq!(std::fs::read(&ma).unwrap(), std::fs::read(&mb).unwrap());

    let recorded = read_plans(&a);
    assert!(recorded.len() >= 3, "{} plans", recorded.len());
    assert!(recorded.iter().any(|(_, p)| !p.commands.is_empty()));
    let replayed_bag = scratch("det_replayed");
    // With the block world's robot described as the simulator did.
    let robot = hexnav::sim::closed_loop::BLOCK_ROBOT;
    let described = [
        format!("planner.inflation_m:={}", robot.inflation_m),
        format!("gaits.foot_reach_m:={}", robot.foot_reach_m),
        format!("planner.cell_hysteresis_m:={}", robot.cell_hysteresis_m),
    ];
    let mut args = vec![
        "replay",
        a.to_str().unwrap(),
        "--out",
        replayed_bag.to_str().unwrap(),
        "--json",
    ];
    for d in &described {
        args.extend(["-p", d.as_str()]);
    }
    let o = hexnav(&args);
    assert!(o.status.success(), "{}", text(&o));
    let replayed = read_plans(&replayed_bag);
    assert_eq!(replayed.len(), recorded.len());
    for ((ta, pa), (tb, pb)) in recorded.iter().zip(&replayed) {
        assert_eq!(ta, tb);
        assert_eq!(pa, pb);
    }
    // The ground truth is recorded beside the inputs.
    let reader = BagReader::open(&a).unwrap();
    for topic in [
        "/points",
        "/odom",
        "/tf",
        "/tf_static",
        "/goal_pose",
        "/sim/ground_truth",
    ] {
        assert!(
            reader
                .topic(topic)
                .and_then(|t| t.message_count)
                .unwrap_or(0)
                > 0,
            "{topic}"
        );
    }
}

#[test]
fn bad_worlds_goals_and_maps_are_clear_errors() {
    let o = hexnav(&["sim", "--world", "moon"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("stairs"));

    let out = scratch("bad_goal");
    let o = hexnav(&[
        "sim",
        "--world",
        "narrow",
        "--goal",
        "100,1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("off the map"));
    let o = hexnav(&[
        "sim",
        "--world",
        "narrow",
        "--goal",
        "4.5,1.0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("obstacle"));

    let pcd = scratch("broken.pcd");
    std::fs::write(&pcd, b"VERSION .7\nFIELDS x y z\nSIZE 4 4\n").unwrap();
    let o = hexnav(&[
        "sim",
        "--world",
        "real_map",
        "--map",
        pcd.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));

    // Live is the physics world's: the block world says so, and writes nothing.
    let live_out = scratch("live_block");
    let o = hexnav(&[
        "sim",
        "--world",
        "narrow",
        "--live",
        "--out",
        live_out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--family"));
    assert!(!live_out.exists());
}

/// `--exclude-topics` leaves topics out of the bag altogether (not even
/// registered, as `ros2 bag record --exclude-topics` does), `--no-clouds`
/// the clouds; the rest is recorded as without them.
#[test]
fn excluded_topics_are_not_in_the_bag() {
    let out = scratch("exclude");
    let o = hexnav(&[
        "sim",
        "--world",
        "stairs",
        "--time-limit",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--png",
        "none",
        "--no-clouds",
        "--exclude-topics",
        "/hexnav/height_map",
        "/sim/ground_truth",
    ]);
    assert!(matches!(o.status.code(), Some(0 | 4)), "{}", text(&o));
    let reader = BagReader::open(&out).unwrap();
    for gone in ["/points", "/hexnav/height_map", "/sim/ground_truth"] {
        assert!(reader.topic(gone).is_none(), "{gone} is in the bag");
    }
    for kept in ["/odom", "/tf", "/goal_pose", "/hexnav/gait_plan"] {
        let n = reader.topic(kept).and_then(|t| t.message_count);
        assert!(n.is_some_and(|n| n > 0), "{kept}: {n:?}");
    }
}

/// The real outdoor map becomes a world with a reachable start and goal.
#[test]
fn the_real_map_is_a_world() {
    let pcd = std::fs::read(root().join("../shared/data/hdl_localization_map2.pcd")).unwrap();
    let w = World::named("real_map", 0, Some(&pcd)).unwrap();
    w.validate().unwrap();
    assert!(w.terrain.rows() > 100 && w.terrain.cols() > 100);
    let cycles = w.optimal_cycles().expect("reachable");
    assert!(cycles > 20.0, "{cycles}");
}

/// A goal walled in: the run ends (no path or the time limit), never hangs.
#[test]
fn an_unreachable_goal_ends_the_run() {
    let mut world = World::u_turn();
    // Inside the closed end of the upper corridor, walled off.
    let h = world.terrain.heights().clone();
    let mut h2 = h.clone();
    for r in 10..20 {
        h2[hexnav::core::grid::Cell::new(r, 6)] = 1.2;
    }
    world.terrain = hexnav::sim::terrain::Terrain::new(h2, 0.2, (0.0, 0.0));
    world.goal = (0.7, 3.1);
    world.time_limit_s = 30.0;
    assert!(world.optimal_cycles().is_none());
    let mut sim = block_sim(world);
    let summary = sim.run(|_, _| {});
    assert!(
        matches!(summary.outcome, Some(Outcome::NoPath | Outcome::TimeLimit)),
        "{summary:?}"
    );
    assert!(summary.sim_time_s <= 30.1);
}
