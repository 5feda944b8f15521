//! The VIN baseline (Tamar et al. 2016), for the learning-speed comparison:
//! a CNN turns the free map and the goal map into a reward map
//! (`h = conv3x3(X)`, `r = conv1x1(h)`), then `K` recurrent steps
//! `q = conv3x3([r, v])` with one learned global kernel and `v = max_c q`;
//! the action logits are a linear readout of `q` at the agent's cell (the same
//! readout at every cell, so one pass scores a whole maze).
//!
//! VIN is no planner for the robot: it exists to be compared with CIN
//! (`hexnav train --end-to-end --model vin`, `hexnav eval --weights`).

use std::collections::HashMap;

use candle_core::{Device, Tensor, Var, D};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use safetensors::SafeTensors;

use super::supervised::TrainError;
use hexnav_core::actions::Mechanism;
use hexnav_core::grid::{Cell, Grid};

/// The weight file format tag.
pub const VIN_FORMAT: &str = "hexnav-vin-v1";

/// Names and shapes of VIN's tensors.
fn shapes(hidden: usize, q: usize, actions: usize) -> [(&'static str, Vec<usize>); 6] {
    [
        ("h.weight", vec![hidden, 2, 3, 3]),
        ("h.bias", vec![hidden]),
        ("r.weight", vec![1, hidden, 1, 1]),
        ("q.weight", vec![q, 1, 3, 3]),
        ("w.weight", vec![q, 1, 3, 3]),
        ("out.weight", vec![q, actions]),
    ]
}

/// VIN's parameters as tensors (trainable or loaded).
struct Params {
    h_w: Tensor,
    h_b: Tensor,
    r_w: Tensor,
    q_w: Tensor,
    w_w: Tensor,
    out_w: Tensor,
}

impl Params {
    /// Logits `(b, rows*cols, A)` of `image` `(b, 2, rows, cols)` after `k`
    /// steps. The 3 x 3 convolutions of one channel gather each cell's
    /// neighbours (`neighbours`, from [`neighbour_index`]; zero outside)
    /// and multiply by the kernel: the same zero-padded cross-correlation,
    /// with a cheap backward pass.
    fn q(&self, image: &Tensor, k: usize, neighbours: &Tensor) -> candle_core::Result<Tensor> {
        let (b, _, rows, cols) = image.dims4()?;
        let mm = rows * cols;
        let h = image
            .conv2d(&self.h_w, 1, 1, 1, 1)?
            .broadcast_add(&self.h_b.reshape((1, (), 1, 1))?)?;
        let r = h.conv2d(&self.r_w, 0, 1, 1, 1)?.reshape((b, mm))?;
        let lq = self.q_w.dim(0)?;
        let zero = Tensor::zeros((b, 1), r.dtype(), r.device())?;
        let conv = |x: &Tensor, w: &Tensor| -> candle_core::Result<Tensor> {
            let nb = Tensor::cat(&[x, &zero], 1)?
                .index_select(neighbours, 1)?
                .reshape((b * mm, 9))?;
            nb.matmul(&w.reshape((lq, 9))?.t()?)?.reshape((b, mm, lq))
        };
        let rq = conv(&r, &self.q_w)?;
        let mut q = rq.clone();
        for _ in 1..k {
            let v = q.max(D::Minus1)?;
            q = (&rq + conv(&v, &self.w_w)?)?;
        }
        q.broadcast_matmul(&self.out_w)
    }
}

/// For every cell of a `rows x cols` grid and every slot of its 3 x 3 patch
/// (row-major), the cell's index, or `rows * cols` outside the grid.
pub fn neighbour_index(rows: usize, cols: usize) -> Vec<u32> {
    let mut idx = Vec::with_capacity(rows * cols * 9);
    for row in 0..rows as i64 {
        for col in 0..cols as i64 {
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (y, x) = (row + dr, col + dc);
                    let inside = y >= 0 && x >= 0 && y < rows as i64 && x < cols as i64;
                    idx.push(if inside {
                        (y * cols as i64 + x) as u32
                    } else {
                        (rows * cols) as u32
                    });
                }
            }
        }
    }
    idx
}

