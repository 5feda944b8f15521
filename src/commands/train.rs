//! `hexnav train`: train the capability module alone and write its weights.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use hexnav::train::from_bags::{self, FromBagsOptions};
use hexnav::train::supervised::{self, SupervisedOptions, TrainEnv};

use hexnav::core::actions::Mechanism;

use super::{CliError, EnvName, MechanismName};

/// Train the capability module on random-policy transitions (MSE, Adam),
/// or (`--end-to-end`, mazes) the whole CIN or the VIN baseline by imitation.
///
/// With `--from-bags` (hexapod), recorded walks join the grid model's
/// transitions: each step of a walk, the map hexnav planned on, the action
/// it commanded and where the robot really went (recorded by `hexnav sim`
/// or a robot running hexnav), so the module learns what the perceived
/// maps really allow.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Environment whose dynamics to learn.
    #[arg(long, value_enum)]
    env: EnvName,
    /// Maze action set (maze only).
    #[arg(long, value_enum, default_value = "news")]
    mechanism: MechanismName,
    /// Optimiser steps (default: sized per environment).
    #[arg(long)]
    steps: Option<usize>,
    /// Samples per step (default: per environment).
    #[arg(long)]
    batch: Option<usize>,
    /// Maps to collect random-policy trajectories on (default: per environment).
    #[arg(long)]
    maps: Option<usize>,
    /// Seed for maps, trajectories, initial weights and batches.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Hexapod slip probability (a feasible cycle fails and the robot stays).
    #[arg(long, default_value_t = 0.0)]
    slip: f32,
    /// Training loss: the paper's MSE on the softmax, or cross-entropy.
    #[arg(long, value_enum, default_value = "mse")]
    loss: LossName,
    /// Fixed gain on the output logits while training (default: per environment).
    #[arg(long)]
    logit_gain: Option<f32>,
    /// Peak learning rate (cosine decay to 5%).
    #[arg(long)]
    lr: Option<f64>,
    /// Hidden layer widths.
    #[arg(long, value_delimiter = ',')]
    hidden: Option<Vec<usize>>,
    /// Share of each batch drawn from moves near the climb limit in the last
    /// curriculum stage.
    #[arg(long)]
    near_share: Option<f64>,
    /// Train on terrain with continuous heights instead of the benchmark's
    /// quantised ones (terrain only): the learned boundary then sits at
    /// the climb limit itself.
    #[arg(long)]
    continuous: bool,
    /// Output file (default: params/capability-<env>[-<mechanism>].safetensors).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Recorded walks (bag folders or .mcap files with /odom,
    /// /hexnav/gait_plan and /hexnav/height_map) to learn from (hexapod only).
    #[arg(long = "from-bags", num_args = 1.., value_name = "BAG")]
    from_bags: Vec<PathBuf>,
    /// Recorded walks of other worlds to score on (walks of held-out
    /// worlds), instead of a tenth of `--from-bags` held out.
    #[arg(long = "heldout-bags", num_args = 1.., value_name = "BAG")]
    heldout_bags: Vec<PathBuf>,
    /// Share of each batch drawn from the recorded transitions.
    #[arg(long, default_value_t = 0.5)]
    recorded_share: f64,
    /// Tripod cycle of the recorded robot [s]: a step not made within its
    /// cycles plus two counts as a stall.
    #[arg(long, default_value_t = 0.5)]
    cycle_s: f64,
    /// Weights to score on the held-out recorded transitions beside the new
    /// ones (default: the bundled hexapod weights).
    #[arg(long)]
    compare: Option<PathBuf>,
    #[command(flatten)]
    end_to_end: super::imitation::EndToEndArgs,
}

/// The hexapod's grid cell (the planner's `grid.resolution_m` default) [m].
const HEXAPOD_RESOLUTION_M: f32 = 0.2;

/// Loss names on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LossName {
    /// Mean squared error on the softmax (the paper's).
    Mse,
    /// Cross-entropy.
    Ce,
}

