//! Marker colour and the per-pixel colour tests.
//!
//! Colours are compared in the opponent chromaticity plane. For an RGB value (r, g, b) the
//! chroma vector is
//!
//! ```text
//! c = (r − (g + b) / 2,  (√3 / 2) (g − b))
//! ```
//!
//! Its angle is the hue: 0° red, 60° yellow, 120° green, 180° cyan, 240° blue, 300° magenta,
//! the same as the HSV hue at those six colours and within a few degrees of it between them.
//! Brightening or darkening a colour scales c without turning it, so the hue test ignores
//! lighting; the saturation and value floors only reject greys (whose hue is noise) and black.
//!
//! Because c is linear in RGB, a pixel covered by a fraction a of marker and 1 − a of skin has
//! c = a c_marker + (1 − a) c_skin, and its projection on the marker hue direction is affine in
//! a. The detector weighs centroids by that projection ([`ColourGate::projection`]).

use serde::{Deserialize, Serialize};

use crate::MarkerError;

/// The colour of the markers, as a hue window with saturation and value floors.
///
/// The defaults ([`MarkerColour::GREEN`]) suit saturated green markers on skin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MarkerColour {
    /// Hue of the markers in the opponent chromaticity plane, degrees (0 red, 120 green,
    /// 240 blue). Default 120°.
    pub hue_deg: f32,
    /// Largest angle between a marker pixel's hue and `hue_deg`, degrees, in (0, 90).
    /// Default 40°: wide enough for anti-aliased edges, whose hue leans towards the skin's.
    pub hue_tolerance_deg: f32,
    /// Smallest HSV saturation `(max − min) / max` of a marker pixel, in [0, 1).
    /// Default 0.25 (skin is about 0.3–0.4 but lies 100° away in hue; greys are near 0).
    pub min_saturation: f32,
    /// Smallest HSV value `max(r, g, b) / 255` of a marker pixel, in [0, 1).
    /// Default 0.1, so that a green marker in a shadow at a quarter of full light still passes.
    pub min_value: f32,
}

impl MarkerColour {
    /// Green markers (hue 120°).
    pub const GREEN: Self = Self { hue_deg: 120.0, hue_tolerance_deg: 40.0, min_saturation: 0.25, min_value: 0.1 };

    /// Red markers (hue 0°). Skin lies only about 20° from red, so the hue window is narrow
    /// and the saturation floor high (skin's saturation is about 0.3–0.4).
    pub const RED: Self = Self { hue_deg: 0.0, hue_tolerance_deg: 12.0, min_saturation: 0.5, min_value: 0.1 };

    /// Blue markers (hue 240°).
    pub const BLUE: Self = Self { hue_deg: 240.0, ..Self::GREEN };

    pub(crate) fn validate(&self) -> Result<(), MarkerError> {
        let invalid = |name, reason: &str| Err(MarkerError::InvalidParameter { name, reason: reason.to_owned() });
        if !self.hue_deg.is_finite() {
            return invalid("hue_deg", "must be finite");
        }
        if !(self.hue_tolerance_deg > 0.0 && self.hue_tolerance_deg < 90.0) {
            return invalid("hue_tolerance_deg", "must lie in (0, 90) degrees");
        }
        if !(0.0..1.0).contains(&self.min_saturation) {
            return invalid("min_saturation", "must lie in [0, 1)");
        }
        if !(0.0..1.0).contains(&self.min_value) {
            return invalid("min_value", "must lie in [0, 1)");
        }
        Ok(())
    }
}

impl Default for MarkerColour {
    fn default() -> Self {
        Self::GREEN
    }
}

/// `√3 / 2`, the scale of the second chroma axis.
const HALF_SQRT_3: f32 = 0.866_025_4;

/// The per-pixel tests derived from a [`MarkerColour`], with everything precomputed so the
/// inner loop only multiplies and compares.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ColourGate {
    /// Unit vector of the marker hue in the chroma plane.
    hue_dir: [f32; 2],
    tan_tolerance: f32,
    min_saturation: f32,
    min_value_255: f32,
}

impl ColourGate {
    pub(crate) fn new(colour: &MarkerColour) -> Self {
        let hue_rad = colour.hue_deg.to_radians();
        Self {
            hue_dir: [hue_rad.cos(), hue_rad.sin()],
            tan_tolerance: colour.hue_tolerance_deg.to_radians().tan(),
            min_saturation: colour.min_saturation,
            min_value_255: colour.min_value * 255.0,
        }
    }

    /// Whether an RGB pixel has the marker colour.
    #[inline]
    pub(crate) fn is_marker(&self, [r, g, b]: [u8; 3]) -> bool {
        let (r, g, b) = (f32::from(r), f32::from(g), f32::from(b));
        let max = r.max(g).max(b);
        let min = r.min(g).min(b);
        let cx = r - 0.5 * (g + b);
        let cy = HALF_SQRT_3 * (g - b);
        // Components of c along and across the marker hue direction: the hue is within the
        // tolerance when `across / along` is within ±tan(tolerance) and `along` is positive.
        let along = cx * self.hue_dir[0] + cy * self.hue_dir[1];
        let across = cy * self.hue_dir[0] - cx * self.hue_dir[1];
        // `&` rather than `&&`: no branches, so the loop over a frame vectorises.
        (along > 0.0)
            & (across.abs() <= self.tan_tolerance * along)
            & (max - min >= self.min_saturation * max)
            & (max >= self.min_value_255)
    }

    /// The chroma vector's component along the marker hue, in units of 1/255. Affine in the
    /// fraction of the pixel covered by the marker (see the module docs).
    #[inline]
    pub(crate) fn projection(&self, [r, g, b]: [u8; 3]) -> f32 {
        let (r, g, b) = (f32::from(r), f32::from(g), f32::from(b));
        let cx = r - 0.5 * (g + b);
        let cy = HALF_SQRT_3 * (g - b);
        cx * self.hue_dir[0] + cy * self.hue_dir[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primary_and_secondary_colours_have_their_hsv_hue() {
        let cases: [([u8; 3], f32); 6] = [
            ([255, 0, 0], 0.0),
            ([255, 255, 0], 60.0),
            ([0, 255, 0], 120.0),
            ([0, 255, 255], 180.0),
            ([0, 0, 255], 240.0),
            ([255, 0, 255], 300.0),
        ];
        for (rgb, hue_deg) in cases {
            let colour = MarkerColour { hue_deg, hue_tolerance_deg: 1.0, ..MarkerColour::GREEN };
            assert!(ColourGate::new(&colour).is_marker(rgb), "{rgb:?} at {hue_deg}°");
            let off = MarkerColour { hue_deg: hue_deg + 30.0, ..colour };
            assert!(!ColourGate::new(&off).is_marker(rgb), "{rgb:?} not at {}°", hue_deg + 30.0);
        }
    }

    #[test]
    fn hue_test_ignores_brightness_but_greys_and_black_fail() {
        let gate = ColourGate::new(&MarkerColour::GREEN);
        for scale in [1.0f32, 0.5, 0.25] {
            let rgb = [51.0 * scale, 179.0 * scale, 77.0 * scale].map(|v| v as u8);
            assert!(gate.is_marker(rgb), "green at {scale}");
        }
        assert!(!gate.is_marker([120, 128, 120]), "grey with a green cast");
        assert!(!gate.is_marker([5, 20, 8]), "near black");
        assert!(!gate.is_marker([222, 173, 148]), "skin");
    }
}