/// VIN under training.
pub struct VinNet {
    vars: Vec<Var>,
    params: Params,
    hidden: usize,
    q: usize,
    actions: usize,
}

impl VinNet {
    /// Fresh weights: `hidden` reward channels, `q` Q channels, `actions` outputs.
    pub fn new(
        hidden: usize,
        q: usize,
        actions: usize,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> candle_core::Result<Self> {
        let mut vars = Vec::new();
        // torch's default (uniform +-1/sqrt(fan_in)) for every layer but the
        // recurrent kernel, which starts at zero as in the PyTorch VIN that
        // GPPN compares against: a random one makes 40 steps of
        // `v = max(r + w * v)` blow up before training starts.
        for (name, shape) in shapes(hidden, q, actions) {
            let fan_in: usize = if shape.len() == 4 {
                shape[1..].iter().product()
            } else if shape.len() == 2 {
                shape[0]
            } else {
                18
            };
            let bound = if name == "w.weight" {
                0.0
            } else {
                (1.0 / fan_in as f32).sqrt()
            };
            let n: usize = shape.iter().product();
            let values: Vec<f32> = (0..n)
                .map(|_| {
                    if bound > 0.0 {
                        rng.random_range(-bound..bound)
                    } else {
                        0.0
                    }
                })
                .collect();
            vars.push(Var::from_tensor(&Tensor::from_vec(
                values,
                shape.as_slice(),
                device,
            )?)?);
        }
        let t = |i: usize| vars[i].as_tensor().clone();
        let params = Params {
            h_w: t(0),
            h_b: t(1),
            r_w: t(2),
            q_w: t(3),
            w_w: t(4),
            out_w: t(5),
        };
        Ok(Self {
            vars,
            params,
            hidden,
            q,
            actions,
        })
    }

    /// The trainable variables.
    pub fn vars(&self) -> Vec<Var> {
        self.vars.clone()
    }

    /// Logits `(b, m*m, A)` after `k` recurrent steps (`neighbours`: the
    /// maps' [`neighbour_index`]).
    pub fn q(&self, image: &Tensor, k: usize, neighbours: &Tensor) -> candle_core::Result<Tensor> {
        self.params.q(image, k, neighbours)
    }

    /// The trained weights with their metadata.
    pub fn export(
        &self,
        mechanism: Mechanism,
        size: usize,
        k: usize,
        training: Vec<(String, String)>,
    ) -> Result<VinModel, TrainError> {
        let mut tensors = HashMap::new();
        for ((name, _), var) in shapes(self.hidden, self.q, self.actions)
            .into_iter()
            .zip(&self.vars)
        {
            tensors.insert(name.to_string(), var.as_tensor().detach());
        }
        VinModel::from_parts(mechanism, size, k, training, tensors)
    }
}

/// Trained VIN weights and what they were trained for.
#[derive(Debug, Clone)]
pub struct VinModel {
    /// The maze action set.
    pub mechanism: Mechanism,
    /// Side of the training mazes.
    pub trained_size: usize,
    /// Recurrent steps used in training.
    pub trained_k: usize,
    /// Free-form training facts.
    pub training: Vec<(String, String)>,
    tensors: HashMap<String, Tensor>,
}

impl VinModel {
    fn from_parts(
        mechanism: Mechanism,
        trained_size: usize,
        trained_k: usize,
        training: Vec<(String, String)>,
        tensors: HashMap<String, Tensor>,
    ) -> Result<Self, TrainError> {
        let model = Self {
            mechanism,
            trained_size,
            trained_k,
            training,
            tensors,
        };
        model.params()?;
        Ok(model)
    }

