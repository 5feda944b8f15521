//! Replays of the simulator's scenario bags (`bags/sim_*`, made by
//! `scripts/make-bags.sh` in the physics world): every bag found there goes
//! through `hexnav replay` with the default parameters (but the physics
//! robot's base height) and the goal it recorded on /goal_pose, and the
//! replayed /hexnav/gait_plan, /hexnav/path and
//! /hexnav/height_map are held to what a plan must be: it ends at the
//! goal's cell (or, with the goal outside the window, at the window cell
//! nearest to it), and no step climbs more than the gait chosen for it can,
//! measured on the map the plan was made on. On the stairs the risers take
//! a high-step gait and the flat mostly the long one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use hexnav::bag::BagReader;
use hexnav::core::actions::{HEXAPOD_DIRECTIONS, HEXAPOD_GAITS};
use hexnav::core::env::CLIMB_TOLERANCE_M;
use hexnav::msgs::geometry_msgs::PoseStamped;
use hexnav::msgs::grid_map_msgs::GridMap;
use hexnav::msgs::hexnav_msgs::GaitPlan;
use hexnav::msgs::nav_msgs::Odometry;
use hexnav::msgs::nav_msgs::Path as PathMsg;
use hexnav::msgs::{decode, RosMessage};
use hexnav::physics::ground::Ground;
use hexnav::physics::scenes::{Family, Scene};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

mod common;
use common::text;

/// Worlds that must have a bag (hills and hdl_map are optional).
const REQUIRED_WORLDS: [&str; 5] = ["stairs", "uneven", "u_turn", "narrow", "left_turn"];

/// The whole bags/ folder stays below this [bytes].
const BAGS_BUDGET_BYTES: u64 = 20 << 20;

/// Input topics a scenario bag must hold (with at least one message each).
const INPUT_TOPICS: [&str; 5] = ["/points", "/odom", "/tf", "/tf_static", "/goal_pose"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The scenario bags in bags/, by world name, from listing bags/sim_*.
fn scenario_bags() -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(root().join("bags")).expect("bags/") {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if let Some(world) = name.strip_prefix("sim_") {
            if path.is_dir() {
                out.insert(world.to_string(), path);
            }
        }
    }
    out
}

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexnav-scenario-bags-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// All messages of `topic` in `bag`, decoded, with their log times.
fn read_all<T: RosMessage>(bag: &Path, topic: &str) -> Vec<(u64, T)> {
    let reader = BagReader::open(bag).unwrap();
    let mut out = Vec::new();
    let mut messages = reader.messages().unwrap();
    for m in messages.by_ref() {
        if m.topic.name == topic {
            assert_eq!(m.topic.type_name, T::TYPE_NAME, "{topic}");
            out.push((m.log_time_ns, decode::<T>(&m.data).unwrap()));
        }
    }
    assert!(messages.damage().is_empty(), "{:?}", messages.damage());
    out
}

/// The `elevation` layer of a replayed /hexnav/height_map, back on the
/// Navigator's window (row 0 = lowest y).
struct Map {
    stamp_ns: u64,
    /// Odom coordinates of the window's lower-left corner [m].
    corner: (f64, f64),
    resolution: f64,
    size: usize,
    /// Row-major, row 0 at the lowest y; NaN = unknown to the planner.
    heights: Vec<f32>,
}

impl Map {
    fn from_msg(stamp_ns: u64, m: &GridMap) -> Self {
        let res = m.info.resolution;
        let size = (m.info.length_x / res).round() as usize;
        assert_eq!(
            (m.info.length_y / res).round() as usize,
            size,
            "square window"
        );
        let layer = m
            .layers
            .iter()
            .position(|l| l == "elevation")
            .expect("an elevation layer");
        let data = &m.data[layer].data;
        assert_eq!(data.len(), size * size);
        // grid_map storage: index (i, j) with i along -x, j along -y,
        // column-major (data[j * n + i]); see Navigator::grid_map.
        let mut heights = vec![f32::NAN; size * size];
        for j in 0..size {
            for i in 0..size {
                let (row, col) = (size - 1 - j, size - 1 - i);
                heights[row * size + col] = data[j * size + i];
            }
        }
        let half = size as f64 * res / 2.0;
        Self {
            stamp_ns,
            corner: (m.info.pose.position.x - half, m.info.pose.position.y - half),
            resolution: res,
            size,
            heights,
        }
    }

