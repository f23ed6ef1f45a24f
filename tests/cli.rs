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
    let good = dir.join("good.csv");
    std::fs::write(&good, real_track(3, |_, l| Some(l.into()))).unwrap();
    let (ok, stderr) = estimate(&["--tracks", good.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    let earlier = contents(&out);
    let tracks = dir.join("tracks.csv");
    std::fs::write(&tracks, "frame,index,x,y\n0,1,10,20\n0,2,ten,21\n").unwrap();
    let (ok, stderr) = estimate(&["--tracks", tracks.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("tracks.csv:3") && stderr.contains("'ten' is not a number"), "{stderr}");
    assert_eq!(contents(&out), earlier);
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
    let tracks = muscle_face::assets::checkout_dir().join("samples/real-smile-mediapipe-landmarks.csv");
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
    let sample = muscle_face::assets::checkout_dir().join("samples/markers-smile/frames");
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

/// `estimate` run in `cwd` with `args`: (success, exit code, stderr).
fn estimate_in(cwd: &std::path::Path, args: &[&str]) -> (bool, Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_estimate"))
        .args(args)
        .current_dir(cwd)
        .env("MUSCLE_FACE_BACKEND", "cpu")
        .output()
        .expect("the estimate binary runs");
    (output.status.success(), output.status.code(), String::from_utf8_lossy(&output.stderr).into_owned())
}

/// The first `frames` frames of the shipped real track, with `edit` applied to each row
/// (`None` drops the row).
fn real_track(frames: usize, edit: impl Fn(usize, &str) -> Option<String>) -> String {
    let text =
        std::fs::read_to_string(muscle_face::assets::checkout_dir().join("samples/real-smile-mediapipe-landmarks.csv"))
            .unwrap();
    let mut out = String::from("frame,index,x,y\n");
    for line in text.lines().skip(1) {
        let frame: usize = line.split(',').next().unwrap().parse().unwrap();
        if frame < frames
            && let Some(row) = edit(frame, line)
        {
            out.push_str(&row);
            out.push('\n');
        }
    }
    out
}

fn report(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// Every file under `dir`, relative, with its bytes.
fn contents(dir: &std::path::Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                files.push((path.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn the_output_may_not_be_the_input_folder_nor_hold_it() {
    let dir = scratch("out-is-input");
    let frames = dir.join("data/frames");
    std::fs::create_dir_all(&frames).unwrap();
    sample_frames(&frames, 2);
    std::fs::write(dir.join("data/t.csv"), real_track(3, |_, l| Some(l.into()))).unwrap();
    let before = contents(&dir);
    for args in [
        vec!["data/frames", "--out", "data/frames"],
        vec!["data/frames", "--out", "data"],
        vec!["data/frames", "--out", "."],
        vec!["data/frames", "--out", "data/frames/../../data", "--force"],
        vec!["--tracks", "data/t.csv", "--out", "data", "--force"],
    ] {
        let (ok, _, stderr) = estimate_in(&dir, &args);
        assert!(!ok, "{args:?} must fail");
        assert!(stderr.contains("the input"), "{args:?}: {stderr}");
        assert_eq!(contents(&dir), before, "{args:?} changed the user's files");
    }
}

#[test]
fn the_default_output_is_refused_when_it_is_the_input_folder() {
    let dir = scratch("default-out");
    let frames = dir.join("out/frames");
    std::fs::create_dir_all(&frames).unwrap();
    sample_frames(&frames, 2);
    let before = contents(&dir);
    let (ok, _, stderr) = estimate_in(&dir, &["out/frames"]);
    assert!(!ok && stderr.contains("is the input") && stderr.contains("--out"), "{stderr}");
    assert_eq!(contents(&dir), before);
}

#[test]
fn a_folder_of_the_users_is_replaced_only_with_force_and_a_file_never() {
    let dir = scratch("user-folder");
    std::fs::write(dir.join("t.csv"), real_track(3, |_, l| Some(l.into()))).unwrap();
    let thesis = dir.join("thesis");
    std::fs::create_dir_all(thesis.join("chapters")).unwrap();
    std::fs::write(thesis.join("thesis.txt"), "four years").unwrap();
    std::fs::write(thesis.join("chapters/one.txt"), "one").unwrap();
    let before = contents(&dir);
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "thesis"]);
    assert!(!ok && stderr.contains("not an earlier result") && stderr.contains("--force"), "{stderr}");
    assert_eq!(contents(&dir), before);

    std::fs::write(dir.join("notes.txt"), "a file").unwrap();
    for args in
        [["--tracks", "t.csv", "--out", "notes.txt", ""], ["--tracks", "t.csv", "--out", "notes.txt", "--force"]]
    {
        let args: Vec<&str> = args.into_iter().filter(|a| !a.is_empty()).collect();
        let (ok, _, stderr) = estimate_in(&dir, &args);
        assert!(!ok && stderr.contains("is a file"), "{stderr}");
        assert_eq!(std::fs::read_to_string(dir.join("notes.txt")).unwrap(), "a file");
    }

    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "thesis", "--force"]);
    assert!(ok, "{stderr}");
    assert!(!thesis.join("thesis.txt").exists() && thesis.join("muscles.csv").exists());
}

#[test]
fn an_earlier_result_or_an_empty_folder_is_replaced_without_asking() {
    let dir = scratch("earlier");
    std::fs::write(dir.join("t.csv"), real_track(3, |_, l| Some(l.into()))).unwrap();
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    for out in ["result", "result", "empty"] {
        let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", out]);
        assert!(ok, "{out}: {stderr}");
        assert!(muscle_face::output::is_earlier_result(&dir.join(out), muscle_face::output::ESTIMATE_SCHEMA));
        assert_eq!(report(&dir.join(out))["schema"], muscle_face::output::ESTIMATE_SCHEMA);
    }
    let leftovers: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_failed_run_creates_no_output_folder_and_no_parent_folders() {
    let dir = scratch("failed-parents");
    std::fs::write(dir.join("t.csv"), "frame,index,x,y\n0,1,ten,20\n").unwrap();
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "new/deeper/out"]);
    assert!(!ok && stderr.contains("t.csv:2"), "{stderr}");
    assert!(!dir.join("new").exists(), "the parent folders of a failed run's output stay uncreated");
}

#[test]
fn an_interrupted_run_cleans_up_and_stale_staging_folders_of_dead_runs_go() {
    let dir = scratch("interrupt");
    // A long track: the sample forwards and back, 1,000 frames.
    let sample = real_track(72, |_, l| Some(l.into()));
    let rows: Vec<(usize, &str)> =
        sample.lines().skip(1).map(|l| (l.split(',').next().unwrap().parse().unwrap(), l)).collect();
    let mut text = String::from("frame,index,x,y\n");
    for frame in 0..1000usize {
        let source = if (frame / 71) % 2 == 0 { frame % 71 } else { 71 - frame % 71 };
        for (_, line) in rows.iter().filter(|(f, _)| *f == source) {
            let rest = line.split_once(',').unwrap().1;
            text.push_str(&format!("{frame},{rest}\n"));
        }
    }
    std::fs::write(dir.join("long.csv"), text).unwrap();
    // A staging folder left by a process that no longer exists, and one of somebody else's.
    let stale = dir.join(".out.partial-4999999");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(
        stale.join(muscle_face::output::RESULT_MARKER),
        format!("{}\n", muscle_face::output::ESTIMATE_SCHEMA),
    )
    .unwrap();
    let foreign = dir.join(".out.partial-4999998");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("mine.txt"), "not the tool's").unwrap();

    let child = Command::new(env!("CARGO_BIN_EXE_estimate"))
        .args(["--tracks", "long.csv", "--out", "out"])
        .current_dir(&dir)
        .env("MUSCLE_FACE_BACKEND", "cpu")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let partial = dir.join(format!(".out.partial-{}", child.id()));
    let started = std::time::Instant::now();
    while !partial.join("muscles.csv").exists() {
        assert!(started.elapsed().as_secs() < 120, "the run never started writing");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!stale.exists(), "the dead run's staging folder is removed");
    assert!(foreign.join("mine.txt").exists(), "a folder without the tool's marker is kept");
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(!partial.exists(), "the interrupted run's staging folder is removed");
    assert!(!dir.join("out").exists());
}

#[test]
fn frames_without_enough_points_are_reported_and_left_out_of_the_mean_or_marked() {
    let dir = scratch("missing");
    // Frames 10-14 absent, frame 20 with 3 stray points, then the points come back.
    let text = real_track(40, |frame, line| {
        let index: u32 = line.split(',').nth(1).unwrap().parse().unwrap();
        match frame {
            10..=14 => None,
            20 if index >= 3 => None,
            _ => Some(line.into()),
        }
    });
    std::fs::write(dir.join("t.csv"), text).unwrap();
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "omit"]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("6 frames were not estimated"), "{stderr}");
    let omitted = report(&dir.join("omit"));
    assert_eq!(omitted["frames"], 34);
    assert_eq!(omitted["frames_missing"], 6);
    let runs = omitted["missing_frames"].as_array().unwrap();
    assert_eq!((runs[0]["first"].as_u64(), runs[0]["last"].as_u64()), (Some(10), Some(14)));
    assert!(runs[0]["reason"].as_str().unwrap().contains("absent"), "{runs:?}");
    assert_eq!(runs[1]["first"], 20);
    assert!(runs[1]["reason"].as_str().unwrap().contains("feature points"), "{runs:?}");
    let per_frame = omitted["per_frame"].as_array().unwrap();
    assert!(per_frame.iter().all(|f| f["feature_points_seen"].as_u64().unwrap() > 30), "only estimated frames");
    let errors: Vec<f64> = per_frame.iter().map(|f| f["feature_point_error_px"].as_f64().unwrap()).collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!((mean - omitted["mean_feature_point_error_px"].as_f64().unwrap()).abs() < 1e-4);
    // Estimation recovers: the frames after the gap fit as well as those before it.
    let late: Vec<f64> = per_frame
        .iter()
        .filter(|f| f["frame"].as_u64().unwrap() > 20)
        .map(|f| f["feature_point_error_px"].as_f64().unwrap())
        .collect();
    assert!(late.iter().all(|&e| e < 6.0), "{late:?}");
    let muscles = std::fs::read_to_string(dir.join("omit/muscles.csv")).unwrap();
    assert_eq!(muscles.lines().count(), 1 + 34);
    assert!(!muscles.lines().any(|l| l.starts_with("12,") || l.starts_with("20,")));
    // The action units have a row for every frame, as OpenFace: success 0 where not estimated.
    let aus = std::fs::read_to_string(dir.join("omit/aus.csv")).unwrap();
    assert!(aus.starts_with("frame,timestamp,success,AU01_r,AU02_r,AU04_r,"), "{}", aus.lines().next().unwrap());
    assert_eq!(aus.lines().count(), 1 + 40);
    let row = |frame: usize| aus.lines().find(|l| l.starts_with(&format!("{frame},"))).unwrap().to_string();
    assert!(row(12).starts_with("12,0.400,0,") && row(12).split(',').skip(3).all(|v| v == "0.00"), "{}", row(12));
    assert!(row(30).starts_with("30,1.000,1,"), "{}", row(30));
    assert_eq!(omitted["action_units"].as_array().unwrap().len(), row(30).split(',').count() - 3);

    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "mark", "--missing", "mark"]);
    assert!(ok, "{stderr}");
    let muscles = std::fs::read_to_string(dir.join("mark/muscles.csv")).unwrap();
    assert_eq!(muscles.lines().count(), 1 + 40);
    let row_12 = muscles.lines().find(|l| l.starts_with("12,")).unwrap();
    assert!(row_12.trim_start_matches("12").chars().all(|c| c == ','), "{row_12}");
    assert_eq!(report(&dir.join("mark"))["mean_feature_point_error_px"], omitted["mean_feature_point_error_px"]);
}