    fn params(&self) -> Result<Params, TrainError> {
        let get = |name: &str| {
            self.tensors
                .get(name)
                .cloned()
                .ok_or_else(|| TrainError::Options(format!("VIN weights: no tensor {name}")))
        };
        let h_w = get("h.weight")?;
        let out_w = get("out.weight")?;
        let (hidden, q, actions) = (h_w.dim(0)?, out_w.dim(0)?, out_w.dim(1)?);
        let want = hexnav_core::env::Dynamics::maze(self.mechanism)
            .actions
            .len();
        if actions != want {
            return Err(TrainError::Options(format!(
                "VIN weights: {actions} actions, but {} has {want}",
                self.mechanism.name()
            )));
        }
        for (name, shape) in shapes(hidden, q, actions) {
            let t = get(name)?;
            if t.dims() != shape.as_slice() {
                return Err(TrainError::Options(format!(
                    "VIN weights: {name} has shape {:?}, expected {shape:?}",
                    t.dims()
                )));
            }
        }
        Ok(Params {
            h_w,
            h_b: get("h.bias")?,
            r_w: get("r.weight")?,
            q_w: get("q.weight")?,
            w_w: get("w.weight")?,
            out_w,
        })
    }

    /// Serialises to safetensors with the metadata in `__metadata__`.
    pub fn to_safetensors(&self) -> Result<Vec<u8>, TrainError> {
        let mut meta: HashMap<String, String> = HashMap::new();
        meta.insert("format".into(), VIN_FORMAT.into());
        meta.insert("environment".into(), "maze".into());
        meta.insert("mechanism".into(), self.mechanism.name().into());
        meta.insert(
            "actions".into(),
            hexnav_core::env::Dynamics::maze(self.mechanism)
                .actions
                .names(),
        );
        meta.insert("trained_size".into(), self.trained_size.to_string());
        meta.insert("trained_k".into(), self.trained_k.to_string());
        for (k, v) in &self.training {
            meta.insert(format!("train.{k}"), v.clone());
        }
        let mut data = Vec::new();
        for (name, t) in &self.tensors {
            let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
            data.push((name.clone(), t.dims().to_vec(), values));
        }
        data.sort_by(|a, b| a.0.cmp(&b.0));
        let tensors: Vec<(String, Vec<usize>, &[f32])> = data
            .iter()
            .map(|(name, shape, values)| (name.clone(), shape.clone(), &values[..]))
            .collect();
        hexnav_core::capability::serialize_f32(&tensors, meta)
            .map_err(|e| TrainError::Options(e.to_string()))
    }

    /// True if `bytes` is a VIN weight file (by its format tag).
    pub fn is_vin(bytes: &[u8]) -> bool {
        SafeTensors::read_metadata(bytes).is_ok_and(|(_, h)| {
            h.metadata()
                .as_ref()
                .and_then(|m| m.get("format"))
                .is_some_and(|f| f == VIN_FORMAT)
        })
    }

    /// Loads VIN weights, checking the metadata and shapes.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, TrainError> {
        let bad = |what: String| TrainError::Options(format!("VIN weights: {what}"));
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| bad(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        let get = |key: &str| {
            meta.get(key)
                .cloned()
                .ok_or_else(|| bad(format!("metadata {key} missing")))
        };
        if get("format")? != VIN_FORMAT {
            return Err(bad(format!("format is not {VIN_FORMAT}")));
        }
        let mechanism = match get("mechanism")?.as_str() {
            "news" => Mechanism::News,
            "moore" => Mechanism::Moore,
            other => return Err(bad(format!("unknown mechanism {other:?}"))),
        };
        let number = |key: &str| {
            get(key)?
                .parse::<usize>()
                .ok()
                .filter(|&v| (1..=100_000).contains(&v))
                .ok_or_else(|| bad(format!("metadata {key} is not a positive count")))
        };
        let (trained_size, trained_k) = (number("trained_size")?, number("trained_k")?);
        let tensors = candle_core::safetensors::load_buffer(bytes, &Device::Cpu)
            .map_err(|e| bad(e.to_string()))?;
        let training = meta
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("train.").map(|k| (k.to_string(), v.clone())))
            .collect();
        Self::from_parts(mechanism, trained_size, trained_k, training, tensors)
    }

