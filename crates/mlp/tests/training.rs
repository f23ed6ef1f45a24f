//! Training behaviour: what the trainer learns, and that it does so reproducibly.

use std::f32::consts::TAU;

use mlp::{LayerSpec, Network, Optimizer, Pattern, TrainConfig, TrainError};

fn xor_patterns() -> Vec<Pattern> {
    [([0.0, 0.0], 0.0), ([0.0, 1.0], 1.0), ([1.0, 0.0], 1.0), ([1.0, 1.0], 0.0)]
        .into_iter()
        .map(|(x, t)| Pattern::new(x.to_vec(), vec![t], 1.0))
        .collect()
}

/// `n` points of `sin` spaced evenly over [0, 2π], starting `offset` of a spacing in.
fn sine_patterns(n: usize, offset: f32) -> Vec<Pattern> {
    (0..n)
        .map(|k| {
            let x = (k as f32 + offset) * TAU / n as f32;
            Pattern::new(vec![x], vec![x.sin()], 1.0)
        })
        .collect()
}

fn rms_error(network: &Network, patterns: &[Pattern]) -> f32 {
    let sum: f32 = patterns
        .iter()
        .map(|p| {
            let y = network.predict(&p.input).unwrap();
            y.iter().zip(&p.target).map(|(y, t)| (y - t).powi(2)).sum::<f32>()
        })
        .sum();
    (sum / patterns.len() as f32).sqrt()
}

fn all_weights(network: &Network) -> Vec<u32> {
    network.layers().iter().flat_map(|l| l.weights().iter().chain(l.biases())).map(|w| w.to_bits()).collect()
}

/// The paper's structure (2-4-4-1) trained on XOR with `config` gives every pattern's target
/// within 0.1.
fn assert_learns_xor(config: TrainConfig) {
    let patterns = xor_patterns();
    let mut network = Network::paper(2, 4, 1, 1).unwrap();
    let config = TrainConfig { batch_size: 4, validation_fraction: 0.0, ..config };
    network.train(&patterns, &config).unwrap();
    for p in &patterns {
        let y = network.predict(&p.input).unwrap()[0];
        assert!((y - p.target[0]).abs() < 0.1, "xor{:?} = {y}", p.input);
    }
}

#[test]
fn the_paper_structure_learns_xor_with_adam() {
    assert_learns_xor(TrainConfig { learning_rate: 0.02, epochs: 2000, ..TrainConfig::default() });
}

#[test]
fn the_paper_structure_learns_xor_with_sgd_and_momentum() {
    let optimizer = Optimizer::SGD_MOMENTUM;
    assert_learns_xor(TrainConfig { learning_rate: 0.05, optimizer, epochs: 3000, ..TrainConfig::default() });
}

#[test]
fn the_paper_structure_learns_a_sine_period_to_5_percent_rms_on_held_out_points() {
    let training = sine_patterns(64, 0.0);
    // Midway between the training points: never seen in training.
    let held_out = sine_patterns(64, 0.5);
    let mut network = Network::paper(1, 16, 1, 2).unwrap();
    let config = TrainConfig { learning_rate: 0.01, epochs: 3000, curriculum_stages: 1, ..TrainConfig::default() };
    network.train(&training, &config).unwrap();
    let rms = rms_error(&network, &held_out);
    assert!(rms <= 0.05, "held-out RMS error {rms}");
}

#[test]
fn training_twice_with_the_same_seeds_gives_bit_identical_weights() {
    let patterns = sine_patterns(40, 0.0);
    let config = TrainConfig { epochs: 50, epochs_per_stage: 5, seed: 17, ..TrainConfig::default() };
    let train = || {
        let mut network = Network::paper(1, 8, 1, 5).unwrap();
        let report = network.train(&patterns, &config).unwrap();
        (all_weights(&network), report)
    };
    let (first, first_report) = train();
    let (second, second_report) = train();
    assert_eq!(first, second);
    assert_eq!(first_report, second_report);
}

