//! The short-range face detector as MediaPipe runs it: the frame letterboxed into 128×128
//! (values in [−1, 1], the padding −1), 896 fixed SSD anchors, boxes and six keypoints decoded
//! from the regressors, scores through a sigmoid, weighted non-maximum suppression, the
//! letterbox taken off.

use crate::network::{Network, NetworkError};
use crate::{RgbFrame, sigmoid};

/// The detector's input side (px).
pub const INPUT_SIDE_PX: usize = 128;

/// Anchors per cell of the 16×16 grid (stride 8) and of the 8×8 grid (stride 16): one square
/// anchor and one interpolated one per SSD layer; the three stride-16 layers share a grid.
const ANCHORS_PER_CELL: [(usize, usize); 2] = [(16, 2), (8, 6)];

/// A detection is kept above this score (MediaPipe's `min_detection_confidence` default).
pub const MIN_SCORE: f32 = 0.5;
/// Detections overlapping a better one by more than this intersection over union are merged
/// into it.
pub const SUPPRESSION_IOU: f32 = 0.3;
/// Raw scores are clipped to ±this before the sigmoid.
const SCORE_CLIP: f32 = 100.0;

/// A face found in a frame (px of the frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// The score in [0, 1].
    pub score: f32,
    /// The box's top-left corner.
    pub min_px: [f32; 2],
    /// The box's bottom-right corner.
    pub max_px: [f32; 2],
    /// The keypoints: the right eye, the left eye (the person's), the nose tip, the mouth's
    /// centre, the right ear tragion, the left ear tragion.
    pub keypoints_px: [[f32; 2]; 6],
}

impl Detection {
    fn area(&self) -> f32 {
        (self.max_px[0] - self.min_px[0]).max(0.0) * (self.max_px[1] - self.min_px[1]).max(0.0)
    }

    fn iou(&self, other: &Detection) -> f32 {
        let w = (self.max_px[0].min(other.max_px[0]) - self.min_px[0].max(other.min_px[0])).max(0.0);
        let h = (self.max_px[1].min(other.max_px[1]) - self.min_px[1].max(other.min_px[1])).max(0.0);
        let intersection = w * h;
        let union = self.area() + other.area() - intersection;
        if union > 0.0 { intersection / union } else { 0.0 }
    }
}

/// The detector network with its anchors.
#[derive(Debug)]
pub struct Detector {
    network: Network,
    /// Anchor centres in the input's unit square.
    anchors: Vec<[f32; 2]>,
}

/// The 896 anchors' centres, row by row, each cell's anchors together.
fn anchors() -> Vec<[f32; 2]> {
    let mut anchors = Vec::new();
    for (grid, per_cell) in ANCHORS_PER_CELL {
        for y in 0..grid {
            for x in 0..grid {
                let centre = [(x as f32 + 0.5) / grid as f32, (y as f32 + 0.5) / grid as f32];
                anchors.extend(std::iter::repeat_n(centre, per_cell));
            }
        }
    }
    anchors
}

/// The letterbox: the frame's square around its centre, `side_px` on a side, so that frame
/// pixel p is at `(p − origin) / side` of the input.
#[derive(Clone, Copy, Debug)]
struct Letterbox {
    origin_px: [f32; 2],
    side_px: f32,
}

impl Letterbox {
    fn of(frame: RgbFrame<'_>) -> Self {
        let side_px = frame.width.max(frame.height) as f32;
        let origin_px = [(frame.width as f32 - side_px) / 2.0, (frame.height as f32 - side_px) / 2.0];
        Self { origin_px, side_px }
    }

    /// A point of the input's unit square in frame px (MediaPipe's normalised coordinates
    /// times the frame's size).
    fn to_frame(self, u: [f32; 2]) -> [f32; 2] {
        [self.origin_px[0] + u[0] * self.side_px, self.origin_px[1] + u[1] * self.side_px]
    }
}

impl Detector {
    pub(crate) fn new(network: Network) -> Self {
        Self { network, anchors: anchors() }
    }

    /// The letterboxed input: input pixel (i, j) samples the frame at its unit-square point
    /// (i, j) / 128 (OpenCV's corner-to-corner warp, as MediaPipe's converter does).
    fn input(frame: RgbFrame<'_>, letterbox: Letterbox) -> Vec<f32> {
        let mut input = Vec::with_capacity(INPUT_SIDE_PX * INPUT_SIDE_PX * 3);
        let s = INPUT_SIDE_PX as f32;
        for j in 0..INPUT_SIDE_PX {
            for i in 0..INPUT_SIDE_PX {
                let p = letterbox.to_frame([i as f32 / s, j as f32 / s]);
                match frame.bilinear(p[0], p[1]).filter(|_| {
                    p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= frame.width as f32 - 1.0 && p[1] <= frame.height as f32 - 1.0
                }) {
                    Some(rgb) => input.extend(rgb.map(|c| c / 127.5 - 1.0)),
                    None => input.extend([-1.0; 3]),
                }
            }
        }
        input
    }

