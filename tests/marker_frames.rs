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

/// The default face's feature points through the model camera, by vertex, as the neutral
/// frame's association starts from.
fn chart_px() -> Vec<(u32, glam::Vec2)> {
    let model = muscle_face::default_model().unwrap();
    let rest = muscle_face::fitting::rest_face_px(&model.face, &model.camera);
    model.features.points.iter().map(|p| (p.vertex, rest[p.vertex as usize].unwrap())).collect()
}

/// Markers exactly at `points`.
fn detections(points: &[(u32, glam::Vec2)]) -> Vec<markers::Detection> {
    points
        .iter()
        .map(|(_, p)| markers::Detection { centre_px: p.to_array(), area_px2: 28.0, axis_ratio: 1.0, fill_ratio: 1.0 })
        .collect()
}

/// Whether associating `seen` (the chart moved face by face) gives every vertex its own marker.
fn all_matched(chart: &[(u32, glam::Vec2)], seen: &[(u32, glam::Vec2)]) -> Result<(), String> {
    let (matched, quality) =
        muscle_face::frames::associate_neutral(chart, &detections(seen), 1.0, 0, &[]).map_err(|e| format!("{e:#}"))?;
    if quality.matched != chart.len() {
        return Err(format!("{} of {} matched", quality.matched, quality.expected));
    }
    for (vertex, at) in seen {
        let found = matched.iter().find(|m| m.id == *vertex).ok_or(format!("vertex {vertex} unmatched"))?;
        if glam::Vec2::from(found.position_px).distance(*at) > 0.01 {
            return Err(format!("vertex {vertex} took another marker"));
        }
    }
    Ok(())
}

