//! Subcommands: the only layer that knows clap, anyhow, files and clocks.

#[cfg(feature = "sim")]
mod bench_nav;
mod demo_bag;
#[cfg(feature = "train")]
mod eval;
pub mod exit;
#[cfg(feature = "sim")]
mod explore;
#[cfg(feature = "train")]
mod imitation;
#[cfg(feature = "train")]
mod learning_curves;
#[cfg(feature = "train")]
mod plan;
#[cfg(feature = "node")]
mod play;
#[cfg(feature = "train")]
mod plot_curves;
mod replay;
#[cfg(feature = "node")]
mod run;
#[cfg(feature = "sim")]
mod sim;
#[cfg(feature = "sim")]
mod sim_physical;
#[cfg(feature = "train")]
mod train;

use std::path::Path;

use anyhow::Context;
use clap::{Parser, Subcommand};

#[cfg(feature = "train")]
use hexnav::core::actions::Mechanism;
use hexnav::core::capability::CapabilityModel;

pub use exit::CliError;

/// hexnav: plan for a hexapod robot with a Capability Iteration Network.
///
/// A learned capability module turns each cell's neighbourhood into transition
/// probabilities; value iteration with a sparse reward plans over them.
#[derive(Debug, Parser)]
#[command(name = "hexnav", version, about, long_about = None, after_help = exit::help_text())]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Only errors on stderr.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Train the capability module alone (supervised, on random-policy transitions).
    #[cfg(feature = "train")]
    Train(train::TrainArgs),
    /// CIN and VIN trained end to end on the same mazes over several seeds:
    /// learning curves, their plot and a summary (the paper's Fig. 4).
    #[cfg(feature = "train")]
    LearningCurves(learning_curves::LearningCurvesArgs),
    /// Plot learning-curve CSVs: mean and min-max band over seeds per model.
    #[cfg(feature = "train")]
    PlotCurves(plot_curves::PlotCurvesArgs),
    /// Reproduce the paper's benchmark tables (%Opt, %Suc) on fresh or GPPN test sets.
    #[cfg(feature = "train")]
    Eval(eval::EvalArgs),
    /// Plan on one map and print the result as JSON.
    #[cfg(feature = "train")]
    Plan(plan::PlanArgs),
    /// Write the synthetic wall-and-step recording (a demo and test bag).
    DemoBag(demo_bag::DemoBagArgs),
    /// Replay a recorded bag through the Navigator; record what it publishes.
    Replay(replay::ReplayArgs),
    /// Run a world in closed loop (lidar, odometry, Navigator, hexapod) and record it.
    #[cfg(feature = "sim")]
    Sim(sim::SimArgs),
    /// Run navigation suites in the physics world: success, SPL, falls, per family and split.
    #[cfg(feature = "sim")]
    BenchNav(bench_nav::BenchNavArgs),
    /// Walk the physics robot near its limits and record it, for `train --from-bags`.
    #[cfg(feature = "sim")]
    Explore(explore::ExploreArgs),
    /// Run as a ROS 2 node over DDS (beside a robot stack; --ros-args as ros2 run).
    #[cfg(feature = "node")]
    Run(run::RunArgs),
    /// Publish a bag's messages over DDS in real time, like `ros2 bag play`.
    #[cfg(feature = "node")]
    Play(play::PlayArgs),
}

/// Benchmark environment names on the command line.
#[cfg(feature = "train")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EnvName {
    /// GPPN mazes.
    Maze,
    /// Height maps with one climb limit.
    Terrain,
    /// The hexapod: 8 directions x 3 gaits.
    Hexapod,
}

/// Maze mechanisms on the command line.
#[cfg(feature = "train")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MechanismName {
    /// N, E, W, S.
    News,
    /// N, E, W, S, NE, NW, SE, SW.
    Moore,
}

