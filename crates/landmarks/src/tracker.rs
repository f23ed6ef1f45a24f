//! A sequence's frames: the face detected once and then followed by the crop its landmarks
//! give, as MediaPipe's face mesh does in video mode, detected again when the landmark model's
//! presence score drops or the landmarks drift off the crop's centre; optionally smoothed
//! over time by a One-Euro filter.

use crate::crop::Roi;
use crate::network::NetworkError;
use crate::{Networks, RgbFrame};

/// One face's landmarks in a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceLandmarks {
    /// The 468 landmarks: x, y in frame px, z (depth, px at the crop's scale, smaller nearer).
    pub points_px: Vec<[f32; 3]>,
    /// The landmark model's face-presence score in [0, 1].
    pub presence: f32,
    /// The crop they were found in.
    pub roi: Roi,
}

/// The One-Euro filter on the landmarks (Casiez et al. 2012): a low-pass whose cutoff rises
/// with the speed, so still points stay still and fast motion does not lag. Speeds are in
/// face sizes (the crop's side) a second, so the same values suit any image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkFilter {
    /// The cutoff of a still point (Hz).
    pub min_cutoff_hz: f32,
    /// How fast the cutoff rises with the speed (Hz per face size a second).
    pub beta: f32,
    /// The cutoff of the speed's own low-pass (Hz).
    pub speed_cutoff_hz: f32,
}

impl Default for LandmarkFilter {
    fn default() -> Self {
        Self { min_cutoff_hz: 1.5, beta: 40.0, speed_cutoff_hz: 1.0 }
    }
}

/// How a sequence is followed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerParams {
    /// Run the detector on every frame (MediaPipe's static mode) instead of following the
    /// last frame's landmarks.
    pub detect_every_frame: bool,
    /// Below this presence score the face is lost: the frame has none, the next is detected.
    pub min_presence: f32,
    /// The landmarks' box centre further than this share of the crop's side from the crop's
    /// centre: the crop drifted, and the frame is detected again.
    pub max_drift_share: f32,
    /// The temporal filter; `None` leaves the landmarks as the model gives them.
    pub filter: Option<LandmarkFilter>,
}

impl Default for TrackerParams {
    fn default() -> Self {
        Self {
            detect_every_frame: false,
            min_presence: 0.5,
            max_drift_share: 0.25,
            filter: Some(LandmarkFilter::default()),
        }
    }
}

/// What a frame gave.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameLandmarks {
    /// The face's landmarks, `None` when the frame shows none.
    pub face: Option<FaceLandmarks>,
    /// Whether the detector ran on this frame.
    pub detected: bool,
}

/// Follows one face through a sequence's frames.
#[derive(Debug)]
pub struct Tracker {
    networks: std::sync::Arc<Networks>,
    params: TrackerParams,
    /// The crop the last frame's landmarks give the next frame.
    next_roi: Option<Roi>,
    filter: Option<FilterState>,
}

#[derive(Clone, Debug)]
struct FilterState {
    time_s: f32,
    points: Vec<[f32; 3]>,
    speeds: Vec<[f32; 3]>,
}

impl FilterState {
    fn new(points: &[[f32; 3]], time_s: f32) -> Self {
        Self { time_s, points: points.to_vec(), speeds: vec![[0.0; 3]; points.len()] }
    }

    /// Filters `points` (px) seen at `time_s`, speeds measured in `size_px` a second.
    fn filter(&mut self, points: &mut [[f32; 3]], size_px: f32, time_s: f32, filter: LandmarkFilter) {
        let dt_s = time_s - self.time_s;
        if dt_s <= 0.0 || self.points.len() != points.len() {
            *self = Self::new(points, time_s);
            return;
        }
        let a_speed = smoothing(filter.speed_cutoff_hz, dt_s);
        for ((p, last), speed) in points.iter_mut().zip(&mut self.points).zip(&mut self.speeds) {
            for ((x, last), speed) in p.iter_mut().zip(last.iter_mut()).zip(speed.iter_mut()) {
                let raw_speed = (*x - *last) / dt_s / size_px.max(1.0);
                *speed += a_speed * (raw_speed - *speed);
                let a = smoothing(filter.min_cutoff_hz + filter.beta * speed.abs(), dt_s);
                *last += a * (*x - *last);
                *x = *last;
            }
        }
        self.time_s = time_s;
    }
}