#[test]
fn a_tracks_file_without_the_neutral_frame_says_it_is_absent() {
    let dir = scratch("no-frame-0");
    std::fs::write(dir.join("t.csv"), real_track(8, |f, l| (f >= 5).then(|| l.into()))).unwrap();
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "out"]);
    assert!(!ok && stderr.contains("neutral frame 0 is absent") && stderr.contains("first frame is 5"), "{stderr}");
}

#[test]
fn openface_frames_that_failed_do_not_become_saturated_muscles() {
    let dir = scratch("openface-failed");
    // The real track's first 12 frames as OpenFace rows, frames 4-6 failed with zero points.
    let track = real_track(12, |_, l| Some(l.into()));
    let mut points = std::collections::BTreeMap::<(usize, u32), (String, String)>::new();
    for line in track.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        points.insert((f[0].parse().unwrap(), f[1].parse().unwrap()), (f[2].into(), f[3].into()));
    }
    let mut text = String::from("frame, face_id, timestamp, confidence, success");
    text += &(0..68).map(|k| format!(", x_{k}")).collect::<String>();
    text += &(0..68).map(|k| format!(", y_{k}")).collect::<String>();
    text.push('\n');
    for frame in 0..12 {
        let failed = (4..=6).contains(&frame);
        let (confidence, success) = if failed { ("0", "0") } else { ("0.98", "1") };
        text += &format!("{}, 0, {:.3}, {confidence}, {success}", frame + 1, frame as f32 / 30.0);
        for axis in 0..2 {
            for &v in &muscle_face::tracks::IBUG68_TO_MEDIAPIPE {
                let (x, y) = &points[&(frame, v)];
                let value = if failed {
                    "0"
                } else if axis == 0 {
                    x
                } else {
                    y
                };
                text += &format!(", {value}");
            }
        }
        text.push('\n');
    }
    std::fs::write(dir.join("of.csv"), text).unwrap();
    let (ok, _, stderr) = estimate_in(&dir, &["--openface", "of.csv", "--out", "out"]);
    assert!(ok, "{stderr}");
    let report = report(&dir.join("out"));
    assert_eq!(report["frames"], 9);
    assert!(report["missing_frames"][0]["reason"].as_str().unwrap().contains("success is 0"));
    let muscles = std::fs::read_to_string(dir.join("out/muscles.csv")).unwrap();
    for row in muscles.lines().skip(1) {
        let values: Vec<f32> = row.split(',').skip(1).map(|v| v.parse().unwrap()).collect();
        assert!(values.iter().all(|&v| v < 0.999), "a frame's muscles saturate: {row}");
    }
}

