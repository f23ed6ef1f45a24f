//! Reading inputs: the tracks format, OpenFace CSV, frame folders, and their errors.

use muscle_face::frames::{list_frames, natural_cmp, read_frame};
use muscle_face::tracks::{ReadLimits, TracksReader, read_openface};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("muscle-face-inputs-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn limits(image_size: Option<[u32; 2]>) -> ReadLimits {
    ReadLimits { image_size_px: image_size, ..ReadLimits::new(468) }
}

/// Each frame read: its number and how many points it has.
fn tracks_with(text: &str, limits: ReadLimits) -> Result<Vec<(usize, usize)>, String> {
    let mut reader =
        TracksReader::from_reader(Path::new("t.csv"), Box::new(std::io::Cursor::new(text.to_owned())), limits)
            .map_err(|e| e.to_string())?;
    let mut frames = Vec::new();
    while let Some(frame) = reader.next_frame().map_err(|e| e.to_string())? {
        frames.push((frame.frame, frame.points_px.len()));
    }
    Ok(frames)
}

fn tracks(text: &str, image_size: Option<[u32; 2]>) -> Result<Vec<(usize, usize)>, String> {
    tracks_with(text, limits(image_size))
}

/// A tracks file of `frames` frames of a plausible face (40 points on a 100 px circle around
/// (320, 240)), with `edit` applied to its rows.
fn face_tracks(frames: usize, edit: impl Fn(usize, u32, [f32; 2]) -> Option<String>) -> String {
    let mut text = String::from("frame,index,x,y\n");
    for frame in 0..frames {
        for index in 0..40u32 {
            let angle = index as f32 * std::f32::consts::TAU / 40.0;
            let point = [320.0 + 100.0 * angle.cos(), 240.0 + 100.0 * angle.sin()];
            match edit(frame, index, point) {
                Some(row) => text.push_str(&row),
                None => text.push_str(&format!("{frame},{index},{},{}\n", point[0], point[1])),
            }
        }
    }
    text
}

#[test]
fn tracks_are_read_frame_by_frame_and_missing_points_are_missing_rows() {
    let frames = tracks("frame,index,x,y\n0,1,10,20\n0,2,11,21\n1,1,10,20\n3,5,1,1\n", None).unwrap();
    // Frame 2 has no rows: the caller sees the gap between frames 1 and 3.
    assert_eq!(frames, vec![(0, 2), (1, 1), (3, 1)]);
}

#[test]
fn an_absurd_or_non_finite_coordinate_is_an_error_naming_its_line_and_value() {
    let text = face_tracks(3, |f, i, _| (f == 1 && i == 5).then(|| "1,5,1e30,1e30\n".to_string()));
    let error = tracks(&text, None).unwrap_err();
    assert!(error.contains("t.csv:47:") && error.contains("1e30"), "{error}");
    let error = tracks("frame,index,x,y\n0,1,inf,20\n", None).unwrap_err();
    assert!(error.contains(":2:") && error.contains("finite"), "{error}");
}

#[test]
fn without_an_image_size_a_point_far_from_its_face_is_an_error_naming_its_line() {
    let text = face_tracks(2, |f, i, p| (f == 1 && i == 7).then(|| format!("1,7,5000,{}\n", p[1])));
    let error = tracks(&text, None).unwrap_err();
    assert!(error.contains("t.csv:49:") && error.contains("(5000,") && error.contains("--image-size"), "{error}");
    let text = face_tracks(2, |f, i, p| (f == 0 && i == 3).then(|| format!("0,3,-1000,{}\n", p[1])));
    let error = tracks(&text, None).unwrap_err();
    assert!(error.contains("t.csv:5:") && error.contains("(-1000,"), "{error}");
    // A face moved far across a large image is still a face.
    let moved = face_tracks(2, |f, i, p| (f == 1).then(|| format!("1,{i},{},{}\n", p[0] + 3000.0, p[1] + 2000.0)));
    assert_eq!(tracks(&moved, None).unwrap().len(), 2);
}

