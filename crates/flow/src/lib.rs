//! Optical flow on grey images, knowing nothing of faces or files.
//!
//! [`GreyImage`] holds luminance as `f32` (0–255); [`Pyramid`] halves it level by level after
//! a 5-tap binomial blur. [`LucasKanade`] tracks points from one pyramid to another (Bouguet's
//! pyramidal Lucas–Kanade: at each level, from the coarsest, Gauss–Newton steps on the
//! window's brightness difference, the gradient taken in the first image), and
//! [`LucasKanade::track_checked`] tracks them back again, flagging a point whose round trip
//! misses its start (occlusion, a surface that changed, a wrong match). [`AnchoredTracker`]
//! follows a neutral frame's points through a sequence without drift.

mod anchored;
mod image;
mod lucas_kanade;

pub use anchored::{AnchoredTracker, MAX_INCOHERENCE_SHARE, NEAREST_POINTS};
pub use image::{GreyImage, ImageError, Pyramid};
pub use lucas_kanade::{LucasKanade, Prepared, Track, TrackStatus};
