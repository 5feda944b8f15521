//! `hexnav explore`: exploration walks in the physics world, recorded as
//! bags that `hexnav train --from-bags` cuts into transitions.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use hexnav::bag::{BagWriter, WriteOptions};
use hexnav::sim::explore::{ExploreParams, ExploreStats, Explorer};
use hexnav::sim::physical::{describe_robot, PhysicalOutcome, PhysicalParams, PhysicalSim};
use hexnav::sim::record::{RecordOptions, Recorder};

use super::bench_nav::{
    check_real_files, in_parallel, plan_jobs, scene, successes, Job, WorldArgs,
};
use super::replay::{load_hexapod_model, load_params};
use super::{emit, CliError};

/// Walk the physics robot on purpose near its limits, and record it.
///
/// Each walk is one world of a family and seed, drawn as `hexnav
/// bench-nav` draws them (train on walks of the train split; walks of
/// held-out worlds only score what was learned). The Navigator maps the
/// lidar but plans nothing; one cell at a time the explorer picks an
/// action (a gait and a direction: toward the scene's goal, near a gait's
/// limit on the perceived map, or at random) and hands it to the robot.
/// The bag of a walk holds what the robot perceived and did:
/// `/hexnav/height_map` (the map the Navigator would have planned on) and
/// `/hexnav/gait_plan` (the one-cell plan) at each step, `/odom`, `/tf`,
/// `/joint_states`, `/sim/foot_contacts` and the true pose. A walk ends at
/// `--duration` or when the robot falls.
///
/// Writes into --out: one bag folder per walk (`<family>_<seed>`) and
/// walks.json (what each walk did). Then:
/// `hexnav train --env hexapod --from-bags OUT/*_* --cycle-s 1.1` (the
/// physics robot's slowest tripod cycle, so a high step is not taken for a
/// stall).
#[derive(Debug, Args)]
pub struct ExploreArgs {
    /// The worlds.
    #[command(flatten)]
    pub worlds: WorldArgs,
    /// A walk's length [s of simulated time].
    #[arg(long, default_value_t = 120.0)]
    pub duration: f64,
    /// Share of steps toward the scene's goal.
    #[arg(long, default_value_t = 0.4)]
    pub toward_goal: f64,
    /// Share of the other steps near a gait's limit (when one is).
    #[arg(long, default_value_t = 0.8)]
    pub near_limit: f64,
    /// Keep the lidar clouds in the bags (ten times larger; lets `hexnav
    /// replay` map the walk again with other parameters).
    #[arg(long)]
    pub with_clouds: bool,
    /// Output folder (created; walks in it replaced).
    #[arg(long, default_value = "explore")]
    pub out: PathBuf,
    /// Navigator parameter file (ROS 2 format, see params/hexnav.yaml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Override one Navigator parameter: `-p grid.min_points:=2`.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub overrides: Vec<String>,
}

/// One walk, as walks.json lists it.
#[derive(Debug, Clone, Serialize)]
struct Walk {
    family: String,
    seed: u64,
    bag: String,
    sim_time_s: f64,
    /// "fell" or "time_limit".
    ended: String,
    walked_m: f64,
    explorer: ExploreStats,
}

