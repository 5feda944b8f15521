//! The training loop: the curriculum's sample pools, the batches drawn from
//! them with a random symmetry each, and the optimiser steps.

use super::*;

/// The samples batches are drawn from, by curriculum pool.
pub(super) struct Pools {
    /// Recorded transitions (after the generated ones).
    recorded: Vec<usize>,
    /// Generated moves far from the limit (stage 1).
    far: Vec<usize>,
    /// Generated moves not near the limit (stage 2).
    mid: Vec<usize>,
    /// Generated moves near the limit (drawn extra in stage 3).
    near: Vec<usize>,
    /// Every generated move.
    all: Vec<usize>,
    /// Share of each batch drawn from `recorded`.
    share: f64,
    /// Share of each stage-3 batch drawn from `near` (with a curriculum).
    near_share: f64,
    /// True if training goes through the three stages (terrain and hexapod
    /// with moves both far from and near the limit); else stage 3 throughout.
    pub(super) curriculum: bool,
}

impl Pools {
    /// The pools of `samples`, whose first `generated` come from the grid
    /// model and the rest from recordings, drawn `share` of the time.
    pub(super) fn new(
        samples: &[Sample],
        generated: usize,
        options: &SupervisedOptions,
        share: f64,
    ) -> Self {
        let by_margin = |keep: fn(f32) -> bool| -> Vec<usize> {
            (0..generated)
                .filter(|&i| keep(samples[i].margin))
                .collect()
        };
        let far = by_margin(|m| m > 0.5);
        let mid = by_margin(|m| m > 0.15);
        let near = by_margin(|m| m <= 0.2);
        let curriculum =
            !matches!(options.env, TrainEnv::Maze(_)) && !near.is_empty() && !far.is_empty();
        Self {
            recorded: (generated..samples.len()).collect(),
            far,
            mid,
            near,
            all: (0..generated).collect(),
            share,
            near_share: options.near_share,
            curriculum,
        }
    }

    /// The pool the next sample of a batch in `stage` comes from (`hard`:
    /// the samples the network currently gets wrong).
    fn pick<'p>(&'p self, stage: usize, hard: &'p [usize], rng: &mut ChaCha8Rng) -> &'p [usize] {
        match stage {
            _ if !self.recorded.is_empty() && rng.random_bool(self.share) => &self.recorded,
            1 => &self.far,
            2 => &self.mid,
            _ if !hard.is_empty() && rng.random_bool(0.25) => hard,
            _ if self.curriculum && rng.random_bool(self.near_share) => &self.near,
            _ => &self.all,
        }
    }
}

/// The curriculum stage at `t` (the share of steps done): 1 = far from the
/// limit, 2 = not near it, 3 = everything.
fn stage_at(t: f64, curriculum: bool) -> usize {
    if !curriculum {
        3
    } else if t < 0.25 {
        1
    } else if t < 0.5 {
        2
    } else {
        3
    }
}

/// The learning rate at `t`: cosine decay from `peak` to 5% of it.
fn cosine_rate(peak: f64, t: f64) -> f64 {
    peak * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
}

/// The network under training, its optimiser, and one batch's buffers.
pub(super) struct Trainer<'a> {
    options: &'a SupervisedOptions,
    samples: &'a [Sample],
    pools: &'a Pools,
    symmetries: Vec<(Vec<usize>, Vec<usize>)>,
    pub(super) net: Net,
    opt: AdamW,
    device: Device,
    /// Inputs per sample, actions, patch cells `F^2`.
    in_len: usize,
    a_count: usize,
    f2: usize,
    /// The batch: inputs, one-hot chosen actions, one-hot observed next cells.
    x: Vec<f32>,
    action_mask: Vec<f32>,
    target: Vec<f32>,
}