#[test]
fn muscles_at_full_contraction_are_reported_as_muscles_csv_holds_them() {
    let dir = scratch("full-contraction");
    std::fs::write(dir.join("track.csv"), real_track(72, |_, l| Some(l.into()))).unwrap();
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "track.csv", "--out", "out"]);
    assert!(ok, "{stderr}");
    let muscles = std::fs::read_to_string(dir.join("out/muscles.csv")).unwrap();
    let names: Vec<&str> = muscles.lines().next().unwrap().split(',').skip(1).collect();
    let mut counts = vec![0u64; names.len()];
    for row in muscles.lines().skip(1) {
        for (count, value) in counts.iter_mut().zip(row.split(',').skip(1)) {
            *count += u64::from(value.parse::<f32>().unwrap() >= muscle_face::pipeline::folder::FULL_CONTRACTION);
        }
    }
    let expected: serde_json::Map<String, serde_json::Value> =
        names.iter().zip(&counts).filter(|(_, n)| **n > 0).map(|(m, n)| (m.to_string(), (*n).into())).collect();
    // The shipped smile goes further than the model's smile: the check is not empty.
    assert!(!expected.is_empty(), "no muscle at full contraction in {muscles}");
    assert_eq!(report(&dir.join("out"))["frames_at_full_contraction"], serde_json::Value::Object(expected));
    let (most, frames) = expected_first(&names, &counts);
    assert!(stderr.contains(&format!("{most} {frames}")), "the notice names {most}: {stderr}");
}

