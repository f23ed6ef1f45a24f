//! Prints a table of inference and training times for the paper's network sizes and for the
//! sizes the project ships (twice the paper's hidden units; see the `train` binary).
//!
//! `cargo run --release -p mlp --example timing`

use std::hint::black_box;
use std::time::{Duration, Instant};

use mlp::{Network, Pattern, Scratch, SplitMix64, TrainConfig};

/// Time of one `forward_into`: the mean over 20 000 calls, best of 20 such batches, so that
/// other work on the machine inflates it as little as possible.
fn inference_time(network: &Network) -> Duration {
    let inputs: Vec<Vec<f32>> = (0..64)
        .map(|k| (0..network.input_count()).map(|j| ((k * 31 + j) as f32 * 0.1).sin() * 0.05).collect())
        .collect();
    let mut scratch = Scratch::new(network);
    let mut output = vec![0.0; network.output_count()];
    let mut run = |calls: usize| {
        let start = Instant::now();
        for k in 0..calls {
            network
                .forward_into(black_box(&inputs[k % inputs.len()]), &mut scratch, &mut output)
                .expect("inputs are shaped for the network");
            black_box(&output);
        }
        start.elapsed()
    };
    let calls = 20_000;
    (0..20).map(|_| run(calls) / calls as u32).min().expect("20 batches")
}

/// A fixed pseudo-random number in `[0, 1)` for the pair `(a, b)` (SplitMix64's finaliser).
fn hash_unit(a: usize, b: usize) -> f32 {
    let z = (a as u64).wrapping_mul(SplitMix64::GOLDEN_GAMMA) ^ (b as u64).wrapping_add(0x632B_E59B);
    (SplitMix64::mix(z) >> 40) as f32 / (1u64 << 24) as f32
}

/// 143 synthetic patterns (the paper's count per sub-area): 13 actions × 11 strength steps.
/// An action is a fixed muscle profile scaled by its strength; the movements are a smooth,
/// saturating mix of the muscle parameters, and the network learns the inverse.
fn synthetic_patterns(inputs: usize, outputs: usize) -> Vec<Pattern> {
    let mut patterns = Vec::new();
    for action in 0..13 {
        for step in 0..=10 {
            let strength = step as f32 / 10.0;
            let muscles: Vec<f32> = (0..outputs).map(|m| strength * hash_unit(action, m)).collect();
            let movements: Vec<f32> = (0..inputs)
                .map(|j| {
                    let drive: f32 = muscles.iter().enumerate().map(|(m, c)| c * (hash_unit(1000 + j, m) - 0.5)).sum();
                    0.05 * drive.tanh()
                })
                .collect();
            patterns.push(Pattern::new(movements, muscles, strength));
        }
    }
    patterns
}

fn main() {
    println!("{:<28} {:>16} {:>16}", "network", "inference", "training (143)");
    let sizes = [
        ("forehead 16-20-20-8", 16, 20, 8),
        ("mouth 52-60-60-28", 52, 60, 28),
        ("shipped forehead 16-40-40-6", 16, 40, 6),
        ("shipped mouth 52-120-120-28", 52, 120, 28),
    ];
    for (name, inputs, hidden, outputs) in sizes {
        let mut network = Network::paper(inputs, hidden, outputs, 1).expect("sizes are positive");
        let patterns = synthetic_patterns(inputs, outputs);
        let start = Instant::now();
        let report = network.train(&patterns, &TrainConfig::default()).expect("synthetic patterns are well formed");
        let training = start.elapsed();
        let per_call = inference_time(&network);
        let epochs: usize = report.stages.iter().map(|s| s.epochs).sum();
        println!(
            "{name:<28} {:>13.2} µs {:>11.2} s ({epochs} epochs, validation MSE {:.4})",
            per_call.as_secs_f64() * 1e6,
            training.as_secs_f64(),
            report.best_validation_loss.unwrap_or(f32::NAN),
        );
    }
}
