//! The region of the frame the landmark model sees: a square, rotated so that the eyes are
//! level, 1.5 times the face's box on a side, as MediaPipe's face mesh takes it from a
//! detection or from the last frame's landmarks.

use crate::RgbFrame;
use crate::detector::Detection;

/// The landmark model's input side (px).
pub const INPUT_SIDE_PX: usize = 192;

/// How much larger than the face's box the crop is.
pub const ROI_SCALE: f32 = 1.5;

/// The landmarks whose line is level in the crop: the right eye's outer corner and the left
/// eye's (the person's right and left), as MediaPipe's face mesh takes them.
pub const EYE_CORNERS: (usize, usize) = (33, 263);

/// A square region of the frame, rotated about its centre (px, radians; positive turns the
/// crop's x axis toward the frame's y axis, clockwise on the screen).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roi {
    /// The centre.
    pub centre_px: [f32; 2],
    /// The side.
    pub side_px: f32,
    /// The rotation.
    pub rotation_rad: f32,
}

/// `angle` in (−π, π].
fn normalise_rad(angle: f32) -> f32 {
    use std::f32::consts::PI;
    angle - 2.0 * PI * ((angle + PI) / (2.0 * PI)).floor()
}

impl Roi {
    /// The square of `ROI_SCALE` times the long side of the box `min_px`..`max_px`, about its
    /// centre, rotated so that the line from `start_px` to `end_px` is level.
    fn around(min_px: [f32; 2], max_px: [f32; 2], start_px: [f32; 2], end_px: [f32; 2]) -> Self {
        let centre_px = [(min_px[0] + max_px[0]) / 2.0, (min_px[1] + max_px[1]) / 2.0];
        let side_px = ROI_SCALE * (max_px[0] - min_px[0]).max(max_px[1] - min_px[1]);
        let rotation_rad = normalise_rad(-(-(end_px[1] - start_px[1])).atan2(end_px[0] - start_px[0]));
        Self { centre_px, side_px, rotation_rad }
    }

    /// The crop of a detection: its box, the eyes (keypoints 0 and 1) level.
    pub fn from_detection(detection: &Detection) -> Self {
        Self::around(detection.min_px, detection.max_px, detection.keypoints_px[0], detection.keypoints_px[1])
    }

    /// The crop of the last frame's landmarks (px): their bounding box, the eyes' outer
    /// corners level.
    pub fn from_landmarks(points_px: &[[f32; 3]]) -> Self {
        let (mut min, mut max) = ([f32::MAX; 2], [f32::MIN; 2]);
        for p in points_px {
            for a in 0..2 {
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
        }
        let eye = |k: usize| [points_px[k][0], points_px[k][1]];
        Self::around(min, max, eye(EYE_CORNERS.0), eye(EYE_CORNERS.1))
    }

    /// A point of the crop's unit square (x right, y down) in frame px.
    pub fn to_frame(&self, u: [f32; 2]) -> [f32; 2] {
        let (sin, cos) = self.rotation_rad.sin_cos();
        let (x, y) = ((u[0] - 0.5) * self.side_px, (u[1] - 0.5) * self.side_px);
        [self.centre_px[0] + cos * x - sin * y, self.centre_px[1] + sin * x + cos * y]
    }

    /// The landmark model's input: crop pixel (i, j) samples the frame at the crop's unit-square
    /// point (i, j) / 192, bilinearly, the frame's border replicated beyond it (OpenCV's
    /// corner-to-corner warp, as MediaPipe's converter does); values in [0, 1].
    pub(crate) fn sample(&self, frame: RgbFrame<'_>) -> Vec<f32> {
        let s = INPUT_SIDE_PX as f32;
        // The frame point of crop pixel (i, j) is origin + i·step_x + j·step_y.
        let origin = self.to_frame([0.0, 0.0]);
        let x_end = self.to_frame([1.0, 0.0]);
        let y_end = self.to_frame([0.0, 1.0]);
        let step_x = [(x_end[0] - origin[0]) / s, (x_end[1] - origin[1]) / s];
        let step_y = [(y_end[0] - origin[0]) / s, (y_end[1] - origin[1]) / s];
        let mut input = vec![0.0; INPUT_SIDE_PX * INPUT_SIDE_PX * 3];
        for (j, input_row) in input.chunks_exact_mut(INPUT_SIDE_PX * 3).enumerate() {
            let row = [origin[0] + j as f32 * step_y[0], origin[1] + j as f32 * step_y[1]];
            for (i, input_px) in input_row.chunks_exact_mut(3).enumerate() {
                let p = [row[0] + i as f32 * step_x[0], row[1] + i as f32 * step_x[1]];
                input_px.copy_from_slice(&frame.bilinear_clamped(p[0], p[1]).map(|c| c / 255.0));
            }
        }
        input
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_eyes_give_an_upright_square_one_and_a_half_times_the_box() {
        let roi = Roi::around([100.0, 50.0], [200.0, 170.0], [120.0, 90.0], [180.0, 90.0]);
        assert_eq!(roi.centre_px, [150.0, 110.0]);
        assert_eq!(roi.side_px, 180.0, "1.5 × the long side, 120 px");
        assert_eq!(roi.rotation_rad, 0.0);
        assert_eq!(roi.to_frame([0.0, 0.0]), [60.0, 20.0]);
    }

    #[test]
    fn a_head_tilted_clockwise_on_screen_turns_the_crop_with_it() {
        // The left eye lower than the right on the screen: the crop turns clockwise (positive).
        let roi = Roi::around([0.0, 0.0], [100.0, 100.0], [20.0, 40.0], [80.0, 100.0]);
        assert!((roi.rotation_rad - std::f32::consts::FRAC_PI_4).abs() < 1e-6, "{}", roi.rotation_rad);
        // The crop's x axis runs along the eyes' line.
        let (a, b) = (roi.to_frame([0.25, 0.5]), roi.to_frame([0.75, 0.5]));
        assert!(((b[1] - a[1]) - (b[0] - a[0])).abs() < 1e-3, "{a:?} {b:?}");
    }
}
