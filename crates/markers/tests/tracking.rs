//! Tracking: identities survive motion, occlusion and spurious blobs.
//!
//! Every scene is painted frame by frame (640 × 480, green discs of radius 4 px on skin,
//! Gaussian noise σ = 4/255); the truth is the painted centres.

mod common;

use std::f64::consts::TAU;

use common::{Canvas, Frame, GREEN, Rng, scattered_points};
use markers::{ExpectedMarker, MarkerError, TrackedFrame, Tracker, TrackerParams};

const RADIUS_PX: f64 = 4.0;

/// Paints one frame: the visible markers and any extra (spurious) blobs.
fn paint(markers: &[Option<[f64; 2]>], extra: &[[f64; 2]], seed: u64) -> Frame {
    let mut canvas = Canvas::skin_vga();
    for &centre in markers.iter().flatten().chain(extra) {
        canvas.disc(centre, RADIUS_PX, GREEN);
    }
    canvas.add_noise(4.0 / 255.0, &mut Rng::new(seed));
    Frame::from(&canvas)
}

/// Expected markers for a tracker: the first frame's truth, off by up to `error_px` as a model
/// prediction would be.
fn expected_from(truth: &[[f64; 2]], error_px: f64, rng: &mut Rng) -> Vec<ExpectedMarker> {
    truth
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let angle = rng.range(0.0, TAU);
            let offset = rng.range(0.0, error_px);
            ExpectedMarker {
                id: 100 + 3 * k as u32,
                position_px: [(t[0] + offset * angle.cos()) as f32, (t[1] + offset * angle.sin()) as f32],
            }
        })
        .collect()
}

/// Distance of a reported position from the truth, px.
fn error_px(reported: [f32; 2], truth: [f64; 2]) -> f64 {
    (f64::from(reported[0]) - truth[0]).hypot(f64::from(reported[1]) - truth[1])
}

/// Asserts that marker `k` was reported within 0.5 px of its own truth: markers are at least
/// 20 px apart, so a swapped identity would be far off.
fn assert_on_target(output: &TrackedFrame, k: usize, truth: [f64; 2], frame: usize) {
    let reported =
        output.positions_px[k].unwrap_or_else(|| panic!("frame {frame}: marker {k} missing, truth {truth:?}"));
    let e = error_px(reported, truth);
    assert!(e < 0.5, "frame {frame}: marker {k} at {reported:?}, truth {truth:?} ({e:.2} px)");
}

#[test]
fn forty_markers_moving_smoothly_for_sixty_frames_keep_their_identities() {
    let mut rng = Rng::new(1);
    let bases = scattered_points(&mut rng, 40, [640.0, 480.0], 70.0, 45.0);
    // Per marker a local oscillation of up to 10 px (skin deforming) on top of a shared head
    // motion of 40 × 15 px; peak speed about 6 px per frame.
    let local: Vec<[f64; 4]> = (0..40)
        .map(|_| [rng.range(3.0, 10.0), rng.range(0.0, TAU), rng.range(0.05, 0.2), rng.range(0.0, TAU)])
        .collect();
    let truth_at = |t: f64| -> Vec<[f64; 2]> {
        let head = [40.0 * (TAU * t / 60.0).sin(), 15.0 * (2.0 * TAU * t / 60.0).sin()];
        bases
            .iter()
            .zip(&local)
            .map(|(b, &[amp, phase, freq, phase_y])| {
                [b[0] + head[0] + amp * (freq * t + phase).sin(), b[1] + head[1] + amp * (freq * t + phase_y).cos()]
            })
            .collect()
    };

    let expected = expected_from(&truth_at(0.0), 5.0, &mut rng);
    let mut tracker = Tracker::new(TrackerParams::default(), &expected).unwrap();
    let mut worst_px = 0.0f64;
    for frame in 0..60 {
        let truth = truth_at(frame as f64);
        let visible: Vec<_> = truth.iter().copied().map(Some).collect();
        let output = tracker.track(paint(&visible, &[], frame as u64).view());
        assert_eq!((output.detections, output.unmatched_blobs), (40, 0), "frame {frame}");
        for (k, &t) in truth.iter().enumerate() {
            assert_on_target(&output, k, t, frame);
            worst_px = worst_px.max(error_px(output.positions_px[k].unwrap(), t));
        }
    }
    eprintln!("smooth motion: worst error over 60 frames × 40 markers {worst_px:.3} px");
}

