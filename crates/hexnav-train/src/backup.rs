//! CIN's Bellman backup on a batch of mazes as one differentiable candle
//! operation.
//!
//! Written with candle's elementwise operations a backup is a gather, a
//! product, a sum, a bias, two maxima and a masked mix: eight passes over
//! the `(b, m*m, A, 9)` transition tensor and its gradient, each with its own
//! allocation, repeated `K` times a batch. That dominated end-to-end
//! training. Here the forward pass and its gradient are one loop each over
//! the same data; the result is the same to rounding (see the tests).

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp2, Layout, Shape, Tensor};

/// What a backup returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Out {
    /// `Q(s, a) = R(a) + sum_j P(s, a, j) V(n(s, j))`, `(b, m*m, A)`.
    Q,
    /// The next values, `keep * max(floor, max_a Q) + fixed`, `(b, m*m)`.
    V,
}

/// The constant part of a backup: the layout of one maze size and the
/// batch's masks.
#[derive(Debug, Clone)]
pub struct Backup {
    /// For every cell and patch slot, the index in `V`; `m*m` means outside
    /// (valued at the floor). `m*m*F^2`.
    pub neighbours: Arc<Vec<u32>>,
    /// Per action `R(a)`.
    pub reward: Arc<Vec<f32>>,
    /// 1 at free cells other than the goal, `b*m*m`.
    pub keep: Arc<Vec<f32>>,
    /// The goal reward at the goal, the floor at walls, 0 elsewhere, `b*m*m`.
    pub fixed: Arc<Vec<f32>>,
    /// The floor value.
    pub floor: f32,
    /// Cells per maze.
    pub mm: usize,
    /// Patch slots `F^2`.
    pub f2: usize,
    /// What the backup returns.
    pub out: Out,
}

impl Backup {
    /// One backup of values `v` (`(b, m*m)`) through transitions `p`
    /// (`(b, m*m, A, F^2)`), differentiable in both.
    pub fn apply(&self, p: &Tensor, v: &Tensor) -> candle_core::Result<Tensor> {
        p.apply_op2(v, self.clone())
    }

    fn actions(&self) -> usize {
        self.reward.len()
    }

    /// The neighbour value of slot `idx` of maze `bi`.
    #[inline]
    fn value(&self, v: &[f32], bi: usize, idx: u32) -> f32 {
        let idx = idx as usize;
        if idx == self.mm {
            self.floor
        } else {
            v[bi * self.mm + idx]
        }
    }

    /// `Q` of cell `s` of maze `bi` into `q` (length `A`).
    #[inline]
    fn q_cell(&self, p: &[f32], v: &[f32], bi: usize, s: usize, q: &mut [f32]) {
        let (a_count, f2) = (self.actions(), self.f2);
        let nbr = &self.neighbours[s * f2..(s + 1) * f2];
        let base = (bi * self.mm + s) * a_count * f2;
        for (a, qa) in q.iter_mut().enumerate() {
            let row = &p[base + a * f2..base + (a + 1) * f2];
            let mut sum = self.reward[a];
            for (pj, &n) in row.iter().zip(nbr) {
                sum += pj * self.value(v, bi, n);
            }
            *qa = sum;
        }
    }

    fn check(&self, b: usize) -> candle_core::Result<()> {
        if self.keep.len() != b * self.mm || self.fixed.len() != b * self.mm {
            return Err(candle_core::Error::Msg(format!(
                "backup masks hold {} cells, the batch {}",
                self.keep.len(),
                b * self.mm
            )));
        }
        if self.neighbours.len() != self.mm * self.f2 {
            return Err(candle_core::Error::Msg(
                "backup neighbour index does not match the maze size".into(),
            ));
        }
        Ok(())
    }

    /// The batch size of `p` and `v`, checked against the layout.
    fn batch_of(&self, p_len: usize, v_len: usize) -> candle_core::Result<usize> {
        let per = self.mm * self.actions() * self.f2;
        if per == 0 || p_len % per != 0 || v_len != p_len / per * self.mm {
            return Err(candle_core::Error::Msg(format!(
                "backup of {p_len} transitions and {v_len} values does not fit {} cells x {} actions x {} slots",
                self.mm,
                self.actions(),
                self.f2
            )));
        }
        let b = p_len / per;
        self.check(b)?;
        Ok(b)
    }

