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
//! again from where it was last trusted. So is a point that passed both but moved unlike the
//! points nearest it, by more than [`MAX_INCOHERENCE_SHARE`] of the points' extent: it
//! matched a look-alike elsewhere (the other corner of the mouth).

use crate::image::{GreyImage, Pyramid};
use crate::lucas_kanade::{LucasKanade, Prepared, Track, TrackStatus};
use glam::Vec2;

/// How far a point's motion may differ from the median motion of the nearest tracked points
/// ([`NEAREST_POINTS`] of them), as a share of the diagonal of the neutral points' bounding
/// box (px per px). Measured on `out_of_model`'s textured faces (a face 340 px across the
/// diagonal): the true motions differ from their neighbours' by up to 19.5 px (the lips of a
/// disgusted face), look-alikes the other checks let through by 55–60 px.
pub const MAX_INCOHERENCE_SHARE: f32 = 0.075;

/// The tracked points a point's motion is compared with.
pub const NEAREST_POINTS: usize = 8;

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
    /// Per point, the others from nearest to furthest in the neutral frame.
    by_distance: Vec<Vec<u32>>,
    /// See [`MAX_INCOHERENCE_SHARE`] (px).
    max_incoherence_px: f32,
}

impl AnchoredTracker {
    /// Follows `points_px` of the `neutral` frame with `tracker`.
    pub fn new(tracker: LucasKanade, neutral: GreyImage, points_px: Vec<Vec2>) -> Self {
        let neutral = Pyramid::new(neutral, tracker.levels);
        let neutral_points = tracker.prepare(&neutral, points_px.clone());
        let by_distance = points_px
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut others: Vec<u32> = (0..points_px.len() as u32).filter(|&j| j as usize != i).collect();
                others.sort_by(|&a, &b| {
                    p.distance_squared(points_px[a as usize]).total_cmp(&p.distance_squared(points_px[b as usize]))
                });
                others
            })
            .collect();
        let (low, high) = points_px.iter().fold((Vec2::MAX, Vec2::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
        let max_incoherence_px = MAX_INCOHERENCE_SHARE * (high - low).max(Vec2::ZERO).length();
        Self { tracker, neutral, neutral_points, trusted_px: points_px, by_distance, max_incoherence_px }
    }

    /// The points in the next frame (their order is the neutral points').
    pub fn track(&mut self, frame: GreyImage) -> Vec<Track> {
        let pyramid = Pyramid::new(frame, self.tracker.levels);
        let mut tracks =
            self.tracker.track_prepared_checked(&self.neutral_points, &self.neutral, &pyramid, Some(&self.trusted_px));
        self.flag_incoherent(&mut tracks);
        for (trusted, track) in self.trusted_px.iter_mut().zip(&tracks) {
            if track.is_tracked() {
                *trusted = track.position_px;
            }
        }
        tracks
    }

    /// Flags each tracked point whose motion from the neutral frame differs from the median
    /// motion (each coordinate's) of the nearest tracked points by more than
    /// [`MAX_INCOHERENCE_SHARE`] allows.
    fn flag_incoherent(&self, tracks: &mut [Track]) {
        let neutral = self.neutral_points.points_px();
        let motion = |j: usize, tracks: &[Track]| tracks[j].position_px - neutral[j];
        let incoherent: Vec<usize> = (0..tracks.len())
            .filter(|&i| tracks[i].is_tracked())
            .filter(|&i| {
                let (mut xs, mut ys): (Vec<f32>, Vec<f32>) = self.by_distance[i]
                    .iter()
                    .map(|&j| j as usize)
                    .filter(|&j| tracks[j].is_tracked())
                    .take(NEAREST_POINTS)
                    .map(|j| motion(j, tracks).into())
                    .unzip();
                if xs.len() < NEAREST_POINTS / 2 {
                    return false;
                }
                let median = |v: &mut Vec<f32>| {
                    v.sort_by(f32::total_cmp);
                    v[v.len() / 2]
                };
                let nearest = Vec2::new(median(&mut xs), median(&mut ys));
                motion(i, tracks).distance(nearest) > self.max_incoherence_px
            })
            .collect();
        for i in incoherent {
            tracks[i].status = TrackStatus::Incoherent;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_that_moved_unlike_its_neighbours_is_flagged_and_one_that_moved_with_them_is_not() {
        // A grid of 10 × 10 points 10 px apart (a 127 px diagonal: 9.5 px of incoherence
        // allowed), all moved 3 px right; one of them 30 px instead, one 8 px more than the rest.
        let points: Vec<Vec2> = (0..100).map(|k| Vec2::new((k % 10) as f32 * 10.0, (k / 10) as f32 * 10.0)).collect();
        let image = GreyImage::new(128, 128, vec![0.0; 128 * 128]).unwrap();
        let tracker = AnchoredTracker::new(LucasKanade::default(), image, points.clone());
        let mut tracks: Vec<Track> = points
            .iter()
            .map(|p| Track { position_px: *p + Vec2::new(3.0, 0.0), status: TrackStatus::Tracked, round_trip_px: None })
            .collect();
        tracks[44].position_px = points[44] + Vec2::new(30.0, 0.0);
        tracks[66].position_px = points[66] + Vec2::new(11.0, 0.0);
        tracker.flag_incoherent(&mut tracks);
        let flagged: Vec<usize> = (0..100).filter(|&i| tracks[i].status == TrackStatus::Incoherent).collect();
        assert_eq!(flagged, [44]);
    }
}
