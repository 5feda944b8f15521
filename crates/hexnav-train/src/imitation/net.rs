//! CIN in candle: the capability MLP once per wall pattern, gathered per
//! cell, and the value-iteration module's `K` backups.

use super::*;

/// CIN under training: the capability MLP and the encoded wall patterns.
pub struct CinNet {
    pub(super) net: Net,
    /// Every wall pattern's encoded patch, `(2^(F^2), input_len)`.
    pub(super) patterns: Tensor,
    pub(super) encoding: PatchEncoding,
    pub(super) mechanism: Mechanism,
}

impl CinNet {
    pub(super) fn new(
        options: &ImitationOptions,
        mechanism: Mechanism,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Result<Self, TrainError> {
        let (dynamics, encoding, _) = supervised::setup(TrainEnv::Maze(mechanism));
        let f = encoding.size;
        let f2 = f * f;
        let count = 1usize << f2;
        let len = encoding.input_len();
        let mut inputs = vec![0.0f32; count * len];
        let centre = Cell::new(f / 2, f / 2);
        for code in 0..count {
            let heights = (0..f2)
                .map(|i| if code >> i & 1 == 1 { 0.0 } else { f32::NAN })
                .collect();
            let patch: HeightMap = Grid::from_vec(f, f, heights).expect("F x F values");
            encoding.encode(&patch, centre, &mut inputs[code * len..(code + 1) * len]);
        }
        let mut dims = vec![len];
        dims.extend(&options.hidden);
        dims.push(dynamics.actions.len() * f2);
        Ok(Self {
            net: Net::new(&dims, options.logit_gain as f64, rng, device)?,
            patterns: Tensor::from_vec(inputs, (count, len), device)?,
            encoding,
            mechanism,
        })
    }

    /// `Q_K(s, a)` for every cell, `(b, m*m, A)`.
    pub(super) fn q(&self, g: &Geometry, batch: &Batch, k: usize) -> candle_core::Result<Tensor> {
        let (a, f2) = (g.actions, g.f * g.f);
        let table = self.net.forward(&self.patterns)?;
        let count = table.dim(0)?;
        let table = candle_nn::ops::softmax(&table.reshape((count, a, f2))?, D::Minus1)?
            .reshape((count, a * f2))?;
        plan(g, batch, &table, k)
    }

    /// The trained module in the capability weight format.
    pub(super) fn export(
        &self,
        training: Vec<(String, String)>,
    ) -> Result<CapabilityModel, TrainError> {
        let (_, encoding, mut meta) = supervised::setup(TrainEnv::Maze(self.mechanism));
        debug_assert_eq!(encoding, self.encoding);
        meta.training = training;
        Ok(CapabilityModel {
            meta,
            mlp: self.net.export()?,
        })
    }
}

/// CIN's value-iteration module on a batch: `Q_k(s, a)` for every cell,
/// `(b, m*m, A)`, from `table` — for every wall pattern (row = its code, bit
/// `i` set when patch slot `i` is free), `P(s'|s, a)` over the 3 x 3
/// neighbourhood, `(2^9, A * 9)`. `Q = R + sum P V`, `V = max(floor, max_a
/// Q)` at free cells, the goal reward at the goal and the floor at walls and
/// outside; values start at the floor, `k` backups.
pub fn plan(g: &Geometry, batch: &Batch, table: &Tensor, k: usize) -> candle_core::Result<Tensor> {
    let (mm, a, f2) = (g.m * g.m, g.actions, g.f * g.f);
    let p = table
        .index_select(&batch.codes, 0)?
        .reshape((batch.b, mm, a, f2))?
        .contiguous()?;
    let mut backup = Backup {
        neighbours: g.neighbour_index.clone(),
        reward: g.reward.clone(),
        keep: batch.keep.clone(),
        fixed: batch.fixed.clone(),
        floor: g.floor,
        mm,
        f2,
        out: Out::V,
    };
    let start: Vec<f32> = batch
        .keep
        .iter()
        .zip(batch.fixed.iter())
        .map(|(k, f)| k * g.floor + f)
        .collect();
    let mut v = Tensor::from_vec(start, (batch.b, mm), p.device())?;
    for _ in 1..k.max(1) {
        v = backup.apply(&p, &v)?;
    }
    backup.out = Out::Q;
    backup.apply(&p, &v)
}

/// Labelled states of `mazes` and how many of them `q` (`(b, m*m, A)`, the
/// mazes in order) gets wrong: its argmax is not an optimal action.
pub fn count_errors(q: &Tensor, mazes: &[&LabelledMaze]) -> candle_core::Result<(usize, usize)> {
    let mm = q.dim(1)?;
    let best: Vec<u32> = q.argmax(D::Minus1)?.flatten_all()?.to_vec1()?;
    let (mut wrong, mut all) = (0usize, 0usize);
    for (bi, z) in mazes.iter().enumerate() {
        for i in 0..mm {
            if z.label[i] < 0 {
                continue;
            }
            all += 1;
            if z.optimal[i] >> best[bi * mm + i] & 1 == 0 {
                wrong += 1;
            }
        }
    }
    Ok((wrong, all))
}
