//! The frame rate the status bar shows: frames drawn in the last second. The window is only
//! redrawn while something changes, so a second with fewer than [`MIN_FRAMES`] frames is
//! idle rather than slow.

use std::collections::VecDeque;

/// Span the frame rate is counted over (s).
pub const WINDOW_S: f64 = 1.0;

/// Fewest frames in [`WINDOW_S`] for a rate to be shown.
pub const MIN_FRAMES: usize = 5;

/// The times of the recent frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameClock {
    frame_times_s: VecDeque<f64>,
}

impl FrameClock {
    /// Notes a frame drawn at `now_s` (seconds on any clock that only goes forward).
    pub fn tick(&mut self, now_s: f64) {
        self.frame_times_s.push_back(now_s);
        while self.frame_times_s.front().is_some_and(|&t| t < now_s - WINDOW_S) {
            self.frame_times_s.pop_front();
        }
    }

    /// Frames per second over the frames of the last [`WINDOW_S`], or `None` when fewer than
    /// [`MIN_FRAMES`] were drawn in it (idle).
    pub fn frames_per_s(&self) -> Option<f64> {
        let (first, last) = (self.frame_times_s.front()?, self.frame_times_s.back()?);
        let span_s = last - first;
        (self.frame_times_s.len() >= MIN_FRAMES && span_s > 0.0).then(|| (self.frame_times_s.len() - 1) as f64 / span_s)
    }
}
