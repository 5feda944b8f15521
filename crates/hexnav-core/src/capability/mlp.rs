//! The MLP: dense layers run by `sgemm` on plain `f32` weights.
//!
//! The layers' sizes are checked when they are built ([`Dense::new`],
//! [`Mlp::new`]) and their fields are private, so the unchecked `sgemm`
//! in [`Mlp::forward`] always gets slices as long as the sizes it is told.

use crate::CoreError;

/// One dense layer, `y = W x + b`, `W` row-major `out x in`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    inputs: usize,
    outputs: usize,
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl Dense {
    /// A layer of `inputs -> outputs` from its row-major `outputs x inputs`
    /// weights (candle's `Linear` layout) and its `outputs` biases; an
    /// error if a width is 0 or a length does not fit.
    pub fn new(
        inputs: usize,
        outputs: usize,
        weight: Vec<f32>,
        bias: Vec<f32>,
    ) -> Result<Self, CoreError> {
        let problem = if inputs == 0 || outputs == 0 {
            Some(format!("a layer of {inputs} -> {outputs} has no width"))
        } else if inputs.checked_mul(outputs) != Some(weight.len()) {
            Some(format!(
                "{} weights for a {outputs} x {inputs} layer",
                weight.len()
            ))
        } else if bias.len() != outputs {
            Some(format!("{} biases for {outputs} outputs", bias.len()))
        } else {
            None
        };
        match problem {
            Some(problem) => Err(CoreError::WeightTensor {
                name: "layer".into(),
                problem,
            }),
            None => Ok(Self {
                inputs,
                outputs,
                weight,
                bias,
            }),
        }
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Weights, row-major `outputs x inputs`.
    pub fn weight(&self) -> &[f32] {
        &self.weight
    }

    /// Biases, `outputs`.
    pub fn bias(&self) -> &[f32] {
        &self.bias
    }
}

/// A ReLU MLP: hidden layers then a linear output layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    layers: Vec<Dense>,
}

impl Mlp {
    /// An MLP of these layers in order (ReLU after every layer but the
    /// last); an error if there are none or one's inputs are not the
    /// previous one's outputs.
    pub fn new(layers: Vec<Dense>) -> Result<Self, CoreError> {
        if layers.is_empty() {
            return Err(CoreError::WeightTensor {
                name: "layers".into(),
                problem: "no layers".into(),
            });
        }
        for (i, pair) in layers.windows(2).enumerate() {
            if pair[0].outputs != pair[1].inputs {
                return Err(CoreError::WeightTensor {
                    name: format!("layers.{}.weight", i + 1),
                    problem: format!(
                        "{} inputs after a layer of {} outputs",
                        pair[1].inputs, pair[0].outputs
                    ),
                });
            }
        }
        Ok(Self { layers })
    }

    /// The layers in order.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.inputs)
    }

    /// Forward pass for `n` row-major inputs; returns `n x outputs` logits.
    ///
    /// # Panics
    /// If `input` does not hold `n x inputs` values (a caller's bug, not
    /// input from outside: patches are encoded to the model's width).
    pub fn forward(&self, input: &[f32], n: usize) -> Vec<f32> {
        assert_eq!(
            Some(input.len()),
            n.checked_mul(self.inputs()),
            "{n} inputs of width {} expected",
            self.inputs()
        );
        let widest = self.layers.iter().map(|l| l.outputs).max().unwrap_or(0);
        assert!(n.checked_mul(widest).is_some(), "{n} rows overflow");
        let mut x = input.to_vec();
        let last = self.layers.len().saturating_sub(1);
        for (li, layer) in self.layers.iter().enumerate() {
            let mut y = vec![0.0f32; n * layer.outputs];
            for row in 0..n {
                y[row * layer.outputs..(row + 1) * layer.outputs].copy_from_slice(&layer.bias);
            }
            // SAFETY: `x` holds n x layer.inputs values (the assertion above
            // for the first layer, `Mlp::new`'s width check for the others),
            // `weight` outputs x inputs (`Dense::new`) and `y` n x outputs
            // (no product overflows: the assertions above), matching the
            // dimensions and strides given.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layers_of_the_wrong_size_are_refused() {
        assert!(Dense::new(2, 3, vec![0.0; 6], vec![0.0; 3]).is_ok());
        assert!(Dense::new(2, 3, vec![0.0; 5], vec![0.0; 3]).is_err());
        assert!(Dense::new(2, 3, vec![0.0; 6], vec![0.0; 2]).is_err());
        assert!(Dense::new(0, 3, vec![], vec![0.0; 3]).is_err());
        assert!(Dense::new(usize::MAX, 2, vec![], vec![0.0; 2]).is_err());
        let a = Dense::new(2, 3, vec![0.0; 6], vec![0.0; 3]).unwrap();
        let b = Dense::new(4, 1, vec![0.0; 4], vec![0.0; 1]).unwrap();
        assert!(Mlp::new(vec![a.clone(), b]).is_err());
        assert!(Mlp::new(Vec::new()).is_err());
        let c = Dense::new(3, 1, vec![1.0, -1.0, 2.0], vec![0.5]).unwrap();
        let mlp = Mlp::new(vec![a, c]).unwrap();
        assert_eq!(mlp.forward(&[1.0, 2.0, 3.0, 4.0], 2), vec![0.5, 0.5]);
    }

    #[test]
    #[should_panic(expected = "inputs of width 2 expected")]
    fn a_short_input_panics_instead_of_reading_past_it() {
        let a = Dense::new(2, 1, vec![1.0, 1.0], vec![0.0]).unwrap();
        let _ = Mlp::new(vec![a]).unwrap().forward(&[1.0, 2.0, 3.0], 2);
    }
}
