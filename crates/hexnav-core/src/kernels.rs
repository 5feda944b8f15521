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

use std::hash::{Hash, Hasher};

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
    /// Where to average the network over the symmetries of the square.
    pub symmetrise: Symmetrise,
}

/// Averaging the capability module over the 8 symmetries of the square.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Symmetrise {
    /// One evaluation per patch.
    #[default]
    Off,
    /// Patches whose plain answer has a probability between
    /// [`UNCERTAIN_BAND`]'s bounds get all 8 evaluations; confident ones 1.
    Uncertain,
    /// Every patch gets 8 evaluations.
    All,
}

/// A patch is uncertain if any of its outcome probabilities lies strictly
/// between these.
pub const UNCERTAIN_BAND: (f32, f32) = (1e-4, 1.0 - 1e-4);

impl Default for KernelOptions {
    fn default() -> Self {
        Self {
            prune_below: 0.02,
            symmetrise: Symmetrise::Off,
        }
    }
}

/// Sparse kernels of many patches in two flat arrays: patch `p`, action `a`
/// owns `entries[starts[p * A + a]..starts[p * A + a + 1]]`, each entry a
/// `(neighbour index k in the F x F patch, probability)`.
#[derive(Debug, Clone, PartialEq)]
struct SparseKernels {
    actions: usize,
    starts: Vec<u32>,
    entries: Vec<(u8, f32)>,
}

impl SparseKernels {
    fn new(actions: usize) -> Self {
        Self {
            actions,
            starts: vec![0],
            entries: Vec::new(),
        }
    }

    fn len(&self) -> usize {
        (self.starts.len() - 1) / self.actions.max(1)
    }

    fn clear(&mut self) {
        self.starts.truncate(1);
        self.entries.clear();
    }

    /// Closes the current action's entry list.
    fn end_action(&mut self) {
        self.starts.push(self.entries.len() as u32);
    }

    /// The kernel of patch `p`.
    fn get(&self, p: usize) -> KernelView<'_> {
        KernelView {
            starts: &self.starts[p * self.actions..=(p + 1) * self.actions],
            entries: &self.entries,
        }
    }

    /// Appends every patch of `other`.
    fn append(&mut self, other: &SparseKernels) {
        let base = self.entries.len() as u32;
        self.entries.extend_from_slice(&other.entries);
        self.starts
            .extend(other.starts[1..].iter().map(|&s| s + base));
    }

    /// Drops small probabilities of one network answer (`A x F²` softmax
    /// outputs) and renormalises, per action; appends the result.
    fn push_pruned(&mut self, probs: &[f32], f2: usize, options: KernelOptions) {
        for row in probs.chunks_exact(f2).take(self.actions) {
            let start = self.entries.len();
            let mut sum = 0.0;
            for (k, &p) in row.iter().enumerate() {
                if p >= options.prune_below {
                    self.entries.push((k as u8, p));
                    sum += p;
                }
            }
            if sum <= 0.0 {
                // Nothing confident: keep the single most likely outcome.
                let k = super::most_likely(row.iter().copied().enumerate()).unwrap_or(f2 / 2);
                self.entries.push((k as u8, 1.0));
            } else {
                for e in &mut self.entries[start..] {
                    e.1 /= sum;
                }
            }
            self.end_action();
        }
    }
}

/// One patch's kernel: action `a` owns `entries[starts[a]..starts[a + 1]]`.
#[derive(Debug, Clone, Copy)]
struct KernelView<'a> {
    starts: &'a [u32],
    entries: &'a [(u8, f32)],
}

impl KernelView<'_> {
    fn action(&self, a: usize) -> &[(u8, f32)] {
        &self.entries[self.starts[a] as usize..self.starts[a + 1] as usize]
    }
}

/// Network answers by patch, kept across replans: a patch seen before is
/// never evaluated again.
#[derive(Debug, Default)]
pub struct PatchCache {
    /// Patch hash -> slot.
    index: FxHashMap<u64, u32>,
    /// Encoded patches by slot (`input_len` floats each).
    inputs: Vec<f32>,
    /// Kernels by slot.
    kernels: Option<SparseKernels>,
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
        self.index.len()
    }

    /// True if nothing is cached.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    fn clear(&mut self) {
        self.index.clear();
        self.inputs.clear();
        self.kernels = None;
    }
}