    fn forward(&self, p: &[f32], v: &[f32]) -> candle_core::Result<(Vec<f32>, Shape)> {
        let b = self.batch_of(p.len(), v.len())?;
        let (mm, a_count) = (self.mm, self.actions());
        let mut q = vec![0.0f32; a_count];
        match self.out {
            Out::Q => {
                let mut out = vec![0.0f32; b * mm * a_count];
                for bi in 0..b {
                    for s in 0..mm {
                        let o = (bi * mm + s) * a_count;
                        self.q_cell(p, v, bi, s, &mut out[o..o + a_count]);
                    }
                }
                Ok((out, Shape::from((b, mm, a_count))))
            }
            Out::V => {
                let mut out = vec![0.0f32; b * mm];
                for bi in 0..b {
                    for s in 0..mm {
                        let o = bi * mm + s;
                        if self.keep[o] == 0.0 {
                            out[o] = self.fixed[o];
                            continue;
                        }
                        self.q_cell(p, v, bi, s, &mut q);
                        let best = q.iter().copied().fold(self.floor, f32::max);
                        out[o] = self.keep[o] * best + self.fixed[o];
                    }
                }
                Ok((out, Shape::from((b, mm))))
            }
        }
    }

    /// The gradients of `p` and `v` given the gradient of the output.
    fn backward(
        &self,
        p: &[f32],
        v: &[f32],
        grad: &[f32],
    ) -> candle_core::Result<(Vec<f32>, Vec<f32>)> {
        let b = self.batch_of(p.len(), v.len())?;
        let (mm, a_count, f2) = (self.mm, self.actions(), self.f2);
        let mut gp = vec![0.0f32; p.len()];
        let mut gv = vec![0.0f32; v.len()];
        let mut q = vec![0.0f32; a_count];
        let mut gq = vec![0.0f32; a_count];
        for bi in 0..b {
            for s in 0..mm {
                let o = bi * mm + s;
                match self.out {
                    Out::Q => gq.copy_from_slice(&grad[o * a_count..(o + 1) * a_count]),
                    Out::V => {
                        gq.fill(0.0);
                        if self.keep[o] == 0.0 || grad[o] == 0.0 {
                            continue;
                        }
                        self.q_cell(p, v, bi, s, &mut q);
                        // The first maximum takes the gradient; below the
                        // floor the value is the constant floor.
                        let (mut arg, mut best) = (None, self.floor);
                        for (a, &qa) in q.iter().enumerate() {
                            if qa > best {
                                (arg, best) = (Some(a), qa);
                            }
                        }
                        match arg {
                            Some(a) => gq[a] = self.keep[o] * grad[o],
                            None => continue,
                        }
                    }
                }
                let nbr = &self.neighbours[s * f2..(s + 1) * f2];
                let base = o * a_count * f2;
                for (a, &g) in gq.iter().enumerate() {
                    if g == 0.0 {
                        continue;
                    }
                    let at = base + a * f2;
                    for (j, &n) in nbr.iter().enumerate() {
                        gp[at + j] = g * self.value(v, bi, n);
                        if (n as usize) < mm {
                            gv[bi * mm + n as usize] += g * p[at + j];
                        }
                    }
                }
            }
        }
        Ok((gp, gv))
    }
}

/// A contiguous f32 slice of a CPU tensor's storage.
fn slice<'a>(s: &'a CpuStorage, l: &Layout) -> candle_core::Result<&'a [f32]> {
    let data = match s {
        CpuStorage::F32(d) => d.as_slice(),
        _ => return Err(candle_core::Error::Msg("backup needs f32 tensors".into())),
    };
    match l.contiguous_offsets() {
        Some((start, end)) => Ok(&data[start..end]),
        None => Err(candle_core::Error::Msg(
            "backup needs contiguous tensors".into(),
        )),
    }
}

