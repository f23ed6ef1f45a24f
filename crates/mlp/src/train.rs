//! Training: standardise, split off a validation set, then mini-batch back-propagation
//! through the [`Curriculum`] stages with early stopping (and optionally a decaying step) in
//! the last stage, and optionally a full-batch L-BFGS polish.
//!
//! For a given network seed and [`TrainConfig::seed`] training is bit-for-bit reproducible
//! on a given platform: it runs on one thread, sums in a fixed order and draws the split and
//! every shuffle from one seeded SplitMix64. (Across platforms the sigmoid's `exp` may differ
//! in the last bit.)

use thiserror::Error;

use crate::backprop::{Loss, Trace, zero_gradient};
use crate::curriculum::Curriculum;
use crate::dense::DenseGradient;
use crate::lbfgs;
use crate::network::Network;
use crate::optimizer::{Optimizer, OptimizerState};
use crate::rng::SplitMix64;
use crate::standardisation::Standardisation;

/// One learning pattern: a raw input (feature-point movements), its raw target (muscle
/// parameters) and the strength that places it in the curriculum.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    /// Raw input, `[network inputs]`.
    pub input: Vec<f32>,
    /// Raw target output, `[network outputs]`.
    pub target: Vec<f32>,
    /// How strong the contraction or expression is; weaker patterns are learned first.
    /// Any finite scale works; the paper's 11 steps are `k / 10` for `k = 0..=10`.
    pub strength: f32,
    /// How much the pattern counts in the loss, ≥ 0 (default 1): the losses reported and the
    /// full-batch polish weigh a pattern of weight k as k copies of it, and a mini-batch step
    /// takes k times its gradient (the mean over the batch's patterns, so the step is larger
    /// and noisier than k copies' would be). The standardisation ignores weights.
    pub weight: f32,
}

impl Pattern {
    /// A pattern of weight 1 from its parts.
    pub fn new(input: Vec<f32>, target: Vec<f32>, strength: f32) -> Self {
        Self { input, target, strength, weight: 1.0 }
    }

    /// The pattern with weight `weight`.
    pub fn with_weight(self, weight: f32) -> Self {
        Self { weight, ..self }
    }
}

/// Every training parameter. Losses are mean squared errors in standardised output units
/// (1.0 is the error of always predicting the training mean), weighted by
/// [`TrainConfig::output_metric`] where one is given.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    /// Step size `η` of the optimiser; under Adam about the largest change of one weight per
    /// step (default: 0.001, Kingma and Ba's default, and the best of 0.001, 0.003 and 0.01
    /// on the paper-sized set of `examples/timing.rs`; SGD with momentum 0.9 wants about
    /// 0.02).
    pub learning_rate: f32,
    /// Update rule (default: [`Optimizer::ADAM`]).
    pub optimizer: Optimizer,
    /// Patterns per gradient step; the last batch of an epoch may be smaller (default: 16,
    /// about nine steps per epoch over the paper's 143 patterns).
    pub batch_size: usize,
    /// Most epochs of the last stage, the one holding every training pattern (default: 4000).
    pub epochs: usize,
    /// Epochs of each earlier curriculum stage (default: 100).
    pub epochs_per_stage: usize,
    /// Epochs without a new lowest validation loss after which the last stage stops, keeping
    /// the weights of the lowest (default: 300). Needs a validation set.
    pub patience: usize,
    /// Fraction of the patterns held out for validation, rounded to the nearest count, in
    /// `[0, 1)` (default: 0.1). With no validation patterns, the last stage runs all
    /// `epochs` and keeps the final weights.
    pub validation_fraction: f32,
    /// Number of curriculum stages; 1 trains on every pattern from the start
    /// (default: 11, the paper's 11 strength steps).
    pub curriculum_stages: usize,
    /// Seed of the validation split and the shuffles (default: 0). The initial weights come
    /// from the seed given to [`Network::new`].
    pub seed: u64,
    /// How much each combination of output errors costs: a symmetric positive semi-definite
    /// `m × m` matrix `M` (row-major, raw output units) for the loss `eᵀ M e` of an output
    /// error `e`, e.g. `JᵀJ` of a linear map J from the outputs to what they are judged by, so
    /// that errors J cannot see cost nothing and the rest cost what they change. Training
    /// carries it into standardised units and scales it to trace `m`, so `diag(1/σ²)` of the
    /// training targets' standard deviations σ (the identity in standardised units) gives
    /// the mean squared error. Validation and early stopping use the same loss (default:
    /// `None`, the mean squared error).
    pub output_metric: Option<Vec<f32>>,
    /// Iterations of full-batch L-BFGS after the stages, from the weights they keep, on the
    /// whole training set (default: 0, none). With a validation set it keeps the weights of
    /// the lowest validation loss and stops after `patience` iterations without a new one.
    pub polish_iterations: usize,
    /// Whether the last stage's step size falls along a half cosine from `learning_rate` at
    /// its first epoch toward [`FINAL_LEARNING_RATE_SHARE`] of it at `epochs` (default:
    /// false, constant), so that the mini-batch steps end small, near the minimum.
    pub cosine_decay: bool,
}

