//! The body alone on the stairs family: each flight walked straight from
//! the start towards the goal with one gait, no planner, no sensors, only
//! the robot and its gait controller. It bounds what any planner can reach
//! there: a flight the body tips on when walked straight up it with the
//! highest lift is not climbed by cutting the same walk into cells.
//!
//! ```text
//! cargo run --release -p hexnav-physics --example flights                 # train seeds 0-19, the high gait
//! cargo run --release -p hexnav-physics --example flights -- 0 20 1       # first seed, count, gait
//! ```
//! Prints one line per flight (how the walk ended, the risers drawn) and
//! the count reached.

use hexnav_msgs::hexnav_msgs::GaitCommand;
use hexnav_physics::gait::GaitParams;
use hexnav_physics::hexapod::Hexapod;
use hexnav_physics::robot::RobotSpec;
use hexnav_physics::scenes::{Family, Scene};

/// The paper's gaits: step length, step height, rise [m].
const GAITS: [(f32, f32, f32); 3] = [(0.1, 0.3, 0.3), (0.2, 0.2, 0.2), (0.3, 0.1, 0.1)];

/// Within this of the goal counts as reached [m] (the Navigator's default
/// goal tolerance, and a margin for a walk that ends a step short).
const REACHED_M: f64 = 0.5;

fn arg(i: usize, default: u64) -> Result<u64, String> {
    match std::env::args().nth(i) {
        None => Ok(default),
        Some(s) => s
            .parse()
            .map_err(|_| format!("argument {i}: `{s}` is not a whole number")),
    }
}

/// Walks `scene` straight at its goal with `gait` until the walk ends, the
/// body falls or the scene's time limit passes; prints the outcome.
fn walk(scene: &Scene, gait: usize) -> Result<bool, String> {
    let (l, h, r) = GAITS[gait];
    let bearing = (scene.goal[1] - scene.start[1]).atan2(scene.goal[0] - scene.start[0]);
    let cycles = (scene.straight_distance() / f64::from(l)).ceil() as u32;
    let command = GaitCommand {
        direction: 0,
        gait: gait as u8,
        direction_in_body_rad: (bearing - scene.start[2]) as f32,
        step_length_m: l,
        step_height_m: h,
        rise_m: r,
        cycles,
        distance_m: l * cycles as f32,
    };
    let mut robot = Hexapod::new(
        &scene.ground,
        RobotSpec::default(),
        GaitParams::default(),
        scene.start,
    )
    .map_err(|e| format!("{}: {e}", scene.name))?;
    robot.set_plan(&[command]);
    let t0 = robot.state().time_s;
    while !robot.idle() && robot.state().time_s < t0 + scene.time_limit_s && robot.fall().is_none()
    {
        robot.step();
    }
    let s = robot.state();
    let left = (scene.goal[0] - s.position[0]).hypot(scene.goal[1] - s.position[1]);
    let reached = robot.fall().is_none() && left <= REACHED_M;
    let how = match robot.fall() {
        Some(f) => format!("fell ({f:?})"),
        None if reached => "reached".to_string(),
        None => "stopped short".to_string(),
    };
    let risers = scene
        .description
        .split("; ")
        .filter(|p| p.starts_with("risers"))
        .collect::<Vec<_>>()
        .join("; ");
    println!(
        "{:>10}  {how:<14} {:6.1} s  {left:5.2} of {:5.2} m left  {risers}",
        scene.name,
        s.time_s - t0,
        scene.straight_distance()
    );
    Ok(reached)
}

fn main() -> Result<(), String> {
    let (first, count, gait) = (arg(1, 0)?, arg(2, 20)?, arg(3, 0)?);
    let gait = usize::try_from(gait)
        .ok()
        .filter(|&g| g < GAITS.len())
        .ok_or_else(|| format!("gait {gait}: there are gaits 0, 1 and 2"))?;
    let mut reached = 0;
    for seed in first..first.saturating_add(count) {
        let scene = Scene::generate(Family::Stairs, seed).map_err(|e| e.to_string())?;
        reached += usize::from(walk(&scene, gait)?);
    }
    println!(
        "gait {gait} walked straight: {reached} of {count} flights reached (seeds {first}..{})",
        first.saturating_add(count)
    );
    Ok(())
}
