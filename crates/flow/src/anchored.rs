//! Points followed through a sequence without drift.
//!
//! Chaining frame-to-frame tracks adds each step's error to the last, so the points drift
//! from the surface they started on. [`AnchoredTracker`] tracks every frame against the
//! neutral frame instead, each point starting from its last trusted position, so every
//! position is registered to the neutral frame's own window and a motion grows frame by
//! frame within the pyramid's reach. (Guessing each point by a chained track from the last
//! frame first was measured too: the same points and errors on `out_of_model`'s textured
//! faces, at 1.4 times the time a frame.) A point whose neutral window no longer matches
//! (turned away, covered, or deformed past what a moving square window follows) fails the
//! forward–backward check or the correlation check and is flagged, not trusted; it starts
//! again from where it was last trusted.

use crate::image::{GreyImage, Pyramid};
use crate::lucas_kanade::{LucasKanade, Prepared, Track};
use glam::Vec2;

/// Points of a neutral frame followed through the frames after it; see the module
/// documentation.
#[derive(Clone, Debug)]
pub struct AnchoredTracker {
    tracker: LucasKanade,
    neutral: Pyramid,
    /// The neutral frame's points and their windows, made once.
    neutral_points: Prepared,
    /// Each point's last trusted position.
    trusted_px: Vec<Vec2>,
}

impl AnchoredTracker {
    /// Follows `points_px` of the `neutral` frame with `tracker`.
    pub fn new(tracker: LucasKanade, neutral: GreyImage, points_px: Vec<Vec2>) -> Self {
        let neutral = Pyramid::new(neutral, tracker.levels);
        let neutral_points = tracker.prepare(&neutral, points_px.clone());
        Self { tracker, neutral, neutral_points, trusted_px: points_px }
    }

    /// The points in the next frame (their order is the neutral points').
    pub fn track(&mut self, frame: GreyImage) -> Vec<Track> {
        let pyramid = Pyramid::new(frame, self.tracker.levels);
        let tracks =
            self.tracker.track_prepared_checked(&self.neutral_points, &self.neutral, &pyramid, Some(&self.trusted_px));
        for (trusted, track) in self.trusted_px.iter_mut().zip(&tracks) {
            if track.is_tracked() {
                *trusted = track.position_px;
            }
        }
        tracks
    }
}
