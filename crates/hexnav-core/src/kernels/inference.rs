//! The capability module over a whole grid: one network evaluation per
//! distinct patch, on every core, pruned on the same threads, and the patch
//! cache that keeps them across replans.

use super::*;

/// Network answers by patch, kept across replans: a patch seen before is
/// never evaluated again.
#[derive(Debug, Default)]
pub struct PatchCache {
    /// Patch hash -> slot.
    pub(super) index: FxHashMap<u64, u32>,
    /// Encoded patches by slot (`input_len` floats each).
    pub(super) inputs: Vec<f32>,
    /// Kernels by slot.
    pub(super) kernels: Option<SparseKernels>,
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

    pub(super) fn clear(&mut self) {
        self.index.clear();
        self.inputs.clear();
        self.kernels = None;
    }
}

/// Upper bound on cached patches before the cache is cleared (131,072:
/// about three 200 x 200 windows of distinct patches, some 60 MB).
pub(super) const CACHE_LIMIT: usize = 1 << 17;

pub(super) fn patch_hash(input: &[f32]) -> u64 {
    let mut h = FxHasher::default();
    for v in input {
        h.write_u32(v.to_bits());
    }
    h.finish()
}

pub(super) fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Per-action costs for a model's action set (loading checked that it has one
/// whose size matches the network's output).
pub(super) fn action_costs(model: &CapabilityModel) -> Vec<f32> {
    match model.action_set() {
        Some(set) => set.actions.iter().map(|a| a.cost).collect(),
        None => vec![1.0; model.num_actions()],
    }
}

/// Runs the network over `n` patches, split across the machine's cores, and
/// prunes its answers into sparse kernels on the same threads.
pub(super) fn infer_sparse(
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
