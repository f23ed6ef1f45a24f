//! A layered network: standardise the input, run the [`Dense`] layers in order, restore the
//! output to raw units.
//!
//! Shapes: the raw input is `[inputs]` (for the paper, x and y movement of each feature
//! point: 16 for a forehead sub-area, 52 for the mouth), the raw output is `[outputs]`
//! (muscle parameters: 8 per forehead sub-area, 27 muscles + jaw rotation = 28 for the
//! mouth). Layer `k` maps `[width(k − 1)]` to `[width(k)]`.

use thiserror::Error;

use crate::activation::Activation;
use crate::dense::Dense;
use crate::rng::SplitMix64;
use crate::standardisation::Standardisation;

/// Width and activation of one layer; its input width is the previous layer's width (or the
/// network's input count for the first layer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerSpec {
    /// Number of units.
    pub units: usize,
    /// Activation of every unit.
    pub activation: Activation,
}

impl LayerSpec {
    /// `units` linear units.
    pub const fn linear(units: usize) -> Self {
        Self { units, activation: Activation::Linear }
    }

    /// `units` sigmoid units.
    pub const fn sigmoid(units: usize) -> Self {
        Self { units, activation: Activation::Sigmoid }
    }
}

/// A wrongly shaped input, output buffer, scratch buffer, name list or layer list.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ShapeError {
    /// The input slice has the wrong length.
    #[error("input has {found} values, the network expects {expected}")]
    Input {
        /// The network's input count.
        expected: usize,
        /// The slice's length.
        found: usize,
    },
    /// The output slice has the wrong length.
    #[error("output buffer has room for {found} values, the network produces {expected}")]
    Output {
        /// The network's output count.
        expected: usize,
        /// The slice's length.
        found: usize,
    },
    /// The scratch buffer was made for a narrower network.
    #[error(
        "scratch holds {found} values per buffer, the network needs {expected}; \
         make it with Scratch::new(&network)"
    )]
    Scratch {
        /// The widest layer (or input) of the network.
        expected: usize,
        /// The scratch buffer's width.
        found: usize,
    },
    /// The number of input names differs from the number of inputs.
    #[error("{found} input names for {expected} inputs")]
    InputNames {
        /// The network's input count.
        expected: usize,
        /// The number of names given.
        found: usize,
    },
    /// The number of output names differs from the number of outputs.
    #[error("{found} output names for {expected} outputs")]
    OutputNames {
        /// The network's output count.
        expected: usize,
        /// The number of names given.
        found: usize,
    },
    /// The layer list is empty.
    #[error("a network needs at least one layer")]
    NoLayers,
    /// The network was asked for zero inputs.
    #[error("a network needs at least one input")]
    NoInputs,
    /// A layer was asked for zero units.
    #[error("layer {layer} has no units")]
    EmptyLayer {
        /// Index of the layer, first layer 0.
        layer: usize,
    },
}

/// A trained (or freshly initialised) network with its standardisation and the names of its
/// inputs and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    pub(crate) layers: Vec<Dense>,
    pub(crate) input_standardisation: Standardisation,
    pub(crate) output_standardisation: Standardisation,
    pub(crate) input_names: Vec<String>,
    pub(crate) output_names: Vec<String>,
}

impl Network {
    /// A network with `inputs` inputs and the given layers, Glorot-initialised from `seed`
    /// (the same seed gives the same weights on every platform), with identity
    /// standardisation until trained and names `input_0…`, `output_0…`.
    pub fn new(inputs: usize, layers: &[LayerSpec], seed: u64) -> Result<Self, ShapeError> {
        if inputs == 0 {
            return Err(ShapeError::NoInputs);
        }
        let Some(last) = layers.last() else {
            return Err(ShapeError::NoLayers);
        };
        if let Some(layer) = layers.iter().position(|spec| spec.units == 0) {
            return Err(ShapeError::EmptyLayer { layer });
        }
        let mut rng = SplitMix64::new(seed);
        let mut width = inputs;
        let dense = layers
            .iter()
            .map(|spec| {
                let layer = Dense::glorot(width, spec.units, spec.activation, &mut rng);
                width = spec.units;
                layer
            })
            .collect();
        Ok(Self {
            layers: dense,
            input_standardisation: Standardisation::identity(inputs),
            output_standardisation: Standardisation::identity(last.units),
            input_names: numbered_names("input", inputs),
            output_names: numbered_names("output", last.units),
        })
    }