/// Where [`TrainConfig::cosine_decay`] takes the step size: this share of `learning_rate`.
pub const FINAL_LEARNING_RATE_SHARE: f32 = 0.02;

/// The share of `learning_rate` used at `progress` ∈ [0, 1) through the last stage.
fn cosine_decay(progress: f32) -> f32 {
    let half_cosine = 0.5 * (1.0 + (std::f32::consts::PI * progress).cos());
    FINAL_LEARNING_RATE_SHARE + (1.0 - FINAL_LEARNING_RATE_SHARE) * half_cosine
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            learning_rate: 0.001,
            optimizer: Optimizer::ADAM,
            batch_size: 16,
            epochs: 4000,
            epochs_per_stage: 100,
            patience: 300,
            validation_fraction: 0.1,
            curriculum_stages: 11,
            seed: 0,
            output_metric: None,
            polish_iterations: 0,
            cosine_decay: false,
        }
    }
}

/// What one curriculum stage did.
#[derive(Debug, Clone, PartialEq)]
pub struct StageReport {
    /// Training patterns in the stage.
    pub patterns: usize,
    /// Strength of the strongest pattern in the stage.
    pub max_strength: f32,
    /// Epochs run.
    pub epochs: usize,
    /// Mean loss over the stage's patterns during its last epoch.
    pub training_loss: f32,
}

/// What training did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// The stages in the order run, weakest first.
    pub stages: Vec<StageReport>,
    /// Indices (into the patterns given) of the patterns trained on.
    pub training_indices: Vec<usize>,
    /// Indices of the patterns held out for validation, e.g. for an open test.
    pub validation_indices: Vec<usize>,
    /// Lowest validation loss of the last stage and the polish, whose weights the network
    /// keeps; `None` without a validation set.
    pub best_validation_loss: Option<f32>,
    /// Whether the last stage stopped for lack of improvement before `epochs`.
    pub stopped_early: bool,
    /// L-BFGS iterations run after the stages.
    pub polish_iterations: usize,
    /// Weighted mean loss over the training patterns of the weights kept.
    pub training_loss: f32,
}

/// Why training could not run or did not finish.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrainError {
    /// No patterns were given.
    #[error("no training patterns were given")]
    NoPatterns,
    /// A pattern's input or target length differs from the network's.
    #[error("pattern {pattern}: {part} has {found} values, the network has {expected}")]
    PatternShape {
        /// Index of the pattern.
        pattern: usize,
        /// `"input"` or `"target"`.
        part: &'static str,
        /// The network's input or output count.
        expected: usize,
        /// The pattern's length.
        found: usize,
    },
    /// A pattern holds NaN or an infinity.
    #[error("pattern {pattern}: its {part} is not finite")]
    NonFinitePattern {
        /// Index of the pattern.
        pattern: usize,
        /// `"input"`, `"target"` or `"strength"`.
        part: &'static str,
    },
    /// A pattern's weight is negative, NaN or infinite.
    #[error("pattern {pattern}: its weight {weight} is not a finite number ≥ 0")]
    BadWeight {
        /// Index of the pattern.
        pattern: usize,
        /// The weight.
        weight: f32,
    },
    /// A configuration value is out of range.
    #[error("invalid training configuration: {0}")]
    InvalidConfig(&'static str),
    /// The validation split left nothing to train on.
    #[error("all {patterns} patterns went to validation; lower validation_fraction")]
    NoTrainingPatterns {
        /// Number of patterns given.
        patterns: usize,
    },
    /// The loss became NaN or infinite; the learning rate is too high. The network is left
    /// as it was before training.
    #[error("training diverged in stage {stage}, epoch {epoch}; lower the learning rate")]
    Diverged {
        /// Curriculum stage, first stage 0.
        stage: usize,
        /// Epoch within the stage, first epoch 0.
        epoch: usize,
    },
}

