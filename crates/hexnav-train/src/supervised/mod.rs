//! The paper's supervised method: drive the agent with a random policy, cut the
//! `F x F` patch around every visited state, and label it with where the agent
//! actually went; MSE between the predicted and observed next-state
//! distribution; Adam. Terrain and hexapod use a curriculum: moves far from the
//! climb limit first, then moves close to it.

use candle_core::{DType, Device, Tensor, Var, D};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use hexnav_core::actions::Mechanism;
use hexnav_core::capability::{CapabilityModel, Dense, HeightScale, Mlp, ModelMeta, PatchEncoding};
use hexnav_core::env::{hexapod, maze, terrain, Dynamics};
use hexnav_core::grid::{Cell, HeightMap};
use hexnav_core::most_likely;

mod data;
mod fit;
mod net;
mod score;

pub use data::*;
use fit::*;
pub(crate) use net::*;
pub use score::*;

/// Which environment to learn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrainEnv {
    /// GPPN mazes with the given mechanism.
    Maze(Mechanism),
    /// Terrain (8 moves, one climb limit; inputs normalised by the limit).
    Terrain,
    /// The hexapod on cells of `resolution_m`, with slip probability `slip`.
    Hexapod {
        /// Cell size.
        resolution_m: f32,
        /// Chance a feasible cycle fails.
        slip: f32,
    },
}

impl TrainEnv {
    /// Environment name used in weight metadata and file names.
    pub fn name(&self) -> &'static str {
        match self {
            TrainEnv::Maze(_) => "maze",
            TrainEnv::Terrain => "terrain",
            TrainEnv::Hexapod { .. } => "hexapod",
        }
    }

    /// The default weight file name, `capability-<env>[-<mechanism>].safetensors`.
    pub fn file_name(&self) -> String {
        match self {
            TrainEnv::Maze(m) => format!("capability-maze-{}.safetensors", m.name()),
            other => format!("capability-{}.safetensors", other.name()),
        }
    }
}

/// Training settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SupervisedOptions {
    /// The environment.
    pub env: TrainEnv,
    /// Optimiser steps.
    pub steps: usize,
    /// Samples per step.
    pub batch: usize,
    /// Peak learning rate.
    pub learning_rate: f64,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Maps to drive the random policy on.
    pub maps: usize,
    /// Side of the training maps.
    pub map_size: usize,
    /// Random-policy steps per trajectory.
    pub trajectory_len: usize,
    /// Trajectories per map.
    pub trajectories_per_map: usize,
    /// Held-out maps for the accuracy report.
    pub heldout_maps: usize,
    /// Seed for maps, trajectories, initial weights and batches.
    pub seed: u64,
    /// Training loss.
    pub loss: Loss,
    /// Fixed gain on the output logits during training (folded into the last
    /// layer on export). A sharp capability boundary needs steep logits; the
    /// gain lets Adam's bounded steps reach them.
    pub logit_gain: f32,
    /// Share of each batch drawn from moves near the limit in the last stage.
    pub near_share: f64,
    /// Terrain maps with continuous heights instead of the benchmark's
    /// quantised ones: the capability boundary then sits where the rule's
    /// limit is, not anywhere between two height steps (terrain only).
    pub continuous: bool,
}

/// The training loss between predicted and observed next-state distributions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Loss {
    /// Mean squared error on the softmax output (the paper's choice).
    Mse,
    /// Cross-entropy (negative log-likelihood of the observed next state).
    CrossEntropy,
}

impl SupervisedOptions {
    /// Defaults sized for this environment (seconds to a minute on 2 cores).
    pub fn for_env(env: TrainEnv) -> Self {
        // The shipped weights: these defaults and the flags
        // scripts/train-weights.sh gives.
        let (steps, maps, batch) = match env {
            TrainEnv::Maze(_) => (1500, 300, 1024),
            TrainEnv::Terrain => (16000, 4000, 2048),
            TrainEnv::Hexapod { .. } => (12000, 4000, 2048),
        };
        Self {
            env,
            steps,
            batch,
            learning_rate: 3e-3,
            hidden: vec![64; 4],
            maps,
            map_size: 24,
            trajectory_len: 20,
            trajectories_per_map: 15,
            heldout_maps: 100,
            seed: 1,
            loss: Loss::Mse,
            logit_gain: 10.0,
            near_share: 0.5,
            continuous: false,
        }
    }
}

/// What training measured.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Training samples collected.
    pub samples: usize,
    /// Final training loss (of the chosen loss).
    pub final_loss: f32,
    /// Held-out (state, action) pairs checked.
    pub heldout_pairs: usize,
    /// Share of held-out pairs whose most likely predicted next state is the true one.
    pub heldout_accuracy: f64,
    /// The same over pairs within 10% of the climb limit (terrain and hexapod).
    pub heldout_boundary_accuracy: Option<f64>,
}

/// Training progress, reported every few steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Step just done.
    pub step: usize,
    /// Total steps.
    pub steps: usize,
    /// Loss of that step.
    pub loss: f32,
    /// Curriculum stage (1 = far from the limit, 3 = everything).
    pub stage: usize,
}

