//! Global assignment and neutral-frame association.
//!
//! Reference optima come from brute-force enumeration of every partial one-to-one assignment.

mod common;

use common::Rng;
use markers::{Detection, ExpectedMarker, associate, min_cost_assignment};

const FORBIDDEN: f64 = f64::INFINITY;

/// `(pairs, total cost)` of an assignment; forbidden pairs must not appear.
fn score(cost: &[f64], cols: usize, assignment: &[Option<usize>]) -> (usize, f64) {
    let mut used = vec![false; cols];
    let mut total = 0.0;
    let mut pairs = 0;
    for (row, col) in assignment.iter().enumerate() {
        if let Some(col) = *col {
            assert!(!used[col], "column {col} assigned twice");
            used[col] = true;
            let c = cost[row * cols + col];
            assert!(c.is_finite(), "forbidden pair ({row}, {col}) assigned");
            total += c;
            pairs += 1;
        }
    }
    (pairs, total)
}

/// The best `(pairs, cost)` over all partial one-to-one assignments: most pairs, then least
/// cost.
fn brute_force(cost: &[f64], rows: usize, cols: usize) -> (usize, f64) {
    fn recurse(
        cost: &[f64],
        rows: usize,
        cols: usize,
        row: usize,
        used: &mut [bool],
        acc: (usize, f64),
        best: &mut (usize, f64),
    ) {
        if row == rows {
            if acc.0 > best.0 || (acc.0 == best.0 && acc.1 < best.1) {
                *best = acc;
            }
            return;
        }
        recurse(cost, rows, cols, row + 1, used, acc, best);
        for col in 0..cols {
            let c = cost[row * cols + col];
            if !used[col] && c.is_finite() {
                used[col] = true;
                recurse(cost, rows, cols, row + 1, used, (acc.0 + 1, acc.1 + c), best);
                used[col] = false;
            }
        }
    }
    let mut best = (0, f64::INFINITY);
    recurse(cost, rows, cols, 0, &mut vec![false; cols], (0, 0.0), &mut best);
    if best.0 == 0 {
        best.1 = 0.0;
    }
    best
}

/// Asserts that the solver reaches the brute-force optimum.
fn check_optimal(cost: &[f64], rows: usize, cols: usize) {
    let assignment = min_cost_assignment(cost, rows, cols);
    assert_eq!(assignment.len(), rows);
    let (pairs, total) = score(cost, cols, &assignment);
    let (best_pairs, best_total) = brute_force(cost, rows, cols);
    assert_eq!(pairs, best_pairs, "pair count for {rows}×{cols} {cost:?}");
    assert!(
        (total - best_total).abs() <= 1e-9 * best_total.abs().max(1.0),
        "cost {total} vs optimum {best_total} for {rows}×{cols} {cost:?}"
    );
}

#[test]
fn hungarian_assignment_reaches_the_brute_force_optimum_on_random_small_matrices() {
    let mut rng = Rng::new(7);
    for case in 0..600 {
        let rows = 1 + (rng.next_u64() % 6) as usize;
        let cols = 1 + (rng.next_u64() % 6) as usize;
        let forbidden_share = [0.0, 0.3, 0.7][case % 3];
        let cost: Vec<f64> = (0..rows * cols)
            .map(|_| {
                if rng.uniform() < forbidden_share {
                    FORBIDDEN
                } else {
                    // Integers make ties, which the solver must also resolve optimally.
                    if case % 2 == 0 { (rng.next_u64() % 5) as f64 } else { rng.range(-50.0, 50.0) }
                }
            })
            .collect();
        check_optimal(&cost, rows, cols);
    }
}

#[test]
fn hungarian_assignment_solves_the_textbook_three_by_three_case() {
    // Optimum 5: row 0 → column 1 (1), row 1 → column 0 (2), row 2 → column 2 (2).
    let cost = [4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0];
    assert_eq!(min_cost_assignment(&cost, 3, 3), [Some(1), Some(0), Some(2)]);
}

