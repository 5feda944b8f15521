//! The MLP: dense layers run by `sgemm` on plain `f32` weights.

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