/// Runs the command.
pub fn run(args: ExploreArgs, quiet: bool) -> anyhow::Result<()> {
    for (name, v) in [
        ("--toward-goal", args.toward_goal),
        ("--near-limit", args.near_limit),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return Err(CliError::Usage(format!("{name} {v}: must be in 0..1")).into());
        }
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(CliError::Usage(format!("--duration {}: must be > 0", args.duration)).into());
    }
    let jobs = plan_jobs(&args.worlds)?;
    check_real_files(&jobs, args.worlds.real_terrain.as_deref())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut nav = load_params(args.params.as_deref(), &args.overrides)?;
    let params = PhysicalParams::default();
    describe_robot(&mut nav, &params);
    let model = load_hexapod_model(&nav)?.1;
    let explore = ExploreParams {
        toward_goal: args.toward_goal,
        near_limit: args.near_limit,
        ..ExploreParams::default()
    };
    let done = in_parallel(&jobs, args.worlds.threads(), quiet, "walks", |job| {
        walk(job, &args, &params, &nav, &model, &explore)
    });
    let (mut walks, failed) = successes(done);
    walks.sort_by(|a, b| (&a.family, a.seed).cmp(&(&b.family, b.seed)));
    let path = args.out.join("walks.json");
    std::fs::write(&path, serde_json::to_string_pretty(&walks)?)
        .with_context(|| format!("writing {}", path.display()))?;
    if !quiet {
        emit(&table(&walks))?;
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} walks could not run (above)", jobs.len());
    }
    Ok(())
}

/// One walk into its bag.
fn walk(
    job: &Job,
    args: &ExploreArgs,
    params: &PhysicalParams,
    nav: &hexnav::nav::params::Params,
    model: &hexnav::core::capability::CapabilityModel,
    explore: &ExploreParams,
) -> anyhow::Result<Walk> {
    let mut scene = scene(&job.family, job.seed, args.worlds.real_terrain.as_deref())?;
    scene.time_limit_s = args.duration;
    let mut sim = PhysicalSim::new(scene, params.clone(), nav.clone(), model.clone(), job.seed)
        .map_err(|e| CliError::Usage(e.to_string()))?
        .without_goal();
    let mut explorer = Explorer::new(&sim, nav, explore.clone(), job.seed)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let name = format!("{}_{}", job.family, job.seed);
    let out = args.out.join(&name);
    if out.exists() {
        std::fs::remove_dir_all(&out).with_context(|| format!("replacing {}", out.display()))?;
    }
    let mut writer = BagWriter::create(&out, &WriteOptions::default())
        .with_context(|| format!("creating {}", out.display()))?;
    let topics = nav.topics.in_root_namespace();
    let options = RecordOptions {
        joints: true,
        exclude: if args.with_clouds {
            Vec::new()
        } else {
            vec![topics.points.clone()]
        },
    };
    let recorder = Recorder::new(&mut writer, &topics, &options)?;
    while sim.outcome().is_none() {
        for m in explorer.step(&mut sim) {
            recorder
                .write(&mut writer, &m)
                .with_context(|| format!("writing {}", out.display()))?;
        }
    }
    for m in sim.finish() {
        recorder.write(&mut writer, &m)?;
    }
    super::sim::finish_bag(writer, None, &out)?;
    let summary = sim.summary();
    Ok(Walk {
        family: job.family.clone(),
        seed: job.seed,
        bag: name,
        sim_time_s: summary.sim_time_s,
        ended: summary
            .outcome
            .map_or("running", PhysicalOutcome::name)
            .to_string(),
        walked_m: summary.walked_m,
        explorer: explorer.stats(),
    })
}

/// The walks per family, as markdown.
fn table(walks: &[Walk]) -> String {
    let mut out = String::from(
        "| family | walks | steps | near a limit | timed out | fell | walked [m] | time [s] |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let mut families: Vec<&str> = walks.iter().map(|w| w.family.as_str()).collect();
    families.dedup();
    for f in families {
        let ws: Vec<&Walk> = walks.iter().filter(|w| w.family == f).collect();
        let sum = |g: &dyn Fn(&Walk) -> f64| ws.iter().map(|w| g(w)).sum::<f64>();
        out.push_str(&format!(
            "| {f} | {} | {:.0} | {:.0} | {:.0} | {} | {:.1} | {:.0} |\n",
            ws.len(),
            sum(&|w| w.explorer.steps as f64),
            sum(&|w| w.explorer.near_limit as f64),
            sum(&|w| w.explorer.timed_out as f64),
            ws.iter().filter(|w| w.ended == "fell").count(),
            sum(&|w| w.walked_m),
            sum(&|w| w.sim_time_s),
        ));
    }
    out
}