impl TrainConfig {
    fn check(&self) -> Result<(), TrainError> {
        let fail = |reason| Err(TrainError::InvalidConfig(reason));
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return fail("learning_rate must be positive and finite");
        }
        if self.batch_size == 0 {
            return fail("batch_size must be at least 1");
        }
        if self.epochs == 0 {
            return fail("epochs must be at least 1");
        }
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return fail("validation_fraction must lie in [0, 1)");
        }
        self.optimizer.check().map_err(TrainError::InvalidConfig)
    }

    /// The loss in standardised output units, for outputs of standard deviations `std`.
    fn loss(&self, std: &[f32]) -> Result<Loss, TrainError> {
        let Some(metric) = &self.output_metric else { return Ok(Loss::MeanSquared) };
        let m = std.len();
        if metric.len() != m * m {
            return Err(TrainError::InvalidConfig("output_metric must hold outputs × outputs values"));
        }
        if !metric.iter().all(|v| v.is_finite()) {
            return Err(TrainError::InvalidConfig("output_metric must be finite"));
        }
        let largest = metric.iter().fold(0.0f32, |a, v| a.max(v.abs()));
        let symmetric = (0..m).all(|i| (0..i).all(|j| (metric[i * m + j] - metric[j * m + i]).abs() <= 1e-6 * largest));
        if !symmetric {
            return Err(TrainError::InvalidConfig("output_metric must be symmetric"));
        }
        if !positive_semi_definite(metric, m) {
            return Err(TrainError::InvalidConfig("output_metric must be positive semi-definite"));
        }
        let mut standardised: Vec<f32> = (0..m * m).map(|k| std[k / m] * metric[k] * std[k % m]).collect();
        let trace: f32 = (0..m).map(|i| standardised[i * m + i]).sum();
        if trace <= 0.0 {
            return Err(TrainError::InvalidConfig("output_metric must weigh some output"));
        }
        let scale = m as f32 / trace;
        standardised.iter_mut().for_each(|v| *v *= scale);
        Ok(Loss::Metric(standardised))
    }
}

/// The training loss as a function of the flattened parameters, for L-BFGS; keeps the
/// parameters of the lowest validation loss.
struct Polish<'a> {
    state: &'a mut TrainingState,
    /// The network the parameters are tried in.
    network: Network,
    training: &'a [usize],
    validation: &'a [usize],
    /// The lowest validation loss and its parameters; `None` without validation patterns.
    best: Option<(f32, Vec<f32>)>,
    since_best: usize,
    patience: usize,
}

impl lbfgs::Objective for Polish<'_> {
    fn evaluate(&mut self, x: &[f32], gradient: &mut [f32]) -> f64 {
        unflatten(x, &mut self.network);
        let loss = self.state.full_gradient(&self.network, self.training);
        let parts = self.state.gradient.iter().flat_map(DenseGradient::parts);
        for (g, &v) in gradient.iter_mut().zip(parts.flatten()) {
            *g = v;
        }
        loss
    }

    fn accept(&mut self, x: &[f32], _loss: f64) -> bool {
        let Some((best_loss, best_x)) = &mut self.best else { return true };
        unflatten(x, &mut self.network);
        let loss = self.state.mean_loss(&self.network, self.validation);
        if loss < *best_loss {
            (*best_loss, *best_x) = (loss, x.to_vec());
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
        self.since_best < self.patience
    }
}

/// The parameters, in the optimiser's order, as one vector.
fn flatten<'a>(parts: impl Iterator<Item = &'a [f32]>) -> Vec<f32> {
    parts.flatten().copied().collect()
}