    /// The window cell `(row, col)` holding odom `(x, y)`, unclamped.
    fn cell_unclamped(&self, x: f64, y: f64) -> (i64, i64) {
        (
            ((y - self.corner.1) / self.resolution).floor() as i64,
            ((x - self.corner.0) / self.resolution).floor() as i64,
        )
    }

    fn cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let (r, c) = self.cell_unclamped(x, y);
        let n = self.size as i64;
        (r >= 0 && c >= 0 && r < n && c < n).then_some((r as usize, c as usize))
    }

    /// The window cell nearest to `(x, y)` (the Navigator's clipped goal).
    fn nearest_cell(&self, x: f64, y: f64) -> (usize, usize) {
        let (r, c) = self.cell_unclamped(x, y);
        let n = self.size as i64 - 1;
        (r.clamp(0, n) as usize, c.clamp(0, n) as usize)
    }

    /// Odom coordinates of a cell's centre [m].
    fn centre(&self, (r, c): (usize, usize)) -> (f64, f64) {
        (
            self.corner.0 + (c as f64 + 0.5) * self.resolution,
            self.corner.1 + (r as f64 + 0.5) * self.resolution,
        )
    }

    /// Known height of a cell (None if unknown).
    fn at(&self, (r, c): (usize, usize)) -> Option<f32> {
        let h = self.heights[r * self.size + c];
        h.is_finite().then_some(h)
    }

    /// Known height at offset `(dr, dc)` from a cell (None if unknown or
    /// outside).
    fn at_offset(&self, (r, c): (usize, usize), dr: i64, dc: i64) -> Option<f32> {
        let (r, c) = (r as i64 + dr, c as i64 + dc);
        let n = self.size as i64;
        if r < 0 || c < 0 || r >= n || c >= n {
            return None;
        }
        self.at((r as usize, c as usize))
    }
}

/// One cell-to-cell move of a plan.
struct Move {
    from: (usize, usize),
    to: (usize, usize),
    gait: u8,
}

/// A non-empty replayed plan with the map it was planned on.
struct Plan {
    stamp_ns: u64,
    /// The path cells on `map`'s window, start to goal.
    cells: Vec<(usize, usize)>,
    /// The last pose [m].
    end: (f64, f64),
    moves: Vec<Move>,
    /// Index into `Replayed::maps`.
    map: usize,
}

/// One bag, replayed.
struct Replayed {
    start_ns: u64,
    goal: (f64, f64),
    summary: serde_json::Value,
    /// Plans published, empty ones (stops) included.
    published: usize,
    plans: Vec<Plan>,
    maps: Vec<Map>,
    /// Structural problems found while reading (each a message).
    problems: Vec<String>,
    /// The simulated world, to label failures with the true ground.
    truth: Option<Truth>,
}

/// The true ground of a bag's world and where its odom frame lies in it.
struct Truth {
    ground: Ground,
    world_from_odom: Isometry3<f64>,
}

impl Truth {
    /// The true ground under odom `(x, y)`.
    fn ground_at(&self, (x, y): (f64, f64)) -> Option<f64> {
        let w = self.world_from_odom * Point3::new(x, y, 0.0);
        self.ground.height_at(w.x, w.y)
    }
}

impl Replayed {
    fn map_of(&self, plan: &Plan) -> &Map {
        &self.maps[plan.map]
    }

    fn secs(&self, stamp_ns: u64) -> f64 {
        stamp_ns.saturating_sub(self.start_ns) as f64 / 1e9
    }

    /// A move for a failure message: where (odom, about the world frame:
    /// odometry drifts a few cm), the mapped heights and the true ground.
    fn describe(&self, m: &Map, mv: &Move) -> String {
        let (a, b) = (m.centre(mv.from), m.centre(mv.to));
        let h = |c| {
            m.at(c)
                .map_or("unknown".to_string(), |h| format!("{h:.2} m"))
        };
        let truth = self.truth.as_ref().map_or(String::new(), |w| {
            let g = |p: (f64, f64)| {
                w.ground_at(p)
                    .map_or("none".to_string(), |h| format!("{h:.2}"))
            };
            format!(" (true ground {} -> {} m)", g(a), g(b))
        });
        format!(
            "({:.1}, {:.1}) {} -> ({:.1}, {:.1}) {}{truth}",
            a.0,
            a.1,
            h(mv.from),
            b.0,
            b.1,
            h(mv.to)
        )
    }
}

