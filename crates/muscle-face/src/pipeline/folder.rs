//! An [`Estimation`] written to an output folder: `muscles.csv`, `aus.csv` (action-unit
//! intensities in OpenFace's columns, see [`crate::aus`]), `tracked.csv` (also as
//! `landmarks.csv` when the points are the face landmarks the run found), `regenerated.csv`,
//! `report.json`, and for marker frames `frames/` (the regenerated face
//! textured with the neutral frame, and side by side with the input). Everything is written
//! into a staging folder and renamed into place when the run succeeds (see
//! [`crate::output::Staging`]).

use super::{Estimation, Event, Progress};
use crate::frames::{self, WorkingFrame};
use crate::output::{ESTIMATE_SCHEMA, OutputFile, PngEffort, Staging};
use crate::tracks::{self, FramePoints};
use anyhow::{Context, Result, bail};
use glam::Vec2;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// How frames without enough points appear in muscles.csv.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissingRows {
    /// Their rows are left out.
    Omit,
    /// Their rows hold the frame number and empty values.
    Mark,
}

/// Where and what to write.
#[derive(Clone, Debug)]
pub struct OutputOptions {
    /// The output folder: written whole when the run succeeds; an existing folder is replaced
    /// only if it is empty or an earlier result.
    pub out_dir: PathBuf,
    /// Replace the output folder even if it holds files that are not an earlier result (never
    /// an output that is or holds the input).
    pub force: bool,
    /// How frames without enough points appear in muscles.csv (report.json lists them either
    /// way).
    pub missing_rows: MissingRows,
    /// Write the regenerated frames (marker input only; the estimation must keep its images,
    /// see [`super::ReadOptions::keep_images`]).
    pub write_frames: bool,
}

/// One estimated frame's row of the report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRow {
    /// Frame number.
    pub frame: usize,
    /// Mean distance between measured and regenerated feature points (px).
    pub feature_error_px: f32,
    /// Feature points measured in it.
    pub feature_points_seen: usize,
    /// Points the tracking followed (or the input gave) in it, of every vertex.
    pub points_followed: usize,
    /// Solver steps taken.
    pub solver_steps: u32,
}

/// A contraction (or jaw opening) this close to 1 counts as the model's full reach: the
/// estimate is bounded there, so a face that moves further is regenerated short of it.
pub const FULL_CONTRACTION: f32 = 0.99;

/// Per muscle of `face`'s layout and the jaw (named as in `muscles.csv`), how many of
/// `vectors` hold it at [`FULL_CONTRACTION`] or more: most first, ties in layout order, those
/// that never reach it left out.
pub fn frames_at_full_contraction<'a>(
    face: &face::Face,
    vectors: impl IntoIterator<Item = &'a face::MuscleVector>,
) -> Vec<(String, usize)> {
    let names: Vec<&str> = tracks::muscle_columns(face).collect();
    let mut counts = vec![0usize; names.len()];
    for vector in vectors {
        for (count, c) in counts.iter_mut().zip(vector.values()) {
            *count += usize::from(c >= FULL_CONTRACTION);
        }
    }
    let mut full: Vec<(String, usize)> =
        names.iter().zip(counts).filter(|(_, n)| *n > 0).map(|(name, n)| (name.to_string(), n)).collect();
    full.sort_by_key(|(_, frames)| std::cmp::Reverse(*frames));
    full
}

/// Frames that were not estimated, as runs of consecutive frames with one reason.
#[derive(Clone, Debug, Default)]
pub struct MissingFrames {
    /// (first, last, reason), in frame order.
    pub runs: Vec<(usize, usize, String)>,
    /// Frames in all the runs.
    pub count: usize,
}

impl MissingFrames {
    fn add(&mut self, first: usize, last: usize, reason: String) {
        self.count += last - first + 1;
        match self.runs.last_mut() {
            Some(run) if run.1 + 1 == first && run.2 == reason => run.1 = last,
            _ => self.runs.push((first, last, reason)),
        }
    }

    fn json(&self) -> serde_json::Value {
        self.runs.iter().map(|(a, b, r)| serde_json::json!({"first": a, "last": b, "reason": r})).collect()
    }
}

/// What a written run measured.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The folder written.
    pub out_dir: PathBuf,
    /// Per estimated frame, in order.
    pub rows: Vec<FrameRow>,
    /// The mean of the rows' feature-point errors (px).
    pub mean_feature_error_px: f32,
    /// Frames not estimated.
    pub missing: MissingFrames,
    /// Frames estimated but not to be trusted, with why (see [`super::unreliable_frames`]).
    pub unreliable: Vec<(usize, String)>,
    /// Seconds spent estimating and writing the frames.
    pub frames_s: f64,
    /// Whether `frames/` was written.
    pub wrote_frames: bool,
    /// Whether `landmarks.csv` was written.
    pub wrote_landmarks: bool,
    /// [`frames_at_full_contraction`] of the rows.
    pub at_full_contraction: Vec<(String, usize)>,
}