/// The muscle `counts` hold most often (the first of equals).
fn expected_first<'a>(names: &[&'a str], counts: &[u64]) -> (&'a str, u64) {
    let most = *counts.iter().max().unwrap();
    let m = counts.iter().position(|&n| n == most).unwrap();
    (names[m], most)
}

#[test]
fn numeric_options_out_of_their_range_are_refused() {
    let dir = scratch("options");
    std::fs::write(dir.join("t.csv"), real_track(3, |_, l| Some(l.into()))).unwrap();
    for (option, value) in [
        ("--fps", "0"),
        ("--fps", "-5"),
        ("--fps", "NaN"),
        ("--fps", "inf"),
        ("--image-size", "0x0"),
        ("--image-size", "640x-1"),
        ("--min-confidence", "1.5"),
        ("--max-gap", "-1"),
        ("--focal-px", "0"),
        ("--focal-px", "-600"),
        ("--swap-markers", "287"),
        ("--swap-markers", "287:lip"),
        ("--passes", "0"),
        ("--passes", "-1"),
    ] {
        let (ok, code, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "out", "--smooth", option, value]);
        assert!(!ok && code == Some(2), "{option} {value}: {stderr}");
        assert!(stderr.contains(option), "{option} {value}: {stderr}");
        assert!(!dir.join("out").exists());
    }
}

#[test]
fn a_focal_length_needs_the_principal_point_and_is_reported() {
    let dir = scratch("focal");
    std::fs::write(dir.join("t.csv"), real_track(3, |_, l| Some(l.into()))).unwrap();
    let (ok, code, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "out", "--focal-px", "600"]);
    assert!(!ok && code == Some(1), "{stderr}");
    assert!(
        stderr.contains("t.csv") && stderr.contains("--image-size") && stderr.contains("--principal-px"),
        "{stderr}"
    );
    assert!(!dir.join("out").exists());
    let (ok, code, stderr) = estimate_in(&dir, &["--tracks", "t.csv", "--out", "out", "--principal-px", "320,180"]);
    assert!(!ok && code == Some(2) && stderr.contains("--focal-px"), "{stderr}");
    let (ok, _, stderr) =
        estimate_in(&dir, &["--tracks", "t.csv", "--out", "out", "--focal-px", "600", "--image-size", "640x360"]);
    assert!(ok, "{stderr}");
    let pose = &report(&dir.join("out"))["head_pose"];
    assert_eq!(pose["kind"], "rigid, perspective");
    assert_eq!(pose["focal_px"], 600.0);
    assert_eq!(pose["principal_px"], serde_json::json!([320.0, 180.0]));
}