#[test]
fn a_different_shuffle_seed_gives_different_weights() {
    let patterns = sine_patterns(40, 0.0);
    let train = |seed| {
        let mut network = Network::paper(1, 8, 1, 5).unwrap();
        let config = TrainConfig { epochs: 20, seed, ..TrainConfig::default() };
        network.train(&patterns, &config).unwrap();
        all_weights(&network)
    };
    assert_ne!(train(1), train(2));
}

#[test]
fn training_admits_the_weakest_patterns_first_and_all_patterns_last() {
    // The paper's 11 strength steps k/10, three patterns each, given strongest first.
    let patterns: Vec<Pattern> = (0..33)
        .rev()
        .map(|i| {
            let strength = (i / 3) as f32 / 10.0;
            Pattern::new(vec![strength, i as f32], vec![2.0 * strength], strength)
        })
        .collect();
    let mut network = Network::paper(2, 4, 1, 3).unwrap();
    let config = TrainConfig {
        epochs: 3,
        epochs_per_stage: 2,
        validation_fraction: 0.0,
        curriculum_stages: 11,
        ..TrainConfig::default()
    };
    let report = network.train(&patterns, &config).unwrap();
    let sizes: Vec<usize> = report.stages.iter().map(|s| s.patterns).collect();
    let strongest: Vec<f32> = report.stages.iter().map(|s| s.max_strength).collect();
    assert_eq!(sizes, (1..=11).map(|k| 3 * k).collect::<Vec<_>>());
    assert_eq!(strongest, (0..=10).map(|k| k as f32 / 10.0).collect::<Vec<_>>());
    assert!(report.stages[..10].iter().all(|s| s.epochs == 2));
    assert_eq!(report.stages[10].epochs, 3);
}

#[test]
fn early_stopping_keeps_the_weights_of_the_lowest_validation_loss() {
    // Few noisy points and a large network: the validation loss rises once it overfits.
    let patterns: Vec<Pattern> = (0..30)
        .map(|k| {
            let x = k as f32 / 29.0;
            let noise = if k % 2 == 0 { 0.3 } else { -0.3 };
            Pattern::new(vec![x], vec![x + noise], 1.0)
        })
        .collect();
    let mut network = Network::paper(1, 40, 1, 4).unwrap();
    let config = TrainConfig {
        learning_rate: 0.01,
        epochs: 5000,
        patience: 50,
        validation_fraction: 0.3,
        curriculum_stages: 1,
        seed: 8,
        ..TrainConfig::default()
    };
    let report = network.train(&patterns, &config).unwrap();
    assert!(report.stopped_early, "{report:?}");
    assert_eq!(report.validation_indices.len(), 9);
    assert_eq!(report.training_indices.len(), 21);
    assert!(report.stages[0].epochs < 5000);

    // The kept network's validation loss (mean squared error in standardised output units)
    // is the best one seen, not the last one.
    let std = network.output_standardisation().std()[0];
    let loss = report
        .validation_indices
        .iter()
        .map(|&i| {
            let y = network.predict(&patterns[i].input).unwrap()[0];
            ((y - patterns[i].target[0]) / std).powi(2)
        })
        .sum::<f32>()
        / 9.0;
    let best = report.best_validation_loss.unwrap();
    assert!((loss - best).abs() <= 1e-4 * best, "kept {loss}, best {best}");
}

#[test]
fn callers_pass_raw_values_and_get_raw_values_back() {
    // Inputs around 1000 with spread 0.01 and outputs around −500 would saturate the sigmoid
    // layer without standardisation.
    let patterns: Vec<Pattern> = (0..50)
        .map(|k| {
            let s = k as f32 / 49.0;
            Pattern::new(vec![1000.0 + 0.01 * s, 7.0], vec![-500.0 + 20.0 * s], s)
        })
        .collect();
    let mut network = Network::paper(2, 6, 1, 9).unwrap();
    let config = TrainConfig {
        learning_rate: 0.01,
        epochs: 1500,
        validation_fraction: 0.0,
        curriculum_stages: 3,
        ..TrainConfig::default()
    };
    network.train(&patterns, &config).unwrap();
    assert_eq!(network.input_standardisation().std()[1], 1.0, "constant column");
    let y = network.predict(&[1000.005, 7.0]).unwrap()[0];
    assert!((y - -490.0).abs() < 0.5, "{y}");
}

