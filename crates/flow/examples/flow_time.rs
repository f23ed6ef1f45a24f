//! Times the flow on textured 640 × 480 frames, over the threads: building a frame's
//! pyramid, tracking 468 points, tracking them there and back (the checked track), and a
//! whole frame of a sequence through the anchored tracker (its pyramid, the chain from the
//! last frame and the checked track from the neutral frame), as a table.
//!
//! `cargo run --release -p flow --example flow_time`

use flow::{AnchoredTracker, GreyImage, LucasKanade, Pyramid};
use glam::Vec2;
use std::time::Instant;

const REPEATS: usize = 50;
const SIZE: [usize; 2] = [640, 480];

/// A smooth texture: plane waves of wavelengths 7–45 px.
fn texture(p: Vec2) -> f32 {
    let waves = [(7.0f32, 0.3f32, 0.1f32), (11.0, 1.9, 2.0), (17.0, 0.9, 4.1), (23.0, 2.6, 1.2), (31.0, 1.4, 5.0)];
    128.0
        + waves
            .iter()
            .map(|&(wavelength, angle, phase)| {
                18.0 * ((std::f32::consts::TAU / wavelength) * Vec2::new(angle.cos(), angle.sin()).dot(p) + phase).sin()
            })
            .sum::<f32>()
}

fn frame(shift: Vec2) -> GreyImage {
    let [w, h] = SIZE;
    let pixels = (0..h).flat_map(|y| (0..w).map(move |x| texture(Vec2::new(x as f32, y as f32) - shift)));
    GreyImage::new(w, h, pixels.collect()).expect("a whole frame")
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
    let shift = Vec2::new(2.3, -1.4);
    let (first, second) = (frame(Vec2::ZERO), frame(shift));
    let tracker = LucasKanade::default();
    let (a, b) = (Pyramid::new(first.clone(), tracker.levels), Pyramid::new(second.clone(), tracker.levels));
    // 468 points over the middle of the frame, where a face would be.
    let points: Vec<Vec2> =
        (0..468).map(|k| Vec2::new(170.0 + (k % 26) as f32 * 12.0, 80.0 + (k / 26) as f32 * 18.0)).collect();
    let pyramid = time_ms(|| {
        std::hint::black_box(Pyramid::new(second.clone(), tracker.levels));
    });
    let forward = time_ms(|| {
        std::hint::black_box(tracker.track(&a, &b, &points, None));
    });
    let checked = time_ms(|| {
        std::hint::black_box(tracker.track_checked(&a, &b, &points, None));
    });
    // A sequence drifting away from the neutral frame, a frame a call, back and forth.
    let sequence: Vec<GreyImage> = (0..8).map(|k| frame(shift * (k % 4) as f32 * 0.5)).collect();
    let mut anchored = AnchoredTracker::new(tracker, first.clone(), points.clone());
    let mut next = 0;
    let sequence_frame = time_ms(|| {
        std::hint::black_box(anchored.track(sequence[next % sequence.len()].clone()));
        next += 1;
    });
    let tracks = tracker.track_checked(&a, &b, &points, None);
    let error = tracks.iter().zip(&points).map(|(t, p)| t.position_px.distance(*p + shift)).sum::<f32>() / 468.0;
    println!("| 640 × 480, {} threads | median ms | fastest ms |", rayon::current_num_threads());
    println!("|---|---|---|");
    println!("| pyramid of a frame ({} levels) | {:.2} | {:.2} |", tracker.levels, pyramid.0, pyramid.1);
    println!("| 468 points tracked | {:.2} | {:.2} |", forward.0, forward.1);
    println!("| 468 points tracked there and back | {:.2} | {:.2} |", checked.0, checked.1);
    println!("| a frame of a sequence, anchored tracker | {:.2} | {:.2} |", sequence_frame.0, sequence_frame.1);
    let per_frame = pyramid.0 + checked.0;
    println!();
    println!(
        "a frame (its pyramid and the checked track): {per_frame:.2} ms, {:.0} frames/s; through the anchored tracker {:.0} frames/s; mean end-point error {error:.3} px",
        1e3 / per_frame,
        1e3 / sequence_frame.0
    );
}