#[test]
fn a_gap_of_frame_numbers_beyond_the_limit_is_an_error_unless_allowed() {
    let text = "frame,index,x,y\n0,1,10,20\n1,1,10,20\n9999999999,1,10,20\n";
    let error = tracks(text, None).unwrap_err();
    assert!(error.contains("t.csv:4:") && error.contains("9999999999") && error.contains("--max-gap"), "{error}");
    let allowed = tracks_with(text, ReadLimits { max_gap_frames: usize::MAX, ..limits(None) }).unwrap();
    assert_eq!(allowed, vec![(0, 1), (1, 1), (9999999999, 1)]);
}

#[test]
fn duplicate_and_out_of_order_rows_are_reported_at_their_own_line() {
    let error = tracks("frame,index,x,y\n0,1,10,20\n0,2,10,20\n0,1,11,21\n", None).unwrap_err();
    assert!(error.contains("t.csv:4:") && error.contains("two rows for index 1"), "{error}");
    let error = tracks("frame,index,x,y\n0,1,10,20\n1,1,10,20\n2,1,10,20\n1,2,10,20\n", None).unwrap_err();
    assert!(error.contains("t.csv:5:") && error.contains("frame 1 appears after frame 2"), "{error}");
}

#[test]
fn a_file_with_lone_cr_line_endings_is_named_without_quoting_the_whole_file() {
    let text = face_tracks(200, |_, _, _| None).replace('\n', "\r");
    let error = tracks(&text, None).unwrap_err();
    assert!(error.contains("lone CR"), "{error}");
    assert!(error.len() < 400, "{} characters: {error}", error.len());
    let long_header = format!("{}\n", "x".repeat(5000));
    let error = tracks(&long_header, None).unwrap_err();
    assert!(error.contains("header") && error.len() < 400, "{error}");
}

#[test]
fn a_bad_tracks_row_names_its_line_and_what_is_wrong() {
    let error = tracks("frame,index,x,y\n0,1,10,20\n0,2,abc,21\n", None).unwrap_err();
    assert!(error.contains(":3:") && error.contains("'abc' is not a number"), "{error}");
    let error = tracks("frame,index,x,y\n0,1,10\n", None).unwrap_err();
    assert!(error.contains(":2:") && error.contains("expected 4 fields"), "{error}");
    let error = tracks("frame,index,x,y\n0,999,10,20\n", None).unwrap_err();
    assert!(error.contains("index 999"), "{error}");
    let error = tracks("frame,index,x,y\n0,1,NaN,20\n", None).unwrap_err();
    assert!(error.contains("finite"), "{error}");
    // A quarter of the image beyond its edge is where a tracker puts a face leaving the frame;
    // further is an error.
    let error = tracks("frame,index,x,y\n0,1,801,20\n", Some([640, 480])).unwrap_err();
    assert!(error.contains("outside the 640×480 image"), "{error}");
    let error = tracks("frame,index,x,y\n0,1,10,-121\n", Some([640, 480])).unwrap_err();
    assert!(error.contains("outside the 640×480 image"), "{error}");
    assert!(tracks("frame,index,x,y\n0,1,799,-119\n0,2,-159,599\n", Some([640, 480])).is_ok());
    let error = tracks("frame;index;x;y\n", None).unwrap_err();
    assert!(error.contains("header"), "{error}");
    let error = tracks("frame,index,x,y\n1,1,1,1\n0,1,1,1\n", None).unwrap_err();
    assert!(error.contains("increasing order"), "{error}");
}

#[test]
fn the_shipped_real_track_has_72_frames_of_468_landmarks() {
    let path = muscle_face::assets::checkout_dir().join("samples/real-smile-mediapipe-landmarks.csv");
    let mut reader = TracksReader::open(&path, limits(Some([640, 360]))).unwrap();
    let mut frames = 0;
    while let Some(frame) = reader.next_frame().unwrap() {
        assert_eq!(frame.points_px.len(), 468, "frame {}", frame.frame);
        frames += 1;
    }
    assert_eq!(frames, 72);
}

