//! The capability module `f`: an MLP from the `F x F` patch around a cell
//! (heights relative to the centre, plus a ground/known mask) to, for every
//! action, a softmax distribution over the `F x F` neighbourhood: `P(s'|s,a)`.
//!
//! Inference here is plain `sgemm` on exported weights (no ML framework in the
//! core); training lives in [`hexnav_train`] and writes the same format.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use thiserror::Error;

use super::actions::ActionSet;
use super::grid::{Cell, HeightMap};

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

/// Errors loading or using capability weights.
#[derive(Debug, Error)]
pub enum CapabilityError {
    /// The file is not a safetensors file.
    #[error("not a safetensors weight file: {0}")]
    Format(String),
    /// A required metadata key is missing or malformed.
    #[error("weight metadata: {key}: {problem}")]
    Metadata {
        /// The key.
        key: String,
        /// What is wrong.
        problem: String,
    },
    /// A tensor is missing or has the wrong shape.
    #[error("weight tensor {name}: {problem}")]
    Tensor {
        /// Tensor name.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// The weights were trained for something else.
    #[error("weights were trained for {what} = {found}, but this run needs {expected}")]
    Mismatch {
        /// Which property.
        what: &'static str,
        /// What the file says.
        found: String,
        /// What is needed.
        expected: String,
    },
}

/// One dense layer, `y = W x + b`, `W` row-major `out x in`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Weights, row-major `outputs x inputs` (candle's `Linear` layout).
    pub weight: Vec<f32>,
    /// Biases, `outputs`.
    pub bias: Vec<f32>,
}

/// A ReLU MLP: hidden layers then a linear output layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    /// The layers in order; ReLU after every layer but the last.
    pub layers: Vec<Dense>,
}

impl Mlp {
    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.inputs)
    }

    /// Forward pass for `n` row-major inputs; returns `n x outputs` logits.
    pub fn forward(&self, input: &[f32], n: usize) -> Vec<f32> {
        let mut x = input.to_vec();
        let last = self.layers.len().saturating_sub(1);
        for (li, layer) in self.layers.iter().enumerate() {
            let mut y = vec![0.0f32; n * layer.outputs];
            for row in 0..n {
                y[row * layer.outputs..(row + 1) * layer.outputs].copy_from_slice(&layer.bias);
            }
            // SAFETY: the slices hold n*inputs, outputs*inputs and n*outputs
            // values, matching the dimensions and strides given.
            unsafe {
                matrixmultiply::sgemm(
                    n,
                    layer.inputs,
                    layer.outputs,
                    1.0,
                    x.as_ptr(),
                    layer.inputs as isize,
                    1,
                    layer.weight.as_ptr(),
                    1,
                    layer.inputs as isize,
                    1.0,
                    y.as_mut_ptr(),
                    layer.outputs as isize,
                    1,
                );
            }
            if li != last {
                for v in &mut y {
                    *v = v.max(0.0);
                }
            }
            x = y;
        }
        x
    }
}

/// A trained capability module: its metadata and network.
#[derive(Debug, Clone, PartialEq)]
pub struct CapabilityModel {
    /// What it was trained for.
    pub meta: ModelMeta,
    /// The network.
    pub mlp: Mlp,
}

fn meta_get<'a>(map: &'a HashMap<String, String>, key: &str) -> Result<&'a str, CapabilityError> {
    map.get(key)
        .map(String::as_str)
        .ok_or(CapabilityError::Metadata {
            key: key.into(),
            problem: "missing".into(),
        })
}