#[test]
fn a_marker_occluded_for_ten_frames_is_missing_then_recovered_while_another_stops_on_its_place() {
    // Marker 0 drifts right at 0.3 px per frame and is hidden in frames 20–29; it was last seen
    // at (305.7, 240). Marker 1 comes down at 4 px per frame, stops exactly there in frames
    // 23–26, then leaves to the right at 4 px per frame. Its stop makes its constant-velocity
    // prediction overshoot by 4 px, while its blob sits on marker 0's last position: only the
    // priority of tracked markers over lost ones keeps the identities. Markers 2–5 stand still
    // around them.
    let last_seen = [300.0 + 0.3 * 19.0, 240.0];
    let passer = |t: f64| -> [f64; 2] {
        if t <= 23.0 {
            [last_seen[0], last_seen[1] - 4.0 * (23.0 - t)]
        } else if t <= 26.0 {
            last_seen
        } else {
            [last_seen[0] + 4.0 * (t - 26.0), last_seen[1]]
        }
    };
    let truth_at = |t: f64| -> Vec<[f64; 2]> {
        vec![[300.0 + 0.3 * t, 240.0], passer(t), [250.0, 200.0], [370.0, 200.0], [250.0, 290.0], [370.0, 290.0]]
    };
    let hidden = 20..30;
    let expected = expected_from(&truth_at(0.0), 3.0, &mut Rng::new(2));
    let mut tracker = Tracker::new(TrackerParams::default(), &expected).unwrap();
    for frame in 0..50 {
        let truth = truth_at(frame as f64);
        let mut visible: Vec<_> = truth.iter().copied().map(Some).collect();
        if hidden.contains(&frame) {
            visible[0] = None;
        }
        let output = tracker.track(paint(&visible, &[], 100 + frame as u64).view());
        assert_eq!(output.unmatched_blobs, 0, "frame {frame}");
        if hidden.contains(&frame) {
            assert_eq!(output.positions_px[0], None, "frame {frame}: hidden marker reported");
        } else {
            assert_on_target(&output, 0, truth[0], frame);
        }
        for (k, &t) in truth.iter().enumerate().skip(1) {
            assert_on_target(&output, k, t, frame);
        }
    }
}

#[test]
fn spurious_blobs_do_not_steal_identities() {
    // Ten markers on a moving face. In frames 10–19 a stray blob rides 12 px below marker 0,
    // marker 1 is hidden, and a second stray blob appears 40 px from marker 1's position.
    let bases = scattered_points(&mut Rng::new(4), 10, [640.0, 480.0], 80.0, 60.0);
    let truth_at = |t: f64| -> Vec<[f64; 2]> {
        let head = [20.0 * (TAU * t / 40.0).sin(), 10.0 * (TAU * t / 40.0).cos()];
        bases.iter().map(|b| [b[0] + head[0], b[1] + head[1]]).collect()
    };
    let expected = expected_from(&truth_at(0.0), 3.0, &mut Rng::new(5));
    let mut tracker = Tracker::new(TrackerParams::default(), &expected).unwrap();
    for frame in 0..30 {
        let truth = truth_at(frame as f64);
        let mut visible: Vec<_> = truth.iter().copied().map(Some).collect();
        let strays = (10..20).contains(&frame);
        let extra = if strays {
            visible[1] = None;
            vec![[truth[0][0], truth[0][1] + 12.0], [truth[1][0] + 40.0, truth[1][1]]]
        } else {
            Vec::new()
        };
        let output = tracker.track(paint(&visible, &extra, 200 + frame as u64).view());
        let (detections, unmatched) = if strays { (11, 2) } else { (10, 0) };
        assert_eq!((output.detections, output.unmatched_blobs), (detections, unmatched), "frame {frame}");
        for (k, &t) in truth.iter().enumerate() {
            if strays && k == 1 {
                assert_eq!(output.positions_px[1], None, "frame {frame}: hidden marker took a stray");
            } else {
                assert_on_target(&output, k, t, frame);
            }
        }
    }
}

#[test]
fn a_marker_hidden_on_the_neutral_frame_is_acquired_when_it_appears_near_its_expected_place() {
    let truth = [[200.0, 200.0], [260.0, 200.0], [230.0, 260.0]];
    let expected = expected_from(&truth, 6.0, &mut Rng::new(6));
    let mut tracker = Tracker::new(TrackerParams::default(), &expected).unwrap();
    for frame in 0..8 {
        let mut visible: Vec<_> = truth.iter().copied().map(Some).collect();
        if frame < 4 {
            visible[2] = None;
        }
        let output = tracker.track(paint(&visible, &[], 300 + frame as u64).view());
        if frame < 4 {
            assert_eq!(output.positions_px[2], None, "frame {frame}");
        } else {
            assert_on_target(&output, 2, truth[2], frame);
        }
        assert_on_target(&output, 0, truth[0], frame);
        assert_on_target(&output, 1, truth[1], frame);
    }
}

#[test]
fn positions_follow_the_order_of_the_expected_markers_and_ids_must_be_unique() {
    let expected =
        [ExpectedMarker { id: 7, position_px: [300.0, 100.0] }, ExpectedMarker { id: 3, position_px: [100.0, 100.0] }];
    let mut tracker = Tracker::new(TrackerParams::default(), &expected).unwrap();
    assert_eq!(tracker.ids(), [7, 3]);
    let output = tracker.track(paint(&[Some([100.5, 100.5]), Some([300.5, 100.5])], &[], 9).view());
    assert!(error_px(output.positions_px[0].unwrap(), [300.5, 100.5]) < 0.2);
    assert!(error_px(output.positions_px[1].unwrap(), [100.5, 100.5]) < 0.2);

    let twice = [expected[0], ExpectedMarker { id: 7, position_px: [0.0, 0.0] }];
    assert_eq!(Tracker::new(TrackerParams::default(), &twice).unwrap_err(), MarkerError::DuplicateId(7));
}
