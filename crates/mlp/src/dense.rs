//! Fully connected layer: `y = f(W·x + b)`.
//!
//! Shapes, with `n` = [`Dense::inputs`] and `m` = [`Dense::outputs`]:
//!
//! - `x`: `[n]`, the previous layer's outputs (or the standardised network input);
//! - `W`: `[m × n]`, row-major: row `i` holds the weights into unit `i`, so
//!   `W[i][j]` is stored at `weights[i * n + j]` (the `(out, in)` layout of candle-nn and
//!   PyTorch);
//! - `b`: `[m]`;
//! - `y`: `[m]`, with `f` the layer's [`Activation`] applied element-wise.
//!
//! Back-propagation, for a loss `L` and `δ = ∂L/∂z = ∂L/∂y ⊙ f'(z)`:
//! `∂L/∂W = δ·xᵀ` (`[m × n]`), `∂L/∂b = δ` (`[m]`), `∂L/∂x = Wᵀ·δ` (`[n]`).

use crate::activation::Activation;
use crate::rng::SplitMix64;

/// One fully connected layer: weights, biases and activation.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    inputs: usize,
    outputs: usize,
    activation: Activation,
    /// `[outputs × inputs]`, row-major.
    weights: Vec<f32>,
    /// `[outputs]`.
    biases: Vec<f32>,
}

/// Gradient of the loss with respect to one layer's parameters, laid out like the layer.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DenseGradient {
    pub(crate) weights: Vec<f32>,
    pub(crate) biases: Vec<f32>,
}

impl DenseGradient {
    /// The weights' and the biases' gradients, in that order, as [`Dense::parameters_mut`]
    /// gives the parameters.
    pub(crate) fn parts(&self) -> [&[f32]; 2] {
        [&self.weights, &self.biases]
    }

    /// Every component set to zero.
    pub(crate) fn clear(&mut self) {
        self.weights.fill(0.0);
        self.biases.fill(0.0);
    }

    /// Every component times `factor`.
    pub(crate) fn scale(&mut self, factor: f32) {
        self.weights.iter_mut().chain(&mut self.biases).for_each(|v| *v *= factor);
    }
}

impl Dense {
    /// Glorot/Xavier uniform initialisation (Glorot and Bengio, AISTATS 2010):
    /// `W[i][j] ~ U(−a, a)` with `a = √(6 / (n + m))`, biases zero. This keeps the variance
    /// of the weighted sums near that of the inputs in both directions, which with
    /// standardised inputs keeps the sigmoid units out of saturation at the start.
    pub(crate) fn glorot(inputs: usize, outputs: usize, activation: Activation, rng: &mut SplitMix64) -> Self {
        let half_width = (6.0 / (inputs + outputs) as f64).sqrt();
        let weights = (0..inputs * outputs).map(|_| rng.symmetric(half_width) as f32).collect();
        Self { inputs, outputs, activation, weights, biases: vec![0.0; outputs] }
    }

    /// A layer from stored parameters; the caller has checked the lengths.
    pub(crate) fn from_parts(
        inputs: usize,
        outputs: usize,
        activation: Activation,
        weights: Vec<f32>,
        biases: Vec<f32>,
    ) -> Self {
        debug_assert_eq!(weights.len(), inputs * outputs);
        debug_assert_eq!(biases.len(), outputs);
        Self { inputs, outputs, activation, weights, biases }
    }

    /// Number of inputs `n`.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of units (outputs) `m`.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// The activation `f`.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// `W`, `[outputs × inputs]` row-major: `W[i][j]` is `weights()[i * inputs() + j]`.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// `b`, `[outputs]`.
    pub fn biases(&self) -> &[f32] {
        &self.biases
    }

    /// The weights and the biases, in that order, for the optimiser.
    pub(crate) fn parameters_mut(&mut self) -> [&mut [f32]; 2] {
        [&mut self.weights, &mut self.biases]
    }

    pub(crate) fn zero_gradient(&self) -> DenseGradient {
        DenseGradient { weights: vec![0.0; self.weights.len()], biases: vec![0.0; self.biases.len()] }
    }

    /// `y = f(W·x + b)`. `x.len() == inputs`, `y.len() == outputs`; the network checks the
    /// lengths once at its boundary, so they are only debug-asserted here.
    #[inline]
    pub(crate) fn forward(&self, x: &[f32], y: &mut [f32]) {
        debug_assert_eq!(x.len(), self.inputs);
        debug_assert_eq!(y.len(), self.outputs);
        let rows = self.weights.chunks_exact(self.inputs);
        for ((y_i, row), b_i) in y.iter_mut().zip(rows).zip(&self.biases) {
            *y_i = self.activation.apply(dot(row, x) + b_i);
        }
    }