pub fn run(args: TrainArgs, quiet: bool) -> anyhow::Result<()> {
    if args.end_to_end.end_to_end {
        if args.continuous {
            return Err(super::CliError::Usage(
                "--continuous is for supervised training on --env terrain".into(),
            )
            .into());
        }
        return run_end_to_end(args, quiet);
    }
    let env = match args.env {
        EnvName::Maze => TrainEnv::Maze(args.mechanism.into()),
        EnvName::Terrain => TrainEnv::Terrain,
        EnvName::Hexapod => TrainEnv::Hexapod {
            resolution_m: HEXAPOD_RESOLUTION_M,
            slip: args.slip,
        },
    };
    let options = supervised_options(&args, env)?;
    let (recorded, heldout, bag_stats) = recorded_walks(&args, env)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::params_dir().join(env.file_name()));
    let bar = super::progress_bar(options.steps as u64, quiet, "train");
    let started = std::time::Instant::now();
    let n_recorded = recorded.len();
    let (model, report) =
        supervised::train_with_recorded(&options, recorded, args.recorded_share, |p| {
            bar.set_position(p.step as u64);
            bar.set_message(format!("loss {:.2e} stage {}", p.loss, p.stage));
            tracing::info!(step = p.step, loss = p.loss, stage = p.stage, "training");
        })?;
    bar.finish_and_clear();
    let bytes = model.to_safetensors()?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(&out, bytes).with_context(|| format!("writing {}", out.display()))?;
    let recorded_report = match bag_stats {
        None => serde_json::Value::Null,
        Some((stats, table, held)) => {
            recorded_report(&args, (stats, table, held), &model, &heldout, n_recorded)
        }
    };
    let summary = serde_json::json!({
        "recorded": recorded_report,
        "env": env.name(),
        "mechanism": model.meta.mechanism,
        "out": out.display().to_string(),
        "steps": options.steps,
        "samples": report.samples,
        "final_loss": report.final_loss,
        "heldout_pairs": report.heldout_pairs,
        "heldout_accuracy": report.heldout_accuracy,
        "heldout_boundary_accuracy": report.heldout_boundary_accuracy,
        "seconds": started.elapsed().as_secs_f64(),
    });
    super::emit(&summary.to_string())?;
    Ok(())
}

/// The training options from the command line, every value checked.
fn supervised_options(args: &TrainArgs, env: TrainEnv) -> anyhow::Result<SupervisedOptions> {
    let mut options = SupervisedOptions::for_env(env);
    if let Some(b) = args.batch {
        options.batch = b;
    }
    options.seed = args.seed;
    options.loss = match args.loss {
        LossName::Mse => supervised::Loss::Mse,
        LossName::Ce => supervised::Loss::CrossEntropy,
    };
    if !(0.0..0.9).contains(&args.slip) {
        return Err(super::CliError::Usage(format!(
            "--slip must be in [0, 0.9), got {}",
            args.slip
        ))
        .into());
    }
    if let Some(lr) = args.lr {
        if !(lr.is_finite() && lr > 0.0) {
            return Err(super::CliError::Usage(format!("--lr must be positive, got {lr}")).into());
        }
        options.learning_rate = lr;
    }
    if let Some(h) = args.hidden.clone() {
        if h.is_empty() || h.iter().any(|&w| w == 0 || w > 4096) {
            return Err(super::CliError::Usage(format!(
                "--hidden widths must be 1..4096, got {h:?}"
            ))
            .into());
        }
        options.hidden = h;
    }
    options.continuous = args.continuous;
    if let Some(s) = args.near_share {
        if !(0.0..=1.0).contains(&s) {
            return Err(
                super::CliError::Usage(format!("--near-share must be in [0, 1], got {s}")).into(),
            );
        }
        options.near_share = s;
    }
    if let Some(g) = args.logit_gain.filter(|g| !(g.is_finite() && *g > 0.0)) {
        return Err(
            super::CliError::Usage(format!("--logit-gain must be positive, got {g}")).into(),
        );
    }
    if args.batch.is_some_and(|b| !(1..=65_536).contains(&b)) {
        return Err(super::CliError::Usage("--batch must be 1..65536".into()).into());
    }
    if args.maps.is_some_and(|m| !(1..=1_000_000).contains(&m)) {
        return Err(super::CliError::Usage("--maps must be 1..1000000".into()).into());
    }
    if let Some(g) = args.logit_gain {
        options.logit_gain = g;
    }
    if let Some(s) = args.steps {
        options.steps = s;
    }
    if let Some(m) = args.maps {
        options.maps = m;
    }
    check_env_flags(args, env)?;
    Ok(options)
}

