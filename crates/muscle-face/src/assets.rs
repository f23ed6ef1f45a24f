//! The default assets: built into every binary, or read from a folder.
//!
//! The files a run needs by default (the face mesh, the tissue, muscle, preset, feature-point
//! and camera files, the three networks, the shipped real landmark track and MediaPipe's face
//! detector and landmark model) are compiled in, so a binary copied or installed anywhere
//! (`cargo install --path .`) runs on its own. Set
//! `MUSCLE_FACE_ASSETS` to a folder laid out like `assets/` to read them from there instead:
//! an edited muscle layout, or networks that `train` wrote elsewhere. The commands that write
//! assets (`train`, `feature_points`) write into that folder, or into `assets/` of the source
//! checkout they were built from.

use anyhow::{Context, Result, bail};
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// The environment variable naming a folder to read the assets from.
pub const ASSETS_ENV: &str = "MUSCLE_FACE_ASSETS";

/// The face mesh, relative to the assets folder.
pub const MESH: &str = "mediapipe-face/canonical_face_model.obj";
/// The tissue parameters.
pub const TISSUE: &str = "tissue.toml";
/// The muscle layout.
pub const MUSCLES: &str = "muscles.toml";
/// The presets.
pub const PRESETS: &str = "presets.toml";
/// The feature points and reference points.
pub const FEATURE_POINTS: &str = "feature_points.toml";
/// The model camera.
pub const CAMERA: &str = "camera/default.toml";
/// The shipped real landmark track, the default input of `estimate`.
pub const REAL_TRACK: &str = "samples/real-smile-mediapipe-landmarks.csv";
/// The image size of the video [`REAL_TRACK`] was landmarked on (px).
pub const REAL_TRACK_SIZE_PX: [u32; 2] = [640, 360];

/// MediaPipe's face detector (`crates/landmarks`).
pub const FACE_DETECTOR: &str = "mediapipe/face_detection_short_range.tflite";
/// MediaPipe's face landmark model (`crates/landmarks`).
pub const FACE_LANDMARKER: &str = "mediapipe/face_landmark.tflite";

/// py-feat's map from FACS action units to the MediaPipe mesh, for out-of-model tests.
pub const AU_MESH: &str = "pyfeat-au-mesh/au_to_mesh_pls_v4.json";

/// The network file of a region, relative to the assets folder.
pub fn network(region: face::Region) -> String {
    format!("networks/{}.json", region.name())
}

macro_rules! built_in {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/", $path)) as &[u8])),*]
    };
}

/// Every built-in file by its path relative to the assets folder.
const BUILT_IN: &[(&str, &[u8])] = built_in!(
    "mediapipe-face/canonical_face_model.obj",
    "tissue.toml",
    "muscles.toml",
    "presets.toml",
    "feature_points.toml",
    "camera/default.toml",
    "networks/left_forehead.json",
    "networks/right_forehead.json",
    "networks/mouth.json",
    "samples/real-smile-mediapipe-landmarks.csv",
    "pyfeat-au-mesh/au_to_mesh_pls_v4.json",
    "mediapipe/face_detection_short_range.tflite",
    "mediapipe/face_landmark.tflite",
);

/// The paths of the built-in files, relative to the assets folder.
pub fn built_in_files() -> impl Iterator<Item = &'static str> {
    BUILT_IN.iter().map(|&(path, _)| path)
}

/// Where the assets come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Assets {
    /// The copies compiled into the binary.
    BuiltIn,
    /// A folder laid out like `assets/`.
    Folder(PathBuf),
}

/// One asset's bytes and the name errors give it.
#[derive(Clone, Debug)]
pub struct Asset {
    /// The file's path, or `assets/<path> (built in)`.
    pub name: String,
    /// Its contents.
    pub bytes: Cow<'static, [u8]>,
}

impl Asset {
    /// The contents as UTF-8 text, naming the file when they are not.
    pub fn text(&self) -> Result<&str> {
        std::str::from_utf8(&self.bytes).with_context(|| format!("{} is not UTF-8 text", self.name))
    }
}

impl Assets {
    /// [`Assets::Folder`] of `MUSCLE_FACE_ASSETS` when it is set, else [`Assets::BuiltIn`].
    pub fn from_env() -> Self {
        match std::env::var_os(ASSETS_ENV) {
            Some(folder) if !folder.is_empty() => Self::Folder(PathBuf::from(folder)),
            _ => Self::BuiltIn,
        }
    }

    /// The asset at `relative` (a path inside the assets folder, `/`-separated).
    pub fn read(&self, relative: &str) -> Result<Asset> {
        match self {
            Self::BuiltIn => {
                let Some(&(_, bytes)) = BUILT_IN.iter().find(|(path, _)| *path == relative) else {
                    bail!("assets/{relative} is not built in; set {ASSETS_ENV} to a folder that holds it");
                };
                Ok(Asset { name: format!("assets/{relative} (built in)"), bytes: Cow::Borrowed(bytes) })
            }
            Self::Folder(folder) => {
                let path = folder.join(relative);
                let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
                Ok(Asset { name: path.display().to_string(), bytes: Cow::Owned(bytes) })
            }
        }
    }

    /// Where a file of the assets lives on disk, for the commands that take a path (an input
    /// that must not be overwritten); `None` for built-in assets.
    pub fn path(&self, relative: &str) -> Option<PathBuf> {
        match self {
            Self::BuiltIn => None,
            Self::Folder(folder) => Some(folder.join(relative)),
        }
    }
}

/// `assets/` of the source checkout this binary was built from (it may be gone since): where
/// the samples and the other files that are not built in live.
pub fn checkout_dir() -> PathBuf {
    // This crate lives in `crates/muscle-face/` of the checkout.
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).expect("crates/muscle-face has a root");
    checkout.join("assets")
}

/// The folder that `train` and `feature_points` write assets into: `MUSCLE_FACE_ASSETS`, or
/// `assets/` of the source checkout this binary was built from, if it is still there.
pub fn writable_dir() -> Result<PathBuf> {
    if let Assets::Folder(folder) = Assets::from_env() {
        return Ok(folder);
    }
    let checkout = checkout_dir();
    if !checkout.is_dir() {
        bail!(
            "the source checkout's assets folder {} is gone; set {ASSETS_ENV} to the folder to write into",
            checkout.display()
        );
    }
    Ok(checkout)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_asset_is_built_in() {
        let mut named = vec![MESH, TISSUE, MUSCLES, PRESETS, FEATURE_POINTS, CAMERA, REAL_TRACK];
        let networks: Vec<String> = face::Region::ALL.iter().map(|&r| network(r)).collect();
        named.extend(networks.iter().map(String::as_str));
        for relative in named {
            let asset = Assets::BuiltIn.read(relative).unwrap();
            assert!(!asset.bytes.is_empty(), "{relative}");
            assert!(asset.name.ends_with("(built in)"), "{}", asset.name);
        }
        let error = Assets::BuiltIn.read("nothing.toml").unwrap_err().to_string();
        assert!(error.contains("assets/nothing.toml") && error.contains(ASSETS_ENV), "{error}");
    }

    #[test]
    fn a_folder_names_the_file_it_cannot_read() {
        let error = Assets::Folder(PathBuf::from("/nonexistent/assets")).read(TISSUE).unwrap_err();
        assert!(format!("{error:#}").contains("/nonexistent/assets/tissue.toml"), "{error:#}");
    }
}
