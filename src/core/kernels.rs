//! Sparse transition kernels `P(s'|s,a)` for a whole grid, from the ground-truth
//! dynamics or from the learned capability module.
//!
//! Kernels live in a table shared by every cell with the same patch (a maze has
//! at most 512 distinct 3 x 3 patches, so the network runs on at most 512 inputs
//! however large the map), and a [`PatchCache`] keeps the network's answers
//! across replans so unchanged patches are never evaluated twice.
//!
//! Cell indices here are into the *padded* grid: `radius` extra rows and
//! columns on every side, whose value is always the floor, so a kernel entry is
//! a constant index delta and needs no bounds check.

use std::hash::Hasher;

use rustc_hash::{FxHashMap, FxHasher};

use super::capability::CapabilityModel;
use super::env::Dynamics;
use super::grid::{Cell, HeightMap};

/// Kernel id for cells that are not states (no ground at the centre).
pub const NOT_A_STATE: u32 = u32::MAX;

/// Options for turning network outputs into sparse kernels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelOptions {
    /// Probabilities below this are dropped and the rest renormalised.
    pub prune_below: f32,
}

impl Default for KernelOptions {
    fn default() -> Self {
        Self { prune_below: 0.02 }
    }
}

/// One cell's kernel before it is placed on a grid: per action, entries of
/// `(neighbour index k in the F x F patch, probability)`.
#[derive(Debug, Clone, PartialEq)]
struct LocalKernel {
    /// `starts[a]..starts[a+1]` index `entries` for action `a`.
    starts: Vec<u16>,
    entries: Vec<(u8, f32)>,
}

/// Network answers by patch, kept across replans: a patch seen before is
/// never evaluated again.
#[derive(Debug, Default)]
pub struct PatchCache {
    /// Patch hash -> (encoded patch, its kernel).
    map: FxHashMap<u64, (Box<[f32]>, LocalKernel)>,
    /// Patches answered from the cache in the last build.
    pub hits: usize,
    /// Distinct patches the network evaluated in the last build.
    pub misses: usize,
}

impl PatchCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of distinct patches held.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// True if nothing is cached.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
}

/// Upper bound on cached patches before the cache is cleared.
const CACHE_LIMIT: usize = 1 << 20;

