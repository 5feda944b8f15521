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

/// One maze with its expert labels.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledMaze {
    /// 1 = free, 0 = wall.
    pub free: Grid<u8>,
    /// The goal.
    pub goal: Cell,
    /// Per cell (row-major): the expert's action, or -1 (wall, goal, unreachable).
    pub label: Vec<i8>,
    /// Per cell: bit `a` set if action `a` is optimal there.
    pub optimal: Vec<u8>,
    /// Per cell: steps to the goal under the true dynamics (`u32::MAX` if none).
    pub distance: Vec<u32>,
}

/// Square mazes of one size, labelled.
#[derive(Debug, Clone, PartialEq)]
pub struct MazeSet {
    /// The side.
    pub size: usize,
    /// The maze action set.
    pub mechanism: Mechanism,
    /// The mazes.
    pub mazes: Vec<LabelledMaze>,
}

impl MazeSet {
    /// `n` fresh `m x m` mazes from the core's GPPN generator.
    pub fn generate(mechanism: Mechanism, m: usize, n: usize, rng: &mut ChaCha8Rng) -> Self {
        let mazes = (0..n)
            .map(|_| {
                let mz = maze::generate(m, rng);
                label(mechanism, mz.free, mz.goal, rng)
            })
            .collect();
        Self {
            size: m,
            mechanism,
            mazes,
        }
    }

    /// Labels given mazes (a GPPN dataset's split): `(free, goal)` pairs, all `m x m`.
    pub fn from_mazes(
        mechanism: Mechanism,
        m: usize,
        mazes: impl IntoIterator<Item = (Grid<u8>, Cell)>,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mazes = mazes
            .into_iter()
            .map(|(free, goal)| label(mechanism, free, goal, rng))
            .collect();
        Self {
            size: m,
            mechanism,
            mazes,
        }
    }

    /// Labelled states (free, not the goal, goal reachable).
    pub fn states(&self) -> usize {
        self.mazes
            .iter()
            .map(|z| z.label.iter().filter(|&&l| l >= 0).count())
            .sum()
    }

    /// Share of labelled states within `k - 1` steps of the goal: the ones a
    /// `k`-step planner can tell the way from.
    pub fn share_within(&self, k: usize) -> f64 {
        let (mut within, mut all) = (0usize, 0usize);
        for z in &self.mazes {
            for (l, d) in z.label.iter().zip(&z.distance) {
                if *l >= 0 {
                    all += 1;
                    within += usize::from((*d as usize) < k);
                }
            }
        }
        within as f64 / all.max(1) as f64
    }
}

fn label(mechanism: Mechanism, free: Grid<u8>, goal: Cell, rng: &mut ChaCha8Rng) -> LabelledMaze {
    let dynamics = Dynamics::maze(mechanism);
    let heights = maze::occupancy_to_heights(&free);
    let dist = dijkstra::distances(&heights, &dynamics, goal);
    let n = free.len();
    let mut label = vec![-1i8; n];
    let mut optimal = vec![0u8; n];
    let mut distance = vec![u32::MAX; n];
    for i in 0..n {
        let cell = free.cell(i);
        if dist[cell].is_finite() {
            distance[i] = dist[cell].round() as u32;
        }
        let best = dijkstra::optimal_actions(&heights, &dynamics, &dist, cell);
        if best.is_empty() {
            continue;
        }
        for &a in &best {
            optimal[i] |= 1 << a;
        }
        label[i] = best[rng.random_range(0..best.len())] as i8;
    }
    LabelledMaze {
        free,
        goal,
        label,
        optimal,
        distance,
    }
}

/// The value walls and unreached cells hold while training on `m x m`
/// mazes: below any path (the goal reward less a step's cost per cell, twice).
pub fn training_floor(m: usize, vi: &ViOptions) -> f32 {
    vi.goal_reward - (vi.living_cost.abs() * (m * m) as f32 * 2.0 + 10.0)
}

/// A batch of mazes as tensors.
pub struct Batch {
    /// Mazes in the batch.
    pub b: usize,
    /// CIN: each cell's wall pattern, `b * m * m` (u32).
    pub codes: Tensor,
    /// 1 at free cells other than the goal, `b * m*m`.
    pub keep: Arc<Vec<f32>>,
    /// The goal reward at the goal, the floor at walls, 0 elsewhere, `b * m*m`.
    pub fixed: Arc<Vec<f32>>,
    /// VIN: free map and goal map, `(b, 2, m, m)`.
    pub image: Tensor,
    /// The expert action one-hot at labelled states, `(b * m*m, A)`.
    pub target: Tensor,
    /// Labelled states in the batch.
    pub labelled: usize,
}

