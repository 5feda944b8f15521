//! `hexnav replay`: run the Navigator over a recorded bag in bag time and
//! write what it would have published (and, asked, the inputs) into a new bag.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use hexnav::bag::{BagReader, BagWriter, Compression, WriteOptions};
use hexnav::core::actions::ActionSet;
use hexnav::nav::navigator::Navigator;
use hexnav::nav::params::Params;
use hexnav::replay::{replay, ReplayOptions, Summary};

use super::{emit, CliError};

/// Replay a rosbag2 recording through the Navigator and record its outputs.
///
/// Reads the input topics (by default /points, /odom, /goal_pose, /tf,
/// /tf_static; see params/hexnav.yaml) in log-time order, runs the Navigator
/// in bag time, and writes an output bag with what hexnav publishes:
/// /hexnav/path, /hexnav/gait_plan, /hexnav/height_map and /hexnav/status
/// (plus the goal given with --goal). Open it in Foxglove together with the
/// input bag (both files at once), or pass --with-inputs for one bag that
/// holds both (slower: the inputs are recompressed).
///
/// Exit status: 0 done, 1 error, 3 done but damaged or unusable input was
/// skipped (listed in the summary).
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording: a bag folder (metadata.yaml + .mcap) or a bare .mcap file.
    pub bag: PathBuf,
    /// Output: a bag folder, or a bare file if the name ends in .mcap
    /// [default: <bag name>_hexnav in the working directory, replaced if it
    /// is a previous replay's output].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A goal `x,y` in the odom frame [m], given at the start of the bag
    /// (in addition to any goal recorded on the goal topic).
    #[arg(long, value_parser = parse_xy, allow_hyphen_values = true)]
    pub goal: Option<(f64, f64)>,
    /// Parameter file in the ROS 2 format (see params/hexnav.yaml).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Override one parameter, as `ros2 run ... -p`: `-p grid.size_cells:=100`
    /// (repeatable; applied after --params).
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub overrides: Vec<String>,
    /// Replace the output if it exists.
    #[arg(long)]
    pub force: bool,
    /// Copy every input message into the output bag too, so one file shows
    /// the clouds with the plans (about half the speed: the copies are
    /// compressed again).
    #[arg(long)]
    pub with_inputs: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Chunk compression of the output bag (lz4 is fastest to write; zstd
    /// makes smaller files).
    #[arg(long, value_enum, default_value = "lz4")]
    pub compression: CompressionName,
    /// Report every plan's planning time as 0 ms in /hexnav/status, so the
    /// output bag depends on the input bag and the parameters only: the same
    /// replay gives the same bytes (for regression comparisons).
    #[arg(long)]
    pub deterministic: bool,
}

/// `--compression` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CompressionName {
    /// Uncompressed chunks.
    None,
    /// LZ4.
    Lz4,
    /// Zstandard, level 1.
    Zstd,
}

pub(super) fn parse_xy(s: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').collect();
    match parts.as_slice() {
        [x, y] => {
            let x: f64 = x.trim().parse().map_err(|e| format!("x: {e}"))?;
            let y: f64 = y.trim().parse().map_err(|e| format!("y: {e}"))?;
            if x.is_finite() && y.is_finite() {
                Ok((x, y))
            } else {
                Err("coordinates must be finite".into())
            }
        }
        _ => Err(format!("expected x,y, got {s:?}")),
    }
}

/// Loads the parameters: the file (or the defaults), then `-p` overrides.
pub fn load_params(file: Option<&Path>, overrides: &[String]) -> anyhow::Result<Params> {
    load_params_over(None, file, overrides)
}

/// [`load_params`] over `underlay`, a parameter file's text the robot's
/// own description comes in (the block world's robot): the file and the
/// overrides still win over it.
pub fn load_params_over(
    underlay: Option<&str>,
    file: Option<&Path>,
    overrides: &[String],
) -> anyhow::Result<Params> {
    let text = match file {
        Some(path) => super::read_text(path)?,
        None => "hexnav:\n  ros__parameters: {}\n".to_string(),
    };
    let mut pairs = Vec::new();
    for o in overrides {
        let Some((name, value)) = o.split_once(":=") else {
            return Err(CliError::Usage(format!("-p {o:?}: expected NAME:=VALUE")).into());
        };
        pairs.push((name.trim().to_string(), value.trim().to_string()));
    }
    if underlay.is_some() && file.is_some() {
        // The file alone must hold the node's block: the underlay's would
        // hide a file written for another node.
        Params::from_ros_files(&[text.as_str()], "hexnav", &[]).with_context(|| {
            format!(
                "parameters {}",
                file.map(|p| p.display().to_string()).unwrap_or_default()
            )
        })?;
    }
    let texts: Vec<&str> = underlay.into_iter().chain([text.as_str()]).collect();
    let (params, _) = Params::from_ros_files(&texts, "hexnav", &pairs).with_context(|| {
        format!(
            "parameters{}",
            file.map(|p| format!(" {}", p.display()))
                .unwrap_or_default()
        )
    })?;
    Ok(params)
}