/// Errors from the training framework.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// candle failed.
    #[error("training: {0}")]
    Candle(#[from] candle_core::Error),
    /// Bad options.
    #[error("training options: {0}")]
    Options(String),
}

/// One observed transition: the encoded patch, the action, and the patch
/// index of where the agent went.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The encoded patch around the state.
    pub input: Vec<f32>,
    /// The action taken.
    pub action: usize,
    /// Patch index of the next state.
    pub label: usize,
    /// Distance of the move's height difference from its climb limit, relative.
    pub margin: f32,
    /// The move's height change on the map [m] (NaN where unknown): what
    /// the exact rule `|dh| <= limit` decides on.
    pub climb_m: f32,
}

/// Trains the capability module for `options.env`, calling `progress` as it goes.
pub fn train(
    options: &SupervisedOptions,
    progress: impl FnMut(Progress),
) -> Result<(CapabilityModel, TrainReport), TrainError> {
    train_with_recorded(options, Vec::new(), 0.0, progress)
}

/// [`train`], with `recorded` transitions (from walks, see
/// [`super::from_bags`]) making up `share` of every batch beside the
/// random-policy ones of the grid model.
pub fn train_with_recorded(
    options: &SupervisedOptions,
    recorded: Vec<Sample>,
    share: f64,
    mut progress: impl FnMut(Progress),
) -> Result<(CapabilityModel, TrainReport), TrainError> {
    check_options(options, share)?;
    let (dynamics, encoding, meta) = setup(options.env);
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut samples = collect(options.env, &dynamics, &encoding, options, &mut rng);
    if samples.is_empty() {
        return Err(TrainError::Options(
            "no training samples (maps without ground?)".into(),
        ));
    }
    let generated = samples.len();
    let n_recorded = recorded.len();
    if recorded
        .iter()
        .any(|s| s.input.len() != encoding.input_len() || s.action >= dynamics.actions.len())
    {
        return Err(TrainError::Options(
            "recorded transitions do not match the environment's encoding".into(),
        ));
    }
    samples.extend(recorded);

    let pools = Pools::new(&samples, generated, options, share);
    let mut trainer = Trainer::new(options, (&dynamics, &encoding), &samples, &pools, &mut rng)?;
    let final_loss = trainer.run(&mut rng, &mut progress)?;
    let mut model = CapabilityModel {
        meta,
        mlp: trainer.net.export()?,
    };
    let report = heldout(
        options,
        &dynamics,
        &encoding,
        &model,
        samples.len(),
        final_loss,
    );
    let facts = Facts {
        slip: dynamics.slip,
        n_recorded,
        share,
        curriculum: pools.curriculum,
    };
    model.meta.training = facts.training(options, &report);
    Ok((model, report))
}

/// Refuses settings training cannot run with.
fn check_options(options: &SupervisedOptions, share: f64) -> Result<(), TrainError> {
    if options.steps == 0 || options.batch == 0 || options.maps == 0 {
        return Err(TrainError::Options(
            "steps, batch and maps must be positive".into(),
        ));
    }
    if !(0.0..=1.0).contains(&share) {
        return Err(TrainError::Options(format!(
            "recorded share must be in [0, 1], got {share}"
        )));
    }
    Ok(())
}

/// What the weight file's metadata records of a run beside its options.
struct Facts {
    /// The environment's slip probability.
    slip: f32,
    /// Recorded transitions trained on.
    n_recorded: usize,
    /// Their share of each batch.
    share: f64,
    /// Whether the curriculum ran.
    curriculum: bool,
}

impl Facts {
    /// The `training` metadata: how the module was trained and how it scored.
    fn training(&self, options: &SupervisedOptions, report: &TrainReport) -> Vec<(String, String)> {
        let mut training = vec![
            (
                "method".into(),
                format!(
                    "supervised random-policy transitions{}, {} on the softmax, Adam, symmetry augmentation{}",
                    if self.n_recorded > 0 { " and recorded walks" } else { "" },
                    match options.loss {
                        Loss::Mse => "MSE",
                        Loss::CrossEntropy => "cross-entropy",
                    },
                    if self.curriculum { ", curriculum + hard-example mining" } else { "" }
                ),
            ),
            ("logit_gain".into(), options.logit_gain.to_string()),
            ("learning_rate".into(), options.learning_rate.to_string()),
            ("hidden".into(), format!("{:?}", options.hidden)),
            ("slip".into(), self.slip.to_string()),
            ("steps".into(), options.steps.to_string()),
            ("batch".into(), options.batch.to_string()),
            ("seed".into(), options.seed.to_string()),
            ("continuous_heights".into(), options.continuous.to_string()),
            ("samples".into(), report.samples.to_string()),
            ("recorded_samples".into(), self.n_recorded.to_string()),
            ("recorded_share".into(), self.share.to_string()),
            ("final_loss".into(), format!("{:.3e}", report.final_loss)),
            ("heldout_pairs".into(), report.heldout_pairs.to_string()),
            ("heldout_accuracy".into(), format!("{:.6}", report.heldout_accuracy)),
        ];
        if let Some(b) = report.heldout_boundary_accuracy {
            training.push(("heldout_boundary_accuracy".into(), format!("{b:.6}")));
        }
        training
    }
}
