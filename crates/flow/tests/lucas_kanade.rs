//! Pyramidal Lucas–Kanade on images whose motion is known exactly: textures drawn from a
//! formula at moved coordinates.

use flow::{GreyImage, LucasKanade, Pyramid, TrackStatus};
use glam::{Mat2, Vec2};

const SIZE: [usize; 2] = [320, 240];

/// A smooth texture: a sum of plane waves of wavelengths 7–45 px in several directions.
fn texture(p: Vec2) -> f32 {
    let waves =
        [(7.0, 0.3, 0.1), (11.0, 1.9, 2.0), (17.0, 0.9, 4.1), (23.0, 2.6, 1.2), (31.0, 1.4, 5.0), (45.0, 0.1, 3.3)];
    128.0
        + waves
            .iter()
            .map(|&(wavelength, angle, phase): &(f32, f32, f32)| {
                let k = std::f32::consts::TAU / wavelength * Vec2::new(angle.cos(), angle.sin());
                18.0 * (k.dot(p) + phase).sin()
            })
            .sum::<f32>()
}

/// The image whose pixel at q shows the texture at `source(q)`.
fn image(source: impl Fn(Vec2) -> f32) -> GreyImage {
    let [w, h] = SIZE;
    let pixels = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| source(Vec2::new(x as f32, y as f32)));
    GreyImage::new(w, h, pixels.collect()).unwrap()
}

fn pyramid(image: GreyImage) -> Pyramid {
    Pyramid::new(image, 4)
}

/// A grid of points well inside the image.
fn grid() -> Vec<Vec2> {
    (0..6).flat_map(|j| (0..8).map(move |i| Vec2::new(40.0 + 34.0 * i as f32, 40.0 + 32.0 * j as f32))).collect()
}

/// The worst distance between each point's track and where `motion` takes it (px), with
/// every point tracked.
fn worst_error(tracker: &LucasKanade, motion: impl Fn(Vec2) -> Vec2, second: GreyImage) -> f32 {
    let (first, second) = (pyramid(image(texture)), pyramid(second));
    let points = grid();
    let tracks = tracker.track_checked(&first, &second, &points, None);
    tracks
        .iter()
        .zip(&points)
        .map(|(t, &p)| {
            assert_eq!(t.status, TrackStatus::Tracked, "the point at {p}");
            t.position_px.distance(motion(p))
        })
        .fold(0.0, f32::max)
}

/// The tracker with every pixel of its windows weighted alike.
fn uniform() -> LucasKanade {
    LucasKanade { window_sigma_share: 0.0, ..LucasKanade::default() }
}

#[test]
fn a_subpixel_shift_is_recovered_within_a_twelfth_of_a_pixel() {
    let shift = Vec2::new(3.3, -1.7);
    let second = || image(|q| texture(q - shift));
    let worst = worst_error(&LucasKanade::default(), |p| p + shift, second());
    assert!(worst < 0.08, "{worst} px");
    // The Gaussian weights trade some precision on a pure shift (fewer pixels count) for
    // following skin that deforms: a uniform window recovers it within a twentieth.
    let worst = worst_error(&uniform(), |p| p + shift, second());
    assert!(worst < 0.05, "{worst} px");
}

#[test]
fn a_large_motion_is_recovered_through_the_pyramid_and_not_without_it() {
    let shift = Vec2::new(14.0, 9.0);
    let second = || image(|q| texture(q - shift));
    let worst = worst_error(&LucasKanade::default(), |p| p + shift, second());
    assert!(worst < 0.1, "{worst} px");
    let flat = LucasKanade { levels: 1, ..LucasKanade::default() };
    let tracks = flat.track(&pyramid(image(texture)), &pyramid(second()), &grid(), None);
    let wrong = tracks.iter().zip(grid()).filter(|(t, p)| !t.is_tracked() || t.position_px.distance(*p + shift) > 1.0);
    assert!(wrong.count() > grid().len() / 2, "one level should not reach a 17 px motion");
}

#[test]
fn a_turn_and_a_zoom_are_followed_within_a_third_of_a_pixel() {
    // The second image shows the texture turned by 3° and zoomed by 4 % about its centre.
    let centre = Vec2::new(160.0, 120.0);
    let map = Mat2::from_angle(3f32.to_radians()) * 1.04;
    let inverse = map.inverse();
    let worst = worst_error(
        &LucasKanade::default(),
        |p| centre + map * (p - centre),
        image(|q| texture(centre + inverse * (q - centre))),
    );
    // The windows move as squares: at a window's corner the zoom and turn move the texture
    // half a pixel more than at its centre.
    assert!(worst < 0.3, "{worst} px");
}

#[test]
fn a_change_of_brightness_or_contrast_does_not_move_the_points() {
    let shift = Vec2::new(1.5, 2.5);
    for (tracker, bound) in [(LucasKanade::default(), 0.08), (uniform(), 0.05)] {
        let brighter = worst_error(&tracker, |p| p + shift, image(|q| 25.0 + texture(q - shift)));
        assert!(brighter < bound, "{brighter} px");
        // The light turned down to 60 %: the texture's contrast falls with it.
        let dimmer = worst_error(&tracker, |p| p + shift, image(|q| 0.6 * texture(q - shift) + 30.0));
        assert!(dimmer < bound, "{dimmer} px");
    }
}

