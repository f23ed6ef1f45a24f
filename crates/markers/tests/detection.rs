//! Detection: which blobs are markers, and how accurately their centres are measured.
//!
//! Reference positions are the exact centres the painter used; the painter's anti-aliasing
//! (16 × 16 supersampling) puts the painted centre within about 0.002 px of them.

mod common;

use common::{Canvas, Frame, GREEN, RED, Rng, SKIN, scattered_points};
use markers::{Detection, Detector, DetectorParams, MarkerColour, MarkerError, RgbView};

/// How a frame's detections compare with the painted markers.
#[derive(Debug)]
struct Accuracy {
    /// Painted markers with a detection within 2 px.
    found: usize,
    /// Detections within 2 px of no painted marker.
    spurious: usize,
    /// Root-mean-square centre error over the found markers, px.
    rms_px: f64,
    /// Largest centre error over the found markers, px.
    max_px: f64,
}

fn detect(frame: &Frame, params: DetectorParams) -> Vec<Detection> {
    Detector::new(params).expect("valid parameters").detect(frame.view())
}

fn measure(frame: &Frame, truth: &[[f64; 2]], params: DetectorParams) -> Accuracy {
    let detections = detect(frame, params);
    let distance =
        |d: &Detection, t: &[f64; 2]| (f64::from(d.centre_px[0]) - t[0]).hypot(f64::from(d.centre_px[1]) - t[1]);
    let errors: Vec<f64> = truth
        .iter()
        .filter_map(|t| detections.iter().map(|d| distance(d, t)).min_by(f64::total_cmp).filter(|&e| e <= 2.0))
        .collect();
    let spurious = detections.iter().filter(|d| truth.iter().all(|t| distance(d, t) > 2.0)).count();
    let found = errors.len();
    let rms_px = (errors.iter().map(|e| e * e).sum::<f64>() / found.max(1) as f64).sqrt();
    let max_px = errors.iter().copied().fold(0.0, f64::max);
    Accuracy { found, spurious, rms_px, max_px }
}

/// A 640 × 480 skin frame with `count` green discs of radius 3–5 px at random sub-pixel
/// centres, at least 20 px apart and 20 px from the border.
fn marker_scene(seed: u64, count: usize, colour: [f32; 3]) -> (Canvas, Vec<[f64; 2]>) {
    let mut rng = Rng::new(seed);
    let mut canvas = Canvas::skin_vga();
    let centres = scattered_points(&mut rng, count, [640.0, 480.0], 20.0, 20.0);
    for &c in &centres {
        canvas.disc(c, rng.range(3.0, 5.0), colour);
    }
    (canvas, centres)
}

/// Asserts that every marker is found, nothing else is, the RMS error is at most
/// `rms_limit_px` and no single marker is off by more than three times that.
fn check(name: &str, canvas: &Canvas, truth: &[[f64; 2]], rms_limit_px: f64) {
    let accuracy = measure(&Frame::from(canvas), truth, DetectorParams::default());
    eprintln!("{name}: {accuracy:?}");
    assert_eq!(accuracy.found, truth.len(), "{name}: {accuracy:?}");
    assert_eq!(accuracy.spurious, 0, "{name}: {accuracy:?}");
    assert!(accuracy.rms_px <= rms_limit_px, "{name}: {accuracy:?}");
    assert!(accuracy.max_px <= 3.0 * rms_limit_px, "{name}: {accuracy:?}");
}

/// The requirement is 0.1 px RMS. A centre weighted by coverage reaches about 0.005 px here,
/// while the plain mean of the pixels passing the colour test gives about 0.1 px, so the test
/// holds the tighter 0.02 px to keep the sub-pixel weighting honest.
#[test]
fn sharp_anti_aliased_markers_are_located_within_a_fiftieth_of_a_pixel_rms() {
    for seed in [1, 2, 3] {
        let (canvas, truth) = marker_scene(seed, 40, GREEN);
        check(&format!("sharp, seed {seed}"), &canvas, &truth, 0.02);
    }
}

