//! The capability module `f`: an MLP from the `F x F` patch around a cell
//! (heights relative to the centre, plus a ground/known mask) to, for every
//! action, a softmax distribution over the `F x F` neighbourhood: `P(s'|s,a)`.
//!
//! Inference here is plain `sgemm` on exported weights (no ML framework in the
//! core); training lives in [`hexnav_train`] and writes the same format.

use std::collections::HashMap;

use crate::CoreError;
use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;

use super::actions::ActionSet;
use super::grid::{Cell, HeightMap};

mod mlp;
mod weights;

pub use weights::serialize_f32;

pub use mlp::*;

/// Widest layer a weight file may have.
const MAX_WIDTH: usize = 4096;

/// The weight file format tag stored in the metadata.
pub const FORMAT: &str = "hexnav-capability-v1";

/// How a cell's neighbourhood becomes the network input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchEncoding {
    /// Patch side `F` (odd).
    pub size: usize,
    /// Relative heights are divided by this (metres per input unit).
    pub height_scale_m: f32,
    /// Scaled heights are clipped to `[-clip, clip]`.
    pub clip: f32,
}

impl PatchEncoding {
    /// Length of one encoded patch: `F^2` heights then `F^2` mask values.
    pub fn input_len(&self) -> usize {
        2 * self.size * self.size
    }

    /// Index in the `F x F` patch around `from` of the cell `to` (a
    /// neighbour within the radius).
    pub fn index_of(&self, from: Cell, to: Cell) -> usize {
        let r = self.radius() as i64;
        ((to.row as i64 - from.row as i64 + r) * self.size as i64
            + (to.col as i64 - from.col as i64 + r)) as usize
    }

    /// Patch radius `F / 2`.
    pub fn radius(&self) -> usize {
        self.size / 2
    }

    /// Encodes the patch centred on `cell` into `out` (`input_len` values).
    /// Cells outside the map or without ground get height `+clip` (like a wall
    /// too high to climb) and mask 0; if the centre has no ground the whole
    /// mask is 0.
    pub fn encode(&self, map: &HeightMap, cell: Cell, out: &mut [f32]) {
        self.encode_level(map, cell, &[], out);
    }

    /// [`encode`](Self::encode), except that the neighbours flagged in
    /// `level` (row-major, one flag a cell; empty = none) read as ground
    /// level with the centre, whatever their height: cells nobody has seen,
    /// whose own steps the caller decides, so that what a seen cell's
    /// kernel says does not hang on the height they were filled with.
    pub fn encode_level(&self, map: &HeightMap, cell: Cell, level: &[bool], out: &mut [f32]) {
        let f = self.size;
        let r = self.radius() as i32;
        let (values, mask) = out.split_at_mut(f * f);
        let centre = map[cell];
        for i in 0..f {
            for j in 0..f {
                let k = i * f + j;
                let h = cell
                    .offset(i as i32 - r, j as i32 - r, map.rows(), map.cols())
                    .map(|c| {
                        let unseen = c != cell && level.get(map.index(c)).copied().unwrap_or(false);
                        if unseen {
                            centre
                        } else {
                            map[c]
                        }
                    })
                    .filter(|h| h.is_finite() && centre.is_finite());
                match h {
                    Some(h) => {
                        values[k] =
                            ((h - centre) / self.height_scale_m).clamp(-self.clip, self.clip);
                        mask[k] = 1.0;
                    }
                    None => {
                        // No ground reads as an unclimbable wall, flagged by the mask.
                        values[k] = self.clip;
                        mask[k] = 0.0;
                    }
                }
            }
        }
    }
}

/// How the height scale of the patch encoding is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeightScale {
    /// Divide relative heights by this fraction of the map's climb limit
    /// (terrain benchmark: one network serves every limit; the limit sits at
    /// `1 / fraction` input units). For mazes heights are all 0.
    MaxClimb(f32),
    /// A fixed scale in metres (the hexapod, whose limits are fixed).
    Metres(f32),
}

/// Everything a weight file records about what it was trained for.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelMeta {
    /// `maze`, `terrain` or `hexapod`.
    pub environment: String,
    /// `news`, `moore` or `hexapod`.
    pub mechanism: String,
    /// Comma-separated action names in output order.
    pub actions: String,
    /// Patch side `F`.
    pub patch_size: usize,
    /// Grid resolution the weights assume, metres per cell (`None` = unitless
    /// benchmark grids).
    pub resolution_m: Option<f32>,
    /// Input height normalisation.
    pub height_scale: HeightScale,
    /// Input clip after scaling.
    pub clip: f32,
    /// Free-form training facts (steps, seed, held-out accuracy, ...).
    pub training: Vec<(String, String)>,
}

/// A trained capability module: its metadata and network.
#[derive(Debug, Clone, PartialEq)]
pub struct CapabilityModel {
    /// What it was trained for.
    pub meta: ModelMeta,
    /// The network.
    pub mlp: Mlp,
}