/// A tracks CSV of py-feat's happiness on the model's face, ramped in 11 frames while the head
/// turns (`OutOfModel::turning_ramp`), seen through the model's camera (600 px, 640×480).
fn turning_happiness_track() -> String {
    use muscle_face::out_of_model::{EXPRESSIONS, HeadTurn, OutOfModel, tracks_csv};
    let model = muscle_face::default_model().unwrap();
    tracks_csv(&OutOfModel::of_model(&model).unwrap().turning_ramp(&EXPRESSIONS[0], Some(HeadTurn::DEFAULT)).unwrap())
}

#[test]
fn landmark_tracks_take_the_focal_length_their_turning_head_tells_and_the_affine_camera_otherwise() {
    let dir = scratch("focal-auto");
    std::fs::write(dir.join("smile.csv"), real_track(72, |_, l| Some(l.into()))).unwrap();
    std::fs::write(dir.join("turning.csv"), turning_happiness_track()).unwrap();
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    let (ok, code, stderr) = estimate_in(&dir, &["frames", "--out", "out", "--focal-px", "auto"]);
    assert!(!ok && code == Some(1) && stderr.contains("--tracks"), "{stderr}");
    assert!(!dir.join("out").exists());
    // The shipped smile: its face's edge moves with the cheeks, which stronger perspective
    // explains ever better, down to the shortest focal length tried.
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "smile.csv", "--out", "smile"]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("does not tell the focal length") && stderr.contains("shortest"), "{stderr}");
    assert_eq!(report(&dir.join("smile"))["head_pose"]["kind"], "affine");
    // A turning head: told by default, near the true 600 px with the image size, and without
    // it through the neutral face's centre, said so.
    for (out, size) in [("sized", Some("640x480")), ("unsized", None)] {
        let mut args = vec!["--tracks", "turning.csv", "--out", out];
        args.extend(size.map(|s| ["--image-size", s]).into_iter().flatten());
        let (ok, _, stderr) = estimate_in(&dir, &args);
        assert!(ok, "{stderr}");
        assert!(stderr.contains("focal length from the sequence"), "{stderr}");
        assert_eq!(stderr.contains("the neutral face's centre"), size.is_none(), "{stderr}");
        let pose = &report(&dir.join(out))["head_pose"];
        assert_eq!(pose["kind"], "rigid, perspective", "{stderr}");
        let focal = pose["focal_px"].as_f64().unwrap();
        assert!((focal / 600.0 - 1.0).abs() < 0.25, "{out}: {focal} px");
    }
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "turning.csv", "--out", "affine", "--focal-px", "affine"]);
    assert!(ok && !stderr.contains("focal length"), "{stderr}");
    assert_eq!(report(&dir.join("affine"))["head_pose"]["kind"], "affine");
    // The 42 feature points alone hold none of the nose's and the face edge's stable points.
    let model = muscle_face::default_model().unwrap();
    let features: Vec<String> = model.features.points.iter().map(|p| p.vertex.to_string()).collect();
    let sparse = real_track(12, |_, l| features.contains(&l.split(',').nth(1).unwrap().to_string()).then(|| l.into()));
    std::fs::write(dir.join("sparse.csv"), sparse).unwrap();
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "sparse.csv", "--out", "sparse"]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("shows 0 of the nose's and the face edge's 20 stable points"), "{stderr}");
}

#[cfg(unix)]
#[test]
fn tracks_from_a_pipe_are_read_once_with_the_affine_camera() {
    let dir = scratch("pipe");
    let pipe = dir.join("tracks.csv");
    assert!(Command::new("mkfifo").arg(&pipe).status().expect("mkfifo runs").success());
    let track = real_track(12, |_, l| Some(l.into()));
    let writer = {
        let pipe = pipe.clone();
        std::thread::spawn(move || std::fs::write(pipe, track))
    };
    let (ok, _, stderr) = estimate_in(&dir, &["--tracks", "tracks.csv", "--out", "out"]);
    writer.join().unwrap().unwrap();
    assert!(ok, "{stderr}");
    assert!(stderr.contains("not a file that can be read twice"), "{stderr}");
    assert_eq!(report(&dir.join("out"))["head_pose"]["kind"], "affine");
    // Asked for, the search is refused before anything is read.
    let (ok, code, stderr) = estimate_in(&dir, &["--tracks", "tracks.csv", "--out", "auto", "--focal-px", "auto"]);
    assert!(
        !ok && code == Some(1) && stderr.contains("tracks.csv") && stderr.contains("--focal-px affine"),
        "{stderr}"
    );
    assert!(!dir.join("auto").exists());
}