/// Sets the network's parameters from [`flatten`]'s vector.
fn unflatten(x: &[f32], network: &mut Network) {
    let mut rest = x;
    for part in network.layers.iter_mut().flat_map(|l| l.parameters_mut()) {
        let (head, tail) = rest.split_at(part.len());
        part.copy_from_slice(head);
        rest = tail;
    }
}

/// Whether the symmetric `m × m` matrix has no negative eigenvalue beyond rounding: its
/// Cholesky factorisation, shifted by a millionth of its largest diagonal, succeeds (f64).
fn positive_semi_definite(matrix: &[f32], m: usize) -> bool {
    let shift = 1e-6 * (0..m).map(|i| f64::from(matrix[i * m + i])).fold(0.0, f64::max);
    let mut l = vec![0.0f64; m * m];
    for i in 0..m {
        for j in 0..=i {
            let mut sum = f64::from(matrix[i * m + j]) + if i == j { shift } else { 0.0 };
            sum -= (0..j).map(|k| l[i * m + k] * l[j * m + k]).sum::<f64>();
            if i == j {
                if sum < 0.0 {
                    return false;
                }
                l[i * m + i] = sum.sqrt();
            } else if l[j * m + j] > 0.0 {
                l[i * m + j] = sum / l[j * m + j];
            } else if sum.abs() > 1e-12 {
                // A zero pivot with coupling left: an indefinite 2 × 2 minor.
                return false;
            }
        }
    }
    true
}

/// The patterns standardised once, as contiguous rows.
struct StandardisedPatterns {
    inputs: Vec<f32>,
    targets: Vec<f32>,
    weights: Vec<f32>,
    input_width: usize,
    target_width: usize,
}

impl StandardisedPatterns {
    fn new(network: &Network, patterns: &[Pattern]) -> Self {
        let (input_width, target_width) = (network.input_count(), network.output_count());
        let mut inputs = vec![0.0; patterns.len() * input_width];
        let mut targets = vec![0.0; patterns.len() * target_width];
        let rows = inputs.chunks_exact_mut(input_width).zip(targets.chunks_exact_mut(target_width));
        for ((input, target), pattern) in rows.zip(patterns) {
            network.input_standardisation.standardise_into(&pattern.input, input);
            network.output_standardisation.standardise_into(&pattern.target, target);
        }
        let weights = patterns.iter().map(|p| p.weight).collect();
        Self { inputs, targets, weights, input_width, target_width }
    }

    fn input(&self, pattern: usize) -> &[f32] {
        &self.inputs[pattern * self.input_width..][..self.input_width]
    }

    fn target(&self, pattern: usize) -> &[f32] {
        &self.targets[pattern * self.target_width..][..self.target_width]
    }
}

/// Everything one training run reuses from step to step, so that steps allocate nothing.
struct TrainingState {
    data: StandardisedPatterns,
    trace: Trace,
    gradient: Vec<DenseGradient>,
    optimizer: OptimizerState,
    learning_rate: f32,
    batch_size: usize,
}

impl TrainingState {
    fn new(network: &Network, config: &TrainConfig, loss: Loss, data: StandardisedPatterns) -> Self {
        Self {
            data,
            trace: Trace::new(network, loss),
            gradient: zero_gradient(network),
            optimizer: OptimizerState::new(config.optimizer, &network.layers),
            learning_rate: config.learning_rate,
            batch_size: config.batch_size,
        }
    }

    /// One pass over `order` in mini-batches, one optimiser step per batch with the mean of
    /// the patterns' weighted gradients; returns the weighted mean of the patterns' losses,
    /// each taken just before the step of its batch.
    fn epoch(&mut self, network: &mut Network, order: &[usize]) -> f32 {
        let (mut loss_sum, mut weight_sum) = (0.0f64, 0.0f64);
        for batch in order.chunks(self.batch_size) {
            self.accumulate(network, batch, &mut loss_sum, &mut weight_sum);
            self.scale_gradient(1.0 / batch.len() as f32);
            self.optimizer.step(self.learning_rate, &mut network.layers, &self.gradient);
        }
        (loss_sum / weight_sum.max(f64::MIN_POSITIVE)) as f32
    }