impl CustomOp2 for Backup {
    fn name(&self) -> &'static str {
        "cin-backup"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (out, shape) = self.forward(slice(s1, l1)?, slice(s2, l2)?)?;
        Ok((CpuStorage::F32(out), shape))
    }

    fn bwd(
        &self,
        p: &Tensor,
        v: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let pv = p.flatten_all()?.to_vec1::<f32>()?;
        let vv = v.flatten_all()?.to_vec1::<f32>()?;
        let gv = grad_res.flatten_all()?.to_vec1::<f32>()?;
        let (gp, gvin) = self.backward(&pv, &vv, &gv)?;
        Ok((
            Some(Tensor::from_vec(gp, p.shape(), p.device())?),
            Some(Tensor::from_vec(gvin, v.shape(), v.device())?),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var, D};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::super::imitation::{plan, Batch, Geometry, LabelledMaze, MazeSet};
    use hexnav_core::actions::Mechanism;

    /// The backup written with candle's own operations.
    fn plan_reference(
        g: &Geometry,
        batch: &Batch,
        table: &Tensor,
        k: usize,
    ) -> candle_core::Result<Tensor> {
        let (mm, a, f2) = (g.m * g.m, g.actions, g.f * g.f);
        let b = batch.b;
        let p = table
            .index_select(&batch.codes, 0)?
            .reshape((b, mm, a, f2))?;
        let floor_col = Tensor::full(g.floor, (b, 1), p.device())?;
        let keep = Tensor::from_slice(&batch.keep, (b, mm), p.device())?;
        let fixed = Tensor::from_slice(&batch.fixed, (b, mm), p.device())?;
        let reward = Tensor::from_slice(&g.reward, (1, 1, a), p.device())?;
        let mut v = (keep.affine(g.floor as f64, 0.0)? + &fixed)?;
        let mut step = 0;
        loop {
            let ext = Tensor::cat(&[&v, &floor_col], 1)?;
            let vn = ext
                .index_select(&g.neighbours, 1)?
                .reshape((b, mm, 1, f2))?;
            let q = p
                .broadcast_mul(&vn)?
                .sum(D::Minus1)?
                .broadcast_add(&reward)?;
            step += 1;
            if step >= k.max(1) {
                return Ok(q);
            }
            let best = q.max(D::Minus1)?.maximum(g.floor)?;
            v = ((best * &keep)? + &fixed)?;
        }
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
        (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap()
    }

    #[test]
    fn fused_backup_matches_candle_operations_in_value_and_gradient() {
        let device = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let set = MazeSet::generate(Mechanism::News, 9, 4, &mut rng);
        let g = Geometry::new(9, Mechanism::News, &device).unwrap();
        let refs: Vec<&LabelledMaze> = set.mazes.iter().collect();
        let batch = g.batch(&refs, &device).unwrap();
        // A random kernel table: softmax of random logits per action.
        let logits = Tensor::randn(0.0f32, 2.0, (512, g.actions, 9), &device).unwrap();
        let table = candle_nn::ops::softmax(&logits, D::Minus1)
            .unwrap()
            .reshape((512, g.actions * 9))
            .unwrap();
        let table = Var::from_tensor(&table).unwrap();
        let weights = Tensor::randn(0.0f32, 1.0, (4, 81, g.actions), &device).unwrap();
        for k in [1, 2, 12] {
            let fused = plan(&g, &batch, &table, k).unwrap();
            let reference = plan_reference(&g, &batch, &table, k).unwrap();
            assert_eq!(fused.dims(), reference.dims());
            let scale = reference.abs().unwrap().max_keepdim(0).unwrap();
            let scale = scale.flatten_all().unwrap().max(0).unwrap();
            let scale = scale.to_scalar::<f32>().unwrap();
            assert!(
                max_diff(&fused, &reference) <= 1e-5 * scale.max(1.0),
                "k {k}"
            );
            let grad = |q: &Tensor| {
                let loss = (q * &weights).unwrap().sum_all().unwrap();
                loss.backward().unwrap().get(&table).unwrap().clone()
            };
            let (gf, gr) = (grad(&fused), grad(&reference));
            let gscale = gr.abs().unwrap().flatten_all().unwrap().max(0).unwrap();
            let gscale = gscale.to_scalar::<f32>().unwrap();
            assert!(gscale > 0.0, "k {k}: the gradient reaches the table");
            assert!(
                max_diff(&gf, &gr) <= 1e-4 * gscale,
                "k {k}: gradient differs by {} of {gscale}",
                max_diff(&gf, &gr)
            );
        }
    }

    #[test]
    fn backup_refuses_tensors_that_do_not_fit() {
        let device = Device::Cpu;
        let backup = Backup {
            neighbours: Arc::new(vec![0; 4 * 9]),
            reward: Arc::new(vec![-0.5; 4]),
            keep: Arc::new(vec![1.0; 4]),
            fixed: Arc::new(vec![0.0; 4]),
            floor: -10.0,
            mm: 4,
            f2: 9,
            out: Out::V,
        };
        let p = Tensor::zeros((1, 4, 4, 9), candle_core::DType::F32, &device).unwrap();
        let v = Tensor::zeros((1, 5), candle_core::DType::F32, &device).unwrap();
        let err = backup.apply(&p, &v).unwrap_err().to_string();
        assert!(err.contains("does not fit"), "{err}");
        let v = Tensor::zeros((1, 4), candle_core::DType::F32, &device).unwrap();
        assert_eq!(backup.apply(&p, &v).unwrap().dims(), &[1, 4]);
    }
}
