//! Element-wise activation functions of a [`Dense`](crate::Dense) layer.
//!
//! | kind      | `f(z)`              | `f'(z)` written with `y = f(z)` |
//! |-----------|---------------------|---------------------------------|
//! | `Linear`  | `z`                 | `1`                             |
//! | `Sigmoid` | `1 / (1 + e^(−z))`  | `y · (1 − y)`                   |
//!
//! The paper's networks use linear units in the input, first hidden and output layers "to
//! maintain the range of I/O values" and sigmoid units in the second hidden layer (§3-3).

use serde::{Deserialize, Serialize};

/// The function a layer applies to each unit's weighted sum `z = W·x + b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// Identity: `f(z) = z`.
    Linear,
    /// Logistic sigmoid: `f(z) = 1 / (1 + e^(−z))`, range `(0, 1)`.
    Sigmoid,
}

impl Activation {
    /// `f(z)`.
    #[inline]
    pub fn apply(self, z: f32) -> f32 {
        match self {
            Self::Linear => z,
            // For z below about −88, e^(−z) overflows to +inf and the result is 0, not NaN.
            Self::Sigmoid => 1.0 / (1.0 + (-z).exp()),
        }
    }

    /// `f'(z)` from the unit's output `y = f(z)`; the sigmoid's derivative needs nothing else,
    /// so back-propagation need not keep the weighted sums.
    #[inline]
    pub(crate) fn derivative_from_output(self, y: f32) -> f32 {
        match self {
            Self::Linear => 1.0,
            Self::Sigmoid => y * (1.0 - y),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Activation;

    #[test]
    fn sigmoid_is_one_half_at_zero_and_saturates_without_nan() {
        assert_eq!(Activation::Sigmoid.apply(0.0), 0.5);
        assert_eq!(Activation::Sigmoid.apply(-1000.0), 0.0);
        assert_eq!(Activation::Sigmoid.apply(1000.0), 1.0);
    }

    #[test]
    fn linear_passes_its_input_through() {
        assert_eq!(Activation::Linear.apply(-3.25), -3.25);
    }
}
