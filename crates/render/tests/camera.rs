//! The camera: file format and its errors, the default framing, projection conventions.

mod common;

use render::{Camera, CameraError, DEFAULT_CAMERA_TOML, Intrinsics};

fn webcam() -> Intrinsics {
    Intrinsics { width_px: 640, height_px: 480, focal_px: [600.0, 600.0], principal_px: [320.0, 240.0] }
}

#[test]
fn the_default_camera_shows_the_face_about_300_px_tall_and_centred() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let projected: Vec<[f32; 2]> =
        camera.project_points(&face.positions_cm).into_iter().map(|p| p.expect("in front")).collect();
    let (min_u, max_u) = projected.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
    let (min_v, max_v) = projected.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
    let height_px = max_v - min_v;
    println!("face spans u {min_u:.1}..{max_u:.1}, v {min_v:.1}..{max_v:.1}: {height_px:.1} px tall");
    assert!((285.0..=315.0).contains(&height_px), "face is {height_px} px tall");
    let centre = [(min_u + max_u) / 2.0, (min_v + max_v) / 2.0];
    assert!((centre[0] - 320.0).abs() < 5.0 && (centre[1] - 240.0).abs() < 5.0, "face centred at {centre:?}");
    // The whole face is inside the image with a margin.
    assert!(min_u > 20.0 && max_u < 620.0 && min_v > 20.0 && max_v < 460.0);
}

#[test]
fn a_camera_in_front_sees_the_subjects_right_on_the_image_left_and_the_forehead_on_top() {
    let face = common::canonical_face();
    let camera = Camera::bundled_default();
    let project = |v: usize| camera.project(face.positions_cm[v]).expect("in front");
    // 33: right eye outer corner (x < 0); 263: left eye outer corner.
    assert!(project(33)[0] < 320.0 && project(263)[0] > 320.0);
    // 10: hairline, 152: chin; image y grows downwards.
    assert!(project(10)[1] < project(1)[1] && project(1)[1] < project(152)[1]);
}

#[test]
fn projection_follows_the_pinhole_formula_with_opencv_axes() {
    let camera = Camera::look_at(webcam(), [0.0, 0.0, 50.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap();
    // The target lies on the principal point; 1 cm right and up at 50 cm is 12 px right, 12 px up.
    assert_eq!(camera.project([0.0, 0.0, 0.0]), Some([320.0, 240.0]));
    let p = camera.project([1.0, 1.0, 0.0]).unwrap();
    assert!((p[0] - 332.0).abs() < 1e-4 && (p[1] - 228.0).abs() < 1e-4, "{p:?}");
    assert_eq!(camera.to_camera_cm([1.0, 1.0, 0.0]), [1.0, -1.0, 50.0]);
    assert_eq!(camera.depth_cm([0.0, 0.0, 7.5]), 42.5);
    assert_eq!(camera.eye_cm(), [0.0, 0.0, 50.0]);
}

#[test]
fn points_behind_the_camera_do_not_project() {
    let camera = Camera::look_at(webcam(), [0.0, 0.0, 50.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap();
    assert_eq!(camera.project([0.0, 0.0, 60.0]), None);
    assert_eq!(camera.project([3.0, 0.0, 50.0]), None, "a point level with the camera centre");
    assert!(camera.depth_cm([0.0, 0.0, 60.0]) < 0.0);
    assert_eq!(camera.project_points(&[[0.0, 0.0, 0.0], [0.0, 0.0, 80.0]]), vec![Some([320.0, 240.0]), None]);
}

#[test]
fn look_at_makes_a_rotation_and_puts_the_target_on_the_optical_axis() {
    let eye = [23.0, -8.0, 31.0];
    let target = [1.0, 2.0, 3.0];
    let camera = Camera::look_at(webcam(), eye, target, [0.0, 1.0, 0.0]).unwrap();
    let p = camera.project(target).unwrap();
    assert!((p[0] - 320.0).abs() < 1e-3 && (p[1] - 240.0).abs() < 1e-3, "{p:?}");
    for (a, b) in camera.eye_cm().iter().zip(eye) {
        assert!((a - b).abs() < 1e-4);
    }
    // A point above the target (world +y) is above it in the image.
    assert!(camera.project([1.0, 3.0, 3.0]).unwrap()[1] < 240.0);
    assert!(Camera::new(camera.intrinsics, camera.pose).is_ok());
}

#[test]
fn the_bundled_camera_file_parses() {
    let camera = Camera::from_toml_str(DEFAULT_CAMERA_TOML, "default.toml").unwrap();
    assert_eq!((camera.width_px(), camera.height_px()), (640, 480));
    assert_eq!(camera, Camera::bundled_default());
}

/// `DEFAULT_CAMERA_TOML` with the line of `key` replaced by `replacement` (or removed).
fn edited(key: &str, replacement: Option<&str>) -> String {
    let mut found = false;
    let text = DEFAULT_CAMERA_TOML
        .lines()
        .filter_map(|line| {
            if line.starts_with(&format!("{key} =")) {
                found = true;
                replacement.map(str::to_string)
            } else {
                Some(line.to_string())
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(found, "{key} is in the default camera file");
    text
}

#[test]
fn camera_files_with_bad_values_are_rejected_with_the_file_and_the_field_named() {
    let cases: &[(&str, Option<&str>, &str)] = &[
        ("focal_px", Some("focal_px = [-600.0, 600.0]"), "focal_px"),
        ("focal_px", Some("focal_px = [600.0, nan]"), "focal_px"),
        ("focal_px", Some("focal_px = 600.0"), "focal_px"),
        ("width_px", Some("width_px = 0"), "width_px"),
        ("height_px", Some("height_px = -480"), "height_px"),
        ("height_px", Some("height_px = 100000"), "height_px"),
        ("principal_px", Some("principal_px = [320.0, inf]"), "principal_px"),
        ("target_cm", Some("target_cm = [0.0, -0.57, 40.0]"), "target_cm"),
        ("eye_cm", Some("eye_cm = [0.0, nan, 40.0]"), "eye_cm"),
        ("up", Some("up = [0.0, 0.0, 1.0]"), "up"),
        ("up", Some("up = [0.0, 0.0, 0.0]"), "up"),
        ("up", None, "up"),
        ("up", Some("up_direction = [0.0, 1.0, 0.0]"), "up_direction"),
    ];
    for (key, replacement, field) in cases {
        let text = edited(key, *replacement);
        let error =
            Camera::from_toml_str(&text, "cameras/bad.toml").expect_err(&format!("{replacement:?} is rejected"));
        let message = error.to_string();
        println!("{replacement:?}: {message}");
        assert!(message.contains("cameras/bad.toml"), "{message}");
        assert!(
            message.contains(&format!("`{field}`")) || message.contains(&format!("{field} =")),
            "{message} names {field}"
        );
        if let CameraError::Field { field: named, .. } = &error {
            assert_eq!(named, field);
        }
    }
}

#[test]
fn text_that_is_not_toml_is_rejected_with_the_file_named() {
    let error = Camera::from_toml_str("width_px = [", "broken.toml").unwrap_err();
    assert!(matches!(error, CameraError::Parse { .. }));
    assert!(error.to_string().contains("broken.toml"));
}
