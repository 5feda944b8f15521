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
}
