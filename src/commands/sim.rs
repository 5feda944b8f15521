//! `hexnav sim`: run a world in closed loop and record it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use hexnav::bag::{BagWriter, WriteOptions};
use hexnav::nav::params::Topics;
use hexnav::render::{render_run, RunPicture};
use hexnav::sim::closed_loop::{Outcome, Sim, SimParams, SimSummary};
use hexnav::sim::lidar::RaycastMethod;
use hexnav::sim::record::{RecordOptions, Recorder};
use hexnav::sim::world::{World, WORLD_NAMES};
use hexnav::sim::SimError;

use super::replay::{load_hexapod_model, load_params_over};
use super::{emit, CliError};

/// The real outdoor lidar map `real_map` is built from (relative to the
/// working directory: beside a checkout run from its root; else `--map`).
const REAL_MAP_PCD: &str = "../shared/data/hdl_localization_map2.pcd";

/// Run a world in closed loop: lidar, odometry, the Navigator and a hexapod.
///
/// Two tiers. `--family F` is the physics world: continuous terrain laid
/// out by --seed, its grid lined up with nothing the planner uses, walked
/// by a rapier hexapod under a triangle-gait controller, so what the robot
/// can climb comes from its legs meeting the ground; the lidar is cast from
/// the moving body and odometry drifts. `--world W` is the fast tier:
/// 0.2 m blocks on the planner's grid, the core's climb rule as the robot's
/// capability, a tripod cycle a tick.
///
/// Everything is recorded to a rosbag2 bag: /points, /odom, /tf, /tf_static,
/// /goal_pose, hexnav's /hexnav/* outputs, the true pose on
/// /sim/ground_truth and (physics) /joint_states and /sim/foot_contacts,
/// so RViz and Foxglove draw the robot from ros/hexnav_description. Replay
/// it with `hexnav replay`. Also writes a PNG of the true trajectory over
/// the terrain with the last plan. With `--live` the physics world is the
/// robot for a `hexnav run` over DDS instead.
///
/// Exit status: 0 goal reached, 1 error, 2 bad command line, 3 bad map file,
/// 4 not reached (time limit, no path, fell, or reached the wrong place).
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("which").required(true).args(["world", "family"])))]
pub struct SimArgs {
    /// A block world (the fast tier: 0.2 m blocks on the planner's grid,
    /// the core's climb rule as the robot's capability).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(WORLD_NAMES))]
    pub world: Option<String>,
    /// A physics world instead: a family of continuous terrain (stairs,
    /// uneven, u_turn, narrow, left_turn, hills, slopes, rubble, steps,
    /// ditches, walls, mixed; hdl_map, grid_map_terrain,
    /// grid_map_heightmap_generated with --real-terrain), laid out by
    /// --seed, walked by the rapier hexapod. Records /joint_states too.
    #[arg(long)]
    pub family: Option<String>,
    /// With --family: the folder of the real-terrain files.
    #[arg(long)]
    pub real_terrain: Option<PathBuf>,
    /// Seed of the noise (lidar, odometry, execution) and of `random`'s terrain.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output bag folder [default: sim_<world>_<seed>, replaced if it is a
    /// previous run's].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The trajectory picture [default: <out>.png]; `--png none` for none.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Replace the output if it exists.
    #[arg(long)]
    pub force: bool,
    /// The lidar map for real_map (.pcd).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Goal `x,y` in the world frame [m] instead of the world's own.
    #[arg(long, value_parser = super::replay::parse_xy, allow_hyphen_values = true)]
    pub goal: Option<(f64, f64)>,
    /// Time limit [s] instead of the world's own.
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Navigator parameter file (ROS 2 format, see params/hexnav.yaml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Override one Navigator parameter: `-p planner.replan_period_s:=0.5`.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub overrides: Vec<String>,
    /// Ray caster: dda (exact, fast) or parry (the reference, slower).
    #[arg(long, value_enum, default_value = "dda")]
    pub raycast: RaycastName,
    /// Lidar azimuth step [deg] (default 0.2: 1800 steps a revolution).
    #[arg(long)]
    pub lidar_azimuth_step_deg: Option<f64>,
    /// Lidar revolutions per second [Hz] (default 10).
    #[arg(long)]
    pub lidar_rate_hz: Option<f64>,
    /// Lidar maximum range [m] (default 30).
    #[arg(long)]
    pub lidar_max_range_m: Option<f64>,
    /// Leave the clouds out of the bag (smaller; replay then has nothing to map).
    #[arg(long)]
    pub no_clouds: bool,
    /// Leave these topics out of the bag, as `ros2 bag record
    /// --exclude-topics` does (e.g. `/hexnav/height_map`: replay makes the
    /// Navigator's outputs again from the inputs).
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    pub exclude_topics: Vec<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// With --family: be the robot for a `hexnav run` over DDS instead of
    /// running a Navigator inside: publish the lidar, odometry, TF (the
    /// legs' too), /joint_states, /sim/foot_contacts, the goal, /clock and
    /// /sim/ground_truth in real time and walk the gait plans it publishes
    /// (ROS_DOMAIN_ID and ROS_LOCALHOST_ONLY as the node reads them).
    #[arg(long)]
    pub live: bool,
    /// With --live: DDS on 127.0.0.1 only.
    #[arg(long)]
    pub localhost_only: bool,
    /// With --live: real-time factor (2 = twice as fast as real time).
    #[arg(long, default_value_t = 1.0, value_parser = super::rate)]
    pub rate: f64,
    /// With --live: seconds to wait for the node to subscribe.
    #[arg(long, default_value_t = 60.0, value_parser = super::seconds)]
    pub wait: f64,
}

/// `--raycast` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RaycastName {
    /// The exact 2-D DDA march (spinning fast path).
    Dda,
    /// parry3d against the terrain mesh.
    Parry,
}

