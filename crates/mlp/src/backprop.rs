//! Back-propagation of the squared error through a [`Network`]'s layers.
//!
//! Works on standardised data (the trainer standardises every pattern once). For one pattern
//! with standardised target `t` and network output `y`, both `[m]`, and error `e = y − t`, the
//! loss is the mean squared error `L = (1/m) Σ_k e_k²`, so `∂L/∂y = (2/m) e`, or with a
//! symmetric metric `M` the weighted `L = (1/m) eᵀ M e`, so `∂L/∂y = (2/m) M e`; a
//! mini-batch's loss is the mean of its patterns' losses.

use crate::dense::DenseGradient;
use crate::network::Network;

/// How one pattern's output error is weighed (module docs).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Loss {
    /// Every output alike.
    MeanSquared,
    /// `M`, row-major `m × m`, symmetric, in standardised output units.
    Metric(Vec<f32>),
}

/// The outputs of every layer for one pattern, kept for the backward pass, and the delta
/// buffers; allocated once per training run.
#[derive(Debug, Clone)]
pub(crate) struct Trace {
    /// `outputs[k]` is layer `k`'s output.
    outputs: Vec<Vec<f32>>,
    /// `deltas[k]` is `∂L/∂(layer k's output)`, turned into `∂L/∂z` by the layer.
    deltas: Vec<Vec<f32>>,
    /// The output error `e = y − t`.
    error: Vec<f32>,
    loss: Loss,
}

impl Trace {
    pub(crate) fn new(network: &Network, loss: Loss) -> Self {
        let outputs: Vec<Vec<f32>> = network.layers.iter().map(|layer| vec![0.0; layer.outputs()]).collect();
        Self { deltas: outputs.clone(), outputs, error: vec![0.0; network.output_count()], loss }
    }

    /// The loss of the last forward pass against `target`; leaves `∂L/∂y` in the last delta.
    fn output_loss(&mut self, target: &[f32]) -> f32 {
        let last = self.outputs.len() - 1;
        for ((e, y), t) in self.error.iter_mut().zip(&self.outputs[last]).zip(target) {
            *e = y - t;
        }
        let scale = 2.0 / target.len() as f32;
        let delta = &mut self.deltas[last];
        let mut sum = 0.0;
        match &self.loss {
            Loss::MeanSquared => {
                for (d, &e) in delta.iter_mut().zip(&self.error) {
                    *d = scale * e;
                    sum += e * e;
                }
            }
            Loss::Metric(metric) => {
                for ((d, row), &e) in delta.iter_mut().zip(metric.chunks_exact(self.error.len())).zip(&self.error) {
                    let weighted: f32 = row.iter().zip(&self.error).map(|(m, e)| m * e).sum();
                    *d = scale * weighted;
                    sum += e * weighted;
                }
            }
        }
        sum / target.len() as f32
    }

    /// Runs the layers on the standardised `input`, keeping each layer's output.
    pub(crate) fn forward(&mut self, network: &Network, input: &[f32]) {
        let mut previous = input;
        for (layer, output) in network.layers.iter().zip(self.outputs.iter_mut()) {
            layer.forward(previous, output);
            previous = output;
        }
    }

    /// The loss of the network on one standardised pattern.
    pub(crate) fn loss(&mut self, network: &Network, input: &[f32], target: &[f32]) -> f32 {
        self.forward(network, input);
        self.output_loss(target)
    }

    /// Adds `weight` times the gradient of one pattern's loss to `gradient` (one entry per
    /// layer) and returns the loss.
    pub(crate) fn accumulate_gradient(
        &mut self,
        network: &Network,
        input: &[f32],
        target: &[f32],
        weight: f32,
        gradient: &mut [DenseGradient],
    ) -> f32 {
        self.forward(network, input);
        let loss = self.output_loss(target);
        let last = self.deltas.len() - 1;
        self.deltas[last].iter_mut().for_each(|d| *d *= weight);
        for k in (0..network.layers.len()).rev() {
            let layer_input: &[f32] = if k == 0 { input } else { &self.outputs[k - 1] };
            // Split so layer k's delta and layer k − 1's delta can be borrowed together.
            let (before, from_k) = self.deltas.split_at_mut(k);
            let input_delta = before.last_mut().map(Vec::as_mut_slice);
            network.layers[k].backward(layer_input, &self.outputs[k], &mut from_k[0], &mut gradient[k], input_delta);
        }
        loss
    }
}

pub(crate) fn zero_gradient(network: &Network) -> Vec<DenseGradient> {
    network.layers.iter().map(|layer| layer.zero_gradient()).collect()
}

#[cfg(test)]
mod tests {
    //! Gradient check: the analytic gradient (f32) against central finite differences of an
    //! independent f64 evaluation of the same loss at the same weights.
    //!
    //! In f64 with step h = 1e-5 the central difference has truncation error ~h²·|L'''| ≈ 1e-10
    //! and rounding error ~1e-16/h ≈ 1e-11, so it is exact for this purpose. The analytic
    //! gradient is computed in f32 (ε ≈ 1.2e-7) through at most three layers of sums of at
    //! most six terms of magnitude ≲ 5, so its error is ≲ 1e-5; the tolerance
    //! 1e-4·(1 + |g|) leaves a factor of ten above that, while a missing or wrong derivative
    //! factor would be off by a sizeable fraction of |g| (gradients here are O(0.1–1)).

    use super::*;
    use crate::activation::Activation;
    use crate::network::LayerSpec;

    /// `(inputs, activation, weights, biases)` of one layer, in f64.
    type ReferenceLayer = (usize, Activation, Vec<f64>, Vec<f64>);