/// The world a bag was recorded in (seed 0, as scripts/make-bags.sh records
/// them), with its odom frame from the bag's first odometry and true pose
/// (the same instant; odometry has not drifted yet); None for hdl_map
/// without its lidar map beside the repository.
fn truth_of(name: &str, bag: &Path) -> Option<Truth> {
    let scene: Scene = if name == "hdl_map" {
        let dir = root().join("../shared/data");
        hexnav::sim::real_terrain::hdl_map(dir.join("hdl_localization_map2.pcd"), 0).ok()?
    } else {
        Scene::generate(name.parse::<Family>().ok()?, 0).ok()?
    };
    let pose = |o: &Odometry| {
        let (p, q) = (&o.pose.pose.position, &o.pose.pose.orientation);
        Isometry3::from_parts(
            Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
        )
    };
    let odom: Vec<(u64, Odometry)> = read_all(bag, "/odom");
    let truth: Vec<(u64, Odometry)> = read_all(bag, "/sim/ground_truth");
    let (o, t) = (odom.first()?, truth.first()?);
    assert_eq!(o.1.header.stamp, t.1.header.stamp, "{name}: first stamps");
    Some(Truth {
        ground: scene.ground,
        world_from_odom: pose(&t.1) * pose(&o.1).inverse(),
    })
}

fn stamp_ns(h: &hexnav::msgs::std_msgs::Header) -> u64 {
    h.stamp.to_nanos()
}