/// Builds the world from the command line.
fn world(args: &SimArgs) -> anyhow::Result<World> {
    let name = args.world.clone().unwrap_or_default();
    let map = if name == "real_map" {
        let path = args
            .map
            .clone()
            .unwrap_or_else(|| PathBuf::from(REAL_MAP_PCD));
        Some((super::read_file(&path)?, path))
    } else {
        None
    };
    let mut world = match World::named(&name, args.seed, map.as_ref().map(|m| &m.0[..])) {
        Ok(w) => w,
        Err(e @ (SimError::Map(_) | SimError::MapPoints(_) | SimError::EmptyMap(_))) => {
            let path = map.map(|m| m.1.display().to_string()).unwrap_or_default();
            return Err(CliError::Input(format!("{path}: {e}")).into());
        }
        Err(e) => return Err(CliError::Usage(e.to_string()).into()),
    };
    if let Some(goal) = args.goal {
        world.goal = goal;
        world.time_limit_s = world.default_time_limit();
    }
    if let Some(limit) = args.time_limit {
        if !(limit.is_finite() && limit > 0.0) {
            return Err(CliError::Usage(format!("--time-limit {limit}: must be > 0")).into());
        }
        world.time_limit_s = limit;
    }
    if let Err(e) = world.validate() {
        return Err(CliError::OffMap(e.to_string()).into());
    }
    Ok(world)
}

/// Runs `hexnav sim`.
pub fn run(args: SimArgs, quiet: bool) -> anyhow::Result<()> {
    if args.family.is_some() {
        return super::sim_physical::run(&args, quiet);
    }
    if args.live {
        return Err(CliError::Usage(
            "--live is the physics world's (--family F): the block world runs its Navigator in-process"
                .into(),
        )
        .into());
    }
    let wall = Instant::now();
    let world = world(&args)?;
    // The block world's robot describes itself first: a file or `-p`
    // still wins.
    let robot = block_robot_yaml();
    let params = load_params_over(Some(&robot), args.params.as_deref(), &args.overrides)?;
    let topics = params.topics.in_root_namespace();
    let limit = world.time_limit_s;
    let name = world.name.clone();
    let mut sim = build(&args, world, params)?;

    let (out, mut writer) = output_bag(&args, &name)?;
    let recorder = Recorder::new(&mut writer, &topics, &record_options(&args, &topics, false))?;
    let bar = super::progress_bar((limit * 10.0) as u64, quiet, "sim");
    let mut failed = None;
    let sink = |sim: &Sim, messages: Vec<hexnav::sim::closed_loop::Stamped>| {
        bar.set_position((sim.time_s() * 10.0) as u64);
        if failed.is_some() {
            return;
        }
        for m in &messages {
            if let Err(e) = recorder.write(&mut writer, m) {
                failed = Some(e);
                return;
            }
        }
    };
    let summary = sim.run(sink);
    bar.finish_and_clear();
    finish_bag(writer, failed, &out)?;
    let png = args.png.clone().unwrap_or_else(|| picture_beside(&out));
    if png.as_os_str() != "none" {
        write_picture(&sim, &summary, &png)?;
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if args.json {
        let mut v = serde_json::to_value(&summary)?;
        v["wall_s"] = serde_json::json!(wall_s);
        v["out"] = serde_json::json!(out.display().to_string());
        emit(&serde_json::to_string(&v)?)?;
    } else {
        print_summary(&summary, wall_s, &out)?;
    }
    outcome(&summary)
}

/// The simulator for `world`, with the bundled (or configured) module.
fn build(args: &SimArgs, world: World, params: hexnav::nav::params::Params) -> anyhow::Result<Sim> {
    if (params.grid.resolution_m - world.terrain.resolution()).abs() > 1e-9 {
        return Err(CliError::Usage(format!(
            "grid.resolution_m must be the worlds' {} m",
            world.terrain.resolution()
        ))
        .into());
    }
    let sim_params = sim_params(args);
    let model = load_hexapod_model(&params)?.1;
    match Sim::new(world, sim_params, params, model, args.seed) {
        Ok(sim) => Ok(sim),
        // The weights error itself, so that its kind decides the exit code.
        Err(SimError::Capability(e)) => Err(e.into()),
        Err(e) => Err(CliError::Usage(e.to_string()).into()),
    }
}

/// The simulation's parameters from the command line.
fn sim_params(args: &SimArgs) -> SimParams {
    let mut sim_params = SimParams {
        raycast: match args.raycast {
            RaycastName::Dda => RaycastMethod::Dda,
            RaycastName::Parry => RaycastMethod::Parry,
        },
        ..SimParams::default()
    };
    lidar_args(args, &mut sim_params.lidar);
    sim_params
}

/// What the run's bag records: `--exclude-topics`, `--no-clouds`, and the
/// robot's joints and feet when it has them.
pub fn record_options(args: &SimArgs, topics: &Topics, joints: bool) -> RecordOptions {
    let mut exclude = args.exclude_topics.clone();
    if args.no_clouds {
        exclude.push(topics.points.clone());
    }
    RecordOptions { joints, exclude }
}

/// The run's bag: `--out`, or `sim_<name>_<seed>` (a previous run's is
/// replaced).
pub fn output_bag(args: &SimArgs, name: &str) -> anyhow::Result<(PathBuf, BagWriter)> {
    let is_default = args.out.is_none();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("sim_{name}_{}", args.seed)));
    super::replay::clear_out(&out, args.force, is_default)?;
    let writer = BagWriter::create(&out, &WriteOptions::default())
        .with_context(|| format!("creating {}", out.display()))?;
    Ok((out, writer))
}

