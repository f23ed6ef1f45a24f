//! Marker frames as cameras and users make them: upright whatever their EXIF orientation,
//! markers found at any resolution, and found again when the face comes back after frames
//! without it.

use image::RgbImage;
use muscle_face::frames::{MarkerTracking, WorkingFrame, read_frame};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn sample_frame(k: usize) -> RgbImage {
    let path = muscle_face::assets::checkout_dir().join(format!("samples/markers-smile/frames/frame_{k:04}.png"));
    read_frame(&path, k).unwrap()
}

fn tracking() -> MarkerTracking {
    let model = muscle_face::default_model().unwrap();
    MarkerTracking::new(&model, &muscle_face::estimate::EstimateParams::default())
}

/// The markers of `image` at its working size, in the image's own pixels.
fn track(tracking: &mut MarkerTracking, image: RgbImage) -> BTreeMap<u32, [f32; 2]> {
    let working = WorkingFrame::new(image);
    let view =
        markers::RgbView::new(working.image.width() as usize, working.image.height() as usize, working.image.as_raw())
            .unwrap();
    tracking.track(view).unwrap().into_iter().map(|(v, p)| (v, p.map(|c| c / working.scale))).collect()
}

fn shifted(image: &RgbImage, dx: i64, dy: i64) -> RgbImage {
    let mut out = RgbImage::from_pixel(image.width(), image.height(), *image.get_pixel(0, 0));
    image::imageops::replace(&mut out, image, dx, dy);
    out
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("muscle-face-marker-frames-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn markers_are_found_again_when_the_face_comes_back_elsewhere_after_frames_without_it() {
    let (mut continuous, mut interrupted) = (tracking(), tracking());
    let (dx, dy) = (30, 20);
    let blank = RgbImage::from_pixel(640, 480, image::Rgb([190, 150, 130]));
    for k in 0..30 {
        // The same markers on the frames as they were shot, shifted where the face came back.
        let shift = if k >= 20 { [dx as f32, dy as f32] } else { [0.0; 2] };
        let truth: BTreeMap<u32, [f32; 2]> = track(&mut continuous, sample_frame(k))
            .into_iter()
            .map(|(v, p)| (v, [p[0] + shift[0], p[1] + shift[1]]))
            .collect();
        let seen = match k {
            10..20 => track(&mut interrupted, blank.clone()),
            20.. => track(&mut interrupted, shifted(&sample_frame(k), dx, dy)),
            _ => track(&mut interrupted, sample_frame(k)),
        };
        if (10..20).contains(&k) {
            assert!(seen.is_empty(), "frame {k} has no markers");
            continue;
        }
        assert!(seen.len() >= 40, "frame {k}: {} of 42 markers found", seen.len());
        for (v, p) in &seen {
            let q = truth.get(v).unwrap_or_else(|| panic!("frame {k}: vertex {v} found only after the gap"));
            assert!((p[0] - q[0]).hypot(p[1] - q[1]) < 0.01, "frame {k}, vertex {v}: {p:?} against {q:?}");
        }
    }
    assert_eq!(interrupted.reacquisitions, 1);
    assert_eq!(continuous.reacquisitions, 0, "a sequence tracked throughout is never matched again");
}

#[test]
fn markers_are_found_on_frames_four_times_larger() {
    let frame = sample_frame(0);
    let at_one = track(&mut tracking(), frame.clone());
    let large = image::imageops::resize(&frame, 4 * 640, 4 * 480, image::imageops::FilterType::Triangle);
    let at_four = track(&mut tracking(), large);
    assert!(at_four.len() >= 40 && at_four.len() >= at_one.len() - 1, "{} of 42 markers found", at_four.len());
    for (v, p) in &at_four {
        let Some(q) = at_one.get(v) else { continue };
        // Within half a pixel of the original frame's, after resampling up and down again.
        let expected = q.map(|c| 4.0 * c);
        assert!((p[0] - expected[0]).hypot(p[1] - expected[1]) < 2.0, "vertex {v}: {p:?} against {expected:?}");
    }
}

#[test]
fn a_photo_is_read_upright_by_its_exif_orientation() {
    use image::ImageEncoder;
    let dir = scratch("exif");
    let upright = sample_frame(0);
    // Stored turned a quarter to the left, tagged "rotate 90° clockwise to view" (6).
    let stored = image::imageops::rotate270(&upright);
    let exif =
        [b"MM\0*".as_slice(), &[0, 0, 0, 8, 0, 1, 0x01, 0x12, 0, 3, 0, 0, 0, 1, 0, 6, 0, 0, 0, 0, 0, 0]].concat();
    let mut bytes = Vec::new();
    let mut encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95);
    encoder.set_exif_metadata(exif).unwrap();
    encoder.write_image(stored.as_raw(), stored.width(), stored.height(), image::ExtendedColorType::Rgb8).unwrap();
    let path = dir.join("photo.jpg");
    std::fs::write(&path, bytes).unwrap();
    let read = read_frame(&path, 0).unwrap();
    assert_eq!((read.width(), read.height()), (640, 480));
    let found = track(&mut tracking(), read);
    assert!(found.len() >= 40, "{} of 42 markers found", found.len());
}
