//! Association of detections with the expected marker set.
//!
//! The caller predicts where each marker should be (on the neutral frame, from the face model
//! fitted to the image). Predictions and detections are matched by a global assignment
//! ([`min_cost_assignment`]) on squared distance, the maximum-likelihood match for isotropic
//! Gaussian position errors; pairs farther apart than the gating distance are forbidden. A
//! marker left without a detection is missing; a detection left without a marker is ignored.

use serde::{Deserialize, Serialize};

use crate::{Detection, min_cost_assignment};

/// A marker the caller expects to see, with its predicted position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExpectedMarker {
    /// The caller's id for the marker (for the face model: the mesh vertex index).
    pub id: u32,
    /// Predicted position in image pixels (origin top-left, y down).
    pub position_px: [f32; 2],
}

/// The result of [`associate`]. Per-marker vectors follow the order of the expected markers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Association {
    /// Measured position of each expected marker, `None` when it is missing.
    pub positions_px: Vec<Option<[f32; 2]>>,
    /// Index into the detections of each expected marker's match, `None` when it is missing.
    pub detection_index: Vec<Option<usize>>,
    /// Ids of the expected markers without a detection within the gate.
    pub missing_ids: Vec<u32>,
    /// Indices of the detections matched to no expected marker.
    pub unmatched_detections: Vec<usize>,
}

/// Matches `detections` to `expected` markers: globally least total squared distance among the
/// assignments that match the most markers, no pair farther apart than `gate_px`.
pub fn associate(expected: &[ExpectedMarker], detections: &[Detection], gate_px: f32) -> Association {
    associate_gated(expected, detections, &vec![gate_px; expected.len()])
}

/// [`associate`] with a gate for each expected marker (`gates_px[i]` for `expected[i]`): a
/// marker whose prediction is less sure may look farther.
pub fn associate_gated(expected: &[ExpectedMarker], detections: &[Detection], gates_px: &[f32]) -> Association {
    let predictions: Vec<[f32; 2]> = expected.iter().map(|m| m.position_px).collect();
    let points: Vec<[f32; 2]> = detections.iter().map(|d| d.centre_px).collect();
    let detection_index = match_points(&predictions, gates_px, &points);

    let mut taken = vec![false; detections.len()];
    for &j in detection_index.iter().flatten() {
        taken[j] = true;
    }
    Association {
        positions_px: detection_index.iter().map(|j| j.map(|j| points[j])).collect(),
        missing_ids: expected.iter().zip(&detection_index).filter(|(_, j)| j.is_none()).map(|(m, _)| m.id).collect(),
        unmatched_detections: (0..detections.len()).filter(|&j| !taken[j]).collect(),
        detection_index,
    }
}

/// Gated global matching of `predictions` (each with its own gate, px) to `points`: the point
/// index for each prediction, or `None`.
pub(crate) fn match_points(predictions: &[[f32; 2]], gates_px: &[f32], points: &[[f32; 2]]) -> Vec<Option<usize>> {
    let mut cost = Vec::with_capacity(predictions.len() * points.len());
    for (p, &gate) in predictions.iter().zip(gates_px) {
        let gate2 = f64::from(gate) * f64::from(gate);
        for q in points {
            let dx = f64::from(q[0]) - f64::from(p[0]);
            let dy = f64::from(q[1]) - f64::from(p[1]);
            let d2 = dx * dx + dy * dy;
            cost.push(if d2 <= gate2 { d2 } else { f64::INFINITY });
        }
    }
    min_cost_assignment(&cost, predictions.len(), points.len())
}