fn smoothing(cutoff_hz: f32, dt_s: f32) -> f32 {
    let tau = 1.0 / (2.0 * std::f32::consts::PI * cutoff_hz);
    1.0 / (1.0 + tau / dt_s)
}

impl Tracker {
    /// A tracker that has seen no frame yet.
    pub fn new(networks: std::sync::Arc<Networks>, params: TrackerParams) -> Self {
        Self { networks, params, next_roi: None, filter: None }
    }

    /// The landmarks of the next frame, shown at `time_s`.
    pub fn track(&mut self, frame: RgbFrame<'_>, time_s: f32) -> Result<FrameLandmarks, NetworkError> {
        let followed = match (self.next_roi, self.params.detect_every_frame) {
            (Some(roi), false) => self.accepted(self.networks.landmarks(frame, &roi)?, true),
            _ => None,
        };
        let (found, detected) = match followed {
            Some(found) => (Some(found), false),
            None => (self.detected(frame)?, true),
        };
        self.next_roi = found.as_ref().map(|(_, next)| *next);
        let Some((mut face, _)) = found else {
            self.filter = None;
            return Ok(FrameLandmarks { face: None, detected });
        };
        if let Some(filter) = self.params.filter {
            self.smooth(&mut face, filter, time_s);
        }
        Ok(FrameLandmarks { face: Some(face), detected })
    }

    /// `face` and the crop its landmarks give the next frame, when the face is present and,
    /// with `check_drift`, its landmarks are centred in the crop they were found in.
    fn accepted(&self, face: FaceLandmarks, check_drift: bool) -> Option<(FaceLandmarks, Roi)> {
        if face.presence < self.params.min_presence {
            return None;
        }
        let next = Roi::from_landmarks(&face.points_px);
        let (centre, found_in) = (next.centre_px, face.roi.centre_px);
        let drift = ((centre[0] - found_in[0]).powi(2) + (centre[1] - found_in[1]).powi(2)).sqrt();
        (!check_drift || drift <= self.params.max_drift_share * face.roi.side_px).then_some((face, next))
    }

    /// The best detection's landmarks and the crop they give the next frame, if it has a face.
    fn detected(&self, frame: RgbFrame<'_>) -> Result<Option<(FaceLandmarks, Roi)>, NetworkError> {
        let Some(best) = self.networks.detector.detect(frame)?.into_iter().next() else { return Ok(None) };
        Ok(self.accepted(self.networks.landmarks(frame, &Roi::from_detection(&best))?, false))
    }

    /// One-Euro filters every coordinate of `face` (the last filtered frame's state carried).
    fn smooth(&mut self, face: &mut FaceLandmarks, filter: LandmarkFilter, time_s: f32) {
        let size = face.roi.side_px;
        match &mut self.filter {
            Some(state) => state.filter(&mut face.points_px, size, time_s, filter),
            None => self.filter = Some(FilterState::new(&face.points_px, time_s)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point's x through the filter at 30 frames/s, a face of 200 px.
    fn filtered(xs: &[f32]) -> Vec<f32> {
        let mut state = FilterState::new(&[[xs[0], 0.0, 0.0]], 0.0);
        let mut out = vec![xs[0]];
        for (k, &x) in xs.iter().enumerate().skip(1) {
            let mut p = [[x, 0.0, 0.0]];
            state.filter(&mut p, 200.0, k as f32 / 30.0, LandmarkFilter::default());
            out.push(p[0][0]);
        }
        out
    }

    #[test]
    fn the_filter_quietens_jitter_of_a_still_point() {
        let jitter: Vec<f32> = (0..60).map(|k| if k % 2 == 0 { 100.5 } else { 99.5 }).collect();
        let out = filtered(&jitter);
        let spread = out[30..].iter().fold(0.0f32, |m, x| m.max((x - 100.0).abs()));
        assert!(spread < 0.2, "±0.5 px of jitter left at ±{spread}");
    }

    #[test]
    fn the_filter_follows_a_fast_move_within_a_few_frames() {
        // A jump of 40 px (a fifth of the face) held: within 2 px of it three frames later.
        let steps: Vec<f32> = (0..20).map(|k| if k < 5 { 100.0 } else { 140.0 }).collect();
        let out = filtered(&steps);
        assert!((out[8] - 140.0).abs() < 2.0, "{:?}", &out[4..10]);
    }
}
