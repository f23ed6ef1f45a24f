//! Times marker detection and tracking on synthetic 640 × 480 frames (one core).
//!
//! `cargo run --release -p markers --example detection_time`

// The tests' frame painter, shared rather than copied.
#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{Canvas, Frame, GREEN, Rng, scattered_points};
use markers::{Detector, DetectorParams, ExpectedMarker, RgbView, Tracker, TrackerParams};

const REPEATS: usize = 300;

fn scene(markers: usize, seed: u64) -> (Frame, Vec<[f64; 2]>) {
    let mut rng = Rng::new(seed);
    let mut canvas = Canvas::skin_vga();
    let centres = scattered_points(&mut rng, markers, [640.0, 480.0], 20.0, 20.0);
    for &c in &centres {
        canvas.disc(c, rng.range(3.0, 5.0), GREEN);
    }
    canvas.gaussian_blur(1.0);
    canvas.add_noise(4.0 / 255.0, &mut rng);
    (Frame::from(&canvas), centres)
}

/// Milliseconds per call of `run`: (median, minimum).
fn time_ms(mut run: impl FnMut()) -> (f64, f64) {
    let mut samples: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let start = Instant::now();
            run();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    (samples[REPEATS / 2], samples[0])
}

fn main() {
    println!("640 × 480 RGB, Gaussian blur σ 1 px, noise σ 4/255, {REPEATS} runs each");
    println!("{:<40} {:>10} {:>10}", "case", "median ms", "min ms");
    for markers in [0, 40, 200] {
        let (frame, centres) = scene(markers, 1);
        let view: RgbView<'_> = frame.view();
        let mut detector = Detector::new(DetectorParams::default()).expect("default parameters");
        let found = detector.detect(view).len();
        assert_eq!(found, markers, "every painted marker is detected");
        let (median, min) = time_ms(|| {
            std::hint::black_box(detector.detect(view));
        });
        println!("{:<40} {median:>10.3} {min:>10.3}", format!("detect, {markers} markers"));

        let expected: Vec<ExpectedMarker> = centres
            .iter()
            .enumerate()
            .map(|(k, c)| ExpectedMarker { id: k as u32, position_px: [c[0] as f32, c[1] as f32] })
            .collect();
        let mut tracker = Tracker::new(TrackerParams::default(), &expected).expect("valid");
        let (median, min) = time_ms(|| {
            std::hint::black_box(tracker.track(view));
        });
        println!("{:<40} {median:>10.3} {min:>10.3}", format!("track (detect + assign), {markers} markers"));
    }
}
