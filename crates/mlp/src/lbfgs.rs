//! Full-batch L-BFGS (Nocedal 1980; Nocedal and Wright, *Numerical Optimization*, Algorithm
//! 7.4 with the initial scaling of eq. 7.20) with a backtracking Armijo line search.
//!
//! Mini-batch steps leave the weights jittering around a minimum by an amount set by the
//! step size and the gradient noise; on the exact gradient of the whole training set,
//! L-BFGS then walks into it. Used by training as its last phase
//! ([`crate::TrainConfig::polish_iterations`]).

use std::collections::VecDeque;

/// Curvature pairs kept.
const MEMORY: usize = 10;
/// Armijo's sufficient-decrease constant.
const SUFFICIENT_DECREASE: f64 = 1e-4;
/// Halvings of the step before the line search gives up.
const MAX_HALVINGS: usize = 30;

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| f64::from(x) * f64::from(y)).sum()
}

/// What [`minimise`] minimises.
pub(crate) trait Objective {
    /// `f(x)`, with `∇f(x)` written into `gradient`.
    fn evaluate(&mut self, x: &[f32], gradient: &mut [f32]) -> f64;
    /// Runs after each accepted step; `false` stops the minimisation.
    fn accept(&mut self, _x: &[f32], _loss: f64) -> bool {
        true
    }
}

/// Minimises `objective` from `x` for at most `iterations` iterations, stopping early when
/// [`Objective::accept`] says so or the line search finds no decrease (the minimum, to the
/// precision of f32 weights). Returns the iterations taken.
pub(crate) fn minimise(x: &mut [f32], iterations: usize, objective: &mut impl Objective) -> usize {
    let n = x.len();
    let mut gradient = vec![0.0f32; n];
    let mut loss = objective.evaluate(x, &mut gradient);
    let (mut direction, mut trial, mut trial_gradient) = (vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]);
    let mut pairs: VecDeque<(Vec<f32>, Vec<f32>, f64)> = VecDeque::with_capacity(MEMORY);
    let mut alphas = [0.0f64; MEMORY];
    for iteration in 0..iterations {
        // Two-loop recursion: direction = −H ∇f.
        let mut q: Vec<f64> = gradient.iter().map(|&g| f64::from(g)).collect();
        for (k, (s, y, rho)) in pairs.iter().enumerate().rev() {
            let alpha = rho * s.iter().zip(&q).map(|(&s, q)| f64::from(s) * q).sum::<f64>();
            alphas[k] = alpha;
            q.iter_mut().zip(y).for_each(|(q, &y)| *q -= alpha * f64::from(y));
        }
        let scale = match pairs.back() {
            Some((s, y, _)) => dot(s, y) / dot(y, y),
            // The first step moves by about 1e-3 of the weights' unit.
            None => 1e-3 / dot(&gradient, &gradient).sqrt().max(f64::MIN_POSITIVE),
        };
        q.iter_mut().for_each(|q| *q *= scale);
        for (k, (s, y, rho)) in pairs.iter().enumerate() {
            let beta = rho * y.iter().zip(&q).map(|(&y, q)| f64::from(y) * q).sum::<f64>();
            q.iter_mut().zip(s).for_each(|(q, &s)| *q += (alphas[k] - beta) * f64::from(s));
        }
        direction.iter_mut().zip(&q).for_each(|(d, &q)| *d = -q as f32);
        let mut slope = dot(&gradient, &direction);
        if slope.is_nan() || slope >= 0.0 {
            // Not a descent direction (curvature pairs gone stale): restart from steepest descent.
            pairs.clear();
            let scale = 1e-3 / dot(&gradient, &gradient).sqrt().max(f64::MIN_POSITIVE);
            direction.iter_mut().zip(&gradient).for_each(|(d, &g)| *d = -(scale * f64::from(g)) as f32);
            slope = dot(&gradient, &direction);
        }
        // Backtracking from the full step.
        let mut step = 1.0f64;
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            trial
                .iter_mut()
                .zip(x.iter())
                .zip(&direction)
                .for_each(|((t, &x), &d)| *t = x + (step * f64::from(d)) as f32);
            let trial_loss = objective.evaluate(&trial, &mut trial_gradient);
            // Strictly lower too: once the step is below the weights' f32 precision the trial
            // point is the current one, and the Armijo bound rounds to the current loss.
            if trial_loss.is_finite() && trial_loss < loss && trial_loss <= loss + SUFFICIENT_DECREASE * step * slope {
                accepted = Some(trial_loss);
                break;
            }
            step *= 0.5;
        }
        let Some(trial_loss) = accepted else { return iteration };
        let s: Vec<f32> = trial.iter().zip(x.iter()).map(|(t, x)| t - x).collect();
        let y: Vec<f32> = trial_gradient.iter().zip(&gradient).map(|(a, b)| a - b).collect();
        let curvature = dot(&s, &y);
        if curvature > 1e-12 * dot(&y, &y).sqrt() * dot(&s, &s).sqrt() {
            if pairs.len() == MEMORY {
                pairs.pop_front();
            }
            pairs.push_back((s, y, 1.0 / curvature));
        }
        x.copy_from_slice(&trial);
        std::mem::swap(&mut gradient, &mut trial_gradient);
        loss = trial_loss;
        if !objective.accept(x, loss) {
            return iteration + 1;
        }
    }
    iterations
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f = (1 − a)² + 100 (b − a²)², minimum 0 at (1, 1), a curved narrow valley.
    struct Rosenbrock;

    impl Objective for Rosenbrock {
        fn evaluate(&mut self, x: &[f32], g: &mut [f32]) -> f64 {
            let (a, b) = (f64::from(x[0]), f64::from(x[1]));
            g[0] = (-2.0 * (1.0 - a) - 400.0 * a * (b - a * a)) as f32;
            g[1] = (200.0 * (b - a * a)) as f32;
            (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
        }
    }

    #[test]
    fn it_finds_the_minimum_of_the_rosenbrock_valley() {
        let mut x = [-1.2f32, 1.0];
        let taken = minimise(&mut x, 500, &mut Rosenbrock);
        assert!((x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 2e-3, "{x:?} after {taken} iterations");
    }

    /// f = x⁴ (flat at its minimum, so no step lands on it), which stops after `steps`
    /// accepted steps.
    struct Counted {
        steps: usize,
    }

    impl Objective for Counted {
        fn evaluate(&mut self, x: &[f32], g: &mut [f32]) -> f64 {
            g[0] = 4.0 * x[0].powi(3);
            f64::from(x[0]).powi(4)
        }
        fn accept(&mut self, _x: &[f32], _loss: f64) -> bool {
            self.steps -= 1;
            self.steps > 0
        }
    }

    #[test]
    fn it_stops_when_the_objective_says_so() {
        let mut x = [3.0f32];
        assert_eq!(minimise(&mut x, 100, &mut Counted { steps: 4 }), 4);
        assert!(x[0].abs() < 3.0);
    }

    /// f = (x − 1)², whose minimum a secant step lands on.
    struct Quadratic;

    impl Objective for Quadratic {
        fn evaluate(&mut self, x: &[f32], g: &mut [f32]) -> f64 {
            g[0] = 2.0 * (x[0] - 1.0);
            f64::from(x[0] - 1.0).powi(2)
        }
    }

    #[test]
    fn it_stops_once_no_step_lowers_the_function() {
        let mut x = [3.0f32];
        let taken = minimise(&mut x, 100, &mut Quadratic);
        assert!(taken < 10, "{taken} iterations");
        assert!((x[0] - 1.0).abs() < 1e-6, "{x:?}");
    }
}