#[test]
fn openface_rows_map_the_68_points_to_mesh_vertices() {
    let dir = scratch("openface");
    let path = dir.join("of.csv");
    let header: Vec<String> = ["frame".to_string(), "success".to_string()]
        .into_iter()
        .chain((0..68).map(|k| format!("x_{k}")))
        .chain((0..68).map(|k| format!("y_{k}")))
        .collect();
    let row: Vec<String> = ["1".to_string(), "1".to_string()]
        .into_iter()
        .chain((0..68).map(|k| format!("{}", 100 + k)))
        .chain((0..68).map(|k| format!("{}", 200 + k)))
        .collect();
    std::fs::write(&path, format!("{}\n{}\n", header.join(", "), row.join(", "))).unwrap();
    let frames = read_openface(&path, limits(None), 0.8).unwrap();
    assert_eq!(frames.len(), 1);
    // Point 30 of the 68-point scheme is the nose tip, MediaPipe landmark 4.
    assert_eq!(frames[0].points_px[&4], [130.0, 230.0]);
}

/// An OpenFace CSV whose rows are (success, confidence, x offset) for a 68-point face.
fn openface(rows: &[(&str, &str, f32)]) -> String {
    let header: Vec<String> = ["frame", "face_id", "timestamp", "confidence", "success"]
        .iter()
        .map(|h| h.to_string())
        .chain((0..68).map(|k| format!("x_{k}")))
        .chain((0..68).map(|k| format!("y_{k}")))
        .collect();
    let mut text = header.join(", ") + "\n";
    for (n, (success, confidence, dx)) in rows.iter().enumerate() {
        let mut row = vec![
            format!("{}", n + 1),
            "0".into(),
            format!("{:.3}", n as f32 / 30.0),
            confidence.to_string(),
            success.to_string(),
        ];
        let angle = |k: usize| k as f32 * std::f32::consts::TAU / 68.0;
        row.extend((0..68).map(|k| format!("{}", dx + 300.0 + 80.0 * angle(k).cos())));
        row.extend((0..68).map(|k| format!("{}", 200.0 + 100.0 * angle(k).sin())));
        text += &(row.join(", ") + "\n");
    }
    text
}

#[test]
fn openface_rows_that_failed_or_have_low_confidence_are_frames_without_points() {
    let text = openface(&[("1", "0.98", 0.0), ("0", "0.0", -300.0), ("1", "0.3", 0.0), ("1", "0.9", 1.0)]);
    let read = |min| {
        muscle_face::tracks::read_openface_from(
            Path::new("of.csv"),
            Box::new(std::io::Cursor::new(text.clone())),
            limits(None),
            min,
        )
    };
    let frames = read(0.8).unwrap();
    let counts: Vec<usize> = frames.iter().map(|f| f.points_px.len()).collect();
    assert_eq!(counts, [68, 0, 0, 68]);
    assert!(frames[1].missing_reason.as_deref().unwrap().contains("success is 0"));
    assert!(frames[2].missing_reason.as_deref().unwrap().contains("confidence 0.3"));
    let frames = read(0.2).unwrap();
    assert_eq!(frames[2].points_px.len(), 68, "a lower minimum takes the frame");
}

#[test]
fn frames_are_listed_in_natural_order_ignoring_other_files() {
    let dir = scratch("frames");
    for name in ["frame_10.png", "frame_2.png", "frame_1.jpg", "notes.txt"] {
        std::fs::write(dir.join(name), b"x").unwrap();
    }
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let listed: Vec<String> = list_frames(dir.to_str().unwrap())
        .unwrap()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(listed, ["frame_1.jpg", "frame_2.png", "frame_10.png"]);
    let globbed = list_frames(dir.join("frame_1*.png").to_str().unwrap()).unwrap();
    assert_eq!(globbed.len(), 1);
    assert_eq!(natural_cmp("a9", "a10"), std::cmp::Ordering::Less);
}

