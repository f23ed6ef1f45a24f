//! Layered neural networks that map feature-point movements to muscle parameters.
//!
//! Morishima's tracker ("3D facial expression tracking and regeneration from single camera
//! image based on muscle constraint face model", §3-3 and §3-4) trains one network per face
//! sub-area: two forehead networks of 16-20-20-8 units and a mouth network of 52-60-60-28,
//! each an input layer, a linear hidden layer, a sigmoid hidden layer and a linear output
//! layer ([`Network::paper`]), trained by back-propagation on learning patterns admitted
//! weakest first ([`Curriculum`]).
//!
//! - [`Network`]: the layers ([`Dense`], [`Activation`]) plus the input and output
//!   [`Standardisation`] and names; inference with [`Network::forward_into`] (no allocation)
//!   or [`Network::predict`].
//! - [`Network::train`] with a [`TrainConfig`]: mini-batch SGD with momentum or Adam,
//!   curriculum stages, early stopping on a validation split, optionally a step size that
//!   decays, a full-batch L-BFGS polish, pattern weights and a metric on the output error;
//!   deterministic for a seed.
//! - [`Network::to_json_string`] / [`Network::from_json_str`]: the versioned JSON file.
//! - [`SplitMix64`]: the seeded generator behind all of it, reproducible on every platform.
//!
//! Architecture invariant: this crate knows nothing of markers, muscles, images or files;
//! inputs and outputs are plain `f32` columns with names, and persistence goes through
//! strings and `std::io` streams.
//!
//! ```
//! use mlp::{Network, Pattern, TrainConfig};
//!
//! // y = 3·s from x = (s, 2s), at 11 strength steps.
//! let patterns: Vec<Pattern> = (0..=10)
//!     .map(|k| {
//!         let s = k as f32 / 10.0;
//!         Pattern::new(vec![s, 2.0 * s], vec![3.0 * s], s)
//!     })
//!     .collect();
//! let mut network = Network::paper(2, 4, 1, 7)?;
//! let config = TrainConfig { epochs: 300, validation_fraction: 0.0, ..TrainConfig::default() };
//! network.train(&patterns, &config)?;
//! let y = network.predict(&[0.5, 1.0])?;
//! assert!((y[0] - 1.5).abs() < 0.1);
//! let reloaded = Network::from_json_str(&network.to_json_string())?;
//! assert_eq!(reloaded.predict(&[0.5, 1.0])?, y);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod activation;
mod backprop;
mod curriculum;
mod dense;
mod format;
mod lbfgs;
mod network;
mod optimizer;
mod rng;
mod standardisation;
mod train;

pub use activation::Activation;
pub use curriculum::Curriculum;
pub use dense::Dense;
pub use format::{FORMAT_VERSION, LoadError};
pub use network::{LayerSpec, Network, Scratch, ShapeError};
pub use optimizer::Optimizer;
pub use rng::SplitMix64;
pub use standardisation::Standardisation;
pub use train::{FINAL_LEARNING_RATE_SHARE, Pattern, StageReport, TrainConfig, TrainError, TrainReport};