#[test]
fn frames_followed_by_flow_need_the_neutral_frames_points_inside_it() {
    let dir = scratch("flow");
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    for k in 0..2 {
        image::RgbImage::from_pixel(64, 48, image::Rgb([200, 160, 140]))
            .save(dir.join(format!("frames/f{k}.png")))
            .unwrap();
    }
    std::fs::write(dir.join("neutral.csv"), "frame,index,x,y\n0,1,30,20\n0,4,100,10\n").unwrap();
    std::fs::write(dir.join("later.csv"), "frame,index,x,y\n3,1,30,20\n").unwrap();
    let (ok, code, stderr) = estimate_in(&dir, &["frames", "--tracks", "neutral.csv", "--out", "out"]);
    assert!(!ok && code == Some(1) && stderr.contains("--flow"), "{stderr}");
    let (ok, code, stderr) = estimate_in(&dir, &["frames", "--flow", "--out", "out"]);
    assert!(!ok && code == Some(2) && stderr.contains("--tracks"), "{stderr}");
    let (ok, _, stderr) = estimate_in(&dir, &["frames", "--flow", "--tracks", "later.csv", "--out", "out"]);
    assert!(!ok && stderr.contains("later.csv: no rows of the neutral frame 0"), "{stderr}");
    let (ok, _, stderr) = estimate_in(&dir, &["frames", "--flow", "--tracks", "neutral.csv", "--out", "out"]);
    assert!(!ok, "{stderr}");
    assert!(stderr.contains("vertex 4 at (100.0, 10.0) px is outside the frame (64×48 px)"), "{stderr}");
    assert!(!dir.join("out").exists());
}

#[test]
fn a_run_without_a_gpu_prints_no_error_before_it_starts() {
    if gpu::has_gpu_device_node() {
        eprintln!("notice: this machine has a GPU device node; the adapter probe may print what its driver prints");
        return;
    }
    let dir = scratch("no-gpu");
    std::fs::write(dir.join("t.csv"), real_track(3, |_, l| Some(l.into()))).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_estimate"))
        .args(["--tracks", "t.csv", "--out", "out"])
        .current_dir(&dir)
        .env_remove("MUSCLE_FACE_BACKEND")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(!stderr.contains("error"), "{stderr}");
    assert!(stderr.contains("using the CPU backend"), "{stderr}");
}

#[test]
fn synth_replaces_only_its_own_sequences_and_never_the_users_frames() {
    let dir = scratch("synth-out");
    let synth = |out: &str, extra: &[&str]| {
        let output = Command::new(env!("CARGO_BIN_EXE_synth"))
            .args(["--out", out, "--frames", "3"])
            .args(extra)
            .current_dir(&dir)
            .env("MUSCLE_FACE_BACKEND", "cpu")
            .output()
            .unwrap();
        (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned())
    };
    std::fs::create_dir_all(dir.join("recording/frames")).unwrap();
    std::fs::write(dir.join("recording/frames/frame_0000.png"), "the user's own frame").unwrap();
    let (ok, stderr) = synth("recording", &[]);
    assert!(!ok && stderr.contains("--force"), "{stderr}");
    assert_eq!(std::fs::read_to_string(dir.join("recording/frames/frame_0000.png")).unwrap(), "the user's own frame");
    for _ in 0..2 {
        let (ok, stderr) = synth("sequence", &[]);
        assert!(ok, "{stderr}");
        assert_eq!(std::fs::read_dir(dir.join("sequence/frames")).unwrap().count(), 3);
    }
}