    /// The paper's four-layer structure (§3-3): input layer, `hidden` linear units,
    /// `hidden` sigmoid units, `outputs` linear units. Forehead sub-area:
    /// `paper(16, 20, 8, seed)`; mouth: `paper(52, 60, 28, seed)`.
    pub fn paper(inputs: usize, hidden: usize, outputs: usize, seed: u64) -> Result<Self, ShapeError> {
        Self::new(inputs, &[LayerSpec::linear(hidden), LayerSpec::sigmoid(hidden), LayerSpec::linear(outputs)], seed)
    }

    /// The same network with the given input and output names (e.g. `"marker_3_x"`,
    /// `"zygomaticus_major_left"`); their counts must match the input and output counts.
    pub fn with_names(mut self, input_names: Vec<String>, output_names: Vec<String>) -> Result<Self, ShapeError> {
        if input_names.len() != self.input_count() {
            return Err(ShapeError::InputNames { expected: self.input_count(), found: input_names.len() });
        }
        if output_names.len() != self.output_count() {
            return Err(ShapeError::OutputNames { expected: self.output_count(), found: output_names.len() });
        }
        self.input_names = input_names;
        self.output_names = output_names;
        Ok(self)
    }

    /// Number of raw inputs.
    pub fn input_count(&self) -> usize {
        self.layers[0].inputs()
    }

    /// Number of raw outputs.
    pub fn output_count(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs()
    }

    /// The layers, first (nearest the input) first.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Name of each input.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    /// Name of each output.
    pub fn output_names(&self) -> &[String] {
        &self.output_names
    }

    /// The map applied to raw inputs before the first layer.
    pub fn input_standardisation(&self) -> &Standardisation {
        &self.input_standardisation
    }

    /// The map whose inverse is applied to the last layer's output.
    pub fn output_standardisation(&self) -> &Standardisation {
        &self.output_standardisation
    }

    /// Widest vector a forward pass holds: the input or any layer.
    pub(crate) fn max_width(&self) -> usize {
        self.layers.iter().map(Dense::outputs).fold(self.input_count(), usize::max)
    }

    /// Maps raw `input` to raw `output` without allocating, using `scratch` for the
    /// intermediate layers.
    pub fn forward_into(&self, input: &[f32], scratch: &mut Scratch, output: &mut [f32]) -> Result<(), ShapeError> {
        if input.len() != self.input_count() {
            return Err(ShapeError::Input { expected: self.input_count(), found: input.len() });
        }
        if output.len() != self.output_count() {
            return Err(ShapeError::Output { expected: self.output_count(), found: output.len() });
        }
        if scratch.width() < self.max_width() {
            return Err(ShapeError::Scratch { expected: self.max_width(), found: scratch.width() });
        }
        let (mut current, mut next) = (&mut scratch.front[..], &mut scratch.back[..]);
        let mut width = input.len();
        self.input_standardisation.standardise_into(input, &mut current[..width]);
        let (last, hidden) = self.layers.split_last().expect("a network has a layer");
        for layer in hidden {
            layer.forward(&current[..width], &mut next[..layer.outputs()]);
            width = layer.outputs();
            std::mem::swap(&mut current, &mut next);
        }
        last.forward(&current[..width], output);
        self.output_standardisation.restore_in_place(output);
        Ok(())
    }

    /// Maps raw `input` to a new vector of raw outputs; allocates, unlike
    /// [`forward_into`](Self::forward_into).
    pub fn predict(&self, input: &[f32]) -> Result<Vec<f32>, ShapeError> {
        let mut output = vec![0.0; self.output_count()];
        self.forward_into(input, &mut Scratch::new(self), &mut output)?;
        Ok(output)
    }
}

fn numbered_names(prefix: &str, count: usize) -> Vec<String> {
    (0..count).map(|k| format!("{prefix}_{k}")).collect()
}

/// Reusable buffers for [`Network::forward_into`]: two vectors as wide as the widest layer,
/// used in turn as a layer's input and output.
#[derive(Debug, Clone)]
pub struct Scratch {
    front: Vec<f32>,
    back: Vec<f32>,
}

impl Scratch {
    /// Buffers wide enough for `network` (and any narrower one).
    pub fn new(network: &Network) -> Self {
        let width = network.max_width();
        Self { front: vec![0.0; width], back: vec![0.0; width] }
    }

    fn width(&self) -> usize {
        self.front.len()
    }
}