#[test]
fn a_pattern_of_the_wrong_length_is_rejected_and_the_network_is_unchanged() {
    let mut network = Network::paper(2, 3, 1, 0).unwrap();
    let before = network.clone();
    let patterns =
        vec![Pattern::new(vec![0.0, 1.0], vec![1.0], 0.0), Pattern::new(vec![0.0, 1.0, 2.0], vec![1.0], 0.0)];
    let error = network.train(&patterns, &TrainConfig::default()).unwrap_err();
    assert_eq!(error, TrainError::PatternShape { pattern: 1, part: "input", expected: 2, found: 3 });
    assert_eq!(network, before);
}

#[test]
fn a_non_finite_target_or_strength_is_rejected() {
    let mut network = Network::paper(1, 3, 1, 0).unwrap();
    let nan_target = [Pattern::new(vec![0.0], vec![f32::NAN], 0.0)];
    let infinite_strength = [Pattern::new(vec![0.0], vec![1.0], f32::INFINITY)];
    let config = TrainConfig::default();
    assert_eq!(network.train(&nan_target, &config), Err(TrainError::NonFinitePattern { pattern: 0, part: "target" }));
    assert_eq!(
        network.train(&infinite_strength, &config),
        Err(TrainError::NonFinitePattern { pattern: 0, part: "strength" })
    );
    assert_eq!(network.train(&[], &config), Err(TrainError::NoPatterns));
}

#[test]
fn out_of_range_configuration_values_are_rejected() {
    let mut network = Network::paper(1, 3, 1, 0).unwrap();
    let patterns = sine_patterns(10, 0.0);
    let bad = [
        TrainConfig { learning_rate: 0.0, ..TrainConfig::default() },
        TrainConfig { batch_size: 0, ..TrainConfig::default() },
        TrainConfig { validation_fraction: 1.0, ..TrainConfig::default() },
        TrainConfig { optimizer: Optimizer::SgdMomentum { momentum: 1.0 }, ..TrainConfig::default() },
    ];
    for config in bad {
        assert!(matches!(network.train(&patterns, &config), Err(TrainError::InvalidConfig(_))), "{config:?}");
    }
}

#[test]
fn an_output_the_metric_gives_no_weight_has_no_influence_on_the_others() {
    // Output 0 is the sine; output 1 is noise, different in the two runs. With a metric that
    // weighs only output 0, the gradient never sees output 1, so output 0 trains bit for bit
    // the same.
    let patterns = |noise_seed: usize| -> Vec<Pattern> {
        sine_patterns(30, 0.0)
            .into_iter()
            .enumerate()
            .map(|(k, p)| {
                let noise = (((k * 7919 + noise_seed * 104_729) % 1000) as f32 / 500.0) - 1.0;
                Pattern::new(p.input, vec![p.target[0], noise], 1.0)
            })
            .collect()
    };
    let config = TrainConfig {
        epochs: 200,
        epochs_per_stage: 5,
        output_metric: Some(vec![1.0, 0.0, 0.0, 0.0]),
        ..TrainConfig::default()
    };
    let output_0 = |noise_seed| {
        let mut network = Network::paper(1, 8, 2, 5).unwrap();
        network.train(&patterns(noise_seed), &config).unwrap();
        (0..20).map(|k| network.predict(&[k as f32 * 0.3]).unwrap()[0].to_bits()).collect::<Vec<_>>()
    };
    assert_eq!(output_0(1), output_0(2));
}