#[test]
fn marker_frames_without_markers_are_reported_and_estimation_resumes_after_them() {
    let (whole, cut) = (scratch("markers-whole"), scratch("markers-cut"));
    sample_frames(&whole, 12);
    sample_frames(&cut, 12);
    let blank = image::RgbImage::from_pixel(640, 480, image::Rgb([190, 150, 130]));
    for k in 4..7 {
        blank.save(cut.join(format!("frame_{k:04}.png"))).unwrap();
    }
    let seen_after_the_gap = |dir: &std::path::Path| -> (serde_json::Value, Vec<u64>) {
        let out = dir.join("out");
        let (ok, stderr) = estimate(&[dir.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-frames"]);
        assert!(ok, "{stderr}");
        let report = report(&out);
        let seen = report["per_frame"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["frame"].as_u64().unwrap() >= 7)
            .map(|f| f["feature_points_seen"].as_u64().unwrap())
            .collect();
        (report, seen)
    };
    let (report, after) = seen_after_the_gap(&cut);
    assert_eq!((report["frames"].as_u64(), report["frames_missing"].as_u64()), (Some(9), Some(3)));
    let run = &report["missing_frames"][0];
    assert_eq!((run["first"].as_u64(), run["last"].as_u64()), (Some(4), Some(6)));
    // The neutral frame's matching, and how sure it is.
    let neutral = &report["neutral_markers"];
    assert_eq!((neutral["matched"].as_u64(), neutral["expected"].as_u64()), (Some(42), Some(42)), "{neutral}");
    assert!(neutral["max_residual_px"].as_f64().unwrap() < 2.0, "{neutral}");
    assert!(neutral["ambiguous_vertices"].as_array().unwrap().is_empty(), "{neutral}");
    // As many markers as in the sequence without the gap (the eyelids hide a few).
    let (_, uninterrupted) = seen_after_the_gap(&whole);
    assert_eq!(after, uninterrupted);
    assert!(after.iter().all(|&n| n >= 38), "{after:?}");
}

/// `estimate` run in `cwd` with `args` and `MUSCLE_FACE_FFMPEG` set to `ffmpeg`.
fn estimate_with_ffmpeg(cwd: &std::path::Path, ffmpeg: &std::path::Path, args: &[&str]) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_estimate"))
        .args(args)
        .current_dir(cwd)
        .env("MUSCLE_FACE_BACKEND", "cpu")
        .env(muscle_face::video::FFMPEG_VARIABLE, ffmpeg)
        .output()
        .expect("the estimate binary runs");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned())
}

/// A stand-in for ffmpeg: a script that prints the "video" it is given, which holds its
/// frames as binary PPM images already, or fails as ffmpeg does on a file it cannot read.
#[cfg(unix)]
fn stand_in_ffmpeg(dir: &std::path::Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let script = dir.join("ffmpeg");
    std::fs::write(
        &script,
        "#!/bin/sh\nwhile [ \"$1\" != \"-i\" ]; do shift; done\n\
         if head -c 2 \"$2\" | grep -q P6; then cat \"$2\"; else echo \"$2: Invalid data found when processing input\" >&2; exit 1; fi\n",
    )
    .unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    script
}

#[cfg(unix)]
#[test]
fn a_video_is_read_through_ffmpeg_as_its_frames_are_and_without_ffmpeg_says_how_to_get_it() {
    let dir = scratch("video");
    std::fs::create_dir(dir.join("frames")).unwrap();
    sample_frames(&dir.join("frames"), 3);
    let mut video = Vec::new();
    for k in 0..3 {
        let frame = image::open(dir.join(format!("frames/frame_{k:04}.png"))).unwrap().to_rgb8();
        video.extend(format!("P6\n{} {}\n255\n", frame.width(), frame.height()).into_bytes());
        video.extend_from_slice(frame.as_raw());
    }
    std::fs::write(dir.join("take.mp4"), &video).unwrap();
    let ffmpeg = stand_in_ffmpeg(&dir);

    let (ok, stderr) = estimate_with_ffmpeg(&dir, &ffmpeg, &["frames", "--out", "from-frames", "--no-frames"]);
    assert!(ok, "{stderr}");
    let (ok, stderr) = estimate_with_ffmpeg(&dir, &ffmpeg, &["take.mp4", "--out", "from-video", "--no-frames"]);
    assert!(ok, "{stderr}");
    for file in ["muscles.csv", "tracked.csv", "regenerated.csv"] {
        let (frames, video) = (dir.join("from-frames").join(file), dir.join("from-video").join(file));
        assert_eq!(std::fs::read(frames).unwrap(), std::fs::read(video).unwrap(), "{file}");
    }
    assert_eq!(report(&dir.join("from-video"))["frames"], 3);

    std::fs::write(dir.join("broken.mov"), b"not a video").unwrap();
    let (ok, stderr) = estimate_with_ffmpeg(&dir, &ffmpeg, &["broken.mov", "--out", "broken"]);
    assert!(!ok && stderr.contains("broken.mov: ffmpeg could not decode it"), "{stderr}");
    assert!(stderr.contains("Invalid data found"), "ffmpeg's own words are passed on: {stderr}");
    assert!(!dir.join("broken").exists());

    let (ok, stderr) = estimate_with_ffmpeg(&dir, &dir.join("no-ffmpeg-here"), &["take.mp4", "--out", "none"]);
    assert!(!ok && stderr.contains("take.mp4: a video is decoded by ffmpeg"), "{stderr}");
    assert!(stderr.contains("apt-get install ffmpeg") && stderr.contains("frames/%05d.png"), "{stderr}");
    assert!(!dir.join("none").exists());
}

