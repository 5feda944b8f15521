//! `hexnav train --env maze --end-to-end`: CIN (or the VIN baseline) trained
//! end to end by imitation of Dijkstra's actions, with a learning curve.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use hexnav::core::actions::Mechanism;
use hexnav::formats;
use hexnav::train::imitation::{
    self, EpochStats, ImitationOptions, ImitationProgress, MazeSet, ModelKind, Trained,
};

use super::CliError;

/// Models on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelName {
    /// The Capability Iteration Network (the capability MLP is what is learned).
    Cin,
    /// Tamar et al.'s Value Iteration Network (the baseline).
    Vin,
}

impl From<ModelName> for ModelKind {
    fn from(m: ModelName) -> Self {
        match m {
            ModelName::Cin => ModelKind::Cin,
            ModelName::Vin => ModelKind::Vin,
        }
    }
}

/// The end-to-end flags of `hexnav train`.
#[derive(Debug, Clone, Args)]
pub struct EndToEndArgs {
    /// Train the whole planner end to end by imitation (maze only): the
    /// cross-entropy between softmax(Q(s, .)) after K value-iteration steps
    /// and Dijkstra's action, backpropagated through every step.
    #[arg(long)]
    pub end_to_end: bool,
    /// With --end-to-end: the planner to train.
    #[arg(long, value_enum, default_value = "cin")]
    pub model: ModelName,
    /// With --end-to-end: append each epoch's validation %Error to this CSV
    /// (model, seed, epoch, train_loss, valid_error_pct, train_seconds,
    /// mazes_per_s); the header is written when the file is new.
    #[arg(long)]
    pub curve: Option<PathBuf>,
    #[command(flatten)]
    pub setup: ImitationArgs,
}

/// The data and schedule of end-to-end runs (the same for every model).
#[derive(Debug, Clone, Args)]
pub struct ImitationArgs {
    /// End to end: passes over the training mazes.
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// End to end: value-iteration steps K.
    #[arg(long, default_value_t = 40)]
    pub k: usize,
    /// End to end: generated training mazes.
    #[arg(long, default_value_t = 2000)]
    pub mazes: usize,
    /// End to end: generated validation mazes.
    #[arg(long, default_value_t = 500)]
    pub valid: usize,
    /// End to end: side of the generated mazes.
    #[arg(long, default_value_t = 15)]
    pub size: usize,
    /// End to end: seed of the generated mazes and the expert's tie breaks
    /// (the same data for every model and --seed).
    #[arg(long, default_value_t = 0)]
    pub data_seed: u64,
    /// End to end: read the train and valid splits of this GPPN `.npz`
    /// instead of generating mazes.
    #[arg(long)]
    pub dataset: Option<PathBuf>,
}

/// The training and validation mazes for `args`.
pub fn load_data(args: &ImitationArgs, mechanism: Mechanism) -> anyhow::Result<(MazeSet, MazeSet)> {
    let mut tie_rng = ChaCha8Rng::seed_from_u64(args.data_seed ^ 0x7E5_0000);
    match &args.dataset {
        Some(path) => {
            let bytes = super::read_file(path)?;
            let data = formats::gppn::parse_gppn_npz(&bytes)
                .with_context(|| format!("reading {}", path.display()))?;
            let want = if mechanism == Mechanism::News { 4 } else { 8 };
            if data.num_actions() != 0 && data.num_actions() != want {
                return Err(CliError::Input(format!(
                    "{}: the dataset has {} actions but --mechanism {} has {want}",
                    path.display(),
                    data.num_actions(),
                    mechanism.name()
                ))
                .into());
            }
            let size = data.size();
            let split = |s: &formats::gppn::GppnSplit, rng: &mut ChaCha8Rng| {
                MazeSet::from_mazes(
                    mechanism,
                    size,
                    s.mazes.iter().cloned().zip(s.goals.iter().copied()),
                    rng,
                )
            };
            let train = split(&data.train, &mut tie_rng);
            let valid = split(&data.valid, &mut tie_rng);
            if train.mazes.is_empty() || valid.mazes.is_empty() {
                return Err(CliError::Input(format!(
                    "{}: the train and valid splits must both hold mazes",
                    path.display()
                ))
                .into());
            }
            Ok((train, valid))
        }
        None => {
            if !(4..=64).contains(&args.size) {
                return Err(
                    CliError::Usage(format!("--size must be 4..64, got {}", args.size)).into(),
                );
            }
            if !(1..=1_000_000).contains(&args.mazes) || !(1..=1_000_000).contains(&args.valid) {
                return Err(
                    CliError::Usage("--mazes and --valid must be 1..1000000".into()).into(),
                );
            }
            // Streams apart from eval's test sets (which mix in 0xE7A1_0000).
            let stream = |tag: u64| {
                ChaCha8Rng::seed_from_u64(
                    args.data_seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ tag ^ args.size as u64,
                )
            };
            let train =
                MazeSet::generate(mechanism, args.size, args.mazes, &mut stream(0x7A1_0000));
            let valid =
                MazeSet::generate(mechanism, args.size, args.valid, &mut stream(0x7A1D_0000));
            Ok((train, valid))
        }
    }
}

