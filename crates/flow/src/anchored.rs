//! Points followed through a sequence without drift.
//!
//! Chaining frame-to-frame tracks adds each step's error to the last, so the points drift
//! from the surface they started on. Tracking every frame against the neutral frame alone
//! does not drift, but a motion larger than the pyramid reaches is lost. [`AnchoredTracker`]
//! does both: the chain from the last frame gives each point's guess, and the track from the
//! neutral frame, started at that guess, gives its position, so every position is registered
//! to the neutral frame's own window. A point whose neutral window no longer matches (turned
//! away, covered, or deformed past what a moving square window follows) fails the
//! forward–backward check and is flagged, not trusted.

use crate::image::{GreyImage, Pyramid};
use crate::lucas_kanade::{LucasKanade, Track};
use glam::Vec2;

/// Points of a neutral frame followed through the frames after it; see the module
/// documentation.
#[derive(Clone, Debug)]
pub struct AnchoredTracker {
    tracker: LucasKanade,
    neutral: Pyramid,
    neutral_px: Vec<Vec2>,
    /// The last frame, and each point's last trusted position there or before.
    last: Option<(Pyramid, Vec<Vec2>)>,
}

impl AnchoredTracker {
    /// Follows `points_px` of the `neutral` frame with `tracker`.
    pub fn new(tracker: LucasKanade, neutral: GreyImage, points_px: Vec<Vec2>) -> Self {
        let neutral = Pyramid::new(neutral, tracker.levels);
        Self { tracker, neutral, neutral_px: points_px, last: None }
    }

    /// The points in the next frame (their order is the neutral points').
    pub fn track(&mut self, frame: GreyImage) -> Vec<Track> {
        let pyramid = Pyramid::new(frame, self.tracker.levels);
        let guesses = match &self.last {
            // The chain: from each point's last trusted position, through the last frame.
            Some((last, trusted)) => self
                .tracker
                .track(last, &pyramid, trusted, None)
                .iter()
                .zip(trusted)
                .map(|(t, &was)| if t.is_tracked() { t.position_px } else { was })
                .collect(),
            None => self.neutral_px.clone(),
        };
        let tracks = self.tracker.track_checked(&self.neutral, &pyramid, &self.neutral_px, Some(&guesses));
        let was = self.last.take().map_or_else(|| self.neutral_px.clone(), |(_, trusted)| trusted);
        let trusted = tracks.iter().zip(was).map(|(t, was)| if t.is_tracked() { t.position_px } else { was }).collect();
        self.last = Some((pyramid, trusted));
        tracks
    }
}
