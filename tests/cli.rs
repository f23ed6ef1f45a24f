//! The `estimate` command on bad input: a clear error naming the file, frame or line, a
//! non-zero exit, and an earlier result left whole.

use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("muscle-face-cli-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn estimate(args: &[&str]) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_estimate"))
        .args(args)
        .env("MUSCLE_FACE_BACKEND", "cpu")
        .output()
        .expect("the estimate binary runs");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn a_bad_tracks_row_fails_naming_the_line_and_keeps_the_earlier_result() {
    let dir = scratch("bad-row");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("muscles.csv"), "earlier result").unwrap();
    let tracks = dir.join("tracks.csv");
    std::fs::write(&tracks, "frame,index,x,y\n0,1,10,20\n0,2,ten,21\n").unwrap();
    let (ok, stderr) = estimate(&["--tracks", tracks.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("tracks.csv:3") && stderr.contains("'ten' is not a number"), "{stderr}");
    assert_eq!(std::fs::read_to_string(out.join("muscles.csv")).unwrap(), "earlier result");
}

#[test]
fn an_empty_frame_folder_fails_with_its_name() {
    let dir = scratch("empty");
    let (ok, stderr) = estimate(&[dir.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("no PNG or JPEG frames"), "{stderr}");
}

#[test]
fn an_output_folder_that_cannot_be_written_fails() {
    let tracks = muscle_face::assets_dir().join("samples/real-smile-mediapipe-landmarks.csv");
    let (ok, stderr) = estimate(&["--tracks", tracks.to_str().unwrap(), "--out", "/proc/muscle-face/out"]);
    assert!(!ok);
    assert!(stderr.contains("/proc/muscle-face"), "{stderr}");
}

#[test]
fn too_few_markers_on_the_neutral_frame_says_how_many_were_found_and_expected() {
    let dir = scratch("few-markers");
    image::RgbImage::from_pixel(64, 48, image::Rgb([200, 160, 140])).save(dir.join("frame_0.png")).unwrap();
    let (ok, stderr) = estimate(&[dir.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("found 0 markers") && stderr.contains("42"), "{stderr}");
}