/// The landmarks MediaPipe's models found in frames without markers, as tracks CSV.
pub const LANDMARKS_CSV: &str = "landmarks.csv";

/// The run's CSV files, staged.
struct Outputs {
    muscles: OutputFile,
    aus: OutputFile,
    au_map: crate::aus::AuMap,
    /// Frames per second, for the action units' timestamps.
    fps: f64,
    tracked: OutputFile,
    regenerated: OutputFile,
    muscle_columns: usize,
    missing_rows: MissingRows,
    /// Every estimated frame's muscle vector, in order, for the report.
    estimated_vectors: Vec<face::MuscleVector>,
}

impl Outputs {
    /// The rows of a frame that was not estimated: in muscles.csv when marked, and the points
    /// it did have in tracked.csv.
    fn write_missing(&mut self, frame: usize, points: &FramePoints) -> Result<()> {
        // As OpenFace does for a frame without a face: a row with `success` 0.
        self.aus.write_all(self.au_map.csv_row(frame, frame as f64 / self.fps, None).as_bytes())?;
        if self.missing_rows == MissingRows::Mark {
            self.muscles.write_all(format!("{frame}{}\n", ",".repeat(self.muscle_columns)).as_bytes())?;
        }
        let tracked = points.points_px.iter().map(|(&v, &p)| (v, Some(p)));
        self.tracked.write_all(tracks::tracks_csv_rows(frame, tracked).as_bytes())
    }
}

/// One frame's CSV rows, made before they are written.
struct FrameOutput {
    muscles: face::MuscleVector,
    muscles_row: String,
    aus_row: String,
    tracked_rows: String,
    regenerated_rows: String,
}

