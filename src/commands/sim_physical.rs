//! `hexnav sim --family F --seed S`: one run in the physics world,
//! recorded (with `/joint_states` and the legs' `/tf`, so RViz and
//! Foxglove draw the robot from `ros/hexnav_description`), and drawn.

use std::time::Instant;

use anyhow::Context;

use hexnav::sim::closed_loop::Stamped;
use hexnav::sim::physical::{
    describe_robot, PhysicalOutcome, PhysicalParams, PhysicalSim, PhysicalSummary,
};
use hexnav::sim::record::Recorder;
use hexnav::sim::suite::RunRecord;

use super::replay::{load_hexapod_model, load_params};
use super::sim::SimArgs;
use super::{emit, CliError};

/// Runs one physics world.
pub fn run(args: &SimArgs, quiet: bool) -> anyhow::Result<()> {
    if args.goal.is_some() || args.map.is_some() {
        return Err(
            CliError::Usage("--goal and --map are the block world's (--world)".into()).into(),
        );
    }
    if args.live {
        check_live_args(args)?;
    }
    let wall = Instant::now();
    let family = args.family.clone().unwrap_or_default();
    let mut scene = super::bench_nav::scene(&family, args.seed, args.real_terrain.as_deref())?;
    if let Some(limit) = args.time_limit {
        if !(limit.is_finite() && limit > 0.0) {
            return Err(CliError::Usage(format!("--time-limit {limit}: must be > 0")).into());
        }
        scene.time_limit_s = limit;
    }
    let mut nav = load_params(args.params.as_deref(), &args.overrides)?;
    let topics = nav.topics.in_root_namespace();
    let params = physical_params(args);
    describe_robot(&mut nav, &params);
    let base_height_m = nav.planner.base_height_m;
    let limit = scene.time_limit_s;
    let mut sim = build(args, scene.clone(), params, nav)?;
    let (out, mut writer) = super::sim::output_bag(args, &family)?;
    let options = super::sim::record_options(args, &topics, true);
    let recorder = Recorder::new(&mut writer, &topics, &options)?;
    let bar = super::progress_bar((limit * 10.0) as u64, quiet, "sim");
    let mut failed = None;
    let sink = |sim: &PhysicalSim, messages: Vec<Stamped>| {
        bar.set_position((sim.time_s() * 10.0) as u64);
        for m in &messages {
            if failed.is_some() {
                continue;
            }
            if let Err(e) = recorder.write(&mut writer, m) {
                failed = Some(e);
            }
        }
    };
    let mut summary = if args.live {
        live(args, &mut sim, &topics, base_height_m, sink)?
    } else {
        sim.run(sink)
    };
    bar.finish_and_clear();
    super::sim::finish_bag(writer, failed, &out)?;
    summary.wall_s = wall.elapsed().as_secs_f64();
    let png = args
        .png
        .clone()
        .unwrap_or_else(|| super::sim::picture_beside(&out));
    if png.as_os_str() != "none" {
        let record = RunRecord::new(summary.clone(), None, sim.trajectory(), sim.last_path());
        super::bench_nav::grid::picture(&record, &scene)?
            .save(&png)
            .with_context(|| format!("writing {}", png.display()))?;
    }
    if args.json {
        let mut v = serde_json::to_value(&summary)?;
        v["out"] = serde_json::json!(out.display().to_string());
        // Live, the node planned: its counts are in its own summary.
        v["live"] = serde_json::json!(args.live);
        emit(&serde_json::to_string(&v)?)?;
    } else {
        print_summary(&summary, &out, args.live)?;
    }
    exit(&summary)
}

/// Without the `node` feature there is no DDS to be a robot on.
#[cfg(not(feature = "node"))]
fn live(
    _args: &SimArgs,
    _sim: &mut PhysicalSim,
    _topics: &hexnav::nav::params::Topics,
    _base_height_m: f64,
    _sink: impl FnMut(&PhysicalSim, Vec<Stamped>),
) -> anyhow::Result<PhysicalSummary> {
    Err(CliError::Usage("--live needs a hexnav built with the `node` feature".into()).into())
}

