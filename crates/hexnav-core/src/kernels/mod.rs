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

mod inference;
mod overrides;
mod table;

pub use inference::*;
use table::*;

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
        let states = encode_states(map, &encoding, cache, placeholder, level);
        let new_slots = cache.index.len() - old_slots;
        cache.misses = new_slots + states.collided.len();
        let fresh = infer_sparse(model, &cache.inputs[old_slots * len..], new_slots, options);
        let kernels = cache
            .kernels
            .get_or_insert_with(|| SparseKernels::new(a_count));
        kernels.append(&fresh);

        // One table entry per distinct patch.
        let mut placed = vec![NOT_A_STATE; kernels.len()];
        for (cell, slot) in states.cell_slot {
            let id = &mut placed[slot as usize];
            if *id == NOT_A_STATE {
                *id = builder.push(kernels.get(slot as usize));
            }
            builder.assign(cell, *id);
        }
        for (cell, input) in &states.collided {
            let alone = infer_sparse(model, input, 1, options);
            let id = builder.push(alone.get(0));
            builder.assign(*cell, id);
        }
        if !states.placeholders.is_empty() {
            let centre = ((2 * radius + 1) * (2 * radius + 1) / 2) as u8;
            let entries = vec![(centre, 1.0f32); a_count];
            let starts: Vec<u32> = (0..=a_count as u32).collect();
            let id = builder.push(KernelView {
                starts: &starts,
                entries: &entries,
            });
            for cell in states.placeholders {
                builder.assign(cell, id);
            }
        }
        builder.finish()
    }
}

/// Every state's patch, encoded and looked up in the cache.
struct EncodedStates {
    /// States whose patch has a cache slot (new patches got the next slots).
    cell_slot: Vec<(Cell, u32)>,
    /// States whose patch collided in hash with a different one, with the
    /// patch: evaluated alone.
    collided: Vec<(Cell, Vec<f32>)>,
    /// States that share the placeholder kernel.
    placeholders: Vec<Cell>,
}

/// Encodes every state's patch; new distinct patches get the next cache
/// slots (their inputs appended to the cache), repeats count as hits.
fn encode_states(
    map: &HeightMap,
    encoding: &crate::capability::PatchEncoding,
    cache: &mut PatchCache,
    placeholder: &[bool],
    level: &[bool],
) -> EncodedStates {
    let len = encoding.input_len();
    let old_slots = cache.index.len();
    cache.hits = 0;
    cache.misses = 0;
    let mut scratch = vec![0.0f32; len];
    let mut out = EncodedStates {
        cell_slot: Vec::with_capacity(map.len()),
        collided: Vec::new(),
        placeholders: Vec::new(),
    };
    for i in 0..map.len() {
        let cell = map.cell(i);
        if !map[cell].is_finite() {
            continue;
        }
        if placeholder.get(i).copied().unwrap_or(false) {
            out.placeholders.push(cell);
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
                out.collided.push((cell, scratch.clone()));
                continue;
            }
            if s < old_slots {
                cache.hits += 1;
            }
        }
        out.cell_slot.push((cell, slot));
    }
    out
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