#[test]
fn global_assignment_beats_taking_the_nearest_first() {
    // Nearest-first takes (0, 0) at 1 and is left with (1, 1) at 100; the optimum is 4.
    let cost = [1.0, 2.0, 2.0, 100.0];
    assert_eq!(min_cost_assignment(&cost, 2, 2), [Some(1), Some(0)]);
}

#[test]
fn assignment_prefers_more_allowed_pairs_over_a_lower_total() {
    let cost = [1.0, 5.0, 1.0, FORBIDDEN];
    assert_eq!(min_cost_assignment(&cost, 2, 2), [Some(1), Some(0)]);
}

#[test]
fn rows_with_only_forbidden_pairs_and_empty_matrices_get_no_column() {
    assert_eq!(min_cost_assignment(&[FORBIDDEN; 6], 2, 3), [None, None]);
    assert_eq!(min_cost_assignment(&[FORBIDDEN, 3.0, FORBIDDEN, FORBIDDEN], 2, 2), [Some(1), None]);
    assert_eq!(min_cost_assignment(&[], 0, 4), []);
    assert_eq!(min_cost_assignment(&[], 3, 0), [None, None, None]);
}

fn detection_at(centre_px: [f32; 2]) -> Detection {
    Detection { centre_px, area_px2: 50.0, axis_ratio: 1.0, fill_ratio: 1.0 }
}

#[test]
fn neutral_frame_association_recovers_every_marker_from_offset_predictions() {
    // A 6 × 5 grid of markers 20 px apart, predicted up to 6 px off in a random direction:
    // nearest-first would confuse neighbours, the global assignment must not.
    let mut rng = Rng::new(3);
    let truth: Vec<[f32; 2]> =
        (0..30).map(|k| [100.0 + 20.0 * (k % 6) as f32, 100.0 + 20.0 * (k / 6) as f32]).collect();
    let expected: Vec<ExpectedMarker> = truth
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let angle = rng.range(0.0, std::f64::consts::TAU);
            let offset = rng.range(0.0, 6.0);
            ExpectedMarker {
                id: 1000 + k as u32,
                position_px: [t[0] + (offset * angle.cos()) as f32, t[1] + (offset * angle.sin()) as f32],
            }
        })
        .collect();
    // Detections in scrambled order.
    let order: Vec<usize> = (0..30).map(|k| (k * 7) % 30).collect();
    let detections: Vec<Detection> = order.iter().map(|&k| detection_at(truth[k])).collect();

    let association = associate(&expected, &detections, 15.0);
    for (k, t) in truth.iter().enumerate() {
        assert_eq!(association.positions_px[k], Some(*t), "marker {k}");
        assert_eq!(order[association.detection_index[k].unwrap()], k);
    }
    assert!(association.missing_ids.is_empty(), "{:?}", association.missing_ids);
    assert!(association.unmatched_detections.is_empty(), "{:?}", association.unmatched_detections);
}

#[test]
fn expected_markers_without_a_detection_in_the_gate_are_reported_missing() {
    let expected = [
        ExpectedMarker { id: 4, position_px: [50.0, 50.0] },
        ExpectedMarker { id: 9, position_px: [100.0, 50.0] },
        ExpectedMarker { id: 2, position_px: [150.0, 50.0] },
    ];
    // Marker 9 is hidden; a blob 30 px below marker 2 is outside the 15 px gate.
    let detections = [detection_at([151.0, 49.0]), detection_at([50.5, 50.5]), detection_at([150.0, 80.0])];
    let association = associate(&expected, &detections, 15.0);
    assert_eq!(association.detection_index, [Some(1), None, Some(0)]);
    assert_eq!(association.positions_px, [Some([50.5, 50.5]), None, Some([151.0, 49.0])]);
    assert_eq!(association.missing_ids, [9]);
    assert_eq!(association.unmatched_detections, [2]);
}