/// Upper bound on cached patches before the cache is cleared (131,072:
/// about three 200 x 200 windows of distinct patches, some 60 MB).
const CACHE_LIMIT: usize = 1 << 17;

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

    /// Gives `cells` new kernels in which `outcome(cell, action)` decides
    /// the actions it returns `Some` for: `Some(Some((drow, dcol)))` moves
    /// there with certainty, `Some(None)` stays with certainty; `None`
    /// keeps what the capability module said. Cells that are not states
    /// are left alone. Identical new kernels are shared.
    pub fn override_outcomes(
        &mut self,
        cells: &[Cell],
        outcome: impl Fn(Cell, usize) -> Option<Option<(i32, i32)>>,
    ) {
        self.override_outcomes_keyed(cells, |_| None, outcome)
    }

    /// [`override_outcomes`](Self::override_outcomes) with a shortcut: cells
    /// for which `class` gives the same key get the same new kernel, built
    /// once (the caller promises `outcome` then answers `Some` for every
    /// action alike, so the module's kernel does not matter).
    pub fn override_outcomes_keyed(
        &mut self,
        cells: &[Cell],
        class: impl Fn(Cell) -> Option<u64>,
        outcome: impl Fn(Cell, usize) -> Option<Option<(i32, i32)>>,
    ) {
        let a_count = self.num_actions;
        let pc = self.padded_cols() as i64;
        let mut interned: FxHashMap<u64, u32> = FxHashMap::default();
        let mut by_class: FxHashMap<u64, u32> = FxHashMap::default();
        let mut rows: Vec<(usize, usize, f32)> = Vec::with_capacity(a_count);
        let mut entries: Vec<(i32, f32)> = Vec::new();
        for &cell in cells {
            if cell.row >= self.rows || cell.col >= self.cols {
                continue;
            }
            let p = self.padded_index(cell);
            let k = self.kernel_of[p];
            if k == NOT_A_STATE {
                continue;
            }
            let key = class(cell);
            if let Some(id) = key.and_then(|key| by_class.get(&key)) {
                self.kernel_of[p] = *id;
                continue;
            }
            // The new kernel: per action a range of `entries` and p_self.
            rows.clear();
            entries.clear();
            let mut changed = false;
            for a in 0..a_count {
                let ka = k as usize * a_count + a;
                let first = entries.len();
                let p_self = match outcome(cell, a) {
                    Some(Some((dr, dc))) => {
                        entries.push((dr * pc as i32 + dc, 1.0));
                        changed = true;
                        0.0
                    }
                    Some(None) => {
                        changed = true;
                        1.0
                    }
                    None => {
                        for e in self.starts[ka] as usize..self.starts[ka + 1] as usize {
                            entries.push((self.delta[e], self.prob[e]));
                        }
                        self.p_self[ka]
                    }
                };
                rows.push((first, entries.len(), p_self));
            }
            if !changed {
                continue;
            }
            let mut hasher = FxHasher::default();
            for &(a, b, p_self) in &rows {
                (b - a, p_self.to_bits()).hash(&mut hasher);
            }
            for &(d, pr) in &entries {
                (d, pr.to_bits()).hash(&mut hasher);
            }
            let key = hasher.finish();
            let same = |id: u32| {
                rows.iter().enumerate().all(|(a, &(first, end, p_self))| {
                    let ka = id as usize * a_count + a;
                    let (s0, s1) = (self.starts[ka] as usize, self.starts[ka + 1] as usize);
                    self.p_self[ka].to_bits() == p_self.to_bits()
                        && s1 - s0 == end - first
                        && (s0..s1).zip(first..end).all(|(e, i)| {
                            self.delta[e] == entries[i].0
                                && self.prob[e].to_bits() == entries[i].1.to_bits()
                        })
                })
            };
            let id = match interned.get(&key) {
                Some(&id) if same(id) => id,
                _ => {
                    let id = self.num_kernels() as u32;
                    for &(first, end, p_self) in &rows {
                        for &(d, pr) in &entries[first..end] {
                            self.delta.push(d);
                            self.prob.push(pr);
                        }
                        self.starts.push(self.delta.len() as u32);
                        self.p_self.push(p_self);
                    }
                    interned.entry(key).or_insert(id);
                    id
                }
            };
            self.kernel_of[p] = id;
            if let Some(c) = class(cell) {
                by_class.insert(c, id);
            }
        }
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
        let mut kernel = SparseKernels::new(dynamics.actions.len());
        for i in 0..map.len() {
            let cell = map.cell(i);
            if !map[cell].is_finite() {
                continue;
            }
            kernel.clear();
            for a in 0..dynamics.actions.len() {
                for (to, p) in dynamics.transition(map, cell, a) {
                    let k = (to.row + radius - cell.row) * f + (to.col + radius - cell.col);
                    kernel.entries.push((k as u8, p));
                }
                kernel.end_action();
            }
            builder.place(cell, kernel.get(0), &mut interned);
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
        Self::from_model_except(map, model, max_climb_m, options, cache, &[], &[])
    }

    /// [`from_model`](Self::from_model), except that the cells flagged in
    /// `placeholder` (row-major, one flag a cell; empty = none) are states
    /// that share one kernel in which no action moves, and their patches are
    /// neither encoded nor evaluated: for cells whose every action the
    /// caller overrides (unknown ground, say), the module's answer would be
    /// thrown away. The cells flagged in `level` read as level with the
    /// centre of every other cell's patch ([`encode_level`](crate::capability::PatchEncoding::encode_level)).
    #[allow(clippy::too_many_arguments)]
    pub fn from_model_except(
        map: &HeightMap,
        model: &CapabilityModel,
        max_climb_m: f32,
        options: KernelOptions,
        cache: &mut PatchCache,
        placeholder: &[bool],
        level: &[bool],
    ) -> Self {
        let encoding = model.encoding(max_climb_m);
        let radius = encoding.radius();
        let a_count = model.num_actions();
        let len = encoding.input_len();
        let mut builder = Builder::new(map, radius, &action_costs(model));
        if cache.index.len() > CACHE_LIMIT
            || cache.kernels.as_ref().is_some_and(|k| k.actions != a_count)
        {
            cache.clear();
        }
        let old_slots = cache.index.len();
        cache.hits = 0;
        cache.misses = 0;

        // Encode every state's patch; new distinct patches get the next slots.
        let mut scratch = vec![0.0f32; len];
        let mut cell_slot: Vec<(Cell, u32)> = Vec::with_capacity(map.len());
        let mut collided: Vec<(Cell, Vec<f32>)> = Vec::new();
        let mut placeholders: Vec<Cell> = Vec::new();
        for i in 0..map.len() {
            let cell = map.cell(i);
            if !map[cell].is_finite() {
                continue;
            }
            if placeholder.get(i).copied().unwrap_or(false) {
                placeholders.push(cell);
                continue;
            }
            encoding.encode_level(map, cell, level, &mut scratch);
            let h = patch_hash(&scratch);
            let next = cache.index.len() as u32;
            let slot = *cache.index.entry(h).or_insert(next);
            if slot == next {
                cache.inputs.extend_from_slice(&scratch);
            } else {
                let s = slot as usize;
                if !same_bits(&cache.inputs[s * len..(s + 1) * len], &scratch) {
                    // A hash collision with a different patch: evaluate it alone.
                    collided.push((cell, scratch.clone()));
                    continue;
                }
                if s < old_slots {
                    cache.hits += 1;
                }
            }
            cell_slot.push((cell, slot));
        }
        let new_slots = cache.index.len() - old_slots;
        cache.misses = new_slots + collided.len();
        let fresh = infer_sparse(model, &cache.inputs[old_slots * len..], new_slots, options);
        let kernels = cache
            .kernels
            .get_or_insert_with(|| SparseKernels::new(a_count));
        kernels.append(&fresh);

        // One table entry per distinct patch.
        let mut placed = vec![NOT_A_STATE; kernels.len()];
        for (cell, slot) in cell_slot {
            let id = &mut placed[slot as usize];
            if *id == NOT_A_STATE {
                *id = builder.push(kernels.get(slot as usize));
            }
            builder.assign(cell, *id);
        }
        for (cell, input) in &collided {
            let alone = infer_sparse(model, input, 1, options);
            let id = builder.push(alone.get(0));
            builder.assign(*cell, id);
        }
        if !placeholders.is_empty() {
            let centre = ((2 * radius + 1) * (2 * radius + 1) / 2) as u8;
            let entries = vec![(centre, 1.0f32); a_count];
            let starts: Vec<u32> = (0..=a_count as u32).collect();
            let id = builder.push(KernelView {
                starts: &starts,
                entries: &entries,
            });
            for cell in placeholders {
                builder.assign(cell, id);
            }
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

/// Runs the network over `n` patches, split across the machine's cores, and
/// prunes its answers into sparse kernels on the same threads.
fn infer_sparse(
    model: &CapabilityModel,
    inputs: &[f32],
    n: usize,
    options: KernelOptions,
) -> SparseKernels {
    let mut out = SparseKernels::new(model.num_actions());
    if n == 0 {
        return out;
    }
    let len = inputs.len() / n;
    let f2 = model.meta.patch_size * model.meta.patch_size;
    // Bounded working memory however large the map: blocks of 4k patches.
    const BLOCK: usize = 4096;
    let run = |part: &[f32]| {
        let mut sparse = SparseKernels::new(model.num_actions());
        for block in part.chunks(BLOCK * len) {
            let count = block.len() / len;
            let probs = match options.symmetrise {
                Symmetrise::Off => model.probabilities(block, count),
                Symmetrise::All => model.probabilities_symmetrised(block, count),
                Symmetrise::Uncertain => {
                    let mut probs = model.probabilities(block, count);
                    let chunk = model.num_actions() * f2;
                    let (lo, hi) = UNCERTAIN_BAND;
                    let unsure: Vec<usize> = (0..count)
                        .filter(|&i| {
                            probs[i * chunk..(i + 1) * chunk]
                                .iter()
                                .any(|&p| p > lo && p < hi)
                        })
                        .collect();
                    if !unsure.is_empty() {
                        let inputs: Vec<f32> = unsure
                            .iter()
                            .flat_map(|&i| block[i * len..(i + 1) * len].iter().copied())
                            .collect();
                        let sym = model.probabilities_symmetrised(&inputs, unsure.len());
                        for (k, &i) in unsure.iter().enumerate() {
                            probs[i * chunk..(i + 1) * chunk]
                                .copy_from_slice(&sym[k * chunk..(k + 1) * chunk]);
                        }
                    }
                    probs
                }
            };
            for answer in probs.chunks_exact(model.num_actions() * f2) {
                sparse.push_pruned(answer, f2, options);
            }
        }
        sparse
    };
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(8);
    if n < 2048 || threads == 1 {
        return run(inputs);
    }
    let per = n.div_ceil(threads);
    std::thread::scope(|s| {
        let handles: Vec<_> = inputs
            .chunks(per * len)
            .map(|part| s.spawn(move || run(part)))
            .collect();
        for h in handles {
            out.append(&h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
        }
    });
    out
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
    fn place(&mut self, cell: Cell, kernel: KernelView, interned: &mut FxHashMap<Vec<u32>, u32>) {
        let key: Vec<u32> = (0..self.actions)
            .flat_map(|a| {
                let entries = kernel.action(a);
                std::iter::once(entries.len() as u32)
                    .chain(entries.iter().flat_map(|&(k, p)| [k as u32, p.to_bits()]))
            })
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
    fn push(&mut self, kernel: KernelView) -> u32 {
        let f = 2 * self.radius + 1;
        let pc = (self.cols + 2 * self.radius) as i32;
        let id = (self.p_self.len() / self.actions.max(1)) as u32;
        let centre = (f * f / 2) as u8;
        for a in 0..self.actions {
            let mut stay = 0.0;
            for &(k, p) in kernel.action(a) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::Mechanism;
    use crate::env::{maze, Dynamics};

    #[test]
    fn keyed_overrides_give_the_same_outcomes_as_plain_ones() {
        let (mz, _) = maze::from_ascii("S.....\n.##...\n......\n...#..\n.....G\n").unwrap();
        let base = Kernels::from_dynamics(&mz.heights(), &Dynamics::maze(Mechanism::News));
        let cells: Vec<Cell> = (0..5)
            .flat_map(|r| (0..6).map(move |c| Cell::new(r, c)))
            .collect();
        // Interior cells of column 4 and 5: every action stays, whatever the
        // kernel was; the others keep the module's answer except action 0.
        let fixed = |c: Cell| c.col >= 4 && c.row >= 1 && c.row <= 3;
        let outcome = |c: Cell, a: usize| {
            if fixed(c) {
                Some(None)
            } else if a == 0 {
                Some(Some((0, 1)))
            } else {
                None
            }
        };
        let mut plain = base.clone();
        plain.override_outcomes(&cells, outcome);
        let mut keyed = base.clone();
        keyed.override_outcomes_keyed(&cells, |c| fixed(c).then_some(7), outcome);
        for &c in &cells {
            for a in 0..base.num_actions {
                assert_eq!(plain.outcomes(c, a), keyed.outcomes(c, a), "{c:?} {a}");
            }
        }
        assert!(keyed.num_kernels() <= plain.num_kernels());
    }
}
