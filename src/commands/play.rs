//! `hexnav play`: a bag's messages over DDS, like `ros2 bag play`.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::Args;

use hexnav::ros::dds::{self, Domain};
use hexnav::ros::peer::{play, PlayOptions};

use super::{emit, CliError};

/// Publish a recorded bag's messages over DDS in real time, like `ros2 bag play`.
///
/// Each topic is published with the QoS it was recorded with (from the
/// bag's offered_qos_profiles; clouds best effort, /tf_static latched when
/// the bag does not say), in log-time order, paced by the log times.
/// Types hexnav has no wire struct for are counted and skipped. Feed a
/// `hexnav run` with it: `hexnav play bags/wall_step --clock` in one
/// terminal, `hexnav run --ros-args -p use_sim_time:=true` in another (on
/// wall time the recording's stamps are too old to plan on). ROS_DOMAIN_ID
/// and ROS_LOCALHOST_ONLY are read as the node reads them.
#[derive(Debug, Args)]
pub struct PlayArgs {
    /// The recording: a bag folder (metadata.yaml + .mcap) or a bare .mcap file.
    pub bag: PathBuf,
    /// Speed factor (2 = twice as fast).
    #[arg(long, default_value_t = 1.0, value_parser = super::rate)]
    pub rate: f64,
    /// Seconds to wait after creating the publishers, so subscribers are
    /// discovered before the first message.
    #[arg(long, default_value_t = 1.0, value_parser = super::seconds)]
    pub delay: f64,
    /// Publish /clock with each message's log time (for nodes with use_sim_time).
    #[arg(long)]
    pub clock: bool,
    /// Only these topics (repeatable).
    #[arg(long = "topic", value_name = "TOPIC")]
    pub topics: Vec<String>,
    /// DDS on 127.0.0.1 only (as ROS_LOCALHOST_ONLY=1).
    #[arg(long)]
    pub localhost_only: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Plays the bag.
pub fn run(args: PlayArgs) -> anyhow::Result<()> {
    if !(args.delay.is_finite() && args.delay >= 0.0) {
        return Err(CliError::Usage(format!("--delay must be >= 0, not {}", args.delay)).into());
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(CliError::Usage(format!("--rate must be > 0, not {}", args.rate)).into());
    }
    let domain =
        Domain::from_env(args.localhost_only).map_err(|e| CliError::Usage(e.to_string()))?;
    let options = PlayOptions {
        rate: args.rate,
        delay: Duration::from_secs_f64(args.delay),
        clock: args.clock,
        topics: args.topics.clone(),
    };
    let runtime = dds::runtime()?;
    let bag = args.bag.clone();
    let summary = runtime.block_on(async move {
        let mut node = dds::node(
            domain,
            "/",
            &format!("hexnav_player_{}", std::process::id()),
            ros2_client::NodeOptions::new(),
        )?;
        let spinning = dds::Spinning::start(&mut node)?;
        let result = tokio::select! {
            r = play(&mut node, &bag, &options) => r.with_context(|| format!("playing {}", bag.display())),
            _ = tokio::signal::ctrl_c() => Err(anyhow::anyhow!("interrupted")),
        };
        // Let reliable readers take the last messages before leaving.
        tokio::time::sleep(Duration::from_millis(300)).await;
        spinning.stop(&node).await;
        drop(node);
        result
    })?;
    runtime.shutdown_timeout(Duration::from_secs(2));
    if args.json {
        emit(&serde_json::to_string_pretty(&summary)?)?;
    } else {
        let n: u64 = summary.published.values().sum();
        let skipped: usize = summary.skipped.values().map(|e| e.count).sum();
        emit(&format!(
            "hexnav play: {n} messages on {} topics over {:.1} s of bag in {:.1} s ({skipped} skipped)",
            summary.published.len(),
            summary.bag_seconds,
            summary.wall_seconds
        ))?;
        for (kind, e) in &summary.skipped {
            emit(&format!(
                "  skipped {kind}: {} (first: {})",
                e.count, e.first_reason
            ))?;
        }
    }
    Ok(())
}