    /// The faces in `frame`, best first, after non-maximum suppression.
    pub fn detect(&self, frame: RgbFrame<'_>) -> Result<Vec<Detection>, NetworkError> {
        frame.validate()?;
        let letterbox = Letterbox::of(frame);
        let outputs = self.network.run(Self::input(frame, letterbox))?;
        let n = self.anchors.len();
        let (boxes, scores) = match outputs.as_slice() {
            [boxes, scores, ..] if boxes.len() == n * 16 && scores.len() == n => (boxes, scores),
            _ => return Err(NetworkError::Outputs { network: "the face detector" }),
        };
        let s = INPUT_SIDE_PX as f32;
        let mut found: Vec<Detection> = (0..n)
            .filter_map(|a| {
                let score = sigmoid(scores[a].clamp(-SCORE_CLIP, SCORE_CLIP));
                if score < MIN_SCORE {
                    return None;
                }
                let raw = &boxes[16 * a..16 * a + 16];
                let anchor = self.anchors[a];
                let centre = [raw[0] / s + anchor[0], raw[1] / s + anchor[1]];
                let half = [raw[2] / s / 2.0, raw[3] / s / 2.0];
                let keypoints_px = std::array::from_fn(|k| {
                    letterbox.to_frame([raw[4 + 2 * k] / s + anchor[0], raw[5 + 2 * k] / s + anchor[1]])
                });
                Some(Detection {
                    score,
                    min_px: letterbox.to_frame([centre[0] - half[0], centre[1] - half[1]]),
                    max_px: letterbox.to_frame([centre[0] + half[0], centre[1] + half[1]]),
                    keypoints_px,
                })
            })
            .collect();
        found.sort_by(|a, b| b.score.total_cmp(&a.score));
        Ok(weighted_suppression(found))
    }
}

/// MediaPipe's weighted non-maximum suppression: the best remaining detection and those
/// overlapping it by more than [`SUPPRESSION_IOU`] become one, their boxes and keypoints
/// averaged with the scores as weights, the best one's score kept. `sorted` is best first.
pub fn weighted_suppression(mut sorted: Vec<Detection>) -> Vec<Detection> {
    let mut kept = Vec::new();
    while let Some(best) = sorted.first().copied() {
        let (overlapping, rest): (Vec<Detection>, Vec<Detection>) =
            sorted.into_iter().partition(|d| best.iou(d) > SUPPRESSION_IOU);
        sorted = rest;
        let total: f32 = overlapping.iter().map(|d| d.score).sum();
        let mean = |f: &dyn Fn(&Detection) -> f32| overlapping.iter().map(|d| d.score * f(d)).sum::<f32>() / total;
        kept.push(Detection {
            score: best.score,
            min_px: [mean(&|d| d.min_px[0]), mean(&|d| d.min_px[1])],
            max_px: [mean(&|d| d.max_px[0]), mean(&|d| d.max_px[1])],
            keypoints_px: std::array::from_fn(|k| [mean(&|d| d.keypoints_px[k][0]), mean(&|d| d.keypoints_px[k][1])]),
        });
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_anchors_are_mediapipes_896_with_cells_in_row_order() {
        let a = anchors();
        assert_eq!(a.len(), 896);
        assert_eq!(a[0], [0.5 / 16.0, 0.5 / 16.0]);
        assert_eq!(a[1], a[0], "two anchors a cell on the 16×16 grid");
        assert_eq!(a[2], [1.5 / 16.0, 0.5 / 16.0]);
        assert_eq!(a[512], [0.5 / 8.0, 0.5 / 8.0], "the 8×8 grid starts after 16×16×2");
        assert_eq!(a[895], [7.5 / 8.0, 7.5 / 8.0]);
    }

    fn detection(score: f32, min: [f32; 2], max: [f32; 2]) -> Detection {
        Detection { score, min_px: min, max_px: max, keypoints_px: [min; 6] }
    }

    #[test]
    fn overlapping_detections_merge_weighted_by_score_and_separate_ones_stay() {
        let merged = weighted_suppression(vec![
            detection(0.9, [0.0, 0.0], [10.0, 10.0]),
            detection(0.6, [1.0, 1.0], [11.0, 11.0]),
            detection(0.55, [50.0, 50.0], [60.0, 60.0]),
        ]);
        assert_eq!(merged.len(), 2);
        assert_eq!(merged[0].score, 0.9, "the best one's score is kept");
        let expected = 0.6 / 1.5;
        assert!((merged[0].min_px[0] - expected).abs() < 1e-6, "{:?}", merged[0]);
        assert_eq!(merged[1].min_px, [50.0, 50.0]);
    }

    #[test]
    fn the_letterbox_pads_the_short_side_equally() {
        let rgb = vec![0u8; 640 * 360 * 3];
        let frame = RgbFrame { width: 640, height: 360, rgb: &rgb };
        let letterbox = Letterbox::of(frame);
        assert_eq!(letterbox.to_frame([0.0, 0.0]), [0.0, -140.0]);
        assert_eq!(letterbox.to_frame([1.0, 1.0]), [640.0, 500.0]);
    }
}
