//! Parameter updates from a mini-batch gradient `g` with learning rate `η`.
//!
//! - SGD with momentum (Rumelhart, Hinton and Williams 1986; Qian 1999):
//!   `v ← μ·v − η·g`, `θ ← θ + v`.
//! - Adam (Kingma and Ba, ICLR 2015), with bias correction:
//!   `m ← β₁·m + (1 − β₁)·g`, `s ← β₂·s + (1 − β₂)·g²`,
//!   `θ ← θ − η · (m / (1 − β₁ᵗ)) / (√(s / (1 − β₂ᵗ)) + ε)`.

use crate::dense::{Dense, DenseGradient};

/// Which update rule training uses, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Optimizer {
    /// Mini-batch stochastic gradient descent with classical momentum.
    SgdMomentum {
        /// Momentum `μ` in `[0, 1)`; 0 is plain SGD. A usual value is 0.9.
        momentum: f32,
    },
    /// Adam.
    Adam {
        /// Decay `β₁` of the gradient's running mean, in `[0, 1)`; usually 0.9.
        beta1: f32,
        /// Decay `β₂` of the squared gradient's running mean, in `[0, 1)`; usually 0.999.
        beta2: f32,
        /// `ε` added to the denominator, in the parameters' (standardised) unit; usually
        /// 1e-8.
        epsilon: f32,
    },
}

impl Optimizer {
    /// Adam with the defaults of Kingma and Ba: `β₁ = 0.9`, `β₂ = 0.999`, `ε = 1e-8`.
    pub const ADAM: Self = Self::Adam { beta1: 0.9, beta2: 0.999, epsilon: 1e-8 };

    /// SGD with momentum 0.9.
    pub const SGD_MOMENTUM: Self = Self::SgdMomentum { momentum: 0.9 };

    /// `Err(reason)` when a parameter is out of its range.
    pub(crate) fn check(&self) -> Result<(), &'static str> {
        let unit = |v: f32| (0.0..1.0).contains(&v);
        match *self {
            Self::SgdMomentum { momentum } if !unit(momentum) => Err("momentum must lie in [0, 1)"),
            Self::Adam { beta1, beta2, .. } if !unit(beta1) || !unit(beta2) => {
                Err("Adam's beta1 and beta2 must lie in [0, 1)")
            }
            Self::Adam { epsilon, .. } if !(epsilon > 0.0 && epsilon.is_finite()) => {
                Err("Adam's epsilon must be positive and finite")
            }
            _ => Ok(()),
        }
    }
}

/// Per-parameter state of the optimiser: velocity (SGD) or first and second moments (Adam),
/// laid out like the layers' `[weights, biases]`.
#[derive(Debug, Clone)]
pub(crate) struct OptimizerState {
    optimizer: Optimizer,
    first: Vec<Vec<f32>>,
    second: Vec<Vec<f32>>,
    /// `β₁ᵗ` and `β₂ᵗ`, kept as running products in f64 so long runs lose no precision.
    beta1_power: f64,
    beta2_power: f64,
}

impl OptimizerState {
    pub(crate) fn new(optimizer: Optimizer, layers: &[Dense]) -> Self {
        let zeros: Vec<Vec<f32>> =
            layers.iter().flat_map(|l| [vec![0.0; l.weights().len()], vec![0.0; l.biases().len()]]).collect();
        let second = match optimizer {
            Optimizer::Adam { .. } => zeros.clone(),
            Optimizer::SgdMomentum { .. } => Vec::new(),
        };
        Self { optimizer, first: zeros, second, beta1_power: 1.0, beta2_power: 1.0 }
    }

    /// Applies one update with the mean mini-batch gradient.
    pub(crate) fn step(&mut self, learning_rate: f32, layers: &mut [Dense], gradient: &[DenseGradient]) {
        let parameters = layers.iter_mut().flat_map(Dense::parameters_mut);
        let gradients = gradient.iter().flat_map(DenseGradient::parts);
        match self.optimizer {
            Optimizer::SgdMomentum { momentum } => {
                for ((theta, g), v) in parameters.zip(gradients).zip(&mut self.first) {
                    for ((theta, g), v) in theta.iter_mut().zip(g).zip(v.iter_mut()) {
                        *v = momentum * *v - learning_rate * g;
                        *theta += *v;
                    }
                }
            }
            Optimizer::Adam { beta1, beta2, epsilon } => {
                self.beta1_power *= f64::from(beta1);
                self.beta2_power *= f64::from(beta2);
                // Folding both bias corrections into the step size and ε is the form of
                // Kingma and Ba's §2 ("efficiency ... by changing the order of computation").
                let correction1 = 1.0 - self.beta1_power;
                let correction2 = 1.0 - self.beta2_power;
                let step_size = (f64::from(learning_rate) * correction2.sqrt() / correction1) as f32;
                let epsilon_hat = (f64::from(epsilon) * correction2.sqrt()) as f32;
                let moments = self.first.iter_mut().zip(self.second.iter_mut());
                for ((theta, g), (m, s)) in parameters.zip(gradients).zip(moments) {
                    for (((theta, &g), m), s) in theta.iter_mut().zip(g).zip(m.iter_mut()).zip(s.iter_mut()) {
                        *m = beta1 * *m + (1.0 - beta1) * g;
                        *s = beta2 * *s + (1.0 - beta2) * g * g;
                        *theta -= step_size * *m / (s.sqrt() + epsilon_hat);
                    }
                }
            }
        }
    }
}