/// Runs `estimation` to its end, writing its results into `options.out_dir`; `started` is
/// when the run began, for the report's total time.
pub fn write_folder(
    mut estimation: Estimation,
    options: &OutputOptions,
    progress: &mut dyn Progress,
    started: Instant,
) -> Result<Summary> {
    let out_dir = &options.out_dir;
    let input_paths: Vec<&std::path::Path> = estimation.input().paths.iter().map(PathBuf::as_path).collect();
    let staging = Staging::new(out_dir, &input_paths, options.force, ESTIMATE_SCHEMA)?;
    let model = estimation.sequence().model().clone();
    let mut outputs = Outputs {
        muscles: staging.create("muscles.csv")?,
        aus: staging.create("aus.csv")?,
        au_map: crate::aus::AuMap::new(&model.face.layout),
        fps: f64::from(estimation.sequence().params().fps),
        tracked: staging.create("tracked.csv")?,
        regenerated: staging.create("regenerated.csv")?,
        muscle_columns: model.face.layout.muscles.len() + 1,
        missing_rows: options.missing_rows,
        estimated_vectors: Vec::new(),
    };
    outputs.muscles.write_all(tracks::muscle_csv_header(&model.face).as_bytes())?;
    outputs.aus.write_all(outputs.au_map.csv_header().as_bytes())?;
    outputs.tracked.write_all(tracks::TRACKS_CSV_HEADER.as_bytes())?;
    outputs.regenerated.write_all(tracks::TRACKS_CSV_HEADER.as_bytes())?;
    // Marker input paints the regenerated face textured with the neutral frame.
    let painter = estimation.neutral_image().filter(|_| options.write_frames).map(|neutral| Painter {
        texture: neutral.image.clone(),
        scale: neutral.scale,
        depth: model.face.tissue.surface.positions_cm.iter().map(|p| p[2]).collect(),
        texture_px: estimation.sequence().neutral_image_px().iter().map(|p| p.map(|p| p * neutral.scale)).collect(),
        triangles: &model.face.tissue.surface.triangles,
    });
    if painter.is_some() {
        staging.create_dir("frames")?;
    }

    progress.start(estimation.remaining());
    let (mut rows, mut missing) = (Vec::new(), MissingFrames::default());
    let solve_started = Instant::now();
    let stop = |progress: &dyn Progress| -> Result<()> {
        if progress.should_stop() {
            bail!("interrupted: nothing was written to {}", out_dir.display());
        }
        Ok(())
    };
    loop {
        stop(progress)?;
        let Some(events) = estimation.next_events()? else { break };
        let mut estimated = Vec::new();
        for event in events {
            match event {
                Event::Estimated { points, result, image } => estimated.push((points, result, image)),
                Event::Missing { first, last, reason, points } => {
                    write_estimated(&mut estimated, &mut outputs, &staging, painter.as_ref(), &mut rows, progress)?;
                    let none = FramePoints::default();
                    for frame in first..=last {
                        outputs.write_missing(frame, points.as_ref().unwrap_or(&none))?;
                    }
                    if points.is_some() {
                        progress.advance(1);
                    }
                    missing.add(first, last, reason);
                }
            }
        }
        write_estimated(&mut estimated, &mut outputs, &staging, painter.as_ref(), &mut rows, progress)?;
    }
    progress.finish();
    let frames_s = solve_started.elapsed().as_secs_f64();
    outputs.muscles.finish()?;
    outputs.aus.finish()?;
    outputs.tracked.finish()?;
    outputs.regenerated.finish()?;
    if estimation.finds_landmarks() {
        // The landmarks found, under the name `estimate --landmarks-only` gives them.
        let (from, to) = (staging.path("tracked.csv"), staging.path(LANDMARKS_CSV));
        std::fs::copy(&from, &to).with_context(|| format!("cannot copy {} to {}", from.display(), to.display()))?;
    }

    let input_name = &estimation.input().name;
    if rows.is_empty() {
        bail!("{input_name}: no frame had enough points to be estimated ({} frames without)", missing.count);
    }
    let mean_feature_error_px = rows.iter().map(|r| r.feature_error_px).sum::<f32>() / rows.len() as f32;
    let sequence = estimation.sequence();
    let (fit, params) = (sequence.fit(), sequence.params());
    let followed: Vec<(usize, usize, f32)> =
        rows.iter().map(|r| (r.frame, r.points_followed, r.feature_error_px)).collect();
    let unreliable = super::unreliable_frames(&followed, fit.points);
    let at_full_contraction = frames_at_full_contraction(&model.face, &outputs.estimated_vectors);
    let report = serde_json::json!({
        "schema": ESTIMATE_SCHEMA,
        "input": input_name,
        "frames": rows.len(),
        "neutral_frame": params.neutral_frame,
        "frames_before_neutral_ignored": estimation.frames_before_neutral(),
        "backend": sequence.backend_name(),
        "neutral_fit": {
            "points": fit.points,
            "missing_feature_points": fit.missing_feature_points,
            "interpolated_feature_points": fit.interpolated_feature_points,
            "similarity_residual_px": fit.similarity_residual_px,
            "affine_residual_px": fit.affine_residual_px,
        },
        "mean_feature_point_error_px": mean_feature_error_px,
        "per_frame": rows.iter().map(|r| serde_json::json!({"frame": r.frame, "feature_point_error_px": r.feature_error_px, "feature_points_seen": r.feature_points_seen, "points_followed": r.points_followed, "solver_steps": r.solver_steps})).collect::<Vec<_>>(),
        "frames_missing": missing.count,
        "missing_frames": missing.json(),
        "unreliable_frames": unreliable.iter().map(|(frame, reason)| serde_json::json!({"frame": frame, "reason": reason})).collect::<Vec<_>>(),
        "missing_rows": match options.missing_rows { MissingRows::Omit => "omitted", MissingRows::Mark => "marked" },
        "marker_reacquisitions": estimation.marker_reacquisitions(),
        "neutral_markers": estimation.neutral_match().map(|m| {
            let (mean, max) = m.residual_summary_px();
            serde_json::json!({
                "matched": m.matched,
                "expected": m.expected,
                "mean_residual_px": mean,
                "max_residual_px": max,
                "ambiguous_vertices": m.ambiguous,
                "swapped": m.swapped,
            })
        }),
        "seconds": {"total": started.elapsed().as_secs_f64(), "frames": frames_s},
        "frames_per_second": rows.len() as f64 / frames_s.max(1e-9),
        "smoothing": params.smoothing.is_some(),
        "refined": params.refinement.is_some(),
        "refine_passes": params.refinement.map_or(0, |r| r.passes),
        "head_pose": match params.focal_px.zip(params.principal_px) {
            Some((focal_px, principal_px)) => serde_json::json!({"kind": "rigid, perspective", "focal_px": focal_px, "principal_px": principal_px}),
            None => serde_json::json!({"kind": "affine"}),
        },
        "skipped_frames": estimation.skipped_frames(),
        "action_units": outputs.au_map.units.iter().map(|(unit, _)| unit.column).collect::<Vec<_>>(),
        "frames_at_full_contraction": at_full_contraction.iter().map(|(name, n)| (name.clone(), serde_json::json!(n))).collect::<serde_json::Map<_, _>>(),
    });
    staging.write("report.json", serde_json::to_string_pretty(&report)?.as_bytes())?;
    stop(progress)?;
    staging.commit()?;
    Ok(Summary {
        out_dir: out_dir.clone(),
        rows,
        mean_feature_error_px,
        missing,
        unreliable,
        frames_s,
        wrote_frames: painter.is_some(),
        wrote_landmarks: estimation.finds_landmarks(),
        at_full_contraction,
    })
}

