//! Reading inputs: the tracks format, OpenFace CSV, frame folders, and their errors.

use muscle_face::frames::{list_frames, natural_cmp, read_frame};
use muscle_face::tracks::{TracksReader, read_openface};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("muscle-face-inputs-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn tracks(text: &str, image_size: Option<[u32; 2]>) -> Result<Vec<usize>, String> {
    let dir = scratch("tracks");
    let path = dir.join("t.csv");
    std::fs::write(&path, text).unwrap();
    let mut reader = TracksReader::open(&path, 468, image_size).map_err(|e| e.to_string())?;
    let mut counts = Vec::new();
    while let Some(frame) = reader.next_frame().map_err(|e| e.to_string())? {
        counts.push(frame.points_px.len());
    }
    Ok(counts)
}

#[test]
fn tracks_are_read_frame_by_frame_and_missing_points_are_missing_rows() {
    let counts = tracks("frame,index,x,y\n0,1,10,20\n0,2,11,21\n1,1,10,20\n3,5,1,1\n", None).unwrap();
    // Frame 2 has no rows: an empty frame.
    assert_eq!(counts, vec![2, 1, 0, 1]);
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
    let error = tracks("frame,index,x,y\n0,1,700,20\n", Some([640, 480])).unwrap_err();
    assert!(error.contains("outside the 640×480 image"), "{error}");
    let error = tracks("frame;index;x;y\n", None).unwrap_err();
    assert!(error.contains("header"), "{error}");
    let error = tracks("frame,index,x,y\n1,1,1,1\n0,1,1,1\n", None).unwrap_err();
    assert!(error.contains("increasing order"), "{error}");
}

#[test]
fn the_shipped_real_track_has_72_frames_of_468_landmarks() {
    let path = muscle_face::assets_dir().join("samples/real-smile-mediapipe-landmarks.csv");
    let mut reader = TracksReader::open(&path, 468, Some([640, 360])).unwrap();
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
    let frames = read_openface(&path).unwrap();
    assert_eq!(frames.len(), 1);
    // Point 30 of the 68-point scheme is the nose tip, MediaPipe landmark 4.
    assert_eq!(frames[0].points_px[&4], [130.0, 230.0]);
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
