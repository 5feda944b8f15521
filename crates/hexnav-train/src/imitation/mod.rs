//! End-to-end imitation learning on mazes, for CIN and the VIN baseline
//! (the paper's Fig. 4): the whole planner runs `K` value-iteration steps on a
//! batch of mazes, and the cross-entropy between `softmax(Q(s, .))` and the
//! expert's action is backpropagated through every step. The expert is
//! Dijkstra under the true dynamics, one optimal action per state with ties
//! broken at random (as GPPN's labels are); %Error counts states whose
//! predicted action is not any optimal one.
//!
//! Both models see the same mazes in the same order, with the same loss,
//! optimiser and epochs: only the planner differs.
//! - **CIN**: the capability MLP turns each cell's `F x F` patch into
//!   `P(s'|s,a)`; value iteration with the fixed sparse reward (+10 at the
//!   absorbing goal, -0.5 a step), walls and unreached cells at a floor value,
//!   exactly as [`hexnav_core::value_iteration`] plans with the exported
//!   weights. A maze patch is one of `2^(F^2)` wall patterns, so the MLP runs
//!   once per pattern per batch and every cell gathers its row (the same
//!   function, its gradient summed over the cells that share it).
//! - **VIN** ([`super::vin`]): a learned reward map and one global kernel.

use std::sync::Arc;

use candle_core::{DType, Device, Tensor, Var, D};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::backup::{Backup, Out};
use super::supervised::{self, Net, TrainEnv, TrainError};
use super::vin::{VinModel, VinNet};
use hexnav_core::actions::Mechanism;
use hexnav_core::capability::{CapabilityModel, PatchEncoding};
use hexnav_core::dijkstra;
use hexnav_core::env::{maze, Dynamics};
use hexnav_core::grid::{Cell, Grid, HeightMap};
use hexnav_core::value_iteration::ViOptions;

mod data;
mod net;
mod prune;
mod tensors;

pub use data::*;
pub use net::*;
pub use prune::*;
pub use tensors::*;

/// Which planner to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The Capability Iteration Network.
    Cin,
    /// Tamar et al.'s Value Iteration Network.
    Vin,
}

impl ModelKind {
    /// `cin` or `vin`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Cin => "cin",
            ModelKind::Vin => "vin",
        }
    }
}

/// Settings of one end-to-end run.
#[derive(Debug, Clone, PartialEq)]
pub struct ImitationOptions {
    /// The planner.
    pub model: ModelKind,
    /// Seed of the initial weights and of the batch order.
    pub seed: u64,
    /// Passes over the training mazes.
    pub epochs: usize,
    /// Mazes per optimiser step.
    pub batch: usize,
    /// Value-iteration steps `K`.
    pub k: usize,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// CIN: hidden widths of the capability MLP.
    pub hidden: Vec<usize>,
    /// CIN: fixed gain on the capability logits (folded into the export).
    pub logit_gain: f32,
    /// VIN: channels of the reward network's hidden layer (`l_h`).
    pub vin_hidden: usize,
    /// VIN: Q channels (`l_q`).
    pub vin_q: usize,
    /// CIN: choose the planner's pruning threshold on the validation split
    /// when training ends ([`calibrate_prune`]; seconds to minutes, more
    /// for an untrained module whose soft kernels converge slowly).
    pub calibrate: bool,
}

impl ImitationOptions {
    /// The defaults of `model` (the comparison's settings).
    pub fn new(model: ModelKind) -> Self {
        Self {
            model,
            seed: 1,
            epochs: 30,
            batch: 32,
            k: 40,
            learning_rate: match model {
                ModelKind::Cin => 3e-3,
                ModelKind::Vin => 5e-3,
            },
            hidden: vec![64; 4],
            logit_gain: 1.0,
            vin_hidden: 150,
            vin_q: 10,
            calibrate: true,
        }
    }
}

/// A trained planner.
pub enum Trained {
    /// CIN's capability module, in the format the planner loads.
    Cin(CapabilityModel),
    /// The VIN baseline.
    Vin(VinModel),
}

impl Trained {
    /// The weight file.
    pub fn to_safetensors(&self) -> Result<Vec<u8>, TrainError> {
        match self {
            Trained::Cin(m) => m
                .to_safetensors()
                .map_err(|e| TrainError::Options(e.to_string())),
            Trained::Vin(m) => m.to_safetensors(),
        }
    }
}