#[cfg(feature = "train")]
impl From<MechanismName> for Mechanism {
    fn from(m: MechanismName) -> Self {
        match m {
            MechanismName::News => Mechanism::News,
            MechanismName::Moore => Mechanism::Moore,
        }
    }
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        #[cfg(feature = "train")]
        Command::Train(args) => train::run(args, cli.quiet),
        #[cfg(feature = "train")]
        Command::Eval(args) => eval::run(args, cli.quiet),
        #[cfg(feature = "train")]
        Command::LearningCurves(args) => learning_curves::run(args, cli.quiet),
        #[cfg(feature = "train")]
        Command::PlotCurves(args) => plot_curves::run(args),
        #[cfg(feature = "train")]
        Command::Plan(args) => plan::run(args),
        Command::Replay(args) => replay::run(args, cli.quiet),
        Command::DemoBag(args) => demo_bag::run(args),
        #[cfg(feature = "sim")]
        Command::Sim(args) => sim::run(args, cli.quiet),
        #[cfg(feature = "sim")]
        Command::BenchNav(args) => bench_nav::run(args, cli.quiet),
        #[cfg(feature = "sim")]
        Command::Explore(args) => explore::run(args, cli.quiet),
        #[cfg(feature = "node")]
        Command::Run(args) => run::run(args),
        #[cfg(feature = "node")]
        Command::Play(args) => play::run(args),
    }
}

/// Sets up `tracing` on stderr.
pub fn init_logging(verbose: u8, quiet: bool) {
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (_, 0) => "warn",
        (_, 1) => "info",
        _ => "debug",
    };
    // The DDS stack reports every unanswered discovery packet as a warning:
    // its own messages only from -vvv (or RUST_LOG) on.
    let dds = if verbose >= 3 { level } else { "off" };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!("{level},rustdds={dds},ros2_client={dds}"))
    });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// The error and its causes on one line.
pub fn one_line(err: &anyhow::Error) -> String {
    err.chain()
        .map(|e| e.to_string())
        .collect::<Vec<_>>()
        .join(": ")
}

/// Where the defaults name the bundled files (`params/`, relative to the
/// working directory: a file there wins, else the copy built into the
/// binary is used; see `hexnav::bundled`).
#[cfg(feature = "train")]
pub fn params_dir() -> std::path::PathBuf {
    std::path::PathBuf::from("params")
}

/// Longest wait a command line may ask for [s] (about 116 days).
const MAX_SECONDS: f64 = 1e7;

/// A clap parser for a number of seconds: finite, 0 to [`MAX_SECONDS`].
pub fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && (0.0..=MAX_SECONDS).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{s} s: must be between 0 and {MAX_SECONDS:e} s"))
    }
}

/// A clap parser for a real-time factor: 0.001 to 1000.
pub fn rate(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && (1e-3..=1e3).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{s}: a rate must be between 0.001 and 1000"))
    }
}

/// Prints a line on stdout; a closed pipe (`| head`) ends quietly.
pub fn emit(line: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{line}").and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        other => other.context("writing to stdout"),
    }
}

/// Reads a file with its path in the error.
/// A path that names a bundled file and is not found on disk reads the
/// bundled copy.
pub fn read_file(path: &Path) -> anyhow::Result<Vec<u8>> {
    match std::fs::read(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => hexnav::bundled::file(path)
            .map(<[u8]>::to_vec)
            .ok_or_else(|| read_error(path, e)),
        other => other.map_err(|source| read_error(path, source)),
    }
}

/// Reads a text file with its path in the error.
pub fn read_text(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).map_err(|source| read_error(path, source))
}

fn read_error(path: &Path, source: std::io::Error) -> anyhow::Error {
    CliError::Read {
        path: path.to_path_buf(),
        source,
    }
    .into()
}

/// Loads capability weights and checks they fit `environment` and `actions`.
pub fn load_model(
    path: &Path,
    environment: &str,
    actions: &hexnav::core::actions::ActionSet,
    resolution_m: Option<f32>,
) -> anyhow::Result<CapabilityModel> {
    let bytes = read_file(path)?;
    let model = CapabilityModel::from_safetensors(&bytes)
        .with_context(|| format!("loading {}", path.display()))?;
    model
        .check_compatible(environment, actions, resolution_m)
        .with_context(|| format!("weights {}", path.display()))?;
    Ok(model)
}

/// A progress bar on stderr when it is a terminal (and not `--quiet`).
pub fn progress_bar(len: u64, quiet: bool, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}