/// Closes a run's bag, or says why a message of it could not be written.
pub fn finish_bag(
    writer: BagWriter,
    failed: Option<hexnav::bag::BagError>,
    out: &Path,
) -> anyhow::Result<()> {
    if let Some(e) = failed {
        return Err(anyhow::Error::new(e).context(format!("writing {}", out.display())));
    }
    writer
        .finish()
        .with_context(|| format!("finishing {}", out.display()))?;
    Ok(())
}

/// The lidar flags (`--lidar-azimuth-step-deg`, `--lidar-rate-hz`,
/// `--lidar-max-range-m`) over `lidar`.
pub fn lidar_args(args: &SimArgs, lidar: &mut hexnav::sim::lidar::LidarModel) {
    if let Some(v) = args.lidar_azimuth_step_deg {
        lidar.azimuth_step_deg = v;
    }
    if let Some(v) = args.lidar_rate_hz {
        lidar.rate_hz = v;
    }
    if let Some(v) = args.lidar_max_range_m {
        lidar.max_range_m = v;
    }
}

/// The run's end as an exit: ok when the goal was reached.
fn outcome(summary: &SimSummary) -> anyhow::Result<()> {
    match summary.outcome {
        Some(Outcome::Reached) => Ok(()),
        _ => Err(CliError::OffMap(format!(
            "goal not reached ({})",
            match summary.outcome {
                Some(Outcome::NoPath) => format!("no path: {}", summary.final_reason),
                _ => format!("time limit of {:.0} s", summary.time_limit_s),
            }
        ))
        .into()),
    }
}

/// The run from above (the terrain, the last plan, the true trajectory,
/// start and goal) as a PNG, titled with the world and how it ended.
fn write_picture(sim: &Sim, summary: &SimSummary, png: &Path) -> anyhow::Result<()> {
    let ending = match summary.outcome {
        Some(Outcome::Reached) => format!("goal reached in {:.1} s", summary.sim_time_s),
        Some(Outcome::NoPath) => format!("no path after {:.1} s", summary.sim_time_s),
        _ => format!(
            "goal not reached in {:.0} s, {:.1} m short",
            summary.sim_time_s, summary.distance_to_goal_m
        ),
    };
    let title = format!("{} (seed {}): {ending}", summary.world, summary.seed);
    let terrain = &sim.world().terrain;
    let picture = RunPicture {
        title: &title,
        heights: terrain.heights(),
        resolution_m: terrain.resolution(),
        origin: terrain.origin(),
        trajectory: sim.trajectory(),
        plan: sim.last_path(),
        goal: sim.world().goal,
    };
    render_run(&picture)?
        .save(png)
        .with_context(|| format!("writing {}", png.display()))
}