/// The flags of one environment or of recorded walks, checked.
fn check_env_flags(args: &TrainArgs, env: TrainEnv) -> anyhow::Result<()> {
    if args.continuous && !matches!(env, TrainEnv::Terrain) {
        return Err(super::CliError::Usage(
            "--continuous is for supervised training on --env terrain".into(),
        )
        .into());
    }
    if !args.from_bags.is_empty() && !matches!(env, TrainEnv::Hexapod { .. }) {
        return Err(super::CliError::Usage("--from-bags needs --env hexapod".into()).into());
    }
    if !(0.0..=1.0).contains(&args.recorded_share) {
        return Err(super::CliError::Usage(format!(
            "--recorded-share must be in [0, 1], got {}",
            args.recorded_share
        ))
        .into());
    }
    if !(args.cycle_s.is_finite() && args.cycle_s > 0.0) {
        return Err(super::CliError::Usage(format!(
            "--cycle-s must be positive, got {}",
            args.cycle_s
        ))
        .into());
    }
    Ok(())
}

/// The transitions of `--from-bags` for training and those to score on:
/// all of `--heldout-bags`, or else a fixed tenth of `--from-bags` (spread
/// over the walks); with the bags' counts; none without bags.
fn recorded_walks(args: &TrainArgs, env: TrainEnv) -> anyhow::Result<RecordedWalks> {
    if args.from_bags.is_empty() {
        if !args.heldout_bags.is_empty() {
            return Err(CliError::Usage("--heldout-bags needs --from-bags".into()).into());
        }
        return Ok((Vec::new(), Vec::new(), None));
    }
    let (dynamics, encoding, _) = supervised::setup(env);
    let opts = FromBagsOptions {
        cycle_s: args.cycle_s,
        ..FromBagsOptions::default()
    };
    let cut = |bags: &[PathBuf], what: &str| {
        from_bags::collect(bags, &encoding, &dynamics, &opts).map_err(|source| {
            CliError::Recording {
                what: what.into(),
                source,
            }
        })
    };
    let (samples, stats) = cut(&args.from_bags, "the recorded walks")?;
    if samples.is_empty() {
        anyhow::bail!(
            "the recordings hold no usable steps (need /odom, /hexnav/gait_plan and /hexnav/height_map; {stats:?})"
        );
    }
    tracing::info!(?stats, "recorded transitions");
    let table = supervised::climb_table(&samples, &encoding, &dynamics);
    if !args.heldout_bags.is_empty() {
        let (heldout, heldout_stats) = cut(&args.heldout_bags, "the held-out walks")?;
        if heldout.is_empty() {
            tracing::warn!(
                ?heldout_stats,
                "--heldout-bags hold no usable steps: nothing scored"
            );
        }
        return Ok((samples, heldout, Some((stats, table, Some(heldout_stats)))));
    }
    // A fixed tenth, spread over the walks, is held out.
    let (heldout, train): (Vec<_>, Vec<_>) = samples
        .into_iter()
        .enumerate()
        .partition(|(i, _)| i % 10 == 9);
    let strip = |v: Vec<(usize, _)>| v.into_iter().map(|(_, s)| s).collect::<Vec<_>>();
    Ok((strip(train), strip(heldout), Some((stats, table, None))))
}

/// The recorded walks' training and held-out transitions, and the bags'
/// counts.
type RecordedWalks = (
    Vec<supervised::Sample>,
    Vec<supervised::Sample>,
    Option<RecordedCounts>,
);

/// The recorded walks' counts, their table by climb, and the held-out
/// walks' counts (with `--heldout-bags`).
type RecordedCounts = (
    from_bags::FromBagsStats,
    Vec<supervised::ClimbRow>,
    Option<from_bags::FromBagsStats>,
);