/// The requirement is 0.3 px RMS; the detector reaches about 0.05 px and the plain pixel mean
/// about 0.12 px, so the test holds 0.1 px.
#[test]
fn noisy_blurred_markers_are_located_within_a_tenth_of_a_pixel_rms() {
    let noise_sigma = 4.0 / 255.0;
    for (seed, blur) in [(10, "gaussian 1.0"), (11, "gaussian 1.5"), (12, "box 3 px")] {
        let (mut canvas, truth) = marker_scene(seed, 40, GREEN);
        match blur {
            "gaussian 1.0" => canvas.gaussian_blur(1.0),
            "gaussian 1.5" => canvas.gaussian_blur(1.5),
            _ => canvas.box_blur(1),
        }
        canvas.add_noise(noise_sigma, &mut Rng::new(seed + 100));
        check(&format!("noise 4/255, {blur} blur"), &canvas, &truth, 0.1);
    }
}

/// Blur σ 1 px and noise 4/255 as above; a marker straddling the shadow edge is pulled a
/// little towards its lit half, hence 0.15 px.
#[test]
fn markers_are_found_when_half_the_frame_is_at_half_brightness() {
    let (mut canvas, truth) = marker_scene(20, 40, GREEN);
    canvas.gaussian_blur(1.0);
    canvas.illuminate(|x, _| if x < 320.0 { 0.5 } else { 1.0 });
    canvas.add_noise(4.0 / 255.0, &mut Rng::new(21));
    check("left half at 50 %", &canvas, &truth, 0.15);
}

/// Blur σ 1 px and noise 4/255; the darkest corner gets 30 % of the light.
#[test]
fn markers_are_found_under_a_brightness_gradient_from_full_to_thirty_percent() {
    let (mut canvas, truth) = marker_scene(30, 40, GREEN);
    canvas.gaussian_blur(1.0);
    canvas.illuminate(|x, y| (1.0 - 0.7 * (x / 640.0 + y / 480.0) / 2.0) as f32);
    canvas.add_noise(4.0 / 255.0, &mut Rng::new(31));
    check("diagonal gradient 100 % to 30 %", &canvas, &truth, 0.15);
}

#[test]
fn plain_noisy_skin_has_no_markers() {
    let mut canvas = Canvas::skin_vga();
    canvas.add_noise(8.0 / 255.0, &mut Rng::new(40));
    assert_eq!(detect(&Frame::from(&canvas), DetectorParams::default()), []);
}

#[test]
fn red_markers_are_not_detected_as_green_but_are_as_red() {
    let (canvas, truth) = marker_scene(50, 40, RED);
    let frame = Frame::from(&canvas);
    assert_eq!(detect(&frame, DetectorParams::default()), []);
    let red = DetectorParams { colour: MarkerColour::RED, ..DetectorParams::default() };
    let accuracy = measure(&frame, &truth, red);
    assert_eq!((accuracy.found, accuracy.spurious), (40, 0), "{accuracy:?}");
}

/// Paints `rejects` and round `keeps` discs in one frame and checks that exactly the discs
/// are detected.
fn check_only_discs_detected(name: &str, rejects: impl Fn(&mut Canvas), keeps: &[([f64; 2], f64)]) {
    let mut canvas = Canvas::skin_vga();
    rejects(&mut canvas);
    for &(centre, radius_px) in keeps {
        canvas.disc(centre, radius_px, GREEN);
    }
    let truth: Vec<[f64; 2]> = keeps.iter().map(|k| k.0).collect();
    let accuracy = measure(&Frame::from(&canvas), &truth, DetectorParams::default());
    assert_eq!(accuracy.found, keeps.len(), "{name}: {accuracy:?}");
    assert_eq!(accuracy.spurious, 0, "{name}: {accuracy:?}");
}

