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

#[test]
fn the_paper_structure_learns_xor_with_adam() {
    let patterns = xor_patterns();
    let mut network = Network::paper(2, 4, 1, 1).unwrap();
    let config = TrainConfig {
        learning_rate: 0.02,
        batch_size: 4,
        epochs: 2000,
        validation_fraction: 0.0,
        ..TrainConfig::default()
    };
    network.train(&patterns, &config).unwrap();
    for p in &patterns {
        let y = network.predict(&p.input).unwrap()[0];
        assert!((y - p.target[0]).abs() < 0.1, "xor{:?} = {y}", p.input);
    }
}

#[test]
fn the_paper_structure_learns_xor_with_sgd_and_momentum() {
    let patterns = xor_patterns();
    let mut network = Network::paper(2, 4, 1, 1).unwrap();
    let config = TrainConfig {
        learning_rate: 0.05,
        optimizer: Optimizer::SGD_MOMENTUM,
        batch_size: 4,
        epochs: 3000,
        validation_fraction: 0.0,
        ..TrainConfig::default()
    };
    network.train(&patterns, &config).unwrap();
    for p in &patterns {
        let y = network.predict(&p.input).unwrap()[0];
        assert!((y - p.target[0]).abs() < 0.1, "xor{:?} = {y}", p.input);
    }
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
