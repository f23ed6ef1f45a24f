//! The landmarks of a folder of PNG/JPEG frames (name order), both ways: the detector on every
//! frame (`OUT/static.csv`) and tracked from frame to frame with the filter off
//! (`OUT/tracked.csv`), as tracks CSV; then the time a frame of each, for
//! `tools/landmarks_vs_mediapipe.py compare FRAMES OUT/static.csv OUT/tracked.csv`.
//!
//! `cargo run --release -p landmarks --example landmarks_of_frames -- FRAMES_DIR OUT_DIR`

use landmarks::{Networks, RgbFrame, Tracker, TrackerParams};
use std::time::Instant;

const DETECTOR: &[u8] = include_bytes!("../../../assets/mediapipe/face_detection_short_range.tflite");
const LANDMARKER: &[u8] = include_bytes!("../../../assets/mediapipe/face_landmark.tflite");

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [frames_dir, out_dir] = args.as_slice() else {
        return Err("usage: landmarks_of_frames FRAMES_DIR OUT_DIR".into());
    };
    let mut names: Vec<_> = std::fs::read_dir(frames_dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| ["png", "jpg", "jpeg"].contains(&x.to_string_lossy().to_lowercase().as_str()))
        })
        .collect();
    names.sort();
    let images: Vec<image::RgbImage> =
        names.iter().map(|p| image::open(p).map(|i| i.to_rgb8())).collect::<Result<_, _>>()?;
    let networks = std::sync::Arc::new(Networks::from_tflite(DETECTOR, LANDMARKER)?);
    std::fs::create_dir_all(out_dir)?;
    for (name, detect_every_frame) in [("static.csv", true), ("tracked.csv", false)] {
        let mut tracker = Tracker::new(
            networks.clone(),
            TrackerParams { detect_every_frame, filter: None, ..TrackerParams::default() },
        );
        let mut csv = String::from("frame,index,x,y\n");
        let mut times_ms = Vec::new();
        let (mut detections, mut faceless) = (0, 0);
        for (k, image) in images.iter().enumerate() {
            let frame =
                RgbFrame { width: image.width() as usize, height: image.height() as usize, rgb: image.as_raw() };
            let started = Instant::now();
            let result = tracker.track(frame, k as f32 / 30.0)?;
            times_ms.push(started.elapsed().as_secs_f64() * 1e3);
            detections += usize::from(result.detected);
            let Some(face) = result.face else {
                faceless += 1;
                continue;
            };
            for (i, p) in face.points_px.iter().enumerate() {
                csv += &format!("{k},{i},{:.4},{:.4}\n", p[0], p[1]);
            }
        }
        let path = std::path::Path::new(out_dir).join(name);
        std::fs::write(path.with_extension("csv.tmp"), csv)?;
        std::fs::rename(path.with_extension("csv.tmp"), &path)?;
        times_ms.sort_by(f64::total_cmp);
        println!(
            "{name}: {} frames, detector run on {detections}, no face on {faceless}; {:.2} ms a frame (median), {:.2} ms mean",
            images.len(),
            times_ms[times_ms.len() / 2],
            times_ms.iter().sum::<f64>() / times_ms.len() as f64
        );
    }
    Ok(())
}