/// The landmark fixture's four real frames copied into `dir` as frame_0.png…, with `blank`
/// frames (no face) put in at those positions.
fn landmark_frames(dir: &std::path::Path, blank: &[usize]) -> usize {
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/landmarks/tests/fixtures/single_face");
    let mut real = (0..4).map(|k| image::open(fixture.join(format!("frame_{k:04}.png"))).unwrap().to_rgb8());
    let count = 4 + blank.len();
    for k in 0..count {
        let image = if blank.contains(&k) {
            image::RgbImage::from_pixel(300, 300, image::Rgb([200, 160, 140]))
        } else {
            real.next().unwrap()
        };
        image.save(dir.join(format!("frame_{k}.png"))).unwrap();
    }
    count
}

/// A tracks CSV's points by frame and landmark.
fn read_tracks(path: &std::path::Path) -> std::collections::BTreeMap<(usize, usize), (f32, f32)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.starts_with("frame,index,x,y\n"), "{}", path.display());
    text.lines()
        .skip(1)
        .map(|line| {
            let v: Vec<&str> = line.split(',').collect();
            ((v[0].parse().unwrap(), v[1].parse().unwrap()), (v[2].parse().unwrap(), v[3].parse().unwrap()))
        })
        .collect()
}

#[test]
fn landmarks_only_writes_mediapipes_landmarks_of_frames_without_markers() {
    // Measured: 0.02–0.13 px from MediaPipe's video mode on these frames.
    let dir = scratch("landmarks-only");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    landmark_frames(&frames, &[]);
    let out = dir.join("out");
    let args = [frames.to_str().unwrap(), "--landmarks-only", "--no-landmark-filter", "--out", out.to_str().unwrap()];
    let (ok, stderr) = estimate(&args);
    assert!(ok, "{stderr}");
    let ours = read_tracks(&out.join("landmarks.csv"));
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/landmarks/tests/fixtures/single_face");
    let theirs = read_tracks(&fixture.join("tracked.csv"));
    assert_eq!(ours.len(), 4 * 468, "every frame's 468 landmarks");
    let mean = ours
        .iter()
        .map(|(key, (x, y))| {
            let (u, v) = theirs[key];
            ((x - u).powi(2) + (y - v).powi(2)).sqrt()
        })
        .sum::<f32>()
        / ours.len() as f32;
    assert!(mean < 0.5, "{mean} px from MediaPipe's video mode");
    assert!(!out.join("muscles.csv").exists(), "nothing estimated");
}

#[test]
fn landmarks_estimate_frames_without_markers_and_report_a_frame_without_a_face() {
    let dir = scratch("landmarks");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let count = landmark_frames(&frames, &[2]);
    let out = dir.join("out");
    let (ok, stderr) =
        estimate(&[frames.to_str().unwrap(), "--landmarks", "--no-frames", "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    let summary = report(&out);
    let run = &summary["missing_frames"][0];
    assert_eq!((run["first"].as_u64(), run["last"].as_u64()), (Some(2), Some(2)), "{summary}");
    assert!(run["reason"].as_str().unwrap().contains("no face"), "{run}");
    let landmarks = read_tracks(&out.join("landmarks.csv"));
    assert_eq!(landmarks.len(), (count - 1) * 468);
    assert!(!landmarks.keys().any(|&(frame, _)| frame == 2), "the blank frame has no landmarks");
    assert_eq!(std::fs::read(out.join("landmarks.csv")).unwrap(), std::fs::read(out.join("tracked.csv")).unwrap());
    let muscles = std::fs::read_to_string(out.join("muscles.csv")).unwrap();
    assert_eq!(muscles.lines().count(), 1 + count - 1, "a row for each frame with a face");
    // Asked to, the frames' landmarks are found first to look for the camera's focal length;
    // these few frames of a still head do not tell it, and the run says so and goes on.
    let auto = dir.join("auto");
    let (ok, stderr) = estimate(&[
        frames.to_str().unwrap(),
        "--landmarks",
        "--focal-px",
        "auto",
        "--no-frames",
        "--out",
        auto.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("every frame's landmarks first"), "{stderr}");
    let kind = &report(&auto)["head_pose"]["kind"];
    if stderr.contains("focal length from the sequence") {
        assert_eq!(kind, "rigid, perspective", "{stderr}");
    } else {
        assert!(stderr.contains("does not tell the focal length"), "{stderr}");
        assert_eq!(kind, "affine");
    }
}

#[test]
fn frames_whose_neutral_frame_shows_no_markers_are_estimated_from_the_face_landmarks() {
    let dir = scratch("no-markers");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let count = landmark_frames(&frames, &[]);
    let out = dir.join("out");
    let (ok, stderr) = estimate(&[frames.to_str().unwrap(), "--no-frames", "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("shows no markers"), "the switch is said: {stderr}");
    assert_eq!(read_tracks(&out.join("landmarks.csv")).len(), count * 468);
}