#[test]
fn an_identity_metric_trains_like_the_mean_squared_error() {
    let train = |metric: Option<Vec<f32>>| {
        let mut network = Network::paper(1, 8, 2, 5).unwrap();
        let patterns: Vec<Pattern> = sine_patterns(30, 0.0)
            .into_iter()
            .map(|p| Pattern::new(p.input.clone(), vec![p.target[0], p.input[0]], 1.0))
            .collect();
        let config = TrainConfig {
            epochs: 100,
            epochs_per_stage: 5,
            validation_fraction: 0.0,
            output_metric: metric,
            ..TrainConfig::default()
        };
        network.train(&patterns, &config).unwrap();
        all_weights(&network)
    };
    // The identity in standardised units: raw weights 1/σ², scaled to trace 2 in training.
    let identity = train(None);
    // The population std of sin over a whole period, and of the evenly spaced x.
    let sine_std = std::f32::consts::FRAC_1_SQRT_2;
    let xs: Vec<f32> = sine_patterns(30, 0.0).iter().map(|p| p.input[0]).collect();
    let mean = xs.iter().sum::<f32>() / 30.0;
    let ramp_std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / 30.0).sqrt();
    let metric = vec![1.0 / (sine_std * sine_std), 0.0, 0.0, 1.0 / (ramp_std * ramp_std)];
    let weighted = train(Some(metric));
    // Equal up to the last bits of the metric's scaling.
    let far = identity
        .iter()
        .zip(&weighted)
        .filter(|&(&a, &b)| (f32::from_bits(a) - f32::from_bits(b)).abs() > 1e-3 * (1.0 + f32::from_bits(a).abs()))
        .count();
    assert_eq!(far, 0, "{far} weights differ by more than rounding");
}

#[test]
fn patterns_of_weight_zero_do_not_pull_the_fit() {
    // The line y = x, and on top of it the line y = −x at weight 0.
    let line = |sign: f32, weight: f32| -> Vec<Pattern> {
        (0..21)
            .map(|k| {
                let x = k as f32 / 20.0;
                Pattern::new(vec![x], vec![sign * x], 1.0).with_weight(weight)
            })
            .collect()
    };
    let patterns: Vec<Pattern> = line(1.0, 1.0).into_iter().chain(line(-1.0, 0.0)).collect();
    let mut network = Network::paper(1, 6, 1, 3).unwrap();
    let config = TrainConfig {
        learning_rate: 0.01,
        epochs: 1000,
        validation_fraction: 0.0,
        curriculum_stages: 1,
        ..TrainConfig::default()
    };
    network.train(&patterns, &config).unwrap();
    for x in [0.1f32, 0.5, 0.9] {
        let y = network.predict(&[x]).unwrap()[0];
        assert!((y - x).abs() < 0.03, "f({x}) = {y}");
    }
}

#[test]
fn the_l_bfgs_polish_brings_the_training_loss_far_below_where_the_mini_batches_leave_it() {
    let patterns = sine_patterns(64, 0.0);
    let train = |polish_iterations| {
        let mut network = Network::paper(1, 16, 1, 2).unwrap();
        let config = TrainConfig {
            learning_rate: 0.01,
            epochs: 300,
            curriculum_stages: 1,
            validation_fraction: 0.0,
            polish_iterations,
            ..TrainConfig::default()
        };
        network.train(&patterns, &config).unwrap()
    };
    let (without, with) = (train(0), train(300));
    assert!((1..=300).contains(&with.polish_iterations), "{} iterations", with.polish_iterations);
    assert!(with.training_loss < 0.1 * without.training_loss, "{} → {}", without.training_loss, with.training_loss);
}

#[test]
fn the_polish_keeps_the_weights_of_the_lowest_validation_loss() {
    let patterns = sine_patterns(40, 0.0);
    let mut network = Network::paper(1, 16, 1, 2).unwrap();
    let config = TrainConfig { epochs: 100, polish_iterations: 200, patience: 20, ..TrainConfig::default() };
    let report = network.train(&patterns, &config).unwrap();
    let std = network.output_standardisation().std()[0];
    let loss = report
        .validation_indices
        .iter()
        .map(|&i| ((network.predict(&patterns[i].input).unwrap()[0] - patterns[i].target[0]) / std).powi(2))
        .sum::<f32>()
        / report.validation_indices.len() as f32;
    let best = report.best_validation_loss.unwrap();
    assert!((loss - best).abs() <= 1e-4 * best, "kept {loss}, best {best}");
}