/// What stays fixed across batches of one maze size.
pub struct Geometry {
    /// Maze side.
    pub m: usize,
    /// Actions.
    pub actions: usize,
    /// Patch side `F`.
    pub f: usize,
    /// For every cell and 3 x 3 patch slot, the index in `V` with one slot
    /// appended (`m*m` = outside), `m*m*9` (u32).
    pub neighbours: Tensor,
    /// `neighbours` as the fused backup reads it.
    pub neighbour_index: Arc<Vec<u32>>,
    /// The floor value.
    pub floor: f32,
    /// Per action `r_n * cost`.
    pub reward: Arc<Vec<f32>>,
    /// The goal reward.
    pub goal_reward: f32,
}

impl Geometry {
    /// The layout of `m x m` mazes under `mechanism`.
    pub fn new(m: usize, mechanism: Mechanism, device: &Device) -> candle_core::Result<Self> {
        let dynamics = Dynamics::maze(mechanism);
        let f = 2 * dynamics.actions.reach() + 1;
        if f != 3 {
            return Err(candle_core::Error::Msg(format!(
                "maze actions reach one cell, not {}",
                f / 2
            )));
        }
        let idx = super::vin::neighbour_index(m, m);
        let vi = ViOptions::default();
        let reward: Vec<f32> = dynamics
            .actions
            .actions
            .iter()
            .map(|a| vi.living_cost * a.cost)
            .collect();
        let actions = reward.len();
        Ok(Self {
            m,
            actions,
            f,
            neighbours: Tensor::from_vec(idx.clone(), m * m * f * f, device)?,
            neighbour_index: Arc::new(idx),
            floor: training_floor(m, &vi),
            reward: Arc::new(reward),
            goal_reward: vi.goal_reward,
        })
    }

    /// The tensors of `mazes`.
    pub fn batch(&self, mazes: &[&LabelledMaze], device: &Device) -> candle_core::Result<Batch> {
        let (m, f, a_count) = (self.m, self.f, self.actions);
        let mm = m * m;
        let b = mazes.len();
        let r = (f / 2) as i64;
        let mut codes = Vec::with_capacity(b * mm);
        let mut keep = vec![0.0f32; b * mm];
        let mut fixed = vec![0.0f32; b * mm];
        let mut image = vec![0.0f32; b * 2 * mm];
        let mut target = vec![0.0f32; b * mm * a_count];
        let mut labelled = 0;
        for (bi, z) in mazes.iter().enumerate() {
            let free = z.free.as_slice();
            for i in 0..mm {
                let (row, col) = ((i / m) as i64, (i % m) as i64);
                let mut code = 0u32;
                let mut bit = 0;
                for dr in -r..=r {
                    for dc in -r..=r {
                        let (y, x) = (row + dr, col + dc);
                        if y >= 0
                            && x >= 0
                            && y < m as i64
                            && x < m as i64
                            && free[(y * m as i64 + x) as usize] != 0
                        {
                            code |= 1 << bit;
                        }
                        bit += 1;
                    }
                }
                codes.push(code);
                let o = bi * mm + i;
                let is_goal = i == z.goal.row * m + z.goal.col;
                if free[i] == 0 {
                    fixed[o] = self.floor;
                } else if is_goal {
                    fixed[o] = self.goal_reward;
                } else {
                    keep[o] = 1.0;
                }
                image[bi * 2 * mm + i] = f32::from(free[i] != 0);
                if is_goal {
                    image[bi * 2 * mm + mm + i] = 1.0;
                }
                if z.label[i] >= 0 {
                    target[o * a_count + z.label[i] as usize] = 1.0;
                    labelled += 1;
                }
            }
        }
        Ok(Batch {
            b,
            codes: Tensor::from_vec(codes, b * mm, device)?,
            keep: Arc::new(keep),
            fixed: Arc::new(fixed),
            image: Tensor::from_vec(image, (b, 2, m, m), device)?,
            target: Tensor::from_vec(target, (b * mm, a_count), device)?,
            labelled,
        })
    }
}

/// CIN under training: the capability MLP and the encoded wall patterns.
pub struct CinNet {
    net: Net,
    /// Every wall pattern's encoded patch, `(2^(F^2), input_len)`.
    patterns: Tensor,
    encoding: PatchEncoding,
    mechanism: Mechanism,
}

