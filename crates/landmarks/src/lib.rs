//! MediaPipe's face detector and face landmark model, run in Rust: an RGB frame in, the 468
//! face-mesh landmarks out (px of the frame), with the pre- and post-processing MediaPipe's
//! face mesh does around its two networks.
//!
//! The crate knows no files and no face model: the networks come in as the bytes of their
//! `.tflite` files ([`Networks::from_tflite`]), frames as RGB buffers ([`RgbFrame`]).
//!
//! - [`detector`]: the short-range face detector (BlazeFace) on the letterboxed frame, its 896
//!   SSD anchors, the boxes' and eye/nose/mouth/ear keypoints' decoding, and weighted
//!   non-maximum suppression.
//! - [`crop`]: the square, rotated region of the face the landmark model sees ([`Roi`]): from a
//!   detection (rotated so the eyes are level, 1.5 times the box) or from the last frame's
//!   landmarks (the same from their bounding box and the eyes' outer corners), and its
//!   sampling into the model's input.
//! - [`tracker`]: a sequence's frames: detect once, then follow the face with the landmarks'
//!   own region, detecting again when the presence score drops or the crop drifts, with an
//!   optional One-Euro filter on the points.
//!
//! Coordinates are pixels of the frame, origin at the top-left corner, y down, the centre of
//! pixel (i, j) at (i + 0.5, j + 0.5), as MediaPipe's normalised coordinates times the frame's
//! size give them.

pub mod crop;
pub mod detector;
mod network;
pub mod tracker;

pub use crop::Roi;
pub use detector::{Detection, Detector};
pub use network::NetworkError;
pub use tracker::{FaceLandmarks, LandmarkFilter, Tracker, TrackerParams};

/// The landmarks the model gives: MediaPipe's face mesh vertices 0..467.
pub const LANDMARK_COUNT: usize = 468;

/// An RGB frame, 8 bits a channel, rows top to bottom.
#[derive(Clone, Copy, Debug)]
pub struct RgbFrame<'a> {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `width × height × 3` bytes.
    pub rgb: &'a [u8],
}

impl RgbFrame<'_> {
    /// Checks that the buffer holds `width × height` pixels and the frame is not empty.
    pub fn validate(&self) -> Result<(), NetworkError> {
        if self.width == 0 || self.height == 0 || self.rgb.len() != self.width * self.height * 3 {
            return Err(NetworkError::Frame { width: self.width, height: self.height, bytes: self.rgb.len() });
        }
        Ok(())
    }

    /// The three channels bilinearly interpolated at (x, y) in OpenCV's convention (pixel
    /// (i, j)'s centre at (i, j)), the border replicated beyond the frame.
    pub(crate) fn bilinear_clamped(&self, x: f32, y: f32) -> [f32; 3] {
        let (x, y) = (x.clamp(0.0, (self.width - 1) as f32), y.clamp(0.0, (self.height - 1) as f32));
        // Truncation is floor() here, x and y being ≥ 0, and needs no library call.
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let stride = self.width * 3;
        let (left, right) = (x0 * 3, (x0 + 1).min(self.width - 1) * 3);
        let (top, bottom) = (y0 * stride, (y0 + 1).min(self.height - 1) * stride);
        let (upper_row, lower_row) = (&self.rgb[top..top + stride], &self.rgb[bottom..bottom + stride]);
        // The three channels at once, as one vector.
        let px = |row: &[u8], i: usize| glam::Vec3A::new(row[i] as f32, row[i + 1] as f32, row[i + 2] as f32);
        let upper = px(upper_row, left) * (1.0 - fx) + px(upper_row, right) * fx;
        let lower = px(lower_row, left) * (1.0 - fx) + px(lower_row, right) * fx;
        (upper * (1.0 - fy) + lower * fy).to_array()
    }

    /// [`Self::bilinear_clamped`], `None` outside the frame's pixel centres by a pixel or more.
    fn bilinear(&self, x: f32, y: f32) -> Option<[f32; 3]> {
        let inside = x > -1.0 && y > -1.0 && x < self.width as f32 && y < self.height as f32;
        inside.then(|| self.bilinear_clamped(x, y))
    }
}

/// The two networks, loaded and optimised once.
#[derive(Debug)]
pub struct Networks {
    /// The face detector.
    pub detector: Detector,
    landmarker: network::Network,
}

impl Networks {
    /// Loads the detector (`face_detection_short_range.tflite`) and the landmark model
    /// (`face_landmark.tflite`) from their files' bytes.
    pub fn from_tflite(detector: &[u8], landmarker: &[u8]) -> Result<Self, NetworkError> {
        Ok(Self {
            detector: Detector::new(network::Network::load("the face detector", detector, detector::INPUT_SIDE_PX)?),
            landmarker: network::Network::load("the face landmark model", landmarker, crop::INPUT_SIDE_PX)?,
        })
    }

    /// The landmarks in `roi` of `frame` and the model's face-presence score in [0, 1].
    pub fn landmarks(&self, frame: RgbFrame<'_>, roi: &Roi) -> Result<FaceLandmarks, NetworkError> {
        frame.validate()?;
        let input = roi.sample(frame);
        let outputs = self.landmarker.run(input)?;
        let (points, presence) = match outputs.as_slice() {
            [points, presence, ..] if points.len() == LANDMARK_COUNT * 3 && presence.len() == 1 => {
                (points, presence[0])
            }
            _ => return Err(NetworkError::Outputs { network: "the face landmark model" }),
        };
        let points_px = (0..LANDMARK_COUNT)
            .map(|k| {
                let side = crop::INPUT_SIDE_PX as f32;
                let p = roi.to_frame([points[3 * k] / side, points[3 * k + 1] / side]);
                [p[0], p[1], points[3 * k + 2] / side * roi.side_px]
            })
            .collect();
        Ok(FaceLandmarks { points_px, presence: sigmoid(presence), roi: *roi })
    }
}

pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}
