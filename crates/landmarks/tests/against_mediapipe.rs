//! The landmarks against MediaPipe's own on real frames (`tests/fixtures/single_face`: four
//! frames of a real video with MediaPipe's static- and video-mode landmarks on the same pixels).

use landmarks::{Networks, RgbFrame, Tracker, TrackerParams};
use std::path::Path;

const DETECTOR: &[u8] = include_bytes!("../../../assets/mediapipe/face_detection_short_range.tflite");
const LANDMARKER: &[u8] = include_bytes!("../../../assets/mediapipe/face_landmark.tflite");

fn fixture() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/single_face")
}

fn frames() -> Vec<image::RgbImage> {
    (0..4).map(|k| image::open(fixture().join(format!("frame_{k:04}.png"))).unwrap().to_rgb8()).collect()
}

/// A tracks CSV's points by frame, in landmark order.
fn tracks(name: &str) -> Vec<Vec<[f32; 2]>> {
    let text = std::fs::read_to_string(fixture().join(name)).unwrap();
    let mut frames: Vec<Vec<[f32; 2]>> = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f32> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (frame, index) = (v[0] as usize, v[1] as usize);
        if frames.len() <= frame {
            frames.resize(frame + 1, Vec::new());
        }
        assert_eq!(frames[frame].len(), index, "{name}: landmarks in order");
        frames[frame].push([v[2], v[3]]);
    }
    frames
}

fn mean_distance(ours: &[[f32; 3]], theirs: &[[f32; 2]]) -> f32 {
    assert_eq!(ours.len(), theirs.len());
    ours.iter().zip(theirs).map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()).sum::<f32>()
        / ours.len() as f32
}

fn run(params: TrackerParams) -> Vec<Vec<[f32; 3]>> {
    let networks = std::sync::Arc::new(Networks::from_tflite(DETECTOR, LANDMARKER).unwrap());
    let mut tracker = Tracker::new(networks, params);
    frames()
        .iter()
        .enumerate()
        .map(|(k, image)| {
            let frame =
                RgbFrame { width: image.width() as usize, height: image.height() as usize, rgb: image.as_raw() };
            let result = tracker.track(frame, k as f32 / 30.0).unwrap();
            assert_eq!(result.detected, k == 0 || params.detect_every_frame, "frame {k}");
            result.face.unwrap_or_else(|| panic!("frame {k}: no face")).points_px
        })
        .collect()
}

#[test]
fn detecting_on_every_frame_gives_mediapipes_static_mode_landmarks_within_a_pixel() {
    let theirs = tracks("static.csv");
    let ours = run(TrackerParams { detect_every_frame: true, filter: None, ..TrackerParams::default() });
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let d = mean_distance(a, b);
        println!("frame {k}: {d:.3} px from MediaPipe's static mode");
        assert!(d < 1.0, "frame {k}: {d} px");
    }
}

#[test]
fn tracking_gives_mediapipes_video_mode_landmarks_within_two_pixels() {
    let theirs = tracks("tracked.csv");
    let ours = run(TrackerParams { filter: None, ..TrackerParams::default() });
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let d = mean_distance(a, b);
        println!("frame {k}: {d:.3} px from MediaPipe's video mode");
        assert!(d < 2.0, "frame {k}: {d} px");
    }
}
