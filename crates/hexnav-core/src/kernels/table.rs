//! The kernel table: sparse per-action outcome lists for each distinct
//! patch, and the builder that interns them into a grid's kernels.

use super::*;

/// Sparse kernels of many patches in two flat arrays: patch `p`, action `a`
/// owns `entries[starts[p * A + a]..starts[p * A + a + 1]]`, each entry a
/// `(neighbour index k in the F x F patch, probability)`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SparseKernels {
    pub(super) actions: usize,
    pub(super) starts: Vec<u32>,
    pub(super) entries: Vec<(u8, f32)>,
}

impl SparseKernels {
    pub(super) fn new(actions: usize) -> Self {
        Self {
            actions,
            starts: vec![0],
            entries: Vec::new(),
        }
    }

    pub(super) fn len(&self) -> usize {
        (self.starts.len() - 1) / self.actions.max(1)
    }

    pub(super) fn clear(&mut self) {
        self.starts.truncate(1);
        self.entries.clear();
    }

    /// Closes the current action's entry list.
    pub(super) fn end_action(&mut self) {
        self.starts.push(self.entries.len() as u32);
    }

    /// The kernel of patch `p`.
    pub(super) fn get(&self, p: usize) -> KernelView<'_> {
        KernelView {
            starts: &self.starts[p * self.actions..=(p + 1) * self.actions],
            entries: &self.entries,
        }
    }

    /// Appends every patch of `other`.
    pub(super) fn append(&mut self, other: &SparseKernels) {
        let base = self.entries.len() as u32;
        self.entries.extend_from_slice(&other.entries);
        self.starts
            .extend(other.starts[1..].iter().map(|&s| s + base));
    }

    /// Drops small probabilities of one network answer (`A x F²` softmax
    /// outputs) and renormalises, per action; appends the result.
    pub(super) fn push_pruned(&mut self, probs: &[f32], f2: usize, options: KernelOptions) {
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
                let k = crate::most_likely(row.iter().copied().enumerate()).unwrap_or(f2 / 2);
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
pub(super) struct KernelView<'a> {
    pub(super) starts: &'a [u32],
    pub(super) entries: &'a [(u8, f32)],
}

impl KernelView<'_> {
    pub(super) fn action(&self, a: usize) -> &[(u8, f32)] {
        &self.entries[self.starts[a] as usize..self.starts[a + 1] as usize]
    }
}

pub(super) struct Builder {
    pub(super) rows: usize,
    pub(super) cols: usize,
    pub(super) radius: usize,
    pub(super) actions: usize,
    pub(super) kernel_of: Vec<u32>,
    pub(super) starts: Vec<u32>,
    pub(super) delta: Vec<i32>,
    pub(super) prob: Vec<f32>,
    pub(super) p_self: Vec<f32>,
    pub(super) action_cost: Vec<f32>,
}

impl Builder {
    pub(super) fn new(map: &HeightMap, radius: usize, costs: &[f32]) -> Self {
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
    pub(super) fn place(
        &mut self,
        cell: Cell,
        kernel: KernelView,
        interned: &mut FxHashMap<Vec<u32>, u32>,
    ) {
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
    pub(super) fn push(&mut self, kernel: KernelView) -> u32 {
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
    pub(super) fn assign(&mut self, cell: Cell, id: u32) {
        let pc = self.cols + 2 * self.radius;
        self.kernel_of[(cell.row + self.radius) * pc + cell.col + self.radius] = id;
    }

    pub(super) fn finish(self) -> Kernels {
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