    /// The weighted mean loss over the patterns `indices` and, in `self.gradient`, its
    /// gradient.
    fn full_gradient(&mut self, network: &Network, indices: &[usize]) -> f64 {
        let (mut sum, mut weight_sum) = (0.0f64, 0.0f64);
        self.accumulate(network, indices, &mut sum, &mut weight_sum);
        self.scale_gradient((1.0 / weight_sum.max(f64::MIN_POSITIVE)) as f32);
        sum / weight_sum.max(f64::MIN_POSITIVE)
    }

    /// Sets `self.gradient` to the sum of the patterns' weighted gradients, and adds their
    /// weighted losses to `loss_sum` and their weights to `weight_sum`.
    fn accumulate(&mut self, network: &Network, indices: &[usize], loss_sum: &mut f64, weight_sum: &mut f64) {
        self.gradient.iter_mut().for_each(DenseGradient::clear);
        for &p in indices {
            let (input, target, weight) = (self.data.input(p), self.data.target(p), self.data.weights[p]);
            let loss = self.trace.accumulate_gradient(network, input, target, weight, &mut self.gradient);
            *loss_sum += f64::from(weight * loss);
            *weight_sum += f64::from(weight);
        }
    }

    fn scale_gradient(&mut self, factor: f32) {
        self.gradient.iter_mut().for_each(|g| g.scale(factor));
    }

    /// Weighted mean loss over the patterns `indices`.
    fn mean_loss(&mut self, network: &Network, indices: &[usize]) -> f32 {
        let (mut sum, mut weight_sum) = (0.0f64, 0.0f64);
        for &p in indices {
            let (input, target, weight) = (self.data.input(p), self.data.target(p), self.data.weights[p]);
            sum += f64::from(weight * self.trace.loss(network, input, target));
            weight_sum += f64::from(weight);
        }
        (sum / weight_sum.max(f64::MIN_POSITIVE)) as f32
    }
}