#[test]
fn a_cosine_decay_ends_the_mini_batches_closer_to_the_minimum() {
    // Noisy targets and small batches: at a constant step the weights keep jittering.
    let patterns: Vec<Pattern> = sine_patterns(64, 0.0)
        .into_iter()
        .enumerate()
        .map(|(k, p)| Pattern::new(p.input, vec![p.target[0] + if k % 2 == 0 { 0.2 } else { -0.2 }], 1.0))
        .collect();
    let train = |cosine_decay, polish_iterations| {
        let mut network = Network::paper(1, 16, 1, 2).unwrap();
        let config = TrainConfig {
            learning_rate: 0.01,
            batch_size: 4,
            epochs: 500,
            curriculum_stages: 1,
            validation_fraction: 0.0,
            cosine_decay,
            polish_iterations,
            ..TrainConfig::default()
        };
        network.train(&patterns, &config).unwrap().training_loss
    };
    // The minimum near where both end, as L-BFGS finds it.
    let minimum = train(true, 500);
    let (constant, decayed) = (train(false, 0) - minimum, train(true, 0) - minimum);
    assert!(constant > 0.0 && decayed > 0.0, "both end above the minimum: {constant}, {decayed}");
    // Measured: 4.0e-3 at a constant step, 1.8e-3 decayed.
    assert!(decayed < 0.7 * constant, "above the minimum: {constant} at a constant step, {decayed} decayed");
}

#[test]
fn a_bad_metric_or_weight_is_rejected() {
    let mut network = Network::paper(1, 3, 2, 0).unwrap();
    let patterns: Vec<Pattern> =
        sine_patterns(10, 0.0).into_iter().map(|p| Pattern::new(p.input, vec![p.target[0], 0.5], 1.0)).collect();
    for (metric, reason) in [
        (vec![1.0, 0.0, 0.0], "output_metric must hold outputs × outputs values"),
        (vec![1.0, 0.5, 0.0, 1.0], "output_metric must be symmetric"),
        (vec![1.0, 2.0, 2.0, 1.0], "output_metric must be positive semi-definite"), // eigenvalue −1
        (vec![0.0, 1.0, 1.0, 0.0], "output_metric must be positive semi-definite"), // ±1, zero diagonal
        (vec![0.0, 0.0, 0.0, 0.0], "output_metric must weigh some output"),
        (vec![f32::NAN, 0.0, 0.0, 1.0], "output_metric must be finite"),
    ] {
        let config = TrainConfig { output_metric: Some(metric.clone()), ..TrainConfig::default() };
        assert_eq!(network.train(&patterns, &config), Err(TrainError::InvalidConfig(reason)), "{metric:?}");
    }
    let mut weighted = patterns.clone();
    weighted[3] = weighted[3].clone().with_weight(-1.0);
    assert_eq!(
        network.train(&weighted, &TrainConfig::default()),
        Err(TrainError::BadWeight { pattern: 3, weight: -1.0 })
    );
}

#[test]
fn a_runaway_learning_rate_reports_divergence_instead_of_returning_nan_weights() {
    let mut network = Network::new(1, &[LayerSpec::linear(4), LayerSpec::linear(1)], 0).unwrap();
    let before = network.clone();
    let config = TrainConfig {
        learning_rate: 1e6,
        optimizer: Optimizer::SGD_MOMENTUM,
        validation_fraction: 0.0,
        ..TrainConfig::default()
    };
    let result = network.train(&sine_patterns(20, 0.0), &config);
    assert!(matches!(result, Err(TrainError::Diverged { .. })), "{result:?}");
    assert_eq!(network, before);
}