/// Runs the simulator as a robot over DDS until it ends or Ctrl-C. The
/// node must know how high this robot's base stands (`base_height_m`).
#[cfg(feature = "node")]
fn live(
    args: &SimArgs,
    sim: &mut PhysicalSim,
    topics: &hexnav::nav::params::Topics,
    base_height_m: f64,
    sink: impl FnMut(&PhysicalSim, Vec<Stamped>),
) -> anyhow::Result<PhysicalSummary> {
    let domain = hexnav::ros::dds::Domain::from_env(args.localhost_only)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let runtime = hexnav::ros::dds::runtime()?;
    let summary = runtime.block_on(async {
        let mut node =
            hexnav::ros::dds::node(domain, "/", "hexnav_sim", ros2_client::NodeOptions::new())?;
        let spinning = hexnav::ros::dds::Spinning::start(&mut node)?;
        tracing::info!(
            "simulated robot on domain {}: waiting for a node on {}",
            domain.id,
            topics.points
        );
        tracing::warn!(
            "this robot's base stands {base_height_m:.2} m over the ground: run the node \
             with `--ros-args -p planner.base_height_m:={base_height_m:.2}`"
        );
        let result = hexnav::live_sim::run(
            sim,
            &mut node,
            topics,
            args.rate,
            std::time::Duration::from_secs_f64(args.wait),
            sink,
            async {
                let why = super::run::stop_signal().await;
                tracing::info!("{why}: the simulated robot stops");
            },
        )
        .await;
        spinning.stop(&node).await;
        drop(node);
        result
    })?;
    runtime.shutdown_timeout(std::time::Duration::from_secs(2));
    Ok(summary)
}

/// The run: with the bundled (or configured) module inside, or for a node
/// over DDS (`--live`).
fn build(
    args: &SimArgs,
    scene: hexnav::physics::scenes::Scene,
    params: PhysicalParams,
    nav: hexnav::nav::params::Params,
) -> anyhow::Result<PhysicalSim> {
    let built = if args.live {
        PhysicalSim::new_external(scene, params, nav, args.seed)
    } else {
        let model = load_hexapod_model(&nav)?.1;
        PhysicalSim::new(scene, params, nav, model, args.seed)
    };
    match built {
        Ok(sim) => Ok(sim),
        // The weights error itself, so that its kind decides the exit code.
        Err(hexnav::sim::SimError::Capability(e)) => Err(e.into()),
        Err(e) => Err(CliError::Usage(e.to_string()).into()),
    }
}

/// `--rate` and `--wait`, checked before anything is written.
fn check_live_args(args: &SimArgs) -> anyhow::Result<()> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(CliError::Usage(format!("--rate must be > 0, not {}", args.rate)).into());
    }
    if !(args.wait.is_finite() && args.wait >= 0.0) {
        return Err(CliError::Usage(format!("--wait must be >= 0, not {}", args.wait)).into());
    }
    #[cfg(feature = "node")]
    hexnav::ros::dds::Domain::from_env(args.localhost_only)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    Ok(())
}

/// The physics world's parameters from the command line.
fn physical_params(args: &SimArgs) -> PhysicalParams {
    // One run: the Navigator and the lidar on a thread of their own (the
    // same run as on one thread, in about half the time on two cores).
    let mut params = PhysicalParams {
        planning_thread: true,
        ..PhysicalParams::default()
    };
    super::sim::lidar_args(args, &mut params.lidar);
    params
}

/// The run's end as an exit: ok when the goal was reached.
fn exit(summary: &PhysicalSummary) -> anyhow::Result<()> {
    match summary.outcome {
        Some(PhysicalOutcome::Reached) => Ok(()),
        other => Err(CliError::OffMap(format!(
            "goal not reached ({})",
            other.map_or("running", PhysicalOutcome::name)
        ))
        .into()),
    }
}

fn print_summary(s: &PhysicalSummary, out: &std::path::Path, live: bool) -> anyhow::Result<()> {
    let outcome = s.outcome.map_or("running", PhysicalOutcome::name);
    emit(&format!(
        "world      {} (seed {}), physics",
        s.scene, s.seed
    ))?;
    emit(&format!(
        "goal       {outcome}, {:.2} m from it at the end ({:.1} m start to goal)",
        s.distance_to_goal_m, s.straight_line_m
    ))?;
    emit(&format!(
        "time       {:.1} s simulated in {:.1} s ({:.1}x real time: physics {:.1} s, lidar {:.1} s, Navigator {:.1} s)",
        s.sim_time_s,
        s.wall_s,
        if s.wall_s > 0.0 { s.sim_time_s / s.wall_s } else { 0.0 },
        s.time_physics_s,
        s.time_lidar_s,
        s.time_navigator_s
    ))?;
    emit(&format!(
        "walked     {:.2} m, {} half cycles, {:.1} s waiting for feet; body touched the ground {} times; max tilt {:.0} deg",
        s.walked_m,
        s.gait.half_cycles,
        s.gait.waiting_s,
        s.contacts.body_collisions,
        s.contacts.max_tilt_rad.to_degrees()
    ))?;
    if !live {
        emit(&format!(
            "planning   {} plans, {} stalls, {} clouds; {}",
            s.replans, s.stalls, s.clouds, s.final_reason
        ))?;
    } else {
        emit(&format!(
            "planning   by the node over DDS (see its own summary); {}",
            s.final_reason
        ))?;
    }
    emit(&format!("recorded   {}", out.display()))?;
    Ok(())
}