/// Replays `bag` into `out` with the default parameters and reads it back.
fn replay(world: &str, bag: &Path, out: &Path) -> Replayed {
    let _ = std::fs::remove_dir_all(out);
    let o = Command::new(env!("CARGO_BIN_EXE_hexnav"))
        .args([
            "replay",
            bag.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
            "-p",
            &common::physics_base_height(),
        ])
        .output()
        .expect("run hexnav replay");
    assert!(o.status.success(), "replay of {world}: {}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{world}: {e}\n{}", text(&o)));
    let start_ns = BagReader::open(bag).unwrap().start_time_ns().unwrap_or(0);

    // The goal the sim gave, read from the input bag (replay takes it from
    // there: no --goal).
    let goals: Vec<(u64, PoseStamped)> = read_all(bag, "/goal_pose");
    assert_eq!(goals.len(), 1, "{world}: one goal on /goal_pose");
    let goal = (goals[0].1.pose.position.x, goals[0].1.pose.position.y);

    let maps: Vec<Map> = read_all::<GridMap>(out, "/hexnav/height_map")
        .iter()
        .map(|(_, m)| Map::from_msg(stamp_ns(&m.header), m))
        .collect();
    let gait_plans: Vec<(u64, GaitPlan)> = read_all(out, "/hexnav/gait_plan");
    let paths: Vec<(u64, PathMsg)> = read_all(out, "/hexnav/path");
    let mut problems = Vec::new();
    let mut plans = Vec::new();
    if paths.len() != gait_plans.len() {
        problems.push(format!(
            "{} paths for {} gait plans",
            paths.len(),
            gait_plans.len()
        ));
    }
    for ((_, gp), (_, path)) in gait_plans.iter().zip(&paths) {
        let t = stamp_ns(&gp.header);
        let at = format!("plan at {:.2} s", t.saturating_sub(start_ns) as f64 / 1e9);
        if stamp_ns(&path.header) != t {
            problems.push(format!("{at}: the path has another stamp"));
            continue;
        }
        // /hexnav/path and the gait plan's poses are the same path.
        let same = path.poses.len() == gp.poses.len()
            && path
                .poses
                .iter()
                .zip(&gp.poses)
                .all(|(a, b)| a.pose.position == b.position);
        if !same {
            problems.push(format!(
                "{at}: /hexnav/path differs from the gait plan's poses"
            ));
        }
        if gp.poses.is_empty() {
            if !gp.commands.is_empty() {
                problems.push(format!("{at}: commands without poses"));
            }
            continue;
        }
        // The map published with this plan: the latest at or before it
        // (a replan publishes its map with the plan; a path update follows
        // the policy of the last replan, on its map).
        let Some(map) = maps.iter().rposition(|m| m.stamp_ns <= t) else {
            problems.push(format!("{at}: no height map before it"));
            continue;
        };
        let m = &maps[map];
        let mut cells = Vec::new();
        for p in &gp.poses {
            match m.cell(p.position.x, p.position.y) {
                Some(c) => {
                    // The pose's z is the planning map's height: equal to
                    // the published elevation wherever that is known.
                    if let Some(h) = m.at(c) {
                        if (p.position.z - h as f64).abs() > 1e-6 {
                            problems.push(format!(
                                "{at}: pose z {:.3} on a cell of elevation {h:.3}",
                                p.position.z
                            ));
                        }
                    }
                    cells.push(c);
                }
                None => problems.push(format!(
                    "{at}: pose ({:.2}, {:.2}) outside the map",
                    p.position.x, p.position.y
                )),
            }
        }
        if cells.len() != gp.poses.len() {
            continue;
        }
        // Commands, expanded to one gait per cell-to-cell move, in the
        // directions the poses step in.
        // Later commands cover whole cells; the first walks from wherever
        // the base is, so it has the moves left over.
        let counts: Vec<usize> = gp
            .commands
            .iter()
            .map(|c| {
                let (dx, dy) = HEXAPOD_DIRECTIONS[c.direction as usize];
                let step = m.resolution * ((dx * dx + dy * dy) as f64).sqrt();
                (c.distance_m as f64 / step).round() as usize
            })
            .collect();
        let later: usize = counts.iter().skip(1).sum();
        let first = (cells.len() - 1).saturating_sub(later);
        let mut moves = Vec::new();
        let mut i = 0;
        for (k, c) in gp.commands.iter().enumerate() {
            let (dx, dy) = HEXAPOD_DIRECTIONS[c.direction as usize];
            let n = if k == 0 { first } else { counts[k] };
            for _ in 0..n {
                if i + 1 >= cells.len() {
                    break;
                }
                let (from, to) = (cells[i], cells[i + 1]);
                let d = (to.1 as i64 - from.1 as i64, to.0 as i64 - from.0 as i64);
                if d != (dx as i64, dy as i64) {
                    problems.push(format!(
                        "{at}: move {i} steps {d:?}, its command says {:?}",
                        (dx, dy)
                    ));
                }
                moves.push(Move {
                    from,
                    to,
                    gait: c.gait,
                });
                i += 1;
            }
        }
        if moves.len() + 1 != cells.len() {
            problems.push(format!(
                "{at}: commands cover {} moves of a {}-cell path",
                moves.len(),
                cells.len()
            ));
            continue;
        }
        let last = gp.poses.last().unwrap().position;
        plans.push(Plan {
            stamp_ns: t,
            cells,
            end: (last.x, last.y),
            moves,
            map,
        });
    }
    Replayed {
        start_ns,
        goal,
        summary,
        published: gait_plans.len(),
        plans,
        maps,
        problems,
        truth: truth_of(world, bag),
    }
}

/// Every scenario bag, replayed once per test binary (two at a time: the
/// machine has two cores).
fn replayed() -> &'static BTreeMap<String, Replayed> {
    static CELL: OnceLock<BTreeMap<String, Replayed>> = OnceLock::new();
    CELL.get_or_init(|| {
        let bags: Vec<(String, PathBuf)> = scenario_bags().into_iter().collect();
        let dir = scratch();
        let mut out = BTreeMap::new();
        for pair in bags.chunks(2) {
            std::thread::scope(|s| {
                let handles: Vec<_> = pair
                    .iter()
                    .map(|(world, bag)| {
                        let o = dir.join(format!("{world}_replayed"));
                        s.spawn(move || (world.clone(), replay(world, bag, &o)))
                    })
                    .collect();
                for h in handles {
                    let (world, r) = h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
                    out.insert(world, r);
                }
            });
        }
        out
    })
}