    /// The argmax action of every free cell of `free` (1 = free) towards
    /// `goal` after `k` recurrent steps; -1 at walls and the goal.
    pub fn policy(&self, free: &Grid<u8>, goal: Cell, k: usize) -> Result<Grid<i8>, TrainError> {
        let (rows, cols) = (free.rows(), free.cols());
        let mm = rows * cols;
        let mut image = vec![0.0f32; 2 * mm];
        for (i, &v) in free.as_slice().iter().enumerate() {
            image[i] = f32::from(v != 0);
        }
        if free.contains(goal) {
            image[mm + free.index(goal)] = 1.0;
        }
        let x = Tensor::from_vec(image, (1, 2, rows, cols), &Device::Cpu)?;
        let neighbours =
            Tensor::from_vec(neighbour_index(rows, cols), rows * cols * 9, &Device::Cpu)?;
        let logits = self.params()?.q(&x, k.max(1), &neighbours)?.squeeze(0)?;
        let best: Vec<u32> = logits.argmax(D::Minus1)?.to_vec1()?;
        let policy: Vec<i8> = best
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                if free.as_slice()[i] == 0 || free.cell(i) == goal {
                    -1
                } else {
                    a as i8
                }
            })
            .collect();
        Grid::from_vec(rows, cols, policy).ok_or_else(|| bad_shape(rows, cols))
    }
}

fn bad_shape(rows: usize, cols: usize) -> TrainError {
    TrainError::Options(format!("VIN policy: cannot shape {rows} x {cols}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_gathered_3x3_product_is_a_zero_padded_convolution() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let (b, rows, cols, lq) = (2, 5, 7, 3);
        let x: Vec<f32> = (0..b * rows * cols)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let w: Vec<f32> = (0..lq * 9).map(|_| rng.random_range(-1.0..1.0)).collect();
        let dev = Device::Cpu;
        let xt = Tensor::from_vec(x, (b, 1, rows, cols), &dev).unwrap();
        let wt = Tensor::from_vec(w, (lq, 1, 3, 3), &dev).unwrap();
        let want: Vec<f32> = xt
            .conv2d(&wt, 1, 1, 1, 1)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let nb = Tensor::from_vec(neighbour_index(rows, cols), rows * cols * 9, &dev).unwrap();
        let zero = Tensor::zeros((b, 1), candle_core::DType::F32, &dev).unwrap();
        let flat = xt.reshape((b, rows * cols)).unwrap();
        let got = Tensor::cat(&[&flat, &zero], 1)
            .unwrap()
            .index_select(&nb, 1)
            .unwrap()
            .reshape((b * rows * cols, 9))
            .unwrap()
            .matmul(&wt.reshape((lq, 9)).unwrap().t().unwrap())
            .unwrap()
            .reshape((b, rows * cols, lq))
            .unwrap()
            .transpose(1, 2)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-5, "{g} vs {w}");
        }
    }

    #[test]
    fn weights_round_trip_and_bad_files_are_errors() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let net = VinNet::new(8, 4, 4, &mut rng, &Device::Cpu).unwrap();
        let model = net.export(Mechanism::News, 9, 12, vec![]).unwrap();
        let bytes = model.to_safetensors().unwrap();
        assert!(VinModel::is_vin(&bytes));
        let back = VinModel::from_safetensors(&bytes).unwrap();
        assert_eq!((back.trained_size, back.trained_k), (9, 12));
        let free = Grid::filled(6, 6, 1u8);
        let p = back.policy(&free, Cell::new(2, 2), 10).unwrap();
        assert_eq!(p[Cell::new(2, 2)], -1);
        assert!(p.as_slice().iter().filter(|&&a| a >= 0).all(|&a| a < 4));
        assert!(VinModel::from_safetensors(&bytes[..bytes.len() / 2]).is_err());
        assert!(VinModel::from_safetensors(b"not a weight file").is_err());
        // The wrong action count for the mechanism.
        let net = VinNet::new(8, 4, 8, &mut rng, &Device::Cpu).unwrap();
        assert!(net.export(Mechanism::News, 9, 12, vec![]).is_err());
    }
}
