//! What the camera does to a rendered frame, in the order light reaches the sensor: the
//! illumination gain, the optical blur and the sensor noise (see the parent module's doc).

use super::curves::Interpolate;
use super::{RgbImage, SequenceSpec};
use mlp::SplitMix64;
use rayon::prelude::*;

/// Scene illumination as the camera records it: each pixel scaled by
/// `gain · (1 + left_right_gradient · (u − ½))`, `u = (x + ½) / width` from the left edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Illumination {
    /// Global gain, unitless (1 = as rendered).
    pub gain: f32,
    /// Relative change of the gain from the left edge to the right edge, unitless (0.4: the
    /// right edge 40 % brighter than the left, the centre unchanged).
    pub left_right_gradient: f32,
}

impl Default for Illumination {
    /// As rendered: gain 1, no gradient.
    fn default() -> Self {
        Self { gain: 1.0, left_right_gradient: 0.0 }
    }
}

impl Interpolate for Illumination {
    fn lerp(&self, other: &Self, t: f32) -> Self {
        Self {
            gain: self.gain + (other.gain - self.gain) * t,
            left_right_gradient: self.left_right_gradient + (other.left_right_gradient - self.left_right_gradient) * t,
        }
    }
}

/// Optical blur, applied separably with the edge pixels repeated outside the image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Blur {
    /// Sharp.
    #[default]
    None,
    /// The mean over a (2r + 1) × (2r + 1) square.
    Box {
        /// Half-width r, px.
        radius_px: u32,
    },
    /// A Gaussian of standard deviation σ, truncated at ⌈3σ⌉.
    Gaussian {
        /// σ, px.
        sigma_px: f32,
    },
}

impl Blur {
    /// The normalised 1D kernel, centre in the middle; `None` when the blur does nothing.
    pub(super) fn kernel(&self) -> Option<Vec<f32>> {
        let weights: Vec<f32> = match *self {
            Blur::None | Blur::Box { radius_px: 0 } => return None,
            Blur::Gaussian { sigma_px } if sigma_px <= 0.0 => return None,
            Blur::Box { radius_px } => vec![1.0; 2 * radius_px as usize + 1],
            Blur::Gaussian { sigma_px } => {
                let radius = (3.0 * sigma_px).ceil() as i32;
                (-radius..=radius).map(|i| (-0.5 * (i as f32 / sigma_px).powi(2)).exp()).collect()
            }
        };
        let sum: f32 = weights.iter().sum();
        Some(weights.into_iter().map(|w| w / sum).collect())
    }
}

/// Illumination, blur and noise on a rendered frame; see the module docs.
pub(super) fn degrade(
    rendered: &render::RenderedImage,
    spec: &SequenceSpec,
    frame: usize,
    illumination: Illumination,
) -> RgbImage {
    let (width, height) = (rendered.width as usize, rendered.height as usize);
    let mut pixels: Vec<f32> = rendered
        .rgba
        .chunks_exact(4)
        .enumerate()
        .flat_map(|(i, p)| {
            let u = ((i % width) as f32 + 0.5) / width as f32;
            let gain = illumination.gain * (1.0 + illumination.left_right_gradient * (u - 0.5));
            [p[0], p[1], p[2]].map(|c| c as f32 * gain)
        })
        .collect();
    if let Some(kernel) = spec.blur.kernel() {
        pixels = convolve_rows(&pixels, width, &kernel);
        pixels = convolve_columns(&pixels, width, height, &kernel);
    }
    let sigma = spec.noise_sigma_levels;
    let rgb = pixels
        .par_chunks(width * 3)
        .enumerate()
        .flat_map_iter(|(y, row)| {
            let mut rng = SplitMix64::new(noise_seed(spec.seed, frame, y));
            let mut spare: Option<f32> = None;
            row.iter()
                .map(move |&value| {
                    let noise = if sigma > 0.0 { sigma * standard_normal(&mut rng, &mut spare) } else { 0.0 };
                    (value + noise).round().clamp(0.0, 255.0) as u8
                })
                .collect::<Vec<u8>>()
        })
        .collect();
    RgbImage { width: rendered.width, height: rendered.height, rgb }
}

/// A seed per (sequence seed, frame, row), mixed so that neighbouring rows and frames get
/// unrelated streams.
fn noise_seed(seed: u64, frame: usize, row: usize) -> u64 {
    let frame_bits = (frame as u64).wrapping_mul(SplitMix64::GOLDEN_GAMMA);
    SplitMix64::mix(seed ^ frame_bits ^ (row as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// A standard normal by Box–Muller, both values of each pair used.
fn standard_normal(rng: &mut SplitMix64, spare: &mut Option<f32>) -> f32 {
    if let Some(z) = spare.take() {
        return z;
    }
    let radius = (-2.0 * (1.0 - rng.unit_f32()).ln()).sqrt();
    let (sin, cos) = (std::f32::consts::TAU * rng.unit_f32()).sin_cos();
    *spare = Some(radius * sin);
    radius * cos
}

/// Each row of an interleaved RGB image convolved with `kernel`, edges repeated.
fn convolve_rows(pixels: &[f32], width: usize, kernel: &[f32]) -> Vec<f32> {
    let radius = (kernel.len() / 2) as isize;
    pixels
        .par_chunks(width * 3)
        .flat_map_iter(|row| {
            (0..width * 3).map(move |i| {
                let (x, channel) = ((i / 3) as isize, i % 3);
                kernel
                    .iter()
                    .enumerate()
                    .map(|(k, w)| {
                        let xs = (x + k as isize - radius).clamp(0, width as isize - 1) as usize;
                        w * row[xs * 3 + channel]
                    })
                    .sum::<f32>()
            })
        })
        .collect()
}

/// Each column of an interleaved RGB image convolved with `kernel`, edges repeated.
fn convolve_columns(pixels: &[f32], width: usize, height: usize, kernel: &[f32]) -> Vec<f32> {
    let radius = (kernel.len() / 2) as isize;
    let stride = width * 3;
    (0..height)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..stride).map(move |i| {
                kernel
                    .iter()
                    .enumerate()
                    .map(|(k, w)| {
                        let ys = (y as isize + k as isize - radius).clamp(0, height as isize - 1) as usize;
                        w * pixels[ys * stride + i]
                    })
                    .sum::<f32>()
            })
        })
        .collect()
}