impl CinNet {
    fn new(
        options: &ImitationOptions,
        mechanism: Mechanism,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Result<Self, TrainError> {
        let (dynamics, encoding, _) = supervised::setup(TrainEnv::Maze(mechanism));
        let f = encoding.size;
        let f2 = f * f;
        let count = 1usize << f2;
        let len = encoding.input_len();
        let mut inputs = vec![0.0f32; count * len];
        let centre = Cell::new(f / 2, f / 2);
        for code in 0..count {
            let heights = (0..f2)
                .map(|i| if code >> i & 1 == 1 { 0.0 } else { f32::NAN })
                .collect();
            let patch: HeightMap = Grid::from_vec(f, f, heights).expect("F x F values");
            encoding.encode(&patch, centre, &mut inputs[code * len..(code + 1) * len]);
        }
        let mut dims = vec![len];
        dims.extend(&options.hidden);
        dims.push(dynamics.actions.len() * f2);
        Ok(Self {
            net: Net::new(&dims, options.logit_gain as f64, rng, device)?,
            patterns: Tensor::from_vec(inputs, (count, len), device)?,
            encoding,
            mechanism,
        })
    }

    /// `Q_K(s, a)` for every cell, `(b, m*m, A)`.
    fn q(&self, g: &Geometry, batch: &Batch, k: usize) -> candle_core::Result<Tensor> {
        let (a, f2) = (g.actions, g.f * g.f);
        let table = self.net.forward(&self.patterns)?;
        let count = table.dim(0)?;
        let table = candle_nn::ops::softmax(&table.reshape((count, a, f2))?, D::Minus1)?
            .reshape((count, a * f2))?;
        plan(g, batch, &table, k)
    }

    /// The trained module in the capability weight format.
    fn export(&self, training: Vec<(String, String)>) -> Result<CapabilityModel, TrainError> {
        let (_, encoding, mut meta) = supervised::setup(TrainEnv::Maze(self.mechanism));
        debug_assert_eq!(encoding, self.encoding);
        meta.training = training;
        Ok(CapabilityModel {
            meta,
            mlp: self.net.export()?,
        })
    }
}

/// CIN's value-iteration module on a batch: `Q_k(s, a)` for every cell,
/// `(b, m*m, A)`, from `table` — for every wall pattern (row = its code, bit
/// `i` set when patch slot `i` is free), `P(s'|s, a)` over the 3 x 3
/// neighbourhood, `(2^9, A * 9)`. `Q = R + sum P V`, `V = max(floor, max_a
/// Q)` at free cells, the goal reward at the goal and the floor at walls and
/// outside; values start at the floor, `k` backups.
pub fn plan(g: &Geometry, batch: &Batch, table: &Tensor, k: usize) -> candle_core::Result<Tensor> {
    let (mm, a, f2) = (g.m * g.m, g.actions, g.f * g.f);
    let p = table
        .index_select(&batch.codes, 0)?
        .reshape((batch.b, mm, a, f2))?
        .contiguous()?;
    let mut backup = Backup {
        neighbours: g.neighbour_index.clone(),
        reward: g.reward.clone(),
        keep: batch.keep.clone(),
        fixed: batch.fixed.clone(),
        floor: g.floor,
        mm,
        f2,
        out: Out::V,
    };
    let start: Vec<f32> = batch
        .keep
        .iter()
        .zip(batch.fixed.iter())
        .map(|(k, f)| k * g.floor + f)
        .collect();
    let mut v = Tensor::from_vec(start, (batch.b, mm), p.device())?;
    for _ in 1..k.max(1) {
        v = backup.apply(&p, &v)?;
    }
    backup.out = Out::Q;
    backup.apply(&p, &v)
}

/// Labelled states of `mazes` and how many of them `q` (`(b, m*m, A)`, the
/// mazes in order) gets wrong: its argmax is not an optimal action.
pub fn count_errors(q: &Tensor, mazes: &[&LabelledMaze]) -> candle_core::Result<(usize, usize)> {
    let mm = q.dim(1)?;
    let best: Vec<u32> = q.argmax(D::Minus1)?.flatten_all()?.to_vec1()?;
    let (mut wrong, mut all) = (0usize, 0usize);
    for (bi, z) in mazes.iter().enumerate() {
        for i in 0..mm {
            if z.label[i] < 0 {
                continue;
            }
            all += 1;
            if z.optimal[i] >> best[bi * mm + i] & 1 == 0 {
                wrong += 1;
            }
        }
    }
    Ok((wrong, all))
}

/// The pruning thresholds [`calibrate_prune`] tries.
pub const PRUNE_CANDIDATES: [f32; 7] = [0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4];

/// The metadata key of the calibrated threshold in CIN's weight file.
pub const PRUNE_KEY: &str = "planning_prune_below";

/// Chooses the kernel pruning threshold the planner should use with an end
/// to end module: for every candidate, the core planner (pruned kernels,
/// value iteration to convergence) on the validation mazes, scored with
/// GPPN's %Opt; the smallest threshold with the best score wins (the search
/// stops at the first perfect score). Returns it and every tried
/// candidate's %Opt.
///
/// Imitation only asks that `argmax Q` be right after `K` steps, so the
/// module's most likely outcomes are the real moves but its small
/// probabilities are free to be anything that ranks actions well after `K`
/// steps; planned to convergence those tails mislead. The threshold is a
/// planning setting chosen on validation data, like any hyperparameter.
pub fn calibrate_prune(model: &CapabilityModel, valid: &MazeSet) -> (f32, Vec<(f32, f64)>) {
    use hexnav_core::kernels::{KernelOptions, Kernels, PatchCache};
    use hexnav_core::metrics::{score_policy, Score};
    use hexnav_core::value_iteration::value_iteration;
    let dynamics = Dynamics::maze(valid.mechanism);
    let mut scores = Vec::new();
    for &prune in &PRUNE_CANDIDATES {
        let options = KernelOptions {
            prune_below: prune,
            ..KernelOptions::default()
        };
        let mut cache = PatchCache::new();
        let mut score = Score::default();
        for z in &valid.mazes {
            let heights = maze::occupancy_to_heights(&z.free);
            let kernels = Kernels::from_model(&heights, model, 1.0, options, &mut cache);
            let values = value_iteration(&kernels, z.goal, ViOptions::default(), None);
            let dist = dijkstra::distances(&heights, &dynamics, z.goal);
            score.add(score_policy(
                &heights,
                &dynamics,
                z.goal,
                &values.policy,
                &dist,
            ));
        }
        let pct = score.pct_opt();
        scores.push((prune, pct));
        if pct >= 100.0 {
            // No larger threshold can score higher, and the smallest wins.
            break;
        }
    }
    let best = scores.iter().map(|s| s.1).fold(f64::NEG_INFINITY, f64::max);
    let chosen = scores
        .iter()
        .find(|s| s.1 >= best)
        .map_or(PRUNE_CANDIDATES[0], |s| s.0);
    (chosen, scores)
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
    let device = Device::Cpu;
    let mechanism = train.mechanism;
    let g = Geometry::new(train.size, mechanism, &device)?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x1E2E_0000);
    let model = match options.model {
        ModelKind::Cin => Model::Cin(CinNet::new(options, mechanism, &mut rng, &device)?),
        ModelKind::Vin => Model::Vin(VinNet::new(
            options.vin_hidden,
            options.vin_q,
            g.actions,
            &mut rng,
            &device,
        )?),
    };
    let mut opt = AdamW::new(
        model.vars(),
        ParamsAdamW {
            lr: options.learning_rate,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;
    let mut order: Vec<usize> = (0..train.mazes.len()).collect();
    let batches = order.len().div_ceil(options.batch);
    let mut curve = Vec::with_capacity(options.epochs);
    for epoch in 1..=options.epochs {
        order.shuffle(&mut rng);
        let started = std::time::Instant::now();
        let mut sum = 0.0f64;
        for (done, chunk) in order.chunks(options.batch).enumerate() {
            let refs: Vec<&LabelledMaze> = chunk.iter().map(|&i| &train.mazes[i]).collect();
            let bt = g.batch(&refs, &device)?;
            let q = model.q(&g, &bt, options.k)?;
            let l = loss(&q, &bt)?;
            opt.backward_step(&l)?;
            let lv = l.to_dtype(DType::F32)?.to_scalar::<f32>()?;
            sum += lv as f64;
            progress(ImitationProgress::Batch {
                epoch,
                done: done + 1,
                of: batches,
                loss: lv,
            });
        }
        let train_seconds = started.elapsed().as_secs_f64();
        let valid_error = error_pct(&model, &g, valid, options.k, options.batch, &device)?;
        let stats = EpochStats {
            epoch,
            train_loss: (sum / batches as f64) as f32,
            valid_error,
            train_seconds,
            mazes_per_s: train.mazes.len() as f64 / train_seconds.max(1e-9),
        };
        progress(ImitationProgress::Epoch(stats));
        curve.push(stats);
    }
    let last = curve.last().copied();
    let facts = vec![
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
    ];
    let trained = match model {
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
        Model::Vin(net) => Trained::Vin(net.export(mechanism, train.size, options.k, facts)?),
    };
    Ok((trained, curve))
}
