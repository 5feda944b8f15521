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
mod net;
mod score;

pub use data::*;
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
        // The shipped weights were trained with exactly these defaults.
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
    let (dynamics, encoding, mut meta) = setup(options.env);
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
    let recorded_pool: Vec<usize> = (generated..samples.len()).collect();
    let a_count = dynamics.actions.len();
    let f2 = encoding.size * encoding.size;
    let in_len = encoding.input_len();

    // Curriculum pools: far from the limit, not near it, and near it.
    let far: Vec<usize> = (0..generated)
        .filter(|&i| samples[i].margin > 0.5)
        .collect();
    let mid: Vec<usize> = (0..generated)
        .filter(|&i| samples[i].margin > 0.15)
        .collect();
    let near: Vec<usize> = (0..generated)
        .filter(|&i| samples[i].margin <= 0.2)
        .collect();
    let all: Vec<usize> = (0..generated).collect();
    let curriculum =
        !matches!(options.env, TrainEnv::Maze(_)) && !near.is_empty() && !far.is_empty();

    let device = Device::Cpu;
    let mut dims = vec![in_len];
    dims.extend(&options.hidden);
    dims.push(a_count * f2);
    let net = Net::new(&dims, options.logit_gain as f64, &mut rng, &device)?;
    let vars = net.vars();
    let mut opt = AdamW::new(
        vars,
        ParamsAdamW {
            lr: options.learning_rate,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;

    let symmetries = dynamics.actions.symmetries(encoding.size);
    let mut x = vec![0.0f32; options.batch * in_len];
    let mut action_mask = vec![0.0f32; options.batch * a_count];
    let mut target = vec![0.0f32; options.batch * f2];
    let mut final_loss = f32::NAN;
    // Hard-example mining in the last stage: samples the network currently
    // gets wrong are drawn again, so rare contexts are not outvoted.
    let mut hard: Vec<usize> = Vec::new();
    for step in 0..options.steps {
        let t = step as f64 / options.steps as f64;
        let stage = if !curriculum {
            3
        } else if t < 0.25 {
            1
        } else if t < 0.5 {
            2
        } else {
            3
        };
        // Cosine decay to 5% of the peak rate.
        let lr =
            options.learning_rate * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()));
        opt.set_learning_rate(lr);
        if stage == 3 && step % 250 == 0 {
            hard = mine_hard(&net, &samples, &mut rng, a_count, f2, in_len)?;
        }
        action_mask.iter_mut().for_each(|v| *v = 0.0);
        target.iter_mut().for_each(|v| *v = 0.0);
        for b in 0..options.batch {
            let pool = match stage {
                _ if !recorded_pool.is_empty() && rng.random_bool(share) => &recorded_pool,
                1 => &far,
                2 => &mid,
                _ if !hard.is_empty() && rng.random_bool(0.25) => &hard,
                _ if curriculum && rng.random_bool(options.near_share) => &near,
                _ => &all,
            };
            let s = &samples[pool[rng.random_range(0..pool.len())]];
            // A random symmetry of the observed transition.
            let (perm, amap) = &symmetries[rng.random_range(0..symmetries.len())];
            let row = &mut x[b * in_len..(b + 1) * in_len];
            for k in 0..f2 {
                row[perm[k]] = s.input[k];
                row[f2 + perm[k]] = s.input[f2 + k];
            }
            action_mask[b * a_count + amap[s.action]] = 1.0;
            target[b * f2 + perm[s.label]] = 1.0;
        }
        let xt = Tensor::from_slice(&x, (options.batch, in_len), &device)?;
        let mt = Tensor::from_slice(&action_mask, (options.batch, a_count, 1), &device)?;
        let yt = Tensor::from_slice(&target, (options.batch, f2), &device)?;
        let logits = net.forward(&xt)?.reshape((options.batch, a_count, f2))?;
        let loss = match options.loss {
            Loss::Mse => {
                // softmax, not softmax_last_dim: the latter has no backward pass.
                let p = candle_nn::ops::softmax(&logits, D::Minus1)?;
                let chosen = p.broadcast_mul(&mt)?.sum(1)?;
                (chosen - &yt)?.sqr()?.mean_all()?
            }
            Loss::CrossEntropy => {
                let lp = candle_nn::ops::log_softmax(&logits, D::Minus1)?;
                let chosen = lp.broadcast_mul(&mt)?.sum(1)?;
                (chosen * &yt)?.sum(1)?.neg()?.mean_all()?
            }
        };
        opt.backward_step(&loss)?;
        if step % 50 == 0 || step + 1 == options.steps {
            final_loss = loss.to_dtype(DType::F32)?.to_scalar::<f32>()?;
            progress(Progress {
                step: step + 1,
                steps: options.steps,
                loss: final_loss,
                stage,
            });
        }
    }

    let mlp = net.export()?;
    let mut model = CapabilityModel {
        meta: meta.clone(),
        mlp,
    };
    let report = heldout(
        options,
        &dynamics,
        &encoding,
        &model,
        samples.len(),
        final_loss,
    );
    meta.training = vec![
        (
            "method".into(),
            format!(
                "supervised random-policy transitions{}, {} on the softmax, Adam, symmetry augmentation{}",
                if n_recorded > 0 { " and recorded walks" } else { "" },
                match options.loss {
                    Loss::Mse => "MSE",
                    Loss::CrossEntropy => "cross-entropy",
                },
                if curriculum { ", curriculum + hard-example mining" } else { "" }
            ),
        ),
        ("logit_gain".into(), options.logit_gain.to_string()),
        ("learning_rate".into(), options.learning_rate.to_string()),
        ("hidden".into(), format!("{:?}", options.hidden)),
        ("slip".into(), dynamics.slip.to_string()),
        ("steps".into(), options.steps.to_string()),
        ("batch".into(), options.batch.to_string()),
        ("seed".into(), options.seed.to_string()),
        ("samples".into(), report.samples.to_string()),
        ("recorded_samples".into(), n_recorded.to_string()),
        ("recorded_share".into(), share.to_string()),
        ("final_loss".into(), format!("{:.3e}", report.final_loss)),
        ("heldout_pairs".into(), report.heldout_pairs.to_string()),
        ("heldout_accuracy".into(), format!("{:.6}", report.heldout_accuracy)),
    ];
    if let Some(b) = report.heldout_boundary_accuracy {
        meta.training
            .push(("heldout_boundary_accuracy".into(), format!("{b:.6}")));
    }
    model.meta = meta;
    Ok((model, report))
}
