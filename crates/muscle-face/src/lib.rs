//! The muscle face model as an application: the shipped assets, the default face and model,
//! and the pipelines that the command-line tools and the Muscle Editor run.
//!
//! Architecture invariant: this crate and the programs above it (the command-line tools in
//! the root package, the editor) are the only ones that read or write files; the crates it
//! builds on take and return plain data.

use anyhow::Context;
use assets::Assets;
use std::path::Path;
use std::sync::Arc;

/// Reads a text file, naming it in the error.
pub fn read_text(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

/// The default surface mesh: the MediaPipe canonical face.
pub fn default_mesh() -> anyhow::Result<tissue::SurfaceMesh> {
    let asset = Assets::from_env().read(assets::MESH)?;
    Ok(tissue::SurfaceMesh::from_obj_str(&asset.name, asset.text()?)?)
}

/// Loads `assets/tissue.toml`.
pub fn default_tissue_params() -> anyhow::Result<tissue::TissueParams> {
    let asset = Assets::from_env().read(assets::TISSUE)?;
    Ok(tissue::TissueParams::from_toml_str(&asset.name, asset.text()?)?)
}

/// The default face's tissue: the tissue of [`default_face`], openings cut.
pub fn default_tissue() -> anyhow::Result<Arc<tissue::Tissue>> {
    Ok(default_face()?.tissue)
}

pub mod networks;
pub mod normalise;
pub mod patterns;

/// The default face: the canonical mesh with `assets/tissue.toml` and `assets/muscles.toml`.
pub fn default_face() -> anyhow::Result<face::Face> {
    let layout = Assets::from_env().read(assets::MUSCLES)?;
    Ok(face::Face::build(default_mesh()?, default_tissue_params()?, &layout.name, layout.text()?)?)
}

/// `assets/presets.toml` for `face`.
pub fn default_presets(face: &face::Face) -> anyhow::Result<face::Presets> {
    let asset = Assets::from_env().read(assets::PRESETS)?;
    Ok(face::Presets::from_toml_str(&asset.name, asset.text()?, &face.layout)?)
}

/// `assets/feature_points.toml` for `face`.
pub fn default_feature_points(face: &face::Face) -> anyhow::Result<face::FeaturePoints> {
    let asset = Assets::from_env().read(assets::FEATURE_POINTS)?;
    Ok(face::FeaturePoints::from_toml_str(&asset.name, asset.text()?, face.tissue.surface_count())?)
}

/// `assets/camera/default.toml`.
pub fn default_camera() -> anyhow::Result<render::Camera> {
    let asset = Assets::from_env().read(assets::CAMERA)?;
    Ok(render::Camera::from_toml_str(asset.text()?, &asset.name)?)
}

/// The three shipped networks, wired to `face` and `features`.
pub fn load_estimator(face: &face::Face, features: &face::FeaturePoints) -> anyhow::Result<networks::Estimator> {
    let mut list = Vec::new();
    let source = Assets::from_env();
    for region in face::Region::ALL {
        let asset = source.read(&assets::network(region))?;
        let network = mlp::Network::from_json_str(asset.text()?)
            .with_context(|| format!("{}: not a network file", asset.name))?;
        list.push(networks::RegionNetwork::wire(face, features, region, network, &asset.name)?);
    }
    Ok(networks::Estimator { networks: list })
}

/// The default face with its feature points, the shipped networks and the model camera:
/// everything estimation runs on.
pub fn default_model() -> anyhow::Result<estimate::Model> {
    let face = default_face()?;
    let features = default_feature_points(&face)?;
    let estimator = load_estimator(&face, &features)?;
    Ok(estimate::Model {
        face: Arc::new(face),
        features: Arc::new(features),
        estimator: Arc::new(estimator),
        camera: default_camera()?,
    })
}

pub mod assets;
pub mod au_mesh;
pub mod aus;
pub mod estimate;
pub mod export;
pub mod fitting;
pub mod frames;
pub mod out_of_model;
pub mod output;
pub mod pipeline;
pub mod refine;
pub mod synthetic;
pub mod tracks;
pub mod video;
