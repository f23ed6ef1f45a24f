//! The three region networks of §3-2/§3-3 and what they are wired to: which feature points
//! feed each one, which muscles it outputs, and how their outputs assemble into one muscle
//! vector.

use crate::normalise::FaceAxes;
use face::{Face, FeaturePoints, MuscleVector, Region};
use glam::Vec2;
use mlp::Network;

/// One region's network and its wiring.
#[derive(Clone, Debug)]
pub struct RegionNetwork {
    /// The region.
    pub region: Region,
    /// Feature-point vertices feeding it, two inputs (x, y) each.
    pub feature_vertices: Vec<u32>,
    /// Layout indices of the muscles it outputs, in output order.
    pub muscles: Vec<usize>,
    /// Whether its last output is the jaw.
    pub outputs_jaw: bool,
    /// The network.
    pub network: Network,
}

/// Input and output names of a region's network: `NAME.x`, `NAME.y` per feature point, the
/// muscle names, and `jaw` for the mouth.
pub fn region_names(face: &Face, features: &FeaturePoints, region: Region) -> (Vec<String>, Vec<String>) {
    let inputs = features.region(region).flat_map(|p| [format!("{}.x", p.name), format!("{}.y", p.name)]).collect();
    let mut outputs: Vec<String> =
        face.layout.region_muscles(region).iter().map(|&m| face.layout.muscles[m].name.clone()).collect();
    if region == Region::Mouth {
        outputs.push("jaw".into());
    }
    (inputs, outputs)
}

/// Why a network does not fit the face and feature points it is loaded for.
#[derive(Debug, thiserror::Error)]
#[error("{source_name}: {problem}")]
pub struct WiringError {
    /// File or source name.
    pub source_name: String,
    /// What does not match.
    pub problem: String,
}

impl RegionNetwork {
    /// Wires `network` to `region`, checking that its input and output names are exactly the
    /// region's feature points and muscles.
    pub fn wire(
        face: &Face,
        features: &FeaturePoints,
        region: Region,
        network: Network,
        source_name: &str,
    ) -> Result<Self, WiringError> {
        let (inputs, outputs) = region_names(face, features, region);
        if network.input_names() != inputs.as_slice() || network.output_names() != outputs.as_slice() {
            return Err(WiringError {
                source_name: source_name.to_string(),
                problem: format!(
                    "the network's inputs/outputs ({} / {}) are not the {} region's feature points and muscles ({} / {}); retrain with `cargo run --release --bin train`",
                    network.input_count(),
                    network.output_count(),
                    region.name(),
                    inputs.len(),
                    outputs.len()
                ),
            });
        }
        Ok(Self {
            region,
            feature_vertices: features.region(region).map(|p| p.vertex).collect(),
            muscles: face.layout.region_muscles(region),
            outputs_jaw: region == Region::Mouth,
            network,
        })
    }
}

/// The network input of one region: normalised displacements of its feature points.
/// `displacement_px(v)` is the displacement of vertex v from the neutral frame (px).
pub fn region_input(network: &RegionNetwork, axes: &FaceAxes, displacement_px: impl Fn(u32) -> Vec2) -> Vec<f32> {
    let axes = axes.of(network.region);
    network.feature_vertices.iter().flat_map(|&v| axes.normalise(displacement_px(v))).collect()
}

/// Writes one region's outputs into `muscles`, clamped to the contraction range [0, 1].
pub fn apply_outputs(network: &RegionNetwork, outputs: &[f32], muscles: &mut MuscleVector) {
    for (&m, &c) in network.muscles.iter().zip(outputs) {
        muscles.contractions[m] = c.clamp(0.0, 1.0);
    }
    if network.outputs_jaw {
        muscles.jaw = outputs[network.muscles.len()].clamp(0.0, 1.0);
    }
}

/// The three networks together.
#[derive(Clone, Debug)]
pub struct Estimator {
    /// Left forehead, right forehead, mouth.
    pub networks: Vec<RegionNetwork>,
}

impl Estimator {
    /// The muscle vector for one frame, from each vertex's displacement from the neutral frame.
    pub fn estimate(&self, face: &Face, axes: &FaceAxes, displacement_px: impl Fn(u32) -> Vec2) -> MuscleVector {
        let mut muscles = MuscleVector::neutral(&face.layout);
        for network in &self.networks {
            let input = region_input(network, axes, &displacement_px);
            let outputs = network.network.predict(&input).expect("inputs are wired to the network's size");
            apply_outputs(network, &outputs, &mut muscles);
        }
        muscles
    }
}
