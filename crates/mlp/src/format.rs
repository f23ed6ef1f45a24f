//! The network file: versioned JSON.
//!
//! ```json
//! {
//!   "format_version": 1,
//!   "input_names": ["marker_0_x", ...],
//!   "output_names": ["frontalis_inner_left", ...],
//!   "input_standardisation": { "mean": [...], "std": [...] },
//!   "output_standardisation": { "mean": [...], "std": [...] },
//!   "layers": [
//!     { "inputs": 16, "outputs": 20, "activation": "linear",
//!       "weights": [... outputs × inputs, row-major ...], "biases": [... outputs ...] },
//!     ...
//!   ]
//! }
//! ```
//!
//! Numbers are written in the shortest form that reads back to the same f32, so a saved and
//! reloaded network computes bit-identical outputs. Reading checks the version, every
//! length, the chaining of layer widths, that every number is finite and that every
//! standard deviation is positive. This module reads and writes strings and streams; opening
//! files is the caller's business.

use std::io::{Read, Write};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::activation::Activation;
use crate::dense::Dense;
use crate::network::Network;
use crate::standardisation::Standardisation;

/// The `format_version` this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Why a network could not be read.
#[derive(Debug, Error)]
pub enum LoadError {
    /// The reader failed.
    #[error("could not read the network: {0}")]
    Io(#[from] std::io::Error),
    /// The text is not JSON of the network file's form (syntax, a missing or unknown field,
    /// a wrong type).
    #[error("not a network file: {0}")]
    Json(#[from] serde_json::Error),
    /// The file has a `format_version` this build does not read.
    #[error("network format version {found} is not supported; this build reads version {supported}")]
    UnsupportedVersion {
        /// The file's version.
        found: u64,
        /// The version this build reads.
        supported: u32,
    },
    /// The file has no layers.
    #[error("the network has no layers")]
    NoLayers,
    /// A list's length or a layer width is not what the rest of the file implies.
    #[error("{location} has {found} entries, expected {expected}")]
    Shape {
        /// The field, e.g. `"layers[1].weights"` or `"input_names"`.
        location: String,
        /// The length the rest of the file implies.
        expected: usize,
        /// The length found.
        found: usize,
    },
    /// A layer has zero inputs or zero units.
    #[error("{location} is zero")]
    ZeroWidth {
        /// The field, e.g. `"layers[0].outputs"`.
        location: String,
    },
    /// A number is NaN or infinite (or too large for f32).
    #[error("{location}[{index}] is not finite")]
    NonFinite {
        /// The field.
        location: String,
        /// Index of the value within the field.
        index: usize,
    },
    /// A standard deviation is zero or negative.
    #[error("{location}[{index}] is not positive")]
    NonPositiveStd {
        /// The field.
        location: String,
        /// Index of the value within the field.
        index: usize,
    },
}

#[derive(Deserialize)]
struct VersionProbe {
    format_version: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NetworkFile {
    format_version: u32,
    input_names: Vec<String>,
    output_names: Vec<String>,
    input_standardisation: StandardisationFile,
    output_standardisation: StandardisationFile,
    layers: Vec<LayerFile>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StandardisationFile {
    mean: Vec<f32>,
    std: Vec<f32>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LayerFile {
    inputs: usize,
    outputs: usize,
    activation: Activation,
    weights: Vec<f32>,
    biases: Vec<f32>,
}

impl Network {
    /// The network as pretty-printed JSON.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(&self.to_file())
            .expect("serialising strings and numbers into a String cannot fail")
    }

    /// Writes the network as pretty-printed JSON to `writer`.
    pub fn write_json(&self, writer: impl Write) -> std::io::Result<()> {
        serde_json::to_writer_pretty(writer, &self.to_file()).map_err(std::io::Error::from)
    }

    /// Reads a network from JSON text, checking it as the module docs describe.
    pub fn from_json_str(json: &str) -> Result<Self, LoadError> {
        let probe: VersionProbe = serde_json::from_str(json)?;
        if probe.format_version != u64::from(FORMAT_VERSION) {
            return Err(LoadError::UnsupportedVersion { found: probe.format_version, supported: FORMAT_VERSION });
        }
        Self::from_file(serde_json::from_str(json)?)
    }

    /// Reads a network from a JSON stream, checking it as the module docs describe.
    pub fn read_json(mut reader: impl Read) -> Result<Self, LoadError> {
        let mut json = String::new();
        reader.read_to_string(&mut json)?;
        Self::from_json_str(&json)
    }

    fn to_file(&self) -> NetworkFile {
        let standardisation =
            |s: &Standardisation| StandardisationFile { mean: s.mean().to_vec(), std: s.std().to_vec() };
        NetworkFile {
            format_version: FORMAT_VERSION,
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
            input_standardisation: standardisation(&self.input_standardisation),
            output_standardisation: standardisation(&self.output_standardisation),
            layers: self
                .layers
                .iter()
                .map(|l| LayerFile {
                    inputs: l.inputs(),
                    outputs: l.outputs(),
                    activation: l.activation(),
                    weights: l.weights().to_vec(),
                    biases: l.biases().to_vec(),
                })
                .collect(),
        }
    }

    fn from_file(file: NetworkFile) -> Result<Self, LoadError> {
        let (Some(first), Some(last)) = (file.layers.first(), file.layers.last()) else {
            return Err(LoadError::NoLayers);
        };
        for (k, layer) in file.layers.iter().enumerate() {
            for (field, width) in [("inputs", layer.inputs), ("outputs", layer.outputs)] {
                if width == 0 {
                    return Err(LoadError::ZeroWidth { location: format!("layers[{k}].{field}") });
                }
            }
        }
        let (inputs, outputs) = (first.inputs, last.outputs);
        check_length("input_names", inputs, file.input_names.len())?;
        check_length("output_names", outputs, file.output_names.len())?;
        let input_standardisation = standardisation("input_standardisation", inputs, file.input_standardisation)?;
        let output_standardisation = standardisation("output_standardisation", outputs, file.output_standardisation)?;

        let mut width = inputs;
        let mut layers = Vec::with_capacity(file.layers.len());
        for (k, layer) in file.layers.into_iter().enumerate() {
            let location = |field: &str| format!("layers[{k}].{field}");
            if layer.inputs != width {
                return Err(LoadError::Shape { location: location("inputs"), expected: width, found: layer.inputs });
            }
            let weight_count = layer.inputs.checked_mul(layer.outputs).ok_or_else(|| LoadError::Shape {
                location: location("weights"),
                expected: usize::MAX,
                found: layer.weights.len(),
            })?;
            check_length(&location("weights"), weight_count, layer.weights.len())?;
            check_length(&location("biases"), layer.outputs, layer.biases.len())?;
            check_finite(&location("weights"), &layer.weights)?;
            check_finite(&location("biases"), &layer.biases)?;
            width = layer.outputs;
            layers.push(Dense::from_parts(layer.inputs, layer.outputs, layer.activation, layer.weights, layer.biases));
        }

        Ok(Self {
            layers,
            input_standardisation,
            output_standardisation,
            input_names: file.input_names,
            output_names: file.output_names,
        })
    }
}

fn standardisation(field: &str, columns: usize, file: StandardisationFile) -> Result<Standardisation, LoadError> {
    let mean_location = format!("{field}.mean");
    let std_location = format!("{field}.std");
    check_length(&mean_location, columns, file.mean.len())?;
    check_length(&std_location, columns, file.std.len())?;
    check_finite(&mean_location, &file.mean)?;
    check_finite(&std_location, &file.std)?;
    if let Some(index) = file.std.iter().position(|&s| s <= 0.0) {
        return Err(LoadError::NonPositiveStd { location: std_location, index });
    }
    Ok(Standardisation::from_parts(file.mean, file.std))
}

fn check_length(location: &str, expected: usize, found: usize) -> Result<(), LoadError> {
    if expected == found { Ok(()) } else { Err(LoadError::Shape { location: location.to_owned(), expected, found }) }
}

fn check_finite(location: &str, values: &[f32]) -> Result<(), LoadError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(LoadError::NonFinite { location: location.to_owned(), index }),
    }
}