/// How the model and the `--compare` weights do on the held-out recorded
/// transitions.
fn recorded_report(
    args: &TrainArgs,
    (stats, table, held): RecordedCounts,
    model: &hexnav::core::capability::CapabilityModel,
    heldout: &[supervised::Sample],
    n_recorded: usize,
) -> serde_json::Value {
    let compare = args
        .compare
        .clone()
        .unwrap_or_else(|| super::replay::weights_path(&hexnav::nav::params::Params::default()));
    let actions = hexnav::core::actions::ActionSet::hexapod(HEXAPOD_RESOLUTION_M);
    let resolution = Some(HEXAPOD_RESOLUTION_M);
    let env = TrainEnv::Hexapod {
        resolution_m: HEXAPOD_RESOLUTION_M,
        slip: args.slip,
    };
    let (dynamics, encoding, _) = supervised::setup(env);
    let score = |p: &[usize]| supervised::RecordedScore::of(heldout, p, &encoding, &dynamics);
    let baseline = match super::load_model(&compare, "hexapod", &actions, resolution) {
        Ok(m) => Some(score(&supervised::predicted_outcomes(&m, heldout))),
        Err(e) => {
            tracing::warn!("--compare {}: {e:#}", compare.display());
            None
        }
    };
    let mine = score(&supervised::predicted_outcomes(model, heldout));
    serde_json::json!({
        "bags": args.from_bags.len(),
        "heldout_bags": args.heldout_bags.len(),
        "heldout_transitions": held,
        "transitions": stats,
        "by_climb": table,
        "train": n_recorded,
        "heldout": heldout.len(),
        "heldout_accuracy": mine.all.accuracy,
        "heldout_score": mine,
        "compare": compare.display().to_string(),
        "compare_heldout_accuracy": baseline.map(|b| b.all.accuracy),
        "compare_heldout_score": baseline,
        "rule_heldout_score": score(&supervised::rule_outcomes(heldout, &encoding, &dynamics)),
    })
}

/// `--end-to-end`: one model, one seed, trained by imitation on mazes.
fn run_end_to_end(args: TrainArgs, quiet: bool) -> anyhow::Result<()> {
    use super::imitation;
    if args.env != EnvName::Maze {
        return Err(super::CliError::Usage("--end-to-end needs --env maze".into()).into());
    }
    if args.batch.is_some_and(|b| !(1..=4096).contains(&b)) {
        return Err(super::CliError::Usage("--batch must be 1..4096 mazes".into()).into());
    }
    let e2e = &args.end_to_end;
    let model = e2e.model.into();
    let options = imitation::options(
        &e2e.setup,
        model,
        args.seed,
        args.batch,
        args.lr,
        args.hidden.clone(),
        args.logit_gain,
    )?;
    let mechanism = args.mechanism.into();
    let data = imitation::load_data(&e2e.setup, mechanism)?;
    let started = std::time::Instant::now();
    let (trained, curve) = imitation::train_one(&options, &data, e2e.curve.as_deref(), quiet)?;
    let mechanism_name = args.mechanism_name();
    let out = args.out.unwrap_or_else(|| {
        super::params_dir().join(format!(
            "{}-maze-{}-end-to-end.safetensors",
            match model {
                hexnav::train::imitation::ModelKind::Cin => "capability",
                hexnav::train::imitation::ModelKind::Vin => "vin",
            },
            mechanism_name
        ))
    });
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(&out, trained.to_safetensors()?)
        .with_context(|| format!("writing {}", out.display()))?;
    let last = curve.last();
    let summary = serde_json::json!({
        "env": "maze",
        "method": "end-to-end",
        "model": model.name(),
        "seed": options.seed,
        "out": out.display().to_string(),
        "size": data.0.size,
        "train_mazes": data.0.mazes.len(),
        "valid_mazes": data.1.mazes.len(),
        "train_states": data.0.states(),
        "k": options.k,
        "valid_states_within_k": data.1.share_within(options.k),
        "epochs": options.epochs,
        "first_loss": curve.first().map(|s| s.train_loss),
        "final_loss": last.map(|s| s.train_loss),
        "final_valid_error_pct": last.map(|s| s.valid_error),
        "mazes_per_s": last.map(|s| s.mazes_per_s),
        "seconds": started.elapsed().as_secs_f64(),
    });
    super::emit(&summary.to_string())?;
    Ok(())
}

impl TrainArgs {
    fn mechanism_name(&self) -> &'static str {
        Mechanism::from(self.mechanism).name()
    }
}