#[test]
fn elongated_blobs_of_the_marker_colour_are_rejected() {
    check_only_discs_detected(
        "ellipses with axis ratio 0.3",
        |canvas| {
            for (k, angle_deg) in [0.0f64, 30.0, 45.0, 90.0, 135.0].iter().enumerate() {
                let centre = [80.0 + 100.0 * k as f64, 100.0];
                canvas.ellipse(centre, [8.0, 2.4], angle_deg.to_radians(), GREEN);
            }
        },
        &[([80.3, 300.6], 4.0), ([280.7, 300.2], 3.0), ([480.5, 300.5], 5.0)],
    );
}

#[test]
fn rings_and_crosses_of_the_marker_colour_are_rejected() {
    check_only_discs_detected(
        "rings and crosses",
        |canvas| {
            canvas.ring([100.0, 100.0], 3.5, 7.0, GREEN);
            canvas.ring([200.0, 100.0], 4.0, 6.0, GREEN);
            for centre in [[300.0, 100.0], [400.0, 100.0]] {
                let [cx, cy] = centre;
                canvas.paint([cx - 8.0, cy - 1.5, cx + 8.0, cy + 1.5], GREEN, |_, _| true);
                canvas.paint([cx - 1.5, cy - 8.0, cx + 1.5, cy + 8.0], GREEN, |_, _| true);
            }
        },
        &[([100.4, 300.3], 4.0), ([300.6, 300.1], 5.0)],
    );
}

#[test]
fn blobs_below_the_minimum_or_above_the_maximum_area_are_rejected() {
    check_only_discs_detected(
        "discs of radius 1.2 px (4.5 px²) and 16 px (804 px²)",
        |canvas| {
            canvas.disc([100.5, 100.5], 1.2, GREEN);
            canvas.disc([200.2, 100.7], 1.2, GREEN);
            canvas.disc([400.0, 100.0], 16.0, GREEN);
        },
        &[([100.4, 300.3], 2.5), ([300.6, 300.1], 11.0)],
    );
}

#[test]
fn markers_cut_by_the_frame_border_are_not_reported() {
    check_only_discs_detected(
        "discs crossing the border",
        |canvas| {
            canvas.disc([1.5, 200.0], 4.0, GREEN);
            canvas.disc([300.0, 478.0], 4.0, GREEN);
        },
        &[([320.5, 240.5], 4.0)],
    );
}

#[test]
fn centres_use_the_half_integer_pixel_centre_convention() {
    // A disc centred on the corner shared by pixels (99, 99) and (100, 100) is at (100, 100).
    let mut canvas = Canvas::filled(200, 200, SKIN);
    canvas.disc([100.0, 100.0], 4.0, GREEN);
    let detections = detect(&Frame::from(&canvas), DetectorParams::default());
    assert_eq!(detections.len(), 1);
    let [x, y] = detections[0].centre_px;
    assert!((x - 100.0).abs() < 0.01 && (y - 100.0).abs() < 0.01, "{x}, {y}");
}

#[test]
fn a_frame_whose_byte_count_is_not_three_per_pixel_is_an_error() {
    let data = vec![0u8; 10 * 10 * 3 - 1];
    assert_eq!(
        RgbView::new(10, 10, &data).unwrap_err(),
        MarkerError::FrameSize { width: 10, height: 10, len: 299, expected: 300 }
    );
}

#[test]
fn out_of_range_detector_parameters_are_errors() {
    let wide_hue = DetectorParams {
        colour: MarkerColour { hue_tolerance_deg: 95.0, ..MarkerColour::GREEN },
        ..DetectorParams::default()
    };
    let inverted_area = DetectorParams { min_area_px2: 100.0, max_area_px2: 50.0, ..DetectorParams::default() };
    for params in [wide_hue, inverted_area] {
        assert!(matches!(Detector::new(params), Err(MarkerError::InvalidParameter { .. })));
    }
}