/// Fails with every message of `failures`, if any.
fn check(what: &str, failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{what}: {} failure(s)\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Failures of the same move in successive plans, reported once each:
/// message -> (first plan's time [s], plans).
#[derive(Default)]
struct Repeated(BTreeMap<String, (f64, usize)>);

impl Repeated {
    fn add(&mut self, message: String, at_s: f64) {
        self.0.entry(message).or_insert((at_s, 0)).1 += 1;
    }

    fn plans(&self) -> usize {
        self.0.values().map(|v| v.1).sum()
    }

    fn messages(self) -> Vec<String> {
        let mut v: Vec<_> = self.0.into_iter().collect();
        v.sort_by(|a, b| a.1 .0.total_cmp(&b.1 .0).then_with(|| a.0.cmp(&b.0)));
        v.into_iter()
            .map(|(m, (t, n))| format!("{m} [in {n} plan(s) from {t:.2} s]"))
            .collect()
    }
}

/// The bundled bags: one per required world, each with the lidar clouds
/// and the other inputs, zstd-compressed chunks, the folder within budget.
#[test]
fn every_scenario_has_a_bag_with_its_inputs() {
    let bags = scenario_bags();
    for world in REQUIRED_WORLDS {
        assert!(bags.contains_key(world), "bags/sim_{world} is missing");
    }
    let mut failures = Vec::new();
    for (world, bag) in &bags {
        let reader = BagReader::open(bag).unwrap();
        for topic in INPUT_TOPICS {
            let n = reader
                .topic(topic)
                .and_then(|t| t.message_count)
                .unwrap_or(0);
            if n == 0 {
                failures.push(format!("{world}: no messages on {topic}"));
            }
        }
        let seconds =
            (reader.end_time_ns().unwrap_or(0) - reader.start_time_ns().unwrap_or(0)) as f64 / 1e9;
        if !(5.0..=30.0).contains(&seconds) {
            failures.push(format!("{world}: {seconds:.1} s long"));
        }
        for file in reader.files() {
            let bytes = std::fs::read(file).unwrap();
            let summary = mcap::Summary::read(&bytes)
                .unwrap()
                .expect("an MCAP summary");
            if summary.chunk_indexes.is_empty() {
                failures.push(format!("{}: no chunks", file.display()));
            }
            for c in &summary.chunk_indexes {
                if c.compression != "zstd" {
                    failures.push(format!(
                        "{}: a chunk compressed with {:?}",
                        file.display(),
                        c.compression
                    ));
                    break;
                }
            }
        }
    }
    check("scenario bags", failures);
    let total: u64 = walk_bytes(&root().join("bags"));
    assert!(
        total <= BAGS_BUDGET_BYTES,
        "bags/ holds {:.1} MB",
        total as f64 / 1e6
    );
}

fn walk_bytes(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let meta = e.metadata().unwrap();
            if meta.is_dir() {
                walk_bytes(&e.path())
            } else {
                meta.len()
            }
        })
        .sum()
}

/// Each bag replays cleanly to plans (no skipped input), and every
/// non-empty plan ends at the goal's cell when the goal is inside the
/// planning window, or at the window cell nearest to it when it is not.
#[test]
fn every_bag_replays_to_plans_that_end_at_the_goal() {
    let all = replayed();
    assert!(all.len() >= REQUIRED_WORLDS.len());
    let mut failures = Vec::new();
    for (world, r) in all {
        for p in &r.problems {
            failures.push(format!("{world}: {p}"));
        }
        let skipped = r.summary["skipped"].as_object().map_or(0, |s| s.len());
        if skipped > 0 {
            failures.push(format!("{world}: skipped input {}", r.summary["skipped"]));
        }
        if r.plans.is_empty() {
            failures.push(format!(
                "{world}: no non-empty plan among {} published (final state {}, {})",
                r.published, r.summary["final_state"], r.summary["final_reason"]
            ));
        }
        for p in &r.plans {
            let m = r.map_of(p);
            let end = *p.cells.last().unwrap();
            let (want, how) = match m.cell(r.goal.0, r.goal.1) {
                Some(c) => (c, "the goal's cell"),
                None => (
                    m.nearest_cell(r.goal.0, r.goal.1),
                    "the window cell nearest the goal",
                ),
            };
            if end != want {
                failures.push(format!(
                    "{world}: plan at {:.2} s ends at ({:.2}, {:.2}), cell {end:?}, not {how} {want:?} (goal ({:.2}, {:.2}))",
                    r.secs(p.stamp_ns),
                    p.end.0,
                    p.end.1,
                    r.goal.0,
                    r.goal.1
                ));
            }
        }
    }
    check("plans to the goal", failures);
}