fn patch_hash(input: &[f32]) -> u64 {
    let mut h = FxHasher::default();
    for v in input {
        h.write_u32(v.to_bits());
    }
    h.finish()
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The kernels of every cell of one grid.
#[derive(Debug, Clone)]
pub struct Kernels {
    /// Unpadded rows.
    pub rows: usize,
    /// Unpadded columns.
    pub cols: usize,
    /// Padding on each side (the patch radius).
    pub radius: usize,
    /// Number of actions.
    pub num_actions: usize,
    /// Per padded cell: its kernel id, or [`NOT_A_STATE`].
    pub kernel_of: Vec<u32>,
    /// `starts[kernel * A + a]` = start of that action's entries; one extra at the end.
    pub starts: Vec<u32>,
    /// Entry targets as padded-index deltas (self entries excluded).
    pub delta: Vec<i32>,
    /// Entry probabilities (self entries excluded).
    pub prob: Vec<f32>,
    /// Per kernel and action: probability of staying in place.
    pub p_self: Vec<f32>,
    /// Per action: its cost (steps or tripod cycles).
    pub action_cost: Vec<f32>,
}

impl Kernels {
    /// Padded width.
    pub fn padded_cols(&self) -> usize {
        self.cols + 2 * self.radius
    }

    /// Padded height.
    pub fn padded_rows(&self) -> usize {
        self.rows + 2 * self.radius
    }

    /// Padded index of an unpadded cell.
    pub fn padded_index(&self, cell: Cell) -> usize {
        (cell.row + self.radius) * self.padded_cols() + cell.col + self.radius
    }

    /// Unpadded cell of a padded index (must not be in the border).
    pub fn cell_of(&self, padded: usize) -> Cell {
        let pc = self.padded_cols();
        Cell::new(padded / pc - self.radius, padded % pc - self.radius)
    }

    /// Number of distinct kernels in the table.
    pub fn num_kernels(&self) -> usize {
        self.p_self.len() / self.num_actions.max(1)
    }

    /// Number of states (cells with ground).
    pub fn num_states(&self) -> usize {
        self.kernel_of.iter().filter(|&&k| k != NOT_A_STATE).count()
    }

    /// True if `cell` is a state.
    pub fn is_state(&self, cell: Cell) -> bool {
        cell.row < self.rows
            && cell.col < self.cols
            && self.kernel_of[self.padded_index(cell)] != NOT_A_STATE
    }

    /// The `(cell, probability)` outcomes of action `a` at `cell` inside the
    /// grid (self included; mass off the map is left out).
    pub fn outcomes(&self, cell: Cell, a: usize) -> Vec<(Cell, f32)> {
        let p = self.padded_index(cell);
        let k = self.kernel_of[p];
        if k == NOT_A_STATE {
            return Vec::new();
        }
        let ka = k as usize * self.num_actions + a;
        let mut out = Vec::new();
        if self.p_self[ka] > 0.0 {
            out.push((cell, self.p_self[ka]));
        }
        let pc = self.padded_cols() as i64;
        for e in self.starts[ka] as usize..self.starts[ka + 1] as usize {
            let q = p as i64 + self.delta[e] as i64;
            let (r, c) = (q / pc - self.radius as i64, q % pc - self.radius as i64);
            // Mass on the padding (off the map) leads nowhere a path can go.
            if r < 0 || c < 0 || r >= self.rows as i64 || c >= self.cols as i64 {
                continue;
            }
            out.push((Cell::new(r as usize, c as usize), self.prob[e]));
        }
        out
    }

    /// Exact kernels from the ground-truth dynamics.
    pub fn from_dynamics(map: &HeightMap, dynamics: &Dynamics) -> Self {
        let radius = dynamics.actions.reach();
        let f = 2 * radius + 1;
        let mut builder = Builder::new(
            map,
            radius,
            &dynamics
                .actions
                .actions
                .iter()
                .map(|a| a.cost)
                .collect::<Vec<_>>(),
        );
        let mut interned: FxHashMap<Vec<u32>, u32> = FxHashMap::default();
        for i in 0..map.len() {
            let cell = map.cell(i);
            if !map[cell].is_finite() {
                continue;
            }
            let mut kernel = LocalKernel {
                starts: vec![0],
                entries: Vec::new(),
            };
            for a in 0..dynamics.actions.len() {
                for (to, p) in dynamics.transition(map, cell, a) {
                    let k = (to.row + radius - cell.row) * f + (to.col + radius - cell.col);
                    kernel.entries.push((k as u8, p));
                }
                kernel.starts.push(kernel.entries.len() as u16);
            }
            builder.place(cell, &kernel, &mut interned);
        }
        builder.finish()
    }

    /// Kernels from the learned capability module on `map` (climb limit
    /// `max_climb_m` for models that normalise by it). The network runs once
    /// per distinct patch; patches already in `cache` are not evaluated again.
    pub fn from_model(
        map: &HeightMap,
        model: &CapabilityModel,
        max_climb_m: f32,
        options: KernelOptions,
        cache: &mut PatchCache,
    ) -> Self {
        let encoding = model.encoding(max_climb_m);
        let radius = encoding.radius();
        let a_count = model.num_actions();
        let len = encoding.input_len();
        let f2 = encoding.size * encoding.size;
        let mut builder = Builder::new(map, radius, &action_costs(model));
        if cache.map.len() > CACHE_LIMIT {
            cache.map.clear();
        }
        cache.hits = 0;
        cache.misses = 0;

        // Encode every state's patch; find the distinct ones the cache lacks.
        let mut scratch = vec![0.0f32; len];
        let mut cell_hash: Vec<(Cell, u64)> = Vec::with_capacity(map.len());
        let mut pending: FxHashMap<u64, usize> = FxHashMap::default();
        let mut batch: Vec<f32> = Vec::new();
        let mut batch_hashes: Vec<u64> = Vec::new();
        let mut uncached: Vec<(Cell, Box<[f32]>)> = Vec::new();
        for i in 0..map.len() {
            let cell = map.cell(i);
            if !map[cell].is_finite() {
                continue;
            }
            encoding.encode(map, cell, &mut scratch);
            let h = patch_hash(&scratch);
            match cache.map.get(&h) {
                Some((input, _)) if same_bits(input, &scratch) => cache.hits += 1,
                Some(_) => {
                    // A hash collision with a different patch: evaluate it alone.
                    uncached.push((cell, scratch.clone().into_boxed_slice()));
                    continue;
                }
                None => match pending.get(&h) {
                    None => {
                        pending.insert(h, batch_hashes.len());
                        batch.extend_from_slice(&scratch);
                        batch_hashes.push(h);
                    }
                    Some(&n) if same_bits(&batch[n * len..(n + 1) * len], &scratch) => {
                        cache.hits += 1
                    }
                    Some(_) => {
                        uncached.push((cell, scratch.clone().into_boxed_slice()));
                        continue;
                    }
                },
            }
            cell_hash.push((cell, h));
        }
        let n_new = batch_hashes.len();
        for (_, input) in &uncached {
            batch.extend_from_slice(input);
        }
        cache.misses = n_new + uncached.len();

        let mut collided: Vec<LocalKernel> = Vec::new();
        if cache.misses > 0 {
            let probs = infer_parallel(model, &batch, cache.misses, len);
            let chunk = a_count * f2;
            for (n, h) in batch_hashes.into_iter().enumerate() {
                let kernel = sparsify(&probs[n * chunk..(n + 1) * chunk], a_count, f2, options);
                cache
                    .map
                    .insert(h, (batch[n * len..(n + 1) * len].into(), kernel));
            }
            for n in n_new..cache.misses {
                collided.push(sparsify(
                    &probs[n * chunk..(n + 1) * chunk],
                    a_count,
                    f2,
                    options,
                ));
            }
        }

        // One table entry per distinct patch.
        let mut placed: FxHashMap<u64, u32> = FxHashMap::default();
        for (cell, h) in cell_hash {
            let id = match placed.get(&h) {
                Some(&id) => id,
                None => {
                    let Some((_, kernel)) = cache.map.get(&h) else {
                        continue;
                    };
                    let id = builder.push(kernel);
                    placed.insert(h, id);
                    id
                }
            };
            builder.assign(cell, id);
        }
        for ((cell, _), kernel) in uncached.iter().zip(&collided) {
            let id = builder.push(kernel);
            builder.assign(*cell, id);
        }
        builder.finish()
    }
}

/// Per-action costs for a model's action set (loading checked that it has one
/// whose size matches the network's output).
fn action_costs(model: &CapabilityModel) -> Vec<f32> {
    match model.action_set() {
        Some(set) => set.actions.iter().map(|a| a.cost).collect(),
        None => vec![1.0; model.num_actions()],
    }
}

/// Runs the network over `n` patches, split across the machine's cores.
fn infer_parallel(model: &CapabilityModel, inputs: &[f32], n: usize, len: usize) -> Vec<f32> {
    // Bounded working memory however large the map: chunks of 16k patches.
    const CHUNK: usize = 16_384;
    if n > CHUNK {
        return inputs
            .chunks(CHUNK * len)
            .flat_map(|c| infer_parallel(model, c, c.len() / len, len))
            .collect();
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(8);
    if n < 2048 || threads == 1 {
        return model.probabilities(inputs, n);
    }
    let per = n.div_ceil(threads);
    let parts: Vec<Vec<f32>> = std::thread::scope(|s| {
        let handles: Vec<_> = inputs
            .chunks(per * len)
            .map(|chunk| s.spawn(move || model.probabilities(chunk, chunk.len() / len)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    parts.concat()
}

/// Drops small probabilities and renormalises, per action.
fn sparsify(probs: &[f32], actions: usize, f2: usize, options: KernelOptions) -> LocalKernel {
    let mut kernel = LocalKernel {
        starts: vec![0],
        entries: Vec::new(),
    };
    for a in 0..actions {
        let row = &probs[a * f2..(a + 1) * f2];
        let start = kernel.entries.len();
        let mut sum = 0.0;
        for (k, &p) in row.iter().enumerate() {
            if p >= options.prune_below {
                kernel.entries.push((k as u8, p));
                sum += p;
            }
        }
        if sum <= 0.0 {
            // Nothing confident: keep the single most likely outcome.
            let k = super::most_likely(row.iter().copied().enumerate()).unwrap_or(f2 / 2);
            kernel.entries.push((k as u8, 1.0));
        } else {
            for e in &mut kernel.entries[start..] {
                e.1 /= sum;
            }
        }
        kernel.starts.push(kernel.entries.len() as u16);
    }
    kernel
}

struct Builder {
    rows: usize,
    cols: usize,
    radius: usize,
    actions: usize,
    kernel_of: Vec<u32>,
    starts: Vec<u32>,
    delta: Vec<i32>,
    prob: Vec<f32>,
    p_self: Vec<f32>,
    action_cost: Vec<f32>,
}

impl Builder {
    fn new(map: &HeightMap, radius: usize, costs: &[f32]) -> Self {
        let (pr, pc) = (map.rows() + 2 * radius, map.cols() + 2 * radius);
        Self {
            rows: map.rows(),
            cols: map.cols(),
            radius,
            actions: costs.len(),
            kernel_of: vec![NOT_A_STATE; pr * pc],
            starts: vec![0],
            delta: Vec::new(),
            prob: Vec::new(),
            p_self: Vec::new(),
            action_cost: costs.to_vec(),
        }
    }

    /// Interns `kernel` by content and assigns it to `cell`.
    fn place(&mut self, cell: Cell, kernel: &LocalKernel, interned: &mut FxHashMap<Vec<u32>, u32>) {
        let key: Vec<u32> = kernel
            .starts
            .iter()
            .map(|&s| s as u32)
            .chain(
                kernel
                    .entries
                    .iter()
                    .flat_map(|&(k, p)| [k as u32, p.to_bits()]),
            )
            .collect();
        let id = match interned.get(&key) {
            Some(&id) => id,
            None => {
                let id = self.push(kernel);
                interned.insert(key, id);
                id
            }
        };
        self.assign(cell, id);
    }

    /// Appends `kernel` to the table; returns its id.
    fn push(&mut self, kernel: &LocalKernel) -> u32 {
        let f = 2 * self.radius + 1;
        let pc = (self.cols + 2 * self.radius) as i32;
        let id = (self.p_self.len() / self.actions.max(1)) as u32;
        let centre = (f * f / 2) as u8;
        for a in 0..self.actions {
            let mut stay = 0.0;
            for &(k, p) in &kernel.entries[kernel.starts[a] as usize..kernel.starts[a + 1] as usize]
            {
                if k == centre {
                    stay += p;
                } else {
                    let dr = (k as usize / f) as i32 - self.radius as i32;
                    let dc = (k as usize % f) as i32 - self.radius as i32;
                    self.delta.push(dr * pc + dc);
                    self.prob.push(p);
                }
            }
            self.p_self.push(stay);
            self.starts.push(self.delta.len() as u32);
        }
        id
    }

    /// Gives `cell` the kernel `id`.
    fn assign(&mut self, cell: Cell, id: u32) {
        let pc = self.cols + 2 * self.radius;
        self.kernel_of[(cell.row + self.radius) * pc + cell.col + self.radius] = id;
    }

    fn finish(self) -> Kernels {
        Kernels {
            rows: self.rows,
            cols: self.cols,
            radius: self.radius,
            num_actions: self.actions,
            kernel_of: self.kernel_of,
            starts: self.starts,
            delta: self.delta,
            prob: self.prob,
            p_self: self.p_self,
            action_cost: self.action_cost,
        }
    }
}