#[test]
fn an_empty_folder_and_an_unreadable_frame_are_errors_naming_them() {
    let dir = scratch("empty");
    let error = list_frames(dir.to_str().unwrap()).unwrap_err().to_string();
    assert!(error.contains("no PNG or JPEG frames"), "{error}");
    let bad = dir.join("frame_0.png");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\n truncated").unwrap();
    let error = format!("{:#}", read_frame(&bad, 0).unwrap_err());
    assert!(error.contains("frame 0") && error.contains("frame_0.png"), "{error}");
    assert!(list_frames(Path::new("/nonexistent/frames").to_str().unwrap()).is_err());
}

fn muscle_names() -> Vec<String> {
    ["frontalis_left", "frontalis_right", "zygomaticus"].map(String::from).to_vec()
}

fn muscle_csv(text: &str) -> Result<Vec<muscle_face::tracks::MuscleCsvRow>, String> {
    let reader = Box::new(std::io::Cursor::new(text.to_owned()));
    muscle_face::tracks::read_muscle_csv_from_reader(Path::new("m.csv"), reader, &muscle_names())
        .map_err(|e| e.to_string())
}

#[test]
fn muscle_curves_read_back_what_estimate_writes_with_marked_frames_as_none() {
    let rows =
        muscle_csv("frame,frontalis_left,frontalis_right,zygomaticus,jaw\n0,0,0,0,0\n2,,,,\n3,0.25,0.5,1,0.125\n")
            .unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0].0, 0);
    assert_eq!(rows[1], (2, None), "empty values mark a frame that was not estimated");
    let third = rows[2].1.as_ref().unwrap();
    assert_eq!((third.contractions.clone(), third.jaw), (vec![0.25, 0.5, 1.0], 0.125));
}

#[test]
fn the_shipped_marker_sample_truth_reads_as_muscle_curves_of_the_default_layout() {
    let face = muscle_face::default_face().unwrap();
    let names: Vec<String> = face.layout.muscles.iter().map(|m| m.name.clone()).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/samples/markers-smile/truth_muscles.csv");
    let rows = muscle_face::tracks::read_muscle_csv(&path, &names).unwrap();
    assert_eq!(rows.len(), 30);
    assert!(rows.iter().enumerate().all(|(i, (frame, v))| *frame == i && v.is_some()));
    let peak = rows.iter().filter_map(|(_, v)| v.as_ref()).map(|v| v.contractions.iter().copied().fold(0.0, f32::max));
    assert!(peak.fold(0.0, f32::max) > 0.3, "the smile contracts some muscle");
}

#[test]
fn a_muscle_curves_file_of_another_layout_or_with_bad_values_is_refused_naming_the_line() {
    let other = muscle_csv("frame,frontalis_left,orbicularis,zygomaticus,jaw\n0,0,0,0,0\n").unwrap_err();
    assert!(
        other.contains("m.csv:1") && other.contains("'orbicularis'") && other.contains("not of this layout"),
        "{other}"
    );
    let short = muscle_csv("frame,frontalis_left,jaw\n").unwrap_err();
    assert!(short.contains("not of this layout"), "{short}");
    let header = "frame,frontalis_left,frontalis_right,zygomaticus,jaw\n";
    let range = muscle_csv(&format!("{header}0,0,1.5,0,0\n")).unwrap_err();
    assert!(
        range.contains("m.csv:2") && range.contains("frontalis_right") && range.contains("outside [0, 1]"),
        "{range}"
    );
    let text = muscle_csv(&format!("{header}0,0,x,0,0\n")).unwrap_err();
    assert!(text.contains("'x' is not a number"), "{text}");
    let order = muscle_csv(&format!("{header}3,0,0,0,0\n1,0,0,0,0\n")).unwrap_err();
    assert!(order.contains("m.csv:3") && order.contains("must increase"), "{order}");
    let fields = muscle_csv(&format!("{header}0,0,0\n")).unwrap_err();
    assert!(fields.contains("expected 5 fields, found 3"), "{fields}");
}