impl<'a> Trainer<'a> {
    /// A fresh network for `encoding`'s patches and `dynamics`' actions.
    pub(super) fn new(
        options: &'a SupervisedOptions,
        (dynamics, encoding): (&Dynamics, &PatchEncoding),
        samples: &'a [Sample],
        pools: &'a Pools,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self, TrainError> {
        let a_count = dynamics.actions.len();
        let f2 = encoding.size * encoding.size;
        let in_len = encoding.input_len();
        let device = Device::Cpu;
        let mut dims = vec![in_len];
        dims.extend(&options.hidden);
        dims.push(a_count * f2);
        let net = Net::new(&dims, options.logit_gain as f64, rng, &device)?;
        let opt = AdamW::new(
            net.vars(),
            ParamsAdamW {
                lr: options.learning_rate,
                weight_decay: 0.0,
                ..Default::default()
            },
        )?;
        Ok(Self {
            options,
            samples,
            pools,
            symmetries: dynamics.actions.symmetries(encoding.size),
            net,
            opt,
            device,
            in_len,
            a_count,
            f2,
            x: vec![0.0; options.batch * in_len],
            action_mask: vec![0.0; options.batch * a_count],
            target: vec![0.0; options.batch * f2],
        })
    }

    /// Runs every optimiser step, reporting every 50th and the last; the
    /// last reported loss.
    pub(super) fn run(
        &mut self,
        rng: &mut ChaCha8Rng,
        progress: &mut impl FnMut(Progress),
    ) -> Result<f32, TrainError> {
        let steps = self.options.steps;
        let mut final_loss = f32::NAN;
        // Hard-example mining in the last stage: samples the network currently
        // gets wrong are drawn again, so rare contexts are not outvoted.
        let mut hard: Vec<usize> = Vec::new();
        for step in 0..steps {
            let t = step as f64 / steps as f64;
            let stage = stage_at(t, self.pools.curriculum);
            self.opt
                .set_learning_rate(cosine_rate(self.options.learning_rate, t));
            if stage == 3 && step % 250 == 0 {
                let (a, f2, n) = (self.a_count, self.f2, self.in_len);
                hard = mine_hard(&self.net, self.samples, rng, a, f2, n)?;
            }
            self.fill_batch(stage, &hard, rng);
            let loss = self.batch_loss()?;
            self.opt.backward_step(&loss)?;
            if step % 50 == 0 || step + 1 == steps {
                final_loss = loss.to_dtype(DType::F32)?.to_scalar::<f32>()?;
                progress(Progress {
                    step: step + 1,
                    steps,
                    loss: final_loss,
                    stage,
                });
            }
        }
        Ok(final_loss)
    }

    /// Draws the batch of a step in `stage`: each sample under a random
    /// symmetry.
    fn fill_batch(&mut self, stage: usize, hard: &[usize], rng: &mut ChaCha8Rng) {
        let (in_len, a_count, f2) = (self.in_len, self.a_count, self.f2);
        self.action_mask.iter_mut().for_each(|v| *v = 0.0);
        self.target.iter_mut().for_each(|v| *v = 0.0);
        for b in 0..self.options.batch {
            let pool = self.pools.pick(stage, hard, rng);
            let s = &self.samples[pool[rng.random_range(0..pool.len())]];
            // A random symmetry of the observed transition.
            let (perm, amap) = &self.symmetries[rng.random_range(0..self.symmetries.len())];
            let row = &mut self.x[b * in_len..(b + 1) * in_len];
            for k in 0..f2 {
                row[perm[k]] = s.input[k];
                row[f2 + perm[k]] = s.input[f2 + k];
            }
            self.action_mask[b * a_count + amap[s.action]] = 1.0;
            self.target[b * f2 + perm[s.label]] = 1.0;
        }
    }

    /// The chosen loss of the network on the current batch.
    fn batch_loss(&self) -> Result<Tensor, TrainError> {
        let (batch, in_len, a_count, f2) = (self.options.batch, self.in_len, self.a_count, self.f2);
        let xt = Tensor::from_slice(&self.x, (batch, in_len), &self.device)?;
        let mt = Tensor::from_slice(&self.action_mask, (batch, a_count, 1), &self.device)?;
        let yt = Tensor::from_slice(&self.target, (batch, f2), &self.device)?;
        let logits = self.net.forward(&xt)?.reshape((batch, a_count, f2))?;
        Ok(match self.options.loss {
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
        })
    }
}