#[test]
fn the_neutral_markers_of_faces_not_shaped_like_the_model_are_all_matched() {
    let chart = chart_px();
    let ys: Vec<f32> = chart.iter().map(|(_, p)| p.y).collect();
    let (top, bottom) =
        (ys.iter().copied().fold(f32::INFINITY, f32::min), ys.iter().copied().fold(f32::NEG_INFINITY, f32::max));
    let height = bottom - top;
    let centre_x = chart.iter().map(|(_, p)| p.x).sum::<f32>() / chart.len() as f32;
    // Rough heights of the eyes and the mouth on the chart (image y grows downward).
    let (eyes_y, mouth_y) = (top + 0.35 * height, top + 0.78 * height);
    let bump = |y: f32, at: f32, width: f32| (-((y - at) / width).powi(2)).exp();
    let warp = |name: &str, f: &dyn Fn(glam::Vec2) -> glam::Vec2| -> (String, Vec<(u32, glam::Vec2)>) {
        (name.to_string(), chart.iter().map(|&(v, p)| (v, f(p))).collect())
    };
    let centre = glam::Vec2::new(centre_x, top + 0.5 * height);
    let about = |p: glam::Vec2, scale: f32, angle: f32| centre + glam::Mat2::from_angle(angle) * (scale * (p - centre));
    let longer_chin = |p: glam::Vec2| p + glam::Vec2::new(0.0, 0.6 * (p.y - mouth_y).max(0.0));
    let wider_mouth = |p: glam::Vec2| {
        glam::Vec2::new(centre_x + (p.x - centre_x) * (1.0 + 0.2 * bump(p.y, mouth_y, 0.08 * height)), p.y)
    };
    let closer_eyes = |p: glam::Vec2| {
        glam::Vec2::new(centre_x + (p.x - centre_x) * (1.0 - 0.12 * bump(p.y, eyes_y, 0.08 * height)), p.y)
    };
    let faces = [
        warp("half the size", &|p| about(p, 0.5, 0.0)),
        warp("twice the size", &|p| about(p, 2.0, 0.0)),
        warp("rolled 15° one way", &|p| about(p, 1.0, 15f32.to_radians())),
        warp("rolled 15° the other", &|p| about(p, 1.0, -15f32.to_radians())),
        warp("a longer chin", &longer_chin),
        warp("a wider mouth", &wider_mouth),
        warp("closer-set eyes", &closer_eyes),
        warp("all three, rolled 10° and at 1.5 times", &|p| {
            about(closer_eyes(wider_mouth(longer_chin(p))), 1.5, 10f32.to_radians())
        }),
    ];
    let failures: Vec<String> = faces
        .iter()
        .filter_map(|(name, seen)| all_matched(&chart, seen).err().map(|e| format!("{name}: {e}")))
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn marker_frames_of_a_face_the_model_did_not_make_are_accepted_with_every_marker_matched() {
    let model = muscle_face::default_model().unwrap();
    let test = muscle_face::out_of_model::OutOfModel::of_model(&model).unwrap();
    let vertices: Vec<u32> = model.features.points.iter().map(|p| p.vertex).collect();
    let happiness = &muscle_face::out_of_model::EXPRESSIONS[0];
    let mut renderer = render::Renderer::new(gpu::Backend::Cpu);
    let frames = muscle_face::out_of_model::marker_frames(
        &test,
        happiness,
        &model.face.tissue.surface.triangles,
        &vertices,
        &mut renderer,
    )
    .unwrap();
    let mut tracking = tracking();
    let neutral = track(&mut tracking, frames[0].clone());
    assert_eq!(neutral.len(), vertices.len(), "every marker matched on the neutral frame");
    // The matching says how sure it is: every marker near where the bent face put it.
    let quality = tracking.neutral_match.clone().expect("the neutral frame was matched");
    let (mean, max) = quality.residual_summary_px();
    println!("residuals: mean {mean:.2} px, largest {max:.2} px; ambiguous {:?}", quality.ambiguous);
    assert_eq!((quality.matched, quality.expected), (42, 42));
    assert!(max < 3.0, "{quality:?}");
    // Each marker is matched to its own vertex: where that vertex of the face is in the image.
    let truth = test.face_px(&[]).unwrap();
    for (vertex, at) in &neutral {
        let d = glam::Vec2::from(*at).distance(truth[*vertex as usize].unwrap());
        assert!(d < 1.5, "vertex {vertex}: the marker matched is {d} px from it");
    }
}

/// A user's correction of the neutral frame's matching: the two lip corners exchange their
/// markers, the matching says so and flags both as worth checking (each has a nearer marker
/// now), a second swap puts them back, and a vertex that is not a feature point is refused
/// naming it.
#[test]
fn a_marker_swap_exchanges_two_markers_and_is_reported() {
    let chart = chart_px();
    let seen = detections(&chart);
    let at = |matched: &[markers::ExpectedMarker], v: u32| matched.iter().find(|m| m.id == v).unwrap().position_px;
    let (plain, _) = muscle_face::frames::associate_neutral(&chart, &seen, 1.0, 0, &[]).unwrap();
    let (swapped, quality) = muscle_face::frames::associate_neutral(&chart, &seen, 1.0, 0, &[(287, 57)]).unwrap();
    assert_eq!((at(&swapped, 287), at(&swapped, 57)), (at(&plain, 57), at(&plain, 287)));
    assert_eq!(quality.swapped, vec![(287, 57)]);
    assert_eq!(quality.matched, 42);
    assert!(quality.ambiguous.contains(&287) && quality.ambiguous.contains(&57), "{:?}", quality.ambiguous);
    let marker = quality.markers_px.iter().find(|m| m.0 == 287).unwrap().1;
    assert_eq!(marker, at(&plain, 57));
    assert!(quality.unmatched_px.is_empty());
    let (back, quality) =
        muscle_face::frames::associate_neutral(&chart, &seen, 1.0, 0, &[(287, 57), (57, 287)]).unwrap();
    assert_eq!(at(&back, 287), at(&plain, 287));
    assert!(quality.ambiguous.is_empty(), "{:?}", quality.ambiguous);
    let error = muscle_face::frames::associate_neutral(&chart, &seen, 1.0, 0, &[(287, 61)]).unwrap_err().to_string();
    assert!(error.contains("287:61") && error.contains("vertex 61 is not a feature point"), "{error}");
}
