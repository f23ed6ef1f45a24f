//! Coloured skin markers: detection in RGB frames, association with the expected marker set,
//! and frame-to-frame tracking.
//!
//! The pipeline per frame:
//!
//! 1. **Segmentation** ([`MarkerColour`]): a pixel is a marker candidate when its hue, measured
//!    in the opponent chromaticity plane, lies within a tolerance of the marker hue and its HSV
//!    saturation and value are high enough. Hue and saturation do not change when the light
//!    gets brighter or darker, so the test holds under shadows and illumination gradients.
//! 2. **Blobs** ([`Detector`]): 8-connected components of the candidate pixels (flood fill),
//!    kept when their area and their roundness (axis ratio and fill ratio from the second
//!    moments) pass the limits in [`DetectorParams`].
//! 3. **Sub-pixel centroids**: each kept blob's centre is the mean of pixel centres weighted by a
//!    soft membership that is linear in the pixel's marker coverage (the chroma projection on
//!    the marker hue minus the local background), so anti-aliased and blurred edges pull the
//!    centre by exactly their share.
//! 4. **Association** ([`associate`]) on the neutral frame and **tracking** ([`Tracker`]) on the
//!    following ones: a global minimum-cost assignment ([`min_cost_assignment`], the Hungarian
//!    algorithm) of predicted marker positions to detections, with a gating distance.
//!
//! Coordinates are image pixels, origin at the top-left corner, x right, y down; pixel (i, j)
//! covers [i, i + 1) × [j, j + 1), so its centre is (i + 0.5, j + 0.5).
//!
//! Architecture invariant: this crate does no I/O and knows nothing about the face model,
//! windows or the other crates of the workspace. It takes borrowed RGB frames ([`RgbView`]) and
//! returns points in pixels.

mod assignment;
mod association;
mod colour;
mod detection;
mod error;
mod frame;
mod tracking;

pub use assignment::min_cost_assignment;
pub use association::{Association, ExpectedMarker, associate, associate_gated};
pub use colour::MarkerColour;
pub use detection::{Detection, Detector, DetectorParams};
pub use error::MarkerError;
pub use frame::RgbView;
pub use tracking::{TrackedFrame, Tracker, TrackerParams};
