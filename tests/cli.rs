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

/// The first `count` frames of the shipped marker sample, copied into `dir`.
fn sample_frames(dir: &std::path::Path, count: usize) {
    let sample = muscle_face::assets_dir().join("samples/markers-smile/frames");
    for k in 0..count {
        let name = format!("frame_{k:04}.png");
        std::fs::copy(sample.join(&name), dir.join(&name)).unwrap();
    }
}

#[test]
fn a_truncated_frame_fails_naming_it_unless_bad_frames_are_skipped() {
    let dir = scratch("truncated");
    sample_frames(&dir, 3);
    let whole = std::fs::read(dir.join("frame_0001.png")).unwrap();
    std::fs::write(dir.join("frame_0001.png"), &whole[..whole.len() / 2]).unwrap();
    let out = dir.join("out");
    let (ok, stderr) = estimate(&[dir.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-frames"]);
    assert!(!ok);
    assert!(stderr.contains("frame 1") && stderr.contains("frame_0001.png"), "{stderr}");
    assert!(stderr.contains("--skip-bad-frames"), "{stderr}");
    assert!(!out.exists(), "a failed run leaves no output");

    let (ok, stderr) =
        estimate(&[dir.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-frames", "--skip-bad-frames"]);
    assert!(ok, "{stderr}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["frames"], 2, "frames 0 and 2 estimated");
    let skipped = report["skipped_frames"].as_array().unwrap();
    assert_eq!(skipped.len(), 1);
    assert!(skipped[0].as_str().unwrap().contains("frame_0001.png"), "{skipped:?}");
}

#[test]
fn frames_of_different_sizes_fail_naming_the_frame_and_both_sizes() {
    let dir = scratch("sizes");
    sample_frames(&dir, 2);
    let second = image::open(dir.join("frame_0001.png")).unwrap().to_rgb8();
    image::imageops::resize(&second, 320, 240, image::imageops::FilterType::Triangle)
        .save(dir.join("frame_0001.png"))
        .unwrap();
    let (ok, stderr) = estimate(&[dir.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("frame 1") && stderr.contains("320×240") && stderr.contains("640×480"), "{stderr}");
}