impl Network {
    /// Trains the network on `patterns`, starting from its current weights:
    ///
    /// 1. a seeded shuffle holds out `validation_fraction` of the patterns;
    /// 2. the input and output standardisation are recomputed from the rest;
    /// 3. each [`Curriculum`] stage but the last runs `epochs_per_stage` epochs of shuffled
    ///    mini-batches; the last, holding every training pattern, runs up to `epochs`,
    ///    stopping after `patience` epochs without a new lowest validation loss;
    /// 4. the network keeps the weights of the lowest validation loss (the final weights
    ///    without a validation set);
    /// 5. with `polish_iterations`, full-batch L-BFGS goes on from those weights, keeping the
    ///    lowest validation loss's weights again.
    ///
    /// On error the network is unchanged.
    pub fn train(&mut self, patterns: &[Pattern], config: &TrainConfig) -> Result<TrainReport, TrainError> {
        config.check()?;
        self.check_patterns(patterns)?;

        let mut rng = SplitMix64::new(config.seed);
        let mut shuffled: Vec<usize> = (0..patterns.len()).collect();
        rng.shuffle(&mut shuffled);
        let validation_count = (config.validation_fraction as f64 * patterns.len() as f64).round() as usize;
        let (validation, training) = shuffled.split_at(validation_count);
        if training.is_empty() {
            return Err(TrainError::NoTrainingPatterns { patterns: patterns.len() });
        }

        let mut trained = self.clone();
        trained.input_standardisation =
            Standardisation::from_rows(self.input_count(), training.iter().map(|&p| patterns[p].input.as_slice()));
        trained.output_standardisation =
            Standardisation::from_rows(self.output_count(), training.iter().map(|&p| patterns[p].target.as_slice()));
        let loss = config.loss(trained.output_standardisation.std())?;
        let data = StandardisedPatterns::new(&trained, patterns);

        let strengths: Vec<f32> = training.iter().map(|&p| patterns[p].strength).collect();
        let curriculum = Curriculum::new(&strengths, config.curriculum_stages);
        let last_stage = curriculum.stage_count() - 1;

        let mut state = TrainingState::new(&trained, config, loss, data);
        let mut order = Vec::with_capacity(training.len());
        let mut report = TrainReport {
            stages: Vec::with_capacity(curriculum.stage_count()),
            training_indices: training.to_vec(),
            validation_indices: validation.to_vec(),
            best_validation_loss: None,
            stopped_early: false,
            polish_iterations: 0,
            training_loss: f32::NAN,
        };
        let mut best_layers = None;
        let mut epochs_since_best = 0;

        for (stage, members) in curriculum.stages().enumerate() {
            let is_last = stage == last_stage;
            let epochs = if is_last { config.epochs } else { config.epochs_per_stage };
            order.clear();
            order.extend(members.iter().map(|&m| training[m]));
            let mut stage_report = StageReport {
                patterns: order.len(),
                max_strength: patterns[*order.last().expect("a stage is never empty")].strength,
                epochs: 0,
                training_loss: f32::NAN,
            };

            for epoch in 0..epochs {
                if is_last && config.cosine_decay {
                    state.learning_rate = config.learning_rate * cosine_decay(epoch as f32 / epochs as f32);
                }
                rng.shuffle(&mut order);
                stage_report.epochs = epoch + 1;
                stage_report.training_loss = state.epoch(&mut trained, &order);
                if !stage_report.training_loss.is_finite() {
                    return Err(TrainError::Diverged { stage, epoch });
                }
                if !is_last || validation.is_empty() {
                    continue;
                }
                let loss = state.mean_loss(&trained, validation);
                if !loss.is_finite() {
                    return Err(TrainError::Diverged { stage, epoch });
                }
                if report.best_validation_loss.is_none_or(|best| loss < best) {
                    report.best_validation_loss = Some(loss);
                    best_layers = Some(trained.layers.clone());
                    epochs_since_best = 0;
                } else {
                    epochs_since_best += 1;
                    if epochs_since_best >= config.patience {
                        report.stopped_early = epoch + 1 < epochs;
                        break;
                    }
                }
            }
            report.stages.push(stage_report);
        }

        if let Some(layers) = best_layers {
            trained.layers = layers;
        }
        if config.polish_iterations > 0 {
            let mut x = flatten(trained.layers.iter().flat_map(|l| [l.weights(), l.biases()]));
            let mut polish = Polish {
                state: &mut state,
                network: trained.clone(),
                training,
                validation,
                best: report.best_validation_loss.map(|loss| (loss, x.clone())),
                since_best: 0,
                patience: config.patience,
            };
            report.polish_iterations = lbfgs::minimise(&mut x, config.polish_iterations, &mut polish);
            if let Some((loss, best_x)) = polish.best {
                report.best_validation_loss = Some(loss);
                x = best_x;
            }
            unflatten(&x, &mut trained);
        }
        report.training_loss = state.mean_loss(&trained, training);
        // The last update is not followed by a loss evaluation; it must not leave NaN behind.
        let finite = trained.layers.iter().all(|l| l.weights().iter().chain(l.biases()).all(|v| v.is_finite()));
        if !finite {
            let last = report.stages.last().expect("a curriculum has a stage");
            return Err(TrainError::Diverged { stage: last_stage, epoch: last.epochs - 1 });
        }
        *self = trained;
        Ok(report)
    }

    fn check_patterns(&self, patterns: &[Pattern]) -> Result<(), TrainError> {
        if patterns.is_empty() {
            return Err(TrainError::NoPatterns);
        }
        for (index, pattern) in patterns.iter().enumerate() {
            let parts =
                [("input", &pattern.input, self.input_count()), ("target", &pattern.target, self.output_count())];
            for (part, values, expected) in parts {
                if values.len() != expected {
                    return Err(TrainError::PatternShape { pattern: index, part, expected, found: values.len() });
                }
                if !values.iter().all(|v| v.is_finite()) {
                    return Err(TrainError::NonFinitePattern { pattern: index, part });
                }
            }
            if !pattern.strength.is_finite() {
                return Err(TrainError::NonFinitePattern { pattern: index, part: "strength" });
            }
            if !(pattern.weight >= 0.0 && pattern.weight.is_finite()) {
                return Err(TrainError::BadWeight { pattern: index, weight: pattern.weight });
            }
        }
        Ok(())
    }
}