/// No planned move climbs (up or down) more than its gait's limit, on the
/// known heights of the map the plan was made on.
#[test]
fn no_planned_step_exceeds_its_gaits_climb_limit() {
    let all = replayed();
    let mut failures = Repeated::default();
    let mut checked = 0usize;
    for (world, r) in all {
        for p in &r.plans {
            let m = r.map_of(p);
            for mv in &p.moves {
                let (Some(h0), Some(h1)) = (m.at(mv.from), m.at(mv.to)) else {
                    continue; // unknown: the high step's rule, not a height
                };
                checked += 1;
                let limit = HEXAPOD_GAITS[mv.gait as usize].max_climb_m;
                let dh = h1 - h0;
                if dh.abs() > limit + CLIMB_TOLERANCE_M {
                    failures.add(
                        format!(
                            "{world}: {dh:+.2} m on gait {} (limit {limit} m): {}",
                            mv.gait,
                            r.describe(m, mv)
                        ),
                        r.secs(p.stamp_ns),
                    );
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} moves with known heights");
    let plans = failures.plans();
    check(
        &format!(
            "climb limits ({checked} planned moves with known heights; {plans} over the limit)"
        ),
        failures.messages(),
    );
}

/// On the stairs the moves across a riser (more than the long gait's 0.10 m
/// on the map the plan was made on) take a high-step gait whose limit
/// covers it, and on the flat (both cells known, and at least three cells
/// of the 3 x 3 around each, all within 2 cm: away from risers and walls)
/// the long gait is the most common.
#[test]
fn stairs_take_risers_on_a_high_step_and_the_flat_on_the_long_gait() {
    let r = replayed().get("stairs").expect("bags/sim_stairs");
    let long = HEXAPOD_GAITS[2].max_climb_m;
    let mut risers = [0usize; 3];
    let mut failures = Repeated::default();
    let mut flat = [0usize; 3];
    for p in &r.plans {
        let m = r.map_of(p);
        for mv in &p.moves {
            let (Some(h0), Some(h1)) = (m.at(mv.from), m.at(mv.to)) else {
                continue;
            };
            let g = mv.gait as usize;
            let dh = (h1 - h0).abs();
            if dh > long + CLIMB_TOLERANCE_M {
                risers[g] += 1;
                if g > 1 || dh > HEXAPOD_GAITS[g].max_climb_m + CLIMB_TOLERANCE_M {
                    failures.add(
                        format!("a {dh:.2} m riser on gait {g}: {}", r.describe(m, mv)),
                        r.secs(p.stamp_ns),
                    );
                }
                continue;
            }
            // Flat: every known cell of the 3 x 3 around it (itself
            // included) is level with it, and at least three are known (the
            // sparse lidar and the blind ring beside the robot leave the
            // rest unknown).
            let level = |c: (usize, usize)| {
                let around: Vec<f32> = (-1..=1)
                    .flat_map(|dr| (-1..=1).filter_map(move |dc| m.at_offset(c, dr, dc)))
                    .collect();
                around.len() >= 3 && around.iter().all(|h| (h - h0).abs() < 0.02)
            };
            if dh < 0.02 && level(mv.from) && level(mv.to) {
                flat[g] += 1;
            }
        }
    }
    let crossed: usize = risers.iter().sum();
    let total: usize = flat.iter().sum();
    let summary = format!(
        "{} plans; riser moves by gait (high, middle, long) {risers:?}; flat moves by gait {flat:?}",
        r.plans.len()
    );
    assert!(crossed > 0, "no planned move crosses a riser: {summary}");
    assert!(total >= 10, "too few flat moves: {summary}");
    let mut failures = failures.messages();
    if flat[2] <= flat[0].max(flat[1]) {
        failures.push("the long gait is not the most common on the flat".into());
    }
    check(&format!("stairs ({summary})"), failures);
}