#[test]
fn points_under_a_hand_that_covers_the_second_frame_are_flagged_not_trusted() {
    // A flat patch covers the left third of the second frame; elsewhere the texture moved.
    // Points near its edge may be flagged too: the coarsest level's window (8 × 15 px) sees it.
    let shift = Vec2::new(2.0, 1.0);
    let covered = |q: Vec2| q.x < 110.0;
    let second = image(|q| if covered(q) { 60.0 } else { texture(q - shift) });
    let points = grid();
    let tracks = LucasKanade::default().track_checked(&pyramid(image(texture)), &pyramid(second), &points, None);
    for (track, &p) in tracks.iter().zip(&points) {
        if p.x < 90.0 {
            assert!(!track.is_tracked(), "the covered point at {p} is flagged: {track:?}");
        } else if p.x > 110.0 + 8.0 * 8.0 {
            assert!(track.is_tracked() && track.position_px.distance(p + shift) < 0.1, "{p}: {track:?}");
        }
    }
}

#[test]
fn a_flat_window_and_a_point_outside_the_image_are_not_tracked() {
    let flat = Pyramid::new(GreyImage::new(64, 64, vec![100.0; 64 * 64]).unwrap(), 3);
    let tracks = LucasKanade::default().track(&flat, &flat, &[Vec2::new(32.0, 32.0), Vec2::new(-5.0, 10.0)], None);
    assert_eq!(tracks[0].status, TrackStatus::Flat);
    assert_eq!(tracks[1].status, TrackStatus::OutOfImage);
    assert_eq!(tracks[1].position_px, Vec2::new(-5.0, 10.0));
}

#[test]
fn a_buffer_of_the_wrong_length_is_refused_saying_what_it_needs() {
    let error = GreyImage::from_rgb(4, 3, &[0; 35]).unwrap_err().to_string();
    assert_eq!(error, "an image of 4×3 px needs 36 values, got 35");
}

/// The texture moved by `shift` (px), with sensor noise (uniform, ±`noise` grey levels) that
/// differs from frame to frame (`seed`).
fn shifted(shift: Vec2, noise: f32, seed: u32) -> GreyImage {
    let hash = |q: Vec2| {
        let mut h = (q.x as u32).wrapping_mul(73_856_093)
            ^ (q.y as u32).wrapping_mul(19_349_663)
            ^ seed.wrapping_mul(83_492_791);
        h ^= h >> 13;
        h = h.wrapping_mul(0x5bd1_e995);
        h ^= h >> 15;
        (h & 0xffff) as f32 / 65_535.0 * 2.0 - 1.0
    };
    image(|q| texture(q - shift) + noise * hash(q))
}

/// Over 60 noisy frames (±8 grey levels) the texture wanders 30 px in steps of a fraction of
/// a pixel to two pixels, and a flat patch covers its left third in frames 20–25: while it is
/// covered the points under it are flagged, and afterwards the anchored tracker finds them
/// again; its error does not grow with the frames (the mean after 59 frames is within
/// 0.03 px of the first frame's, and under 0.1 px).
#[test]
fn points_followed_through_a_sequence_against_the_neutral_frame_do_not_drift_and_come_back() {
    use flow::AnchoredTracker;
    let path = |k: usize| {
        let t = k as f32 / 59.0;
        Vec2::new(30.0 * t + 1.3 * (9.0 * t).sin(), 12.0 * (3.0 * t).sin())
    };
    let covered = |k: usize| (20..=25).contains(&k);
    let frame = |k: usize| {
        let noisy = shifted(path(k), 8.0, k as u32);
        if !covered(k) {
            return noisy;
        }
        let [w, h] = SIZE;
        let pixels = (0..w * h).map(|i| if i % w < 110 { 60.0 } else { noisy.pixels()[i] });
        GreyImage::new(w, h, pixels.collect()).unwrap()
    };
    let points = grid();
    let mut tracker = AnchoredTracker::new(LucasKanade::default(), frame(0), points.clone());
    let mean_error = |tracks: &[flow::Track], k: usize| {
        let truth = points.iter().map(|&p| p + path(k) - path(0));
        tracks.iter().zip(truth).map(|(t, p)| t.position_px.distance(p)).sum::<f32>() / points.len() as f32
    };
    let mut first = 0.0;
    for k in 1..60 {
        let tracks = tracker.track(frame(k));
        if covered(k) {
            let under: Vec<&flow::Track> = tracks
                .iter()
                .zip(&points)
                .filter(|(_, p)| p.x + path(k).x - path(0).x < 90.0)
                .map(|(t, _)| t)
                .collect();
            assert!(under.iter().all(|t| !t.is_tracked()), "frame {k}: a covered point is trusted");
            continue;
        }
        assert!(tracks.iter().all(|t| t.is_tracked()), "frame {k}: every point is tracked");
        let error = mean_error(&tracks, k);
        if k == 1 {
            first = error;
        }
        if k == 59 {
            println!("mean error: frame 1 {first:.3} px, frame 59 {error:.3} px");
            assert!(error < 0.1 && error < first + 0.03, "{error} after {first}");
        }
    }
}