/// Checks the shared flags of one run.
pub fn options(
    args: &ImitationArgs,
    model: ModelKind,
    seed: u64,
    batch: Option<usize>,
    lr: Option<f64>,
    hidden: Option<Vec<usize>>,
    logit_gain: Option<f32>,
) -> anyhow::Result<ImitationOptions> {
    let mut o = ImitationOptions::new(model);
    o.seed = seed;
    if !(1..=10_000).contains(&args.epochs) {
        return Err(
            CliError::Usage(format!("--epochs must be 1..10000, got {}", args.epochs)).into(),
        );
    }
    if !(1..=1000).contains(&args.k) {
        return Err(CliError::Usage(format!("--k must be 1..1000, got {}", args.k)).into());
    }
    o.epochs = args.epochs;
    o.k = args.k;
    if let Some(b) = batch {
        o.batch = b;
    }
    if let Some(lr) = lr {
        o.learning_rate = lr;
    }
    if let Some(h) = hidden {
        o.hidden = h;
    }
    if let Some(g) = logit_gain {
        o.logit_gain = g;
    }
    Ok(o)
}

/// Trains one model on `data`, appending to the curve file; returns the
/// weights and the curve.
pub fn train_one(
    options: &ImitationOptions,
    data: &(MazeSet, MazeSet),
    curve: Option<&Path>,
    quiet: bool,
) -> anyhow::Result<(Trained, Vec<EpochStats>)> {
    let (train, valid) = data;
    let batches = train.mazes.len().div_ceil(options.batch) as u64;
    let label = format!("{} seed {}", options.model.name(), options.seed);
    let bar = super::progress_bar(batches * options.epochs as u64, quiet, &label);
    let mut last_error = f64::NAN;
    // Each epoch is appended as it ends: a long run's curve can be watched,
    // and survives an interrupted run.
    let mut write_error: Option<anyhow::Error> = None;
    let (trained, stats) = imitation::train(options, train, valid, |p| match p {
        ImitationProgress::Batch { loss, .. } => {
            bar.inc(1);
            bar.set_message(format!("loss {loss:.3} valid %Error {last_error:.2}"));
        }
        ImitationProgress::Epoch(s) => {
            last_error = s.valid_error;
            tracing::info!(
                model = options.model.name(),
                seed = options.seed,
                epoch = s.epoch,
                loss = s.train_loss,
                valid_error = s.valid_error,
                mazes_per_s = s.mazes_per_s,
                "epoch"
            );
            if let (Some(path), None) = (curve, &write_error) {
                write_error = append_curve(path, options, &s).err();
            }
        }
    })?;
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(e);
    }
    Ok((trained, stats))
}

/// The header of a learning-curve CSV.
pub const CURVE_HEADER: &str =
    "model,seed,epoch,train_loss,valid_error_pct,train_seconds,mazes_per_s";

fn append_curve(path: &Path, options: &ImitationOptions, s: &EpochStats) -> anyhow::Result<()> {
    let new = !path.exists() || std::fs::metadata(path).is_ok_and(|m| m.len() == 0);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    let mut text = String::new();
    if new {
        text.push_str(CURVE_HEADER);
        text.push('\n');
    }
    text.push_str(&format!(
        "{},{},{},{:.6},{:.4},{:.3},{:.2}\n",
        options.model.name(),
        options.seed,
        s.epoch,
        s.train_loss,
        s.valid_error,
        s.train_seconds,
        s.mazes_per_s
    ));
    f.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}