impl CapabilityModel {
    /// The action set the weights predict for (from the mechanism and, for
    /// the hexapod, the resolution); `None` if the metadata names neither.
    pub fn action_set(&self) -> Option<ActionSet> {
        match (self.meta.mechanism.as_str(), self.meta.resolution_m) {
            ("news", _) => Some(ActionSet::news()),
            ("moore", _) => Some(ActionSet::moore()),
            ("hexapod", Some(r)) => Some(ActionSet::hexapod(r)),
            _ => None,
        }
    }

    /// Number of actions the network predicts for.
    pub fn num_actions(&self) -> usize {
        self.meta.actions.split(',').count()
    }

    /// The patch encoding for a map whose climb limit (terrain) is `max_climb_m`.
    pub fn encoding(&self, max_climb_m: f32) -> PatchEncoding {
        PatchEncoding {
            size: self.meta.patch_size,
            height_scale_m: match self.meta.height_scale {
                HeightScale::MaxClimb(fraction) => {
                    if max_climb_m.is_finite() && max_climb_m > 0.0 {
                        max_climb_m * fraction
                    } else {
                        1.0
                    }
                }
                HeightScale::Metres(s) => s,
            },
            clip: self.meta.clip,
        }
    }

    /// Checks that these weights serve `environment` with `actions` on cells of
    /// `resolution_m` (ignored for unitless benchmark grids).
    pub fn check_compatible(
        &self,
        environment: &str,
        actions: &ActionSet,
        resolution_m: Option<f32>,
    ) -> Result<(), CoreError> {
        if self.meta.environment != environment {
            return Err(CoreError::WeightMismatch {
                what: "environment",
                found: self.meta.environment.clone(),
                expected: environment.into(),
            });
        }
        if self.meta.actions != actions.names() {
            return Err(CoreError::WeightMismatch {
                what: "action set",
                found: self.meta.actions.clone(),
                expected: actions.names(),
            });
        }
        if let (Some(have), Some(want)) = (self.meta.resolution_m, resolution_m) {
            if (have - want).abs().is_nan() || (have - want).abs() > 1e-6 {
                return Err(CoreError::WeightMismatch {
                    what: "resolution_m",
                    found: have.to_string(),
                    expected: want.to_string(),
                });
            }
        }
        Ok(())
    }

    /// [`probabilities`](Self::probabilities) averaged over the symmetries
    /// of the square that the action set is closed under: each rotated or
    /// mirrored patch is evaluated and its answer mapped back. The network
    /// was trained under the same symmetries, so this is the same function
    /// with the residue of what one orientation got wrong averaged away.
    pub fn probabilities_symmetrised(&self, inputs: &[f32], n: usize) -> Vec<f32> {
        let f = self.meta.patch_size;
        let f2 = f * f;
        let a_count = self.num_actions();
        let tables = match self.action_set() {
            Some(set) if set.len() == a_count => set.symmetries(f),
            _ => Vec::new(),
        };
        if tables.len() <= 1 || n == 0 {
            return self.probabilities(inputs, n);
        }
        let len = inputs.len() / n;
        let mut sum = vec![0.0f32; n * a_count * f2];
        let mut moved = vec![0.0f32; inputs.len()];
        for (perm, amap) in &tables {
            for (src, dst) in inputs.chunks_exact(len).zip(moved.chunks_exact_mut(len)) {
                for k in 0..f2 {
                    dst[perm[k]] = src[k];
                    dst[f2 + perm[k]] = src[f2 + k];
                }
            }
            let p = self.probabilities(&moved, n);
            for (acc, got) in sum
                .chunks_exact_mut(a_count * f2)
                .zip(p.chunks_exact(a_count * f2))
            {
                for a in 0..a_count {
                    let row = &got[amap[a] * f2..(amap[a] + 1) * f2];
                    for k in 0..f2 {
                        acc[a * f2 + k] += row[perm[k]];
                    }
                }
            }
        }
        let scale = 1.0 / tables.len() as f32;
        for v in &mut sum {
            *v *= scale;
        }
        sum
    }

    /// Transition probabilities for `n` encoded patches: `n x A x F^2`, each
    /// action's row a softmax over the neighbourhood.
    pub fn probabilities(&self, inputs: &[f32], n: usize) -> Vec<f32> {
        let f2 = self.meta.patch_size * self.meta.patch_size;
        let mut out = self.mlp.forward(inputs, n);
        for group in out.chunks_exact_mut(f2) {
            let max = group.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0.0;
            for v in group.iter_mut() {
                // The max term is 1, so terms below 2^-24 (x < -16.7) cannot
                // change the f32 sum: skip their exp (exact, and most are).
                let x = *v - max;
                *v = if x < -17.0 { 0.0 } else { x.exp() };
                sum += *v;
            }
            for v in group.iter_mut() {
                *v /= sum;
            }
        }
        out
    }
}