/// Writes the rows and regenerated frames of `estimated` (emptying it).
fn write_estimated(
    estimated: &mut Vec<(FramePoints, crate::estimate::FrameResult, Option<WorkingFrame>)>,
    outputs: &mut Outputs,
    staging: &Staging,
    painter: Option<&Painter>,
    rows: &mut Vec<FrameRow>,
    progress: &mut dyn Progress,
) -> Result<()> {
    if estimated.is_empty() {
        return Ok(());
    }
    // Each frame's rows are made, and its images painted and written, in parallel; the rows
    // are then written in order.
    let made = estimated
        .par_drain(..)
        .map(|(points, result, input_image)| -> Result<(FrameOutput, FrameRow)> {
            if let (Some(painter), Some(input)) = (painter, &input_image) {
                let (regenerated_png, side_by_side_png) = painter.paint(&input.image, &result.regenerated_px)?;
                staging.write(&format!("frames/regenerated_{:04}.png", result.frame), &regenerated_png)?;
                staging.write(&format!("frames/side_by_side_{:04}.png", result.frame), &side_by_side_png)?;
            }
            let tracked = points.points_px.iter().map(|(&v, &p)| (v, Some(p)));
            let regenerated = (0u32..).zip(result.regenerated_px.iter().map(|p| p.map(|p| p.to_array())));
            let timestamp_s = points.frame as f64 / outputs.fps;
            let output = FrameOutput {
                muscles: result.muscles.clone(),
                muscles_row: tracks::muscle_csv_row(points.frame, &result.muscles),
                aus_row: outputs.au_map.csv_row(points.frame, timestamp_s, Some(&result.muscles)),
                tracked_rows: tracks::tracks_csv_rows(points.frame, tracked),
                regenerated_rows: tracks::tracks_csv_rows(points.frame, regenerated),
            };
            let row = FrameRow {
                frame: result.frame,
                feature_error_px: result.feature_error_px,
                feature_points_seen: result.feature_points_seen,
                points_followed: points.points_px.len(),
                solver_steps: result.solver_steps,
            };
            Ok((output, row))
        })
        .collect::<Result<Vec<_>>>()?;
    for (output, row) in made {
        outputs.muscles.write_all(output.muscles_row.as_bytes())?;
        outputs.estimated_vectors.push(output.muscles);
        outputs.aus.write_all(output.aus_row.as_bytes())?;
        outputs.tracked.write_all(output.tracked_rows.as_bytes())?;
        outputs.regenerated.write_all(output.regenerated_rows.as_bytes())?;
        rows.push(row);
        progress.advance(1);
    }
    Ok(())
}

/// Paints the regenerated face textured with the neutral frame, at the frames' working size.
struct Painter<'a> {
    texture: image::RgbImage,
    /// Working pixels per original pixel.
    scale: f32,
    depth: Vec<f32>,
    /// Where each vertex lies on the neutral frame (working px).
    texture_px: Vec<Option<Vec2>>,
    triangles: &'a [[u32; 3]],
}

impl Painter<'_> {
    /// The regenerated frame (painted over the input, so what the face does not cover is the
    /// scene as it is now) and the input beside it, as PNG files.
    /// `regenerated_px` in the original frame's pixels.
    fn paint(&self, input: &image::RgbImage, regenerated_px: &[Option<Vec2>]) -> Result<(Vec<u8>, Vec<u8>)> {
        let regenerated_px: Vec<Option<Vec2>> = regenerated_px.iter().map(|p| p.map(|p| p * self.scale)).collect();
        let mut canvas = input.clone();
        frames::paint_face(&mut canvas, &self.texture, self.triangles, &self.depth, &self.texture_px, &regenerated_px);
        let mut side = image::RgbImage::new(2 * input.width(), input.height());
        image::imageops::replace(&mut side, input, 0, 0);
        image::imageops::replace(&mut side, &canvas, input.width() as i64, 0);
        Ok((fast_png(&canvas)?, fast_png(&side)?))
    }
}

/// A regenerated frame as PNG, quickly (a run writes many).
fn fast_png(image: &image::RgbImage) -> Result<Vec<u8>> {
    let colour = image::ExtendedColorType::Rgb8;
    Ok(crate::output::png_bytes(image.as_raw(), image.width(), image.height(), colour, PngEffort::Fast)?)
}