/// One epoch's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochStats {
    /// 1-based.
    pub epoch: usize,
    /// Mean cross-entropy over the epoch's batches.
    pub train_loss: f32,
    /// Validation %Error (0-100).
    pub valid_error: f64,
    /// Seconds of training in this epoch (validation not included).
    pub train_seconds: f64,
    /// Training mazes per second in this epoch.
    pub mazes_per_s: f64,
}

/// Progress: a batch done, or an epoch done.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImitationProgress {
    /// A batch of the current epoch; its loss.
    Batch {
        /// 1-based epoch.
        epoch: usize,
        /// Batches done this epoch.
        done: usize,
        /// Batches per epoch.
        of: usize,
        /// The batch's loss.
        loss: f32,
    },
    /// An epoch finished.
    Epoch(EpochStats),
}

enum Model {
    Cin(CinNet),
    Vin(VinNet),
}

impl Model {
    fn q(&self, g: &Geometry, batch: &Batch, k: usize) -> candle_core::Result<Tensor> {
        match self {
            Model::Cin(n) => n.q(g, batch, k),
            Model::Vin(n) => n.q(&batch.image, k, &g.neighbours),
        }
    }

    fn vars(&self) -> Vec<Var> {
        match self {
            Model::Cin(n) => n.net.vars(),
            Model::Vin(n) => n.vars(),
        }
    }
}

/// Cross-entropy of `softmax(q)` against the batch's expert actions.
fn loss(q: &Tensor, batch: &Batch) -> candle_core::Result<Tensor> {
    let a = q.dim(D::Minus1)?;
    let lp = candle_nn::ops::log_softmax(&q.reshape(((), a))?, D::Minus1)?;
    (lp * &batch.target)?
        .sum_all()?
        .affine(-1.0 / batch.labelled.max(1) as f64, 0.0)
}

/// %Error of `model` on `set`: labelled states whose argmax action is not optimal.
fn error_pct(
    model: &Model,
    g: &Geometry,
    set: &MazeSet,
    k: usize,
    batch: usize,
    device: &Device,
) -> candle_core::Result<f64> {
    let (mut wrong, mut all) = (0usize, 0usize);
    for chunk in set.mazes.chunks(batch.max(1)) {
        let refs: Vec<&LabelledMaze> = chunk.iter().collect();
        let bt = g.batch(&refs, device)?;
        let q = model.q(g, &bt, k)?.detach();
        let (w, a) = count_errors(&q, &refs)?;
        wrong += w;
        all += a;
    }
    Ok(100.0 * wrong as f64 / all.max(1) as f64)
}

/// Trains `options.model` end to end on `train`, scoring `valid` after every
/// epoch; returns the trained planner and the curve.
pub fn train(
    options: &ImitationOptions,
    train: &MazeSet,
    valid: &MazeSet,
    mut progress: impl FnMut(ImitationProgress),
) -> Result<(Trained, Vec<EpochStats>), TrainError> {
    check_options(options, train, valid)?;
    let device = Device::Cpu;
    let g = Geometry::new(train.size, train.mechanism, &device)?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x1E2E_0000);
    let model = match options.model {
        ModelKind::Cin => Model::Cin(CinNet::new(options, train.mechanism, &mut rng, &device)?),
        ModelKind::Vin => Model::Vin(VinNet::new(
            options.vin_hidden,
            options.vin_q,
            g.actions,
            &mut rng,
            &device,
        )?),
    };
    let opt = AdamW::new(
        model.vars(),
        ParamsAdamW {
            lr: options.learning_rate,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;
    let mut run = Run {
        options,
        train,
        g,
        device,
        model,
        opt,
    };
    let mut order: Vec<usize> = (0..train.mazes.len()).collect();
    let mut curve = Vec::with_capacity(options.epochs);
    for epoch in 1..=options.epochs {
        order.shuffle(&mut rng);
        let stats = run.epoch(epoch, &order, valid, &mut progress)?;
        progress(ImitationProgress::Epoch(stats));
        curve.push(stats);
    }
    let facts = training_facts(options, train, curve.last());
    let trained = export_trained(run.model, options, train, valid, facts)?;
    Ok((trained, curve))
}

/// Refuses settings and sets training cannot run on.
fn check_options(
    options: &ImitationOptions,
    train: &MazeSet,
    valid: &MazeSet,
) -> Result<(), TrainError> {
    if options.epochs == 0 || options.batch == 0 || options.k == 0 {
        return Err(TrainError::Options(
            "epochs, batch and K must be positive".into(),
        ));
    }
    if train.mazes.is_empty() || valid.mazes.is_empty() {
        return Err(TrainError::Options(
            "the training and validation sets need mazes".into(),
        ));
    }
    if train.size != valid.size || train.mechanism != valid.mechanism {
        return Err(TrainError::Options(
            "training and validation mazes differ in size or mechanism".into(),
        ));
    }
    Ok(())
}

/// A run under way: the model, its optimiser, and the batch geometry.
struct Run<'a> {
    options: &'a ImitationOptions,
    train: &'a MazeSet,
    g: Geometry,
    device: Device,
    model: Model,
    opt: AdamW,
}