/// The hexapod capability weights the parameters name, checked against
/// their grid resolution and gait table.
pub fn load_hexapod_model(
    params: &Params,
) -> anyhow::Result<(PathBuf, hexnav::core::capability::CapabilityModel)> {
    let weights = weights_path(params);
    let resolution = params.grid.resolution_m as f32;
    let model = super::load_model(
        &weights,
        "hexapod",
        &ActionSet::hexapod(resolution),
        Some(resolution),
    )?;
    Ok((weights, model))
}

/// The weight file named by the parameters (the default one is bundled
/// with the binary: see `hexnav::bundled`).
pub fn weights_path(params: &Params) -> PathBuf {
    PathBuf::from(&params.planner.weights)
}

fn default_out(bag: &Path) -> PathBuf {
    let name = bag
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "replay".into());
    PathBuf::from(format!("{name}_hexnav"))
}

/// Removes a previous output at `out` when allowed.
pub(super) fn clear_out(out: &Path, force: bool, is_default: bool) -> anyhow::Result<()> {
    if !out.exists() {
        return Ok(());
    }
    let previous_replay = out.is_dir() && out.join("metadata.yaml").exists();
    if force || (is_default && previous_replay) {
        if out.is_dir() {
            std::fs::remove_dir_all(out)
        } else {
            std::fs::remove_file(out)
        }
        .with_context(|| format!("removing the previous output {}", out.display()))?;
        return Ok(());
    }
    Err(CliError::Usage(format!(
        "{} exists: choose another --out or pass --force",
        out.display()
    ))
    .into())
}

/// Runs `hexnav replay`.
pub fn run(args: ReplayArgs, quiet: bool) -> anyhow::Result<()> {
    let wall = Instant::now();
    let params = load_params(args.params.as_deref(), &args.overrides)?;
    let (weights, model) = load_hexapod_model(&params)?;
    let mut nav =
        Navigator::new(params, model).with_context(|| format!("weights {}", weights.display()))?;
    if !args.deterministic {
        let clock = Instant::now();
        nav = nav.with_timer(move || clock.elapsed().as_nanos() as u64);
    }

    let reader =
        BagReader::open(&args.bag).with_context(|| format!("opening {}", args.bag.display()))?;
    let is_default = args.out.is_none();
    let out_path = args.out.clone().unwrap_or_else(|| default_out(&args.bag));
    clear_out(&out_path, args.force, is_default)?;
    let write_options = WriteOptions {
        compression: match args.compression {
            CompressionName::None => Compression::None,
            CompressionName::Lz4 => Compression::Lz4,
            CompressionName::Zstd => Compression::Zstd { level: 1 },
        },
        ..WriteOptions::default()
    };
    let mut writer = BagWriter::create(&out_path, &write_options)
        .with_context(|| format!("creating {}", out_path.display()))?;
    let bar = super::progress_bar(reader.message_count().unwrap_or(0), quiet, "replay");
    let options = ReplayOptions {
        goal: args.goal,
        copy_inputs: args.with_inputs,
    };
    let mut summary = replay(&reader, &mut writer, &mut nav, &options, || bar.inc(1))
        .with_context(|| format!("replaying {}", args.bag.display()))?;
    bar.finish_and_clear();
    writer
        .finish()
        .with_context(|| format!("finishing {}", out_path.display()))?;
    summary.bag = args.bag.display().to_string();
    summary.out = out_path.display().to_string();
    summary.wall_seconds = wall.elapsed().as_secs_f64();

    if args.json {
        emit(&serde_json::to_string(&summary)?)?;
    } else {
        print_summary(&summary)?;
    }
    let skipped = summary.skipped_total();
    if skipped > 0 {
        return Err(CliError::Input(format!(
            "finished, but skipped {skipped} input(s) (see the summary); the output is complete up to them"
        ))
        .into());
    }
    Ok(())
}

fn print_summary(s: &Summary) -> anyhow::Result<()> {
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1} ms"));
    emit(&format!(
        "replayed   {} ({} messages, {:.1} s of bag in {:.2} s, {:.0}x real time)",
        s.bag,
        s.messages_read,
        s.bag_seconds,
        s.wall_seconds,
        if s.wall_seconds > 0.0 {
            s.bag_seconds / s.wall_seconds
        } else {
            0.0
        }
    ))?;
    emit(&format!(
        "clouds     {} fused into the height grid",
        s.clouds
    ))?;
    emit(&format!(
        "plans      {} (+{} path updates as the robot moved), planning p50 {} p99 {} max {}",
        s.plans,
        s.follows,
        ms(s.planning_ms_p50),
        ms(s.planning_ms_p99),
        ms(s.planning_ms_max)
    ))?;
    let goal = if s.goal_reached {
        "reached".to_string()
    } else {
        match s.distance_to_goal_m {
            Some(d) => format!("not reached ({}, {d:.2} m to go)", s.final_state),
            None => format!("none ({})", s.final_state),
        }
    };
    emit(&format!("goal       {goal}"))?;
    if !s.final_reason.is_empty() {
        emit(&format!("           {}", s.final_reason))?;
    }
    if s.skipped.is_empty() {
        emit("skipped    nothing")?;
    } else {
        for (kind, e) in &s.skipped {
            emit(&format!(
                "skipped    {} x {kind}: {}",
                e.count, e.first_reason
            ))?;
        }
    }
    for hint in &s.hints {
        emit(&format!("hint       {hint}"))?;
    }
    emit(&format!("output     {}", s.out))?;
    Ok(())
}