    /// The loss of the module docs, written out from the formulas, in f64; `metric` is `M`
    /// (the mean squared error without one).
    fn reference_loss(layers: &[ReferenceLayer], metric: Option<&[f64]>, x: &[f64], t: &[f64]) -> f64 {
        let mut a = x.to_vec();
        for (inputs, activation, w, b) in layers {
            a = b
                .iter()
                .enumerate()
                .map(|(i, b_i)| {
                    let z = b_i + (0..*inputs).map(|j| w[i * inputs + j] * a[j]).sum::<f64>();
                    match activation {
                        Activation::Linear => z,
                        Activation::Sigmoid => 1.0 / (1.0 + (-z).exp()),
                    }
                })
                .collect();
        }
        let e: Vec<f64> = a.iter().zip(t).map(|(y, t)| y - t).collect();
        let m = e.len();
        let weighted = |i: usize| metric.map_or(e[i], |w| (0..m).map(|j| w[i * m + j] * e[j]).sum());
        (0..m).map(|i| e[i] * weighted(i)).sum::<f64>() / m as f64
    }

    fn parameter_mut(layers: &mut [ReferenceLayer], k: usize, is_bias: bool, p: usize) -> &mut f64 {
        if is_bias { &mut layers[k].3[p] } else { &mut layers[k].2[p] }
    }

    fn check_gradient(inputs: usize, specs: &[LayerSpec], metric: Option<Vec<f32>>) {
        let network = Network::new(inputs, specs, 11).unwrap();
        let outputs = network.output_count();
        let x: Vec<f32> = (0..inputs).map(|j| (j as f32 * 1.3 + 0.4).sin() * 1.5).collect();
        let t: Vec<f32> = (0..outputs).map(|k| (k as f32 * 0.7 - 0.2).cos()).collect();

        let mut gradient = zero_gradient(&network);
        let loss_kind = metric.clone().map_or(Loss::MeanSquared, Loss::Metric);
        let mut trace = Trace::new(&network, loss_kind);
        let loss = trace.accumulate_gradient(&network, &x, &t, 1.0, &mut gradient);

        let mut layers: Vec<ReferenceLayer> = network
            .layers()
            .iter()
            .map(|l| {
                let w = l.weights().iter().map(|&v| f64::from(v)).collect();
                let b = l.biases().iter().map(|&v| f64::from(v)).collect();
                (l.inputs(), l.activation(), w, b)
            })
            .collect();
        let x64: Vec<f64> = x.iter().map(|&v| f64::from(v)).collect();
        let t64: Vec<f64> = t.iter().map(|&v| f64::from(v)).collect();
        let metric64: Option<Vec<f64>> = metric.map(|m| m.iter().map(|&v| f64::from(v)).collect());
        let metric64 = metric64.as_deref();
        let reference = reference_loss(&layers, metric64, &x64, &t64);
        assert!((f64::from(loss) - reference).abs() < 1e-5 * (1.0 + reference));

        let h = 1e-5;
        let mut largest = 0.0f64;
        for (k, layer_gradient) in gradient.iter().enumerate() {
            for (is_bias, analytic) in [(false, &layer_gradient.weights), (true, &layer_gradient.biases)] {
                for (p, &g) in analytic.iter().enumerate() {
                    let original = *parameter_mut(&mut layers, k, is_bias, p);
                    *parameter_mut(&mut layers, k, is_bias, p) = original + h;
                    let up = reference_loss(&layers, metric64, &x64, &t64);
                    *parameter_mut(&mut layers, k, is_bias, p) = original - h;
                    let down = reference_loss(&layers, metric64, &x64, &t64);
                    *parameter_mut(&mut layers, k, is_bias, p) = original;
                    let numeric = (up - down) / (2.0 * h);
                    largest = largest.max(numeric.abs());
                    let g = f64::from(g);
                    assert!(
                        (g - numeric).abs() <= 1e-4 * (1.0 + numeric.abs()),
                        "layer {k} {} {p}: analytic {g}, finite difference {numeric}",
                        if is_bias { "bias" } else { "weight" },
                    );
                }
            }
        }
        // The check means something only if the gradient is not negligible.
        assert!(largest > 1e-2, "largest gradient component {largest}");
    }

    #[test]
    fn a_linear_layer_back_propagates_the_finite_difference_gradient() {
        check_gradient(5, &[LayerSpec::linear(3)], None);
    }

    #[test]
    fn a_sigmoid_layer_back_propagates_the_finite_difference_gradient() {
        check_gradient(5, &[LayerSpec::sigmoid(3)], None);
    }

    #[test]
    fn the_paper_structure_back_propagates_the_finite_difference_gradient() {
        check_gradient(6, &[LayerSpec::linear(5), LayerSpec::sigmoid(5), LayerSpec::linear(4)], None);
    }

    #[test]
    fn stacked_sigmoid_layers_back_propagate_the_finite_difference_gradient() {
        check_gradient(4, &[LayerSpec::sigmoid(6), LayerSpec::sigmoid(3)], None);
    }

    #[test]
    fn a_metric_weighted_loss_back_propagates_the_finite_difference_gradient() {
        // Symmetric with off-diagonal coupling, as JᵀJ of a response is.
        #[rustfmt::skip]
        let metric = vec![
            2.0, 0.5, -0.3,
            0.5, 1.0, 0.2,
            -0.3, 0.2, 0.5,
        ];
        check_gradient(5, &[LayerSpec::linear(4), LayerSpec::sigmoid(4), LayerSpec::linear(3)], Some(metric));
    }
}
