//! Per-column standardisation: `x̂[k] = (x[k] − mean[k]) / std[k]`, and its inverse
//! `x[k] = x̂[k] · std[k] + mean[k]`.
//!
//! Training computes one for the inputs and one for the outputs from the training patterns
//! and stores both in the [`Network`](crate::Network), so inference takes raw marker
//! movements and returns raw muscle parameters. Standardised data give every column the
//! same scale, which keeps the first layer's sigmoid units out of saturation and lets one
//! learning rate suit every output.

use serde::{Deserialize, Serialize};

/// A column whose spread is below this fraction of its magnitude is taken as constant:
/// f32 data carry about 7 significant digits (ε = 1.2e-7), so variation below 1e-6 of the
/// value is rounding noise, and dividing by it would amplify that noise a millionfold.
const RELATIVE_CONSTANT_SPREAD: f64 = 1e-6;
/// Absolute floor of the same guard, for columns whose mean is zero.
const ABSOLUTE_CONSTANT_SPREAD: f64 = 1e-12;

/// Mean and standard deviation of each column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Standardisation {
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl Standardisation {
    /// The identity map on `columns` columns: mean 0, standard deviation 1.
    pub fn identity(columns: usize) -> Self {
        Self { mean: vec![0.0; columns], std: vec![1.0; columns] }
    }

    /// Mean and population standard deviation of each column of `rows`, computed in f64.
    /// A constant column (see the guard above) gets standard deviation 1, so it maps to 0
    /// instead of to ±infinity. With no rows this is the identity.
    pub(crate) fn from_rows<'a>(columns: usize, rows: impl Iterator<Item = &'a [f32]> + Clone) -> Self {
        let mut count = 0usize;
        let mut sum = vec![0.0f64; columns];
        for row in rows.clone() {
            count += 1;
            for (s, &v) in sum.iter_mut().zip(row) {
                *s += f64::from(v);
            }
        }
        if count == 0 {
            return Self::identity(columns);
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / count as f64).collect();
        let mut squares = vec![0.0f64; columns];
        for row in rows {
            for ((s, &v), m) in squares.iter_mut().zip(row).zip(&mean) {
                *s += (f64::from(v) - m).powi(2);
            }
        }
        let std = squares
            .iter()
            .zip(&mean)
            .map(|(s, m)| {
                let std = (s / count as f64).sqrt();
                let constant = ABSOLUTE_CONSTANT_SPREAD.max(RELATIVE_CONSTANT_SPREAD * m.abs());
                if std > constant { std as f32 } else { 1.0 }
            })
            .collect();
        Self { mean: mean.iter().map(|&m| m as f32).collect(), std }
    }

    /// A standardisation from stored parameters; the caller has checked them.
    pub(crate) fn from_parts(mean: Vec<f32>, std: Vec<f32>) -> Self {
        Self { mean, std }
    }

    /// Number of columns.
    pub fn columns(&self) -> usize {
        self.mean.len()
    }

    /// Mean of each column, in the column's raw unit.
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// Standard deviation of each column, in the column's raw unit; always positive.
    pub fn std(&self) -> &[f32] {
        &self.std
    }

    /// `standardised[k] = (raw[k] − mean[k]) / std[k]`.
    #[inline]
    pub(crate) fn standardise_into(&self, raw: &[f32], standardised: &mut [f32]) {
        for (((s, &r), m), d) in standardised.iter_mut().zip(raw).zip(&self.mean).zip(&self.std) {
            *s = (r - m) / d;
        }
    }

    /// `values[k] ← values[k] · std[k] + mean[k]`.
    #[inline]
    pub(crate) fn restore_in_place(&self, values: &mut [f32]) {
        for ((v, m), d) in values.iter_mut().zip(&self.mean).zip(&self.std) {
            *v = *v * d + m;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Standardisation;

    #[test]
    fn columns_get_their_own_mean_and_population_std() {
        let rows: [&[f32]; 4] = [&[1.0, 10.0], &[2.0, 10.0], &[3.0, 30.0], &[4.0, 30.0]];
        let s = Standardisation::from_rows(2, rows.iter().copied());
        assert_eq!(s.mean(), &[2.5, 20.0]);
        // Population std of [1, 2, 3, 4] is √1.25; of [10, 10, 30, 30] it is 10.
        assert_eq!(s.std(), &[1.25f32.sqrt(), 10.0]);
    }

    #[test]
    fn a_constant_column_gets_unit_std_and_standardises_to_zero() {
        let rows: [&[f32]; 3] = [&[0.3], &[0.3], &[0.3]];
        let s = Standardisation::from_rows(1, rows.iter().copied());
        assert_eq!(s.std(), &[1.0]);
        let mut out = [f32::NAN];
        s.standardise_into(&[0.3], &mut out);
        assert_eq!(out, [0.0]);
    }

    #[test]
    fn restoring_undoes_standardising() {
        let rows: [&[f32]; 3] = [&[-1.0, 0.25], &[4.0, 0.5], &[2.0, 2.0]];
        let s = Standardisation::from_rows(2, rows.iter().copied());
        let mut v = [0.0; 2];
        s.standardise_into(&[3.0, 1.0], &mut v);
        s.restore_in_place(&mut v);
        assert!((v[0] - 3.0).abs() < 1e-6 && (v[1] - 1.0).abs() < 1e-6);
    }
}