fn print_summary(s: &SimSummary, wall_s: f64, out: &std::path::Path) -> anyhow::Result<()> {
    let outcome = match s.outcome {
        Some(Outcome::Reached) => "reached".to_string(),
        Some(Outcome::NoPath) => format!("not reached: no path ({})", s.final_reason),
        Some(Outcome::TimeLimit) | None => {
            format!("not reached: time limit ({:.0} s)", s.time_limit_s)
        }
    };
    emit(&format!("world      {} (seed {})", s.world, s.seed))?;
    emit(&format!(
        "goal       {outcome}, {:.2} m from it at the end",
        s.distance_to_goal_m
    ))?;
    emit(&format!(
        "time       {:.1} s simulated in {:.1} s ({:.0}x real time)",
        s.sim_time_s,
        wall_s,
        if wall_s > 0.0 {
            s.sim_time_s / wall_s
        } else {
            0.0
        }
    ))?;
    let best = s
        .optimal_cycles
        .map_or("-".to_string(), |c| format!("{c:.0}"));
    emit(&format!(
        "walked     {:.2} m in {} tripod cycles (best path: {best}), {} stalled ({} slipped)",
        s.robot.distance_m, s.robot.cycles, s.robot.stalls, s.robot.slips
    ))?;
    emit(&format!(
        "planning   {} plans, {} path updates, {} clouds",
        s.replans, s.follows, s.clouds
    ))?;
    emit(&format!("recorded   {}", out.display()))?;
    Ok(())
}

/// [`hexnav::sim::closed_loop::BLOCK_ROBOT`] as a parameter file's text.
fn block_robot_yaml() -> String {
    let r = &hexnav::sim::closed_loop::BLOCK_ROBOT;
    format!(
        "hexnav:\n  ros__parameters:\n    planner:\n      inflation_m: {:?}\n      \
         cell_hysteresis_m: {:?}\n      inflate_drops: {}\n    gaits:\n      foot_reach_m: {:?}\n",
        r.inflation_m, r.cell_hysteresis_m, r.inflate_drops, r.foot_reach_m
    )
}

/// `<out>.png` beside the bag folder `out` (a dot in its name is kept:
/// `runs/stairs-0.45` gives `runs/stairs-0.45.png`; a bare bag `run.mcap`
/// gives `run.png`).
pub(super) fn picture_beside(out: &Path) -> PathBuf {
    let file = out
        .file_name()
        .map_or_else(|| "sim".into(), |n| n.to_owned());
    let mut name = if Path::new(&file).extension().is_some_and(|e| e == "mcap") {
        Path::new(&file).with_extension("").into_os_string()
    } else {
        file
    };
    name.push(".png");
    match out.parent() {
        Some(dir) => dir.join(name),
        None => PathBuf::from(name),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_picture_is_named_after_the_whole_folder_name() {
        let png = super::picture_beside(std::path::Path::new("runs/stairs-0.45"));
        assert_eq!(png, std::path::Path::new("runs/stairs-0.45.png"));
        let png = super::picture_beside(std::path::Path::new("sim_stairs_0"));
        assert_eq!(png, std::path::Path::new("sim_stairs_0.png"));
        let png = super::picture_beside(std::path::Path::new("runs/stairs/"));
        assert_eq!(png, std::path::Path::new("runs/stairs.png"));
        let png = super::picture_beside(std::path::Path::new("runs/run.mcap"));
        assert_eq!(png, std::path::Path::new("runs/run.png"));
    }

    #[test]
    fn the_block_robot_describes_itself_under_the_file_and_overrides() {
        let robot = super::block_robot_yaml();
        let p = super::load_params_over(Some(&robot), None, &[]).unwrap();
        let mut want = hexnav::nav::params::Params::default();
        hexnav::sim::closed_loop::describe_block_robot(&mut want);
        assert_eq!(p, want);
        // An underlay's value is taken when nothing else sets it.
        let other = "hexnav:\n  ros__parameters:\n    planner:\n      inflation_m: 0.33\n";
        let q = super::load_params_over(Some(other), None, &[]).unwrap();
        assert_eq!(q.planner.inflation_m, 0.33);
        let o = ["planner.inflation_m:=0.5".to_string()];
        let p = super::load_params_over(Some(&robot), None, &o).unwrap();
        assert_eq!(p.planner.inflation_m, 0.5);
        // A file for another node is refused, underlay or not.
        let dir = std::env::temp_dir().join(format!("hexnav-underlay-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("other.yaml");
        std::fs::write(&file, "other_node:\n  ros__parameters: {}\n").unwrap();
        assert!(super::load_params_over(Some(&robot), Some(&file), &[]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