fn meta_parse<T: std::str::FromStr>(
    map: &HashMap<String, String>,
    key: &str,
) -> Result<T, CapabilityError> {
    let v = meta_get(map, key)?;
    v.parse().map_err(|_| CapabilityError::Metadata {
        key: key.into(),
        problem: format!("cannot parse {v:?}"),
    })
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
    ) -> Result<(), CapabilityError> {
        if self.meta.environment != environment {
            return Err(CapabilityError::Mismatch {
                what: "environment",
                found: self.meta.environment.clone(),
                expected: environment.into(),
            });
        }
        if self.meta.actions != actions.names() {
            return Err(CapabilityError::Mismatch {
                what: "action set",
                found: self.meta.actions.clone(),
                expected: actions.names(),
            });
        }
        if let (Some(have), Some(want)) = (self.meta.resolution_m, resolution_m) {
            if (have - want).abs().is_nan() || (have - want).abs() > 1e-6 {
                return Err(CapabilityError::Mismatch {
                    what: "resolution_m",
                    found: have.to_string(),
                    expected: want.to_string(),
                });
            }
        }
        Ok(())
    }

    /// Serialises to safetensors bytes with the metadata in `__metadata__`.
    pub fn to_safetensors(&self) -> Result<Vec<u8>, CapabilityError> {
        let m = &self.meta;
        let mut meta: HashMap<String, String> = HashMap::new();
        meta.insert("format".into(), FORMAT.into());
        meta.insert("environment".into(), m.environment.clone());
        meta.insert("mechanism".into(), m.mechanism.clone());
        meta.insert("actions".into(), m.actions.clone());
        meta.insert("patch_size".into(), m.patch_size.to_string());
        meta.insert(
            "resolution_m".into(),
            m.resolution_m.map_or("unitless".into(), |r| r.to_string()),
        );
        meta.insert(
            "height_scale".into(),
            match m.height_scale {
                HeightScale::MaxClimb(fraction) => format!("max_climb*{fraction}"),
                HeightScale::Metres(s) => s.to_string(),
            },
        );
        meta.insert("clip".into(), m.clip.to_string());
        meta.insert(
            "input".into(),
            "F*F heights (h - h_centre) / height_scale clipped to +-clip (+clip where no ground), then F*F ground mask".into(),
        );
        meta.insert(
            "output".into(),
            "per action (in `actions` order) F*F logits, softmax over the neighbourhood".into(),
        );
        meta.insert("layers".into(), self.mlp.layers.len().to_string());
        for (k, v) in &m.training {
            meta.insert(format!("train.{k}"), v.clone());
        }
        let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = self
            .mlp
            .layers
            .iter()
            .enumerate()
            .flat_map(|(i, l)| {
                [
                    (
                        format!("layers.{i}.weight"),
                        vec![l.outputs, l.inputs],
                        l.weight.iter().flat_map(|v| v.to_le_bytes()).collect(),
                    ),
                    (
                        format!("layers.{i}.bias"),
                        vec![l.outputs],
                        l.bias
                            .iter()
                            .flat_map(|v| v.to_le_bytes())
                            .collect::<Vec<u8>>(),
                    ),
                ]
            })
            .collect();
        let views: Vec<(String, TensorView<'_>)> = bytes
            .iter()
            .map(|(name, shape, data)| {
                TensorView::new(Dtype::F32, shape.clone(), data)
                    .map(|v| (name.clone(), v))
                    .map_err(|e| CapabilityError::Format(e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        safetensors::serialize(views, Some(meta))
            .map_err(|e| CapabilityError::Format(e.to_string()))
    }

    /// Loads weights from safetensors bytes, checking the metadata and shapes.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, CapabilityError> {
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| CapabilityError::Format(e.to_string()))?;
        let tensors =
            SafeTensors::deserialize(bytes).map_err(|e| CapabilityError::Format(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        let format = meta_get(&meta, "format")?;
        if format != FORMAT {
            return Err(CapabilityError::Metadata {
                key: "format".into(),
                problem: format!("expected {FORMAT}, found {format}"),
            });
        }
        let patch_size: usize = meta_parse(&meta, "patch_size")?;
        if patch_size % 2 == 0 || patch_size == 0 || patch_size > 15 {
            return Err(CapabilityError::Metadata {
                key: "patch_size".into(),
                problem: format!("must be odd and at most 15, found {patch_size}"),
            });
        }
        let resolution_m = match meta_get(&meta, "resolution_m")? {
            "unitless" => None,
            _ => Some(meta_parse::<f32>(&meta, "resolution_m")?),
        };
        let scale_text = meta_get(&meta, "height_scale")?;
        let scale_text = if scale_text == "max_climb" {
            "max_climb*1"
        } else {
            scale_text
        };
        let height_scale = match scale_text.strip_prefix("max_climb*") {
            Some(fraction) => {
                let f: f32 = fraction.parse().map_err(|_| CapabilityError::Metadata {
                    key: "height_scale".into(),
                    problem: format!("cannot parse the fraction in max_climb*{fraction}"),
                })?;
                if !(f.is_finite() && f > 0.0) {
                    return Err(CapabilityError::Metadata {
                        key: "height_scale".into(),
                        problem: format!("fraction must be positive, found {f}"),
                    });
                }
                HeightScale::MaxClimb(f)
            }
            None => {
                let s: f32 = meta_parse(&meta, "height_scale")?;
                if !(s.is_finite() && s > 0.0) {
                    return Err(CapabilityError::Metadata {
                        key: "height_scale".into(),
                        problem: format!("must be positive, found {s}"),
                    });
                }
                HeightScale::Metres(s)
            }
        };
        let clip: f32 = meta_parse(&meta, "clip")?;
        if !(clip.is_finite() && clip > 0.0) {
            return Err(CapabilityError::Metadata {
                key: "clip".into(),
                problem: format!("must be positive and finite, found {clip}"),
            });
        }
        if let Some(r) = resolution_m {
            if !(r.is_finite() && r > 0.0) {
                return Err(CapabilityError::Metadata {
                    key: "resolution_m".into(),
                    problem: format!("must be positive, found {r}"),
                });
            }
        }
        let n_layers: usize = meta_parse(&meta, "layers")?;
        if n_layers == 0 || n_layers * 2 > tensors.len() {
            return Err(CapabilityError::Metadata {
                key: "layers".into(),
                problem: format!(
                    "{n_layers} layers, but the file holds {} tensors",
                    tensors.len()
                ),
            });
        }
        let mut training: Vec<(String, String)> = meta
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("train.").map(|k| (k.to_string(), v.clone())))
            .collect();
        training.sort();
        let meta = ModelMeta {
            environment: meta_get(&meta, "environment")?.into(),
            mechanism: meta_get(&meta, "mechanism")?.into(),
            actions: meta_get(&meta, "actions")?.into(),
            patch_size,
            resolution_m,
            height_scale,
            clip,
            training,
        };
        let read = |name: &str, shape: &[usize]| -> Result<Vec<f32>, CapabilityError> {
            let t = tensors.tensor(name).map_err(|_| CapabilityError::Tensor {
                name: name.into(),
                problem: "missing".into(),
            })?;
            if t.dtype() != Dtype::F32 || t.shape() != shape {
                return Err(CapabilityError::Tensor {
                    name: name.into(),
                    problem: format!(
                        "expected F32 {shape:?}, found {:?} {:?}",
                        t.dtype(),
                        t.shape()
                    ),
                });
            }
            Ok(t.data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect())
        };
        let mut layers = Vec::with_capacity(n_layers);
        let mut inputs = 2 * patch_size * patch_size;
        for i in 0..n_layers {
            let name = format!("layers.{i}.weight");
            let shape = tensors
                .tensor(&name)
                .map_err(|_| CapabilityError::Tensor {
                    name: name.clone(),
                    problem: "missing".into(),
                })?
                .shape()
                .to_vec();
            if shape.len() != 2 || shape[1] != inputs || shape[0] == 0 || shape[0] > MAX_WIDTH {
                return Err(CapabilityError::Tensor {
                    name,
                    problem: format!("expected [_, {inputs}], found {shape:?}"),
                });
            }
            let outputs = shape[0];
            layers.push(Dense {
                inputs,
                outputs,
                weight: read(&name, &[outputs, inputs])?,
                bias: read(&format!("layers.{i}.bias"), &[outputs])?,
            });
            inputs = outputs;
        }
        let model = Self {
            meta,
            mlp: Mlp { layers },
        };
        // The mechanism fixes the action set: names, count and patch size must fit it.
        let set = model
            .action_set()
            .ok_or_else(|| CapabilityError::Metadata {
                key: "mechanism".into(),
                problem: format!(
                    "expected news, moore or hexapod (with a numeric resolution_m), found {}",
                    model.meta.mechanism
                ),
            })?;
        if set.names() != model.meta.actions {
            return Err(CapabilityError::Metadata {
                key: "actions".into(),
                problem: format!(
                    "{} does not match mechanism {}",
                    model.meta.actions, model.meta.mechanism
                ),
            });
        }
        if patch_size < 2 * set.reach() + 1 {
            return Err(CapabilityError::Metadata {
                key: "patch_size".into(),
                problem: format!("{patch_size} cannot hold moves of reach {}", set.reach()),
            });
        }
        let want = model.num_actions() * patch_size * patch_size;
        if model.mlp.outputs() != want {
            return Err(CapabilityError::Tensor {
                name: format!("layers.{}.weight", n_layers.saturating_sub(1)),
                problem: format!(
                    "{} outputs, but {} actions x {patch_size}^2 = {want}",
                    model.mlp.outputs(),
                    model.num_actions()
                ),
            });
        }
        Ok(model)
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