    /// Back-propagates through the layer for one pattern.
    ///
    /// On entry `delta` holds `∂L/∂y`; on exit it holds `δ = ∂L/∂z`. The parameter gradient
    /// is *added* to `gradient` (so a mini-batch accumulates); `∂L/∂x = Wᵀ·δ` is *written*
    /// to `input_delta` when given (the first layer needs no input gradient).
    pub(crate) fn backward(
        &self,
        x: &[f32],
        y: &[f32],
        delta: &mut [f32],
        gradient: &mut DenseGradient,
        input_delta: Option<&mut [f32]>,
    ) {
        debug_assert_eq!(x.len(), self.inputs);
        debug_assert_eq!(y.len(), self.outputs);
        debug_assert_eq!(delta.len(), self.outputs);
        for (d, &y_i) in delta.iter_mut().zip(y) {
            *d *= self.activation.derivative_from_output(y_i);
        }
        let gradient_rows = gradient.weights.chunks_exact_mut(self.inputs);
        for ((row, &d), b) in gradient_rows.zip(delta.iter()).zip(&mut gradient.biases) {
            axpy(d, x, row);
            *b += d;
        }
        if let Some(input_delta) = input_delta {
            debug_assert_eq!(input_delta.len(), self.inputs);
            input_delta.fill(0.0);
            for (row, &d) in self.weights.chunks_exact(self.inputs).zip(delta.iter()) {
                axpy(d, row, input_delta);
            }
        }
    }
}

/// `Σ a[k]·b[k]` with eight independent partial sums: a single running sum is bound by the
/// latency of one addition per element, and the compiler may not reorder float additions
/// itself. The order is fixed, so results stay deterministic.
#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    debug_assert_eq!(a.len(), b.len());
    let mut partial = [0.0f32; 8];
    let (chunks_a, tail_a) = a.as_chunks::<8>();
    let (chunks_b, tail_b) = b.as_chunks::<8>();
    for (ca, cb) in chunks_a.iter().zip(chunks_b) {
        for ((p, x), y) in partial.iter_mut().zip(ca).zip(cb) {
            *p += x * y;
        }
    }
    let tail: f32 = tail_a.iter().zip(tail_b).map(|(x, y)| x * y).sum();
    ((partial[0] + partial[4]) + (partial[1] + partial[5]))
        + ((partial[2] + partial[6]) + (partial[3] + partial[7]))
        + tail
}

/// `y += alpha · x`.
#[inline]
fn axpy(alpha: f32, x: &[f32], y: &mut [f32]) {
    debug_assert_eq!(x.len(), y.len());
    for (y_k, x_k) in y.iter_mut().zip(x) {
        *y_k += alpha * x_k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_computes_activation_of_weighted_sum_plus_bias() {
        // W = [[1, 2], [−1, 0.5]], b = [0.5, −1], x = [3, −2]:
        // z = [3 − 4 + 0.5, −3 − 1 − 1] = [−0.5, −5].
        let layer = Dense::from_parts(2, 2, Activation::Linear, vec![1.0, 2.0, -1.0, 0.5], vec![0.5, -1.0]);
        let mut y = [0.0; 2];
        layer.forward(&[3.0, -2.0], &mut y);
        assert_eq!(y, [-0.5, -5.0]);
    }

    #[test]
    fn dot_agrees_with_a_plain_sum_for_lengths_around_the_chunk_size() {
        for n in [0, 1, 7, 8, 9, 16, 17, 52, 60] {
            let a: Vec<f32> = (0..n).map(|k| (k as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..n).map(|k| (k as f32 * 0.11).cos()).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| f64::from(x * y)).sum();
            assert!((f64::from(dot(&a, &b)) - plain).abs() < 1e-5, "n = {n}");
        }
    }

    #[test]
    fn glorot_weights_lie_within_the_glorot_bound_and_biases_start_at_zero() {
        let mut rng = SplitMix64::new(3);
        let layer = Dense::glorot(52, 60, Activation::Sigmoid, &mut rng);
        let bound = (6.0f32 / 112.0).sqrt();
        assert!(layer.weights().iter().all(|w| w.abs() <= bound));
        assert!(layer.weights().iter().any(|w| w.abs() > 0.9 * bound));
        assert!(layer.biases().iter().all(|&b| b == 0.0));
    }
}
