//! Overrides: chosen (cell, action) outcomes replaced by certain moves or
//! stays, new kernels shared when equal.

use super::*;

impl Kernels {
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
        let mut interned: FxHashMap<u64, u32> = FxHashMap::default();
        let mut by_class: FxHashMap<u64, u32> = FxHashMap::default();
        let mut new = NewKernel::default();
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
            if !new.build(self, k, |a| outcome(cell, a)) {
                continue;
            }
            let hash = new.hash();
            let id = match interned.get(&hash) {
                Some(&id) if new.equals(self, id) => id,
                _ => {
                    let id = new.push_into(self);
                    interned.entry(hash).or_insert(id);
                    id
                }
            };
            self.kernel_of[p] = id;
            if let Some(c) = key {
                by_class.insert(c, id);
            }
        }
    }
}

/// A kernel being built by an override: per action a range of `entries`
/// (offset, probability) and the probability of staying.
#[derive(Default)]
struct NewKernel {
    rows: Vec<(usize, usize, f32)>,
    entries: Vec<(i32, f32)>,
}

impl NewKernel {
    /// Kernel `k` with `outcome` applied; whether any action changed.
    fn build(
        &mut self,
        kernels: &Kernels,
        k: u32,
        outcome: impl Fn(usize) -> Option<Option<(i32, i32)>>,
    ) -> bool {
        let a_count = kernels.num_actions;
        let pc = kernels.padded_cols() as i32;
        self.rows.clear();
        self.entries.clear();
        let mut changed = false;
        for a in 0..a_count {
            let ka = k as usize * a_count + a;
            let first = self.entries.len();
            let p_self = match outcome(a) {
                Some(Some((dr, dc))) => {
                    self.entries.push((dr * pc + dc, 1.0));
                    changed = true;
                    0.0
                }
                Some(None) => {
                    changed = true;
                    1.0
                }
                None => {
                    for e in kernels.starts[ka] as usize..kernels.starts[ka + 1] as usize {
                        self.entries.push((kernels.delta[e], kernels.prob[e]));
                    }
                    kernels.p_self[ka]
                }
            };
            self.rows.push((first, self.entries.len(), p_self));
        }
        changed
    }

    fn hash(&self) -> u64 {
        let mut hasher = FxHasher::default();
        for &(a, b, p_self) in &self.rows {
            (b - a, p_self.to_bits()).hash(&mut hasher);
        }
        for &(d, pr) in &self.entries {
            (d, pr.to_bits()).hash(&mut hasher);
        }
        hasher.finish()
    }

    /// Whether kernel `id` of `kernels` is this one, bit for bit.
    fn equals(&self, kernels: &Kernels, id: u32) -> bool {
        let a_count = kernels.num_actions;
        self.rows
            .iter()
            .enumerate()
            .all(|(a, &(first, end, p_self))| {
                let ka = id as usize * a_count + a;
                let (s0, s1) = (kernels.starts[ka] as usize, kernels.starts[ka + 1] as usize);
                kernels.p_self[ka].to_bits() == p_self.to_bits()
                    && s1 - s0 == end - first
                    && (s0..s1).zip(first..end).all(|(e, i)| {
                        kernels.delta[e] == self.entries[i].0
                            && kernels.prob[e].to_bits() == self.entries[i].1.to_bits()
                    })
            })
    }

    /// Appends this kernel to `kernels`; its id.
    fn push_into(&self, kernels: &mut Kernels) -> u32 {
        let id = kernels.num_kernels() as u32;
        for &(first, end, p_self) in &self.rows {
            for &(d, pr) in &self.entries[first..end] {
                kernels.delta.push(d);
                kernels.prob.push(pr);
            }
            kernels.starts.push(kernels.delta.len() as u32);
            kernels.p_self.push(p_self);
        }
        id
    }
}