impl Run<'_> {
    /// One pass over the training mazes in `order`, reporting every batch,
    /// then the validation score.
    fn epoch(
        &mut self,
        epoch: usize,
        order: &[usize],
        valid: &MazeSet,
        progress: &mut impl FnMut(ImitationProgress),
    ) -> Result<EpochStats, TrainError> {
        let (k, batch) = (self.options.k, self.options.batch);
        let batches = order.len().div_ceil(batch);
        let started = std::time::Instant::now();
        let mut sum = 0.0f64;
        for (done, chunk) in order.chunks(batch).enumerate() {
            let lv = self.step(chunk)?;
            sum += lv as f64;
            progress(ImitationProgress::Batch {
                epoch,
                done: done + 1,
                of: batches,
                loss: lv,
            });
        }
        let train_seconds = started.elapsed().as_secs_f64();
        let valid_error = error_pct(&self.model, &self.g, valid, k, batch, &self.device)?;
        Ok(EpochStats {
            epoch,
            train_loss: (sum / batches as f64) as f32,
            valid_error,
            train_seconds,
            mazes_per_s: self.train.mazes.len() as f64 / train_seconds.max(1e-9),
        })
    }

    /// One optimiser step on the training mazes `chunk`; its loss.
    fn step(&mut self, chunk: &[usize]) -> Result<f32, TrainError> {
        let refs: Vec<&LabelledMaze> = chunk.iter().map(|&i| &self.train.mazes[i]).collect();
        let bt = self.g.batch(&refs, &self.device)?;
        let q = self.model.q(&self.g, &bt, self.options.k)?;
        let l = loss(&q, &bt)?;
        self.opt.backward_step(&l)?;
        Ok(l.to_dtype(DType::F32)?.to_scalar::<f32>()?)
    }
}

/// The run's settings and result, for the weight file's metadata.
fn training_facts(
    options: &ImitationOptions,
    train: &MazeSet,
    last: Option<&EpochStats>,
) -> Vec<(String, String)> {
    vec![
        ("method".to_string(), "end-to-end imitation".to_string()),
        ("model".into(), options.model.name().into()),
        ("maze_size".into(), train.size.to_string()),
        ("train_mazes".into(), train.mazes.len().to_string()),
        ("epochs".into(), options.epochs.to_string()),
        ("batch".into(), options.batch.to_string()),
        ("k".into(), options.k.to_string()),
        ("learning_rate".into(), options.learning_rate.to_string()),
        ("seed".into(), options.seed.to_string()),
        (
            "valid_error_pct".into(),
            last.map_or(String::new(), |s| format!("{:.3}", s.valid_error)),
        ),
    ]
}

/// The trained planner with `facts`: CIN's capability module (its pruning
/// threshold chosen on `valid` if `options.calibrate`), or VIN's weights.
fn export_trained(
    model: Model,
    options: &ImitationOptions,
    train: &MazeSet,
    valid: &MazeSet,
    facts: Vec<(String, String)>,
) -> Result<Trained, TrainError> {
    Ok(match model {
        Model::Cin(net) if !options.calibrate => Trained::Cin(net.export(facts)?),
        Model::Cin(net) => {
            let mut module = net.export(facts)?;
            let (prune, scores) = calibrate_prune(&module, valid);
            module
                .meta
                .training
                .push((PRUNE_KEY.into(), prune.to_string()));
            module.meta.training.push((
                "valid_pct_opt_by_prune".into(),
                scores
                    .iter()
                    .map(|(p, s)| format!("{p}:{s:.3}"))
                    .collect::<Vec<_>>()
                    .join(" "),
            ));
            Trained::Cin(module)
        }
        Model::Vin(net) => {
            Trained::Vin(net.export(train.mechanism, train.size, options.k, facts)?)
        }
    })
}
