//! `hexnav demo-bag`: write the synthetic wall-and-step recording.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use hexnav::demo;

/// Write a synthetic recording: the robot standing still on flat ground, a
/// wall between it and a goal 6 m ahead, and a 0.25 m platform in the only
/// gap (so only the high-step gait gets through). Topics /points (10 Hz),
/// /odom (50 Hz), /tf_static, /goal_pose.
#[derive(Debug, Args)]
pub struct DemoBagArgs {
    /// Output bag folder (or a bare file ending in .mcap).
    pub out: PathBuf,
    /// Length of the recording [s].
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
    /// Spacing of the surface samples in each cloud [m] (0.05 gives about
    /// 32,000 points per cloud).
    #[arg(long, default_value_t = 0.1)]
    pub spacing: f64,
}

/// Runs `hexnav demo-bag`.
pub fn run(args: DemoBagArgs) -> anyhow::Result<()> {
    if !(args.seconds > 0.0 && args.seconds <= 600.0) {
        return Err(super::CliError::Usage(format!(
            "--seconds must be in (0, 600], got {}",
            args.seconds
        ))
        .into());
    }
    if !(args.spacing >= 0.01 && args.spacing <= 1.0) {
        return Err(super::CliError::Usage(format!(
            "--spacing must be in [0.01, 1], got {}",
            args.spacing
        ))
        .into());
    }
    let (done, count) = demo::write_bag(&args.out, args.seconds, args.spacing)
        .with_context(|| format!("writing {}", args.out.display()))?;
    super::emit(&format!(
        "wrote {} messages to {}",
        count,
        done.mcap_path.display()
    ))
}
