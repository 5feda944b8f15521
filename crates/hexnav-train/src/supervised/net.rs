//! The capability MLP under training: ReLU layers, a fixed gain on the
//! logits, initialised like torch's `Linear`.

use super::*;

pub(crate) fn init_linear(
    inputs: usize,
    outputs: usize,
    rng: &mut ChaCha8Rng,
) -> (Vec<f32>, Vec<f32>) {
    let bound = (1.0 / inputs as f32).sqrt();
    let w = (0..inputs * outputs)
        .map(|_| rng.random_range(-bound..bound))
        .collect();
    let b = (0..outputs)
        .map(|_| rng.random_range(-bound..bound))
        .collect();
    (w, b)
}

/// The capability MLP under training: ReLU layers, a fixed gain on the logits.
pub(crate) struct Net {
    pub(crate) layers: Vec<(Var, Var)>,
    pub(crate) gain: f64,
}

impl Net {
    /// Layers of widths `dims` (input first), initialised like torch's `Linear`.
    pub(crate) fn new(
        dims: &[usize],
        gain: f64,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> candle_core::Result<Self> {
        let mut layers = Vec::new();
        for w in dims.windows(2) {
            let (wv, bv) = init_linear(w[0], w[1], rng);
            layers.push((
                Var::from_tensor(&Tensor::from_vec(wv, (w[1], w[0]), device)?)?,
                Var::from_tensor(&Tensor::from_vec(bv, w[1], device)?)?,
            ));
        }
        Ok(Self { layers, gain })
    }

    /// The trainable variables.
    pub(crate) fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|(w, b)| [w.clone(), b.clone()])
            .collect()
    }

    pub(crate) fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            h = h
                .matmul(&w.as_tensor().t()?)?
                .broadcast_add(b.as_tensor())?;
            if i != last {
                h = h.relu()?;
            }
        }
        h * self.gain
    }

    pub(crate) fn export(&self) -> candle_core::Result<Mlp> {
        let mut layers = Vec::new();
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let (outputs, inputs) = w.as_tensor().dims2()?;
            let g = if i == last { self.gain as f32 } else { 1.0 };
            let weight: Vec<f32> = w.as_tensor().flatten_all()?.to_vec1()?;
            let bias: Vec<f32> = b.as_tensor().to_vec1()?;
            let dense = Dense::new(
                inputs,
                outputs,
                weight.into_iter().map(|v| v * g).collect(),
                bias.into_iter().map(|v| v * g).collect(),
            );
            layers.push(dense.map_err(|e| candle_core::Error::Msg(e.to_string()))?);
        }
        Mlp::new(layers).map_err(|e| candle_core::Error::Msg(e.to_string()))
    }
}
