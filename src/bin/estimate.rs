//! Estimates muscle contractions from a face sequence and regenerates the face from them.
//!
//! Inputs (one of):
//! * a folder (its PNG/JPEG files in natural name order) or a glob of frames with coloured
//!   markers stuck on the feature points (`cargo run --release --bin render -- --placement-chart`
//!   shows where);
//! * `--tracks FILE`: 2D tracks, CSV `frame,index,x,y` (px, origin top-left, y down; index =
//!   mesh vertex = MediaPipe landmark for the default face), e.g. MediaPipe Face Mesh output;
//! * `--openface FILE`: OpenFace 2.0 CSV (`x_0..x_67`, `y_0..y_67`).
//!
//! With no input it runs on the shipped real landmark track.
//!
//! Outputs in `--out`: `muscles.csv`, `tracked.csv`, `regenerated.csv`, `report.json`, and for
//! image input `frames/` (regenerated face textured with the neutral frame, and side by side
//! with the input). Everything is written to a temporary folder first and renamed into place.

use anyhow::{Context, Result, bail};
use clap::Parser;
use muscle_face::estimate::{FrameInput, Model, OneEuroParams, Sequence};
use muscle_face::output::{OutputFile, Staging};
use muscle_face::tracks::{FramePoints, ReadLimits, TracksReader, read_openface};
use muscle_face::{frames, tracks};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Frames estimated together: their tissue settles run as one batch over the threads.
const FRAMES_PER_BATCH: usize = 16;

#[derive(Parser, Debug)]
#[command(
    about = "Estimate facial muscle contractions from a face sequence and regenerate the face",
    long_about = "Estimate facial muscle contractions from a face sequence and regenerate the face.\n\n\
    Input formats:\n  FRAMES      a folder of PNG/JPEG frames (natural name order; other files ignored) or a glob, with green markers on the feature points\n  \
    --tracks    CSV with header frame,index,x,y (px, origin top-left, y down; index = mesh vertex = MediaPipe landmark)\n  \
    --openface  OpenFace 2.0 CSV (x_0..x_67, y_0..y_67)\n\n\
    Frame 0 (or --neutral N) must show the neutral face. Without any input, the shipped real landmark track is used."
)]
struct Args {
    /// A folder or glob of PNG/JPEG frames with markers.
    frames: Option<String>,
    /// 2D tracks CSV (`frame,index,x,y`) instead of images.
    #[arg(long, conflicts_with_all = ["frames", "openface"])]
    tracks: Option<PathBuf>,
    /// OpenFace 2.0 CSV instead of images.
    #[arg(long, conflicts_with_all = ["frames", "tracks"])]
    openface: Option<PathBuf>,
    /// Output folder, default out/<input name>. Written whole when the run succeeds; an
    /// existing folder is replaced only if it is empty or an earlier result.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output folder even if it holds files that are not an earlier result (never
    /// an output that is or holds the input).
    #[arg(long)]
    force: bool,
    /// The largest gap of frame numbers allowed in a tracks file; a larger one is taken for a
    /// typo and stops the run.
    #[arg(long, default_value_t = tracks::DEFAULT_MAX_GAP_FRAMES, allow_negative_numbers = true)]
    max_gap: usize,
    /// How frames without enough points (absent from the input, too few landmarks or markers,
    /// OpenFace's failures) appear in muscles.csv: `omit` leaves their rows out, `mark` writes
    /// the frame number with empty values. Either way report.json lists them.
    #[arg(long, value_enum, default_value_t = MissingRows::Omit)]
    missing: MissingRows,
    /// OpenFace rows with a lower `confidence` are frames without points.
    #[arg(
        long,
        default_value_t = tracks::DEFAULT_MIN_OPENFACE_CONFIDENCE,
        value_parser = parse_fraction,
        allow_negative_numbers = true
    )]
    min_confidence: f32,
    /// The frame that shows the neutral face.
    #[arg(long, default_value_t = 0)]
    neutral: usize,
    /// Smooth the muscle curves with a One-Euro filter.
    #[arg(long)]
    smooth: bool,
    /// Take the region networks' estimate as it is, as the paper does, instead of refining it
    /// against the measured points (faster, about twice the feature-point error).
    #[arg(long)]
    network_only: bool,
    /// Frames per second of the input (for the filter's time constants and the report).
    #[arg(long, default_value_t = 30.0, value_parser = parse_fps, allow_negative_numbers = true)]
    fps: f32,
    /// Image size WIDTHxHEIGHT of the tracks' source video: points outside it are errors.
    #[arg(long, value_parser = parse_size)]
    image_size: Option<[u32; 2]>,
    /// Solver backend: auto, cpu or gpu (overrides MUSCLE_FACE_BACKEND).
    #[arg(long)]
    backend: Option<String>,
    /// Print every frame's row in the table (default: at most 40 rows and the mean).
    #[arg(long)]
    all_rows: bool,
    /// Skip frames that cannot be read instead of stopping (they are listed in the report).
    #[arg(long)]
    skip_bad_frames: bool,
    /// Do not write the regenerated frames (image input only).
    #[arg(long)]
    no_frames: bool,
}

/// How frames without enough points appear in muscles.csv.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MissingRows {
    /// Their rows are left out.
    Omit,
    /// Their rows hold the frame number and empty values.
    Mark,
}

/// The largest image side `--image-size` takes (px).
const MAX_IMAGE_SIDE_PX: u32 = 100_000;

fn parse_size(text: &str) -> Result<[u32; 2], String> {
    let (w, h) = text.split_once('x').ok_or("expected WIDTHxHEIGHT, e.g. 640x360")?;
    let side = |t: &str, name: &str| -> Result<u32, String> {
        match t.trim().parse::<u32>() {
            Ok(v) if (1..=MAX_IMAGE_SIDE_PX).contains(&v) => Ok(v),
            _ => Err(format!("the {name} '{t}' is not a whole number of pixels from 1 to {MAX_IMAGE_SIDE_PX}")),
        }
    };
    Ok([side(w, "width")?, side(h, "height")?])
}

fn parse_fps(text: &str) -> Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 100_000.0 => Ok(v),
        _ => Err(format!("'{text}' is not a frame rate: give frames per second above 0, e.g. 30")),
    }
}

fn parse_fraction(text: &str) -> Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("'{text}' is not a confidence from 0 to 1")),
    }
}

fn main() {
    muscle_face::output::catch_interrupts();
    if let Err(error) = run() {
        eprintln!("error: {error:#}");
        std::process::exit(if muscle_face::output::interrupted() { 130 } else { 1 });
    }
}

/// One frame's CSV rows, made before they are written.
struct FrameOutput {
    muscles_row: String,
    tracked_rows: String,
    regenerated_rows: String,
}

/// Frames of coloured markers, tracked from the neutral frame on.
struct MarkerSource {
    paths: Vec<PathBuf>,
    next: usize,
    size: Option<(u32, u32)>,
    tracking: frames::MarkerTracking,
    skip_bad_frames: bool,
    skipped: Vec<String>,
    /// The last frame read at its working size, for painting.
    current: Option<frames::WorkingFrame>,
}

impl MarkerSource {
    fn read(&mut self) -> Result<Option<(usize, image::RgbImage)>> {
        while self.next < self.paths.len() {
            let k = self.next;
            self.next += 1;
            match frames::read_frame(&self.paths[k], k) {
                Ok(image) => {
                    let size = (image.width(), image.height());
                    if let Some(first) = self.size
                        && first != size
                    {
                        bail!(
                            "frame {k} ({}): {}×{} px, but the first frame is {}×{} px; all frames must have one size",
                            self.paths[k].display(),
                            size.0,
                            size.1,
                            first.0,
                            first.1
                        );
                    }
                    self.size = Some(size);
                    return Ok(Some((k, image)));
                }
                Err(error) if self.skip_bad_frames => {
                    eprintln!("warning: skipping {error:#}");
                    self.skipped.push(format!("{error:#}"));
                }
                Err(error) => return Err(error.context("use --skip-bad-frames to go on without it")),
            }
        }
        Ok(None)
    }

    fn next_frame(&mut self) -> Result<Option<FramePoints>> {
        let Some((k, image)) = self.read()? else { return Ok(None) };
        let working = frames::WorkingFrame::new(image);
        let image = &working.image;
        let view = markers::RgbView::new(image.width() as usize, image.height() as usize, image.as_raw())?;
        let tracked = self.tracking.track(view).with_context(|| format!("frame {k} ({})", self.paths[k].display()))?;
        let points_px = tracked.into_iter().map(|(v, p)| (v, p.map(|c| c / working.scale))).collect();
        self.current = Some(working);
        Ok(Some(FramePoints { frame: k, points_px, missing_reason: None }))
    }
}

enum Source {
    Tracks(TracksReader),
    Frames(std::vec::IntoIter<FramePoints>),
    Markers(Box<MarkerSource>),
}

impl Source {
    fn next(&mut self) -> Result<Option<FramePoints>> {
        match self {
            Source::Tracks(reader) => Ok(reader.next_frame()?),
            Source::Frames(frames) => Ok(frames.next()),
            Source::Markers(source) => source.next_frame(),
        }
    }

    fn image(&self) -> Option<&frames::WorkingFrame> {
        match self {
            Source::Markers(source) => source.current.as_ref(),
            _ => None,
        }
    }

    /// How many frames are left to read, when it is known (a tracks file is streamed).
    fn remaining(&self) -> Option<usize> {
        match self {
            Source::Tracks(_) => None,
            Source::Frames(frames) => Some(frames.len()),
            Source::Markers(source) => Some(source.paths.len() - source.next),
        }
    }
}

/// Frames that were not estimated, as runs of consecutive frames with one reason.
#[derive(Debug, Default)]
struct MissingFrames {
    runs: Vec<(usize, usize, String)>,
    count: usize,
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

/// The run's output files, staged.
struct Outputs {
    muscles: OutputFile,
    tracked: OutputFile,
    regenerated: OutputFile,
    muscle_columns: usize,
    missing_rows: MissingRows,
}

impl Outputs {
    /// The rows of a frame that was not estimated: in muscles.csv when marked, and the points
    /// it did have in tracked.csv.
    fn write_missing(&mut self, frame: usize, points: &FramePoints) -> Result<()> {
        if self.missing_rows == MissingRows::Mark {
            self.muscles.write_all(format!("{frame}{}\n", ",".repeat(self.muscle_columns)).as_bytes())?;
        }
        let tracked = points.points_px.iter().map(|(&v, &p)| (v, Some(p)));
        self.tracked.write_all(tracks::tracks_csv_rows(frame, tracked).as_bytes())
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    let request = match &args.backend {
        Some(backend) => gpu::BackendRequest::parse(backend)?,
        None => gpu::BackendRequest::from_env()?,
    };
    run_with(args, request)
}

fn run_with(args: Args, request: gpu::BackendRequest) -> Result<()> {
    let started = Instant::now();
    let face = muscle_face::default_face()?;
    let features = muscle_face::default_feature_points(&face)?;
    let estimator = muscle_face::load_estimator(&face, &features)?;
    let camera = muscle_face::default_camera()?;
    let vertex_count = face.tissue.surface_count();
    let limits =
        ReadLimits { image_size_px: args.image_size, max_gap_frames: args.max_gap, ..ReadLimits::new(vertex_count) };

    let (mut source, input_name, default_out, inputs) = if let Some(path) = &args.tracks {
        (
            Source::Tracks(TracksReader::open(path, limits)?),
            path.display().to_string(),
            stem_out(path),
            vec![path.clone()],
        )
    } else if let Some(path) = &args.openface {
        let frames = read_openface(path, limits, args.min_confidence)?;
        (Source::Frames(frames.into_iter()), path.display().to_string(), stem_out(path), vec![path.clone()])
    } else if let Some(input) = &args.frames {
        let paths = frames::list_frames(input)?;
        let name = Path::new(input.trim_end_matches('/'))
            .file_name()
            .map_or("frames".into(), |n| n.to_string_lossy().into_owned());
        let source = MarkerSource {
            paths: paths.clone(),
            next: 0,
            size: None,
            tracking: frames::MarkerTracking::new(&face, &features, &camera),
            skip_bad_frames: args.skip_bad_frames,
            skipped: Vec::new(),
            current: None,
        };
        // The folder itself, so that an output that is the folder is named as such.
        let mut inputs = paths;
        if Path::new(input).is_dir() {
            inputs.insert(0, PathBuf::from(input));
        }
        (Source::Markers(Box::new(source)), input.clone(), PathBuf::from("out").join(name), inputs)
    } else {
        let source = muscle_face::assets::Assets::from_env();
        let track = source.read(muscle_face::assets::REAL_TRACK)?;
        eprintln!("no input given: using the shipped real landmark track {}", track.name);
        let limits = ReadLimits { image_size_px: Some([640, 360]), ..limits };
        let name = PathBuf::from(&track.name);
        let reader = Box::new(std::io::Cursor::new(track.bytes));
        (
            Source::Tracks(TracksReader::from_reader(&name, reader, limits)?),
            track.name.clone(),
            PathBuf::from("out/real-smile"),
            source.path(muscle_face::assets::REAL_TRACK).into_iter().collect(),
        )
    };
    let out_dir = args.out.clone().unwrap_or(default_out);
    let input_paths: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let staging = Staging::new(&out_dir, &input_paths, args.force, muscle_face::output::ESTIMATE_SCHEMA)?;
    let backend = gpu::Backend::resolve(request, |notice| eprintln!("notice: {notice}"))?;
    let solver = tissue::Solver::new(face.tissue.clone(), backend);

    // Frames before the neutral one are read past; the neutral frame starts the sequence.
    let mut skipped = Vec::new();
    let neutral = loop {
        match source.next()? {
            Some(frame) if frame.frame == args.neutral => break frame,
            Some(frame) if frame.frame < args.neutral => skipped.push(frame),
            Some(frame) => bail!(
                "{input_name}: the neutral frame {} is absent (the {} frame is {}); give the frame that shows the neutral face with --neutral",
                args.neutral,
                if skipped.is_empty() { "first" } else { "next" },
                frame.frame
            ),
            None => bail!("{input_name}: no frame {} (the neutral frame) in the input", args.neutral),
        }
    };
    if let Some(reason) = &neutral.missing_reason {
        bail!("{input_name}: the neutral frame {} has no points: {reason}", neutral.frame);
    }
    let smoothing = args.smooth.then(OneEuroParams::default);
    let model = Model { face: &face, features: &features, estimator: &estimator, camera: &camera };
    let mut sequence = Sequence::start(model, solver, neutral.frame, &neutral.points_px, smoothing)
        .with_context(|| format!("{input_name}: fitting the face to the neutral frame"))?;
    if args.network_only {
        sequence = sequence.network_only();
    }

    let mut outputs = Outputs {
        muscles: staging.create("muscles.csv")?,
        tracked: staging.create("tracked.csv")?,
        regenerated: staging.create("regenerated.csv")?,
        muscle_columns: face.layout.muscles.len() + 1,
        missing_rows: args.missing,
    };
    outputs.muscles.write_all(tracks::muscle_csv_header(&face).as_bytes())?;
    outputs.tracked.write_all(tracks::TRACKS_CSV_HEADER.as_bytes())?;
    outputs.regenerated.write_all(tracks::TRACKS_CSV_HEADER.as_bytes())?;

    // A bar with the time left when the frame count is known (the neutral frame is in hand),
    // a spinner for a streamed tracks file.
    let progress = match source.remaining() {
        Some(left) => indicatif::ProgressBar::new(left as u64 + 1).with_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {per_sec} {eta} left {msg}")
                .expect("valid template"),
        ),
        None => indicatif::ProgressBar::new_spinner().with_style(
            indicatif::ProgressStyle::with_template("{spinner} {pos} frames {per_sec} {msg}").expect("valid template"),
        ),
    };
    let mut rows: Vec<(usize, f32, usize, u32)> = Vec::new();
    let mut missing = MissingFrames::default();
    let solve_started = Instant::now();
    // Image input paints the regenerated face textured with the neutral frame.
    let painter = source.image().filter(|_| !args.no_frames).map(|neutral| Painter {
        texture: neutral.image.clone(),
        scale: neutral.scale,
        depth: face.tissue.surface.positions_cm.iter().map(|p| p[2]).collect(),
        texture_px: sequence.neutral_image_px().iter().map(|p| p.map(|p| p * neutral.scale)).collect(),
        triangles: &face.tissue.surface.triangles,
    });
    let write_frames = painter.is_some();
    if write_frames {
        staging.create_dir("frames")?;
    }
    let mut pending = Some(neutral);
    let mut previous_frame: Option<usize> = None;
    // Frames are estimated FRAMES_PER_BATCH at a time, so their settles share the threads.
    let mut batch: Vec<(FramePoints, Option<frames::WorkingFrame>)> = Vec::with_capacity(FRAMES_PER_BATCH);
    loop {
        muscle_face::output::stop_if_interrupted(&out_dir)?;
        let next = match pending.take() {
            Some(f) => Some(f),
            None => source.next()?,
        };
        let finished = next.is_none();
        // A frame without enough points is not estimated: the batch before it is, then the
        // frame is written as missing, and estimation goes on from the last estimated frame.
        let (mut gap, mut not_estimated, mut estimated) = (None, None, None);
        if let Some(frame) = next {
            if let Some(p) = previous_frame {
                if frame.frame <= p {
                    bail!("{input_name}: frame {} comes after frame {p}", frame.frame);
                }
                if frame.frame > p + 1 {
                    gap = Some((p + 1, frame.frame - 1, "absent from the input".to_string(), None));
                }
            }
            previous_frame = Some(frame.frame);
            let coverage = sequence.coverage(&frame.points_px);
            let reason = frame.missing_reason.clone().or_else(|| {
                (!coverage.is_enough()).then(|| {
                    format!(
                        "{} of the {} feature points measured or interpolated, at least {} needed",
                        coverage.covered,
                        coverage.needed,
                        coverage.least_enough()
                    )
                })
            });
            match reason {
                Some(reason) => not_estimated = Some((frame.frame, frame.frame, reason, Some(frame))),
                None => estimated = Some(frame),
            }
        }
        if batch.len() == FRAMES_PER_BATCH || gap.is_some() || not_estimated.is_some() || finished {
            estimate_batch(
                &mut batch,
                &mut sequence,
                &mut outputs,
                &staging,
                painter.as_ref(),
                &args,
                &input_name,
                &mut rows,
                &progress,
            )?;
            write_gap(&mut outputs, &mut missing, gap, &progress)?;
            write_gap(&mut outputs, &mut missing, not_estimated, &progress)?;
        }
        if let Some(frame) = estimated {
            let image = if write_frames { source.image().cloned() } else { None };
            batch.push((frame, image));
        }
        if finished {
            break;
        }
    }
    progress.finish_and_clear();
    let solve_s = solve_started.elapsed().as_secs_f64();
    outputs.muscles.finish()?;
    outputs.tracked.finish()?;
    outputs.regenerated.finish()?;

    if rows.is_empty() {
        bail!("{input_name}: no frame had enough points to be estimated ({} frames without)", missing.count);
    }
    let mean_error = rows.iter().map(|r| r.1).sum::<f32>() / rows.len() as f32;
    let fit = sequence.fit();
    let (skipped_frames, reacquisitions) = match &source {
        Source::Markers(m) => (m.skipped.clone(), m.tracking.reacquisitions),
        _ => (Vec::new(), 0),
    };
    let report = serde_json::json!({
        "schema": muscle_face::output::ESTIMATE_SCHEMA,
        "input": input_name,
        "frames": rows.len(),
        "neutral_frame": args.neutral,
        "frames_before_neutral_ignored": skipped.len(),
        "backend": sequence.backend_name(),
        "neutral_fit": {
            "points": fit.points,
            "missing_feature_points": fit.missing_feature_points,
            "interpolated_feature_points": fit.interpolated_feature_points,
            "similarity_residual_px": fit.similarity_residual_px,
            "affine_residual_px": fit.affine_residual_px,
        },
        "mean_feature_point_error_px": mean_error,
        "per_frame": rows.iter().map(|r| serde_json::json!({"frame": r.0, "feature_point_error_px": r.1, "feature_points_seen": r.2, "solver_steps": r.3})).collect::<Vec<_>>(),
        "frames_missing": missing.count,
        "missing_frames": missing.json(),
        "missing_rows": match args.missing { MissingRows::Omit => "omitted", MissingRows::Mark => "marked" },
        "marker_reacquisitions": reacquisitions,
        "seconds": {"total": started.elapsed().as_secs_f64(), "frames": solve_s},
        "frames_per_second": rows.len() as f64 / solve_s.max(1e-9),
        "smoothing": args.smooth,
        "refined": !args.network_only,
        "skipped_frames": skipped_frames,
    });
    staging.write("report.json", serde_json::to_string_pretty(&report)?.as_bytes())?;
    muscle_face::output::stop_if_interrupted(&out_dir)?;
    staging.commit()?;

    println!("input: {input_name} ({} frames estimated, neutral frame {})", rows.len(), args.neutral);
    println!(
        "neutral fit on {} points: residual {:.2} px after pose and scale, {:.2} px after the face's proportions",
        fit.points, fit.similarity_residual_px, fit.affine_residual_px
    );
    println!();
    println!("| frame | feature-point error (px) | points | solver steps |");
    println!("|---|---|---|---|");
    let stride = if args.all_rows { 1 } else { rows.len().div_ceil(40).max(1) };
    for row in rows.iter().step_by(stride) {
        println!("| {} | {:.2} | {} | {} |", row.0, row.1, row.2, row.3);
    }
    println!("| mean | {mean_error:.2} | | |");
    println!();
    if missing.count > 0 {
        eprintln!(
            "warning: {} frames were not estimated ({} in muscles.csv; report.json lists them under missing_frames):",
            missing.count,
            match args.missing {
                MissingRows::Omit => "their rows are left out",
                MissingRows::Mark => "their rows are marked with empty values",
            }
        );
        for (first, last, reason) in missing.runs.iter().take(5) {
            let frames = if first == last { format!("frame {first}") } else { format!("frames {first}–{last}") };
            eprintln!("  {frames}: {reason}");
        }
        if missing.runs.len() > 5 {
            eprintln!("  … and {} more runs", missing.runs.len() - 5);
        }
    }
    println!(
        "{} frames in {:.2} s ({:.0} frames/s, backend {})",
        rows.len(),
        solve_s,
        rows.len() as f64 / solve_s.max(1e-9),
        sequence.backend_name()
    );
    let frames_note = if write_frames { ", frames/" } else { "" };
    println!("results in {}/ (muscles.csv, tracked.csv, regenerated.csv, report.json{frames_note})", out_dir.display());
    Ok(())
}

/// Paints the regenerated face textured with the neutral frame, at the frames' working size.
struct Painter<'a> {
    texture: image::RgbImage,
    /// Working pixels per original pixel.
    scale: f32,
    depth: Vec<f32>,
    /// Where each vertex lies on the neutral frame (working px).
    texture_px: Vec<Option<glam::Vec2>>,
    triangles: &'a [[u32; 3]],
}

impl Painter<'_> {
    /// The regenerated frame (painted over the input, so what the face does not cover is the
    /// scene as it is now) and the input beside it, as PNG files.
    /// `regenerated_px` in the original frame's pixels.
    fn paint(&self, input: &image::RgbImage, regenerated_px: &[Option<glam::Vec2>]) -> Result<(Vec<u8>, Vec<u8>)> {
        let regenerated_px: Vec<Option<glam::Vec2>> =
            regenerated_px.iter().map(|p| p.map(|p| p * self.scale)).collect();
        let mut canvas = input.clone();
        frames::paint_face(&mut canvas, &self.texture, self.triangles, &self.depth, &self.texture_px, &regenerated_px);
        let mut side = image::RgbImage::new(2 * input.width(), input.height());
        image::imageops::replace(&mut side, input, 0, 0);
        image::imageops::replace(&mut side, &canvas, input.width() as i64, 0);
        Ok((fast_png(&canvas)?, fast_png(&side)?))
    }
}

/// Writes the frames `gap` names as not estimated.
fn write_gap(
    outputs: &mut Outputs,
    missing: &mut MissingFrames,
    gap: Option<(usize, usize, String, Option<FramePoints>)>,
    progress: &indicatif::ProgressBar,
) -> Result<()> {
    let Some((first, last, reason, points)) = gap else { return Ok(()) };
    let none = FramePoints::default();
    for frame in first..=last {
        outputs.write_missing(frame, points.as_ref().unwrap_or(&none))?;
    }
    if points.is_some() {
        progress.inc(1);
    }
    missing.add(first, last, reason);
    Ok(())
}

/// Estimates the frames of `batch` (emptying it) and writes their rows and regenerated frames.
#[allow(clippy::too_many_arguments)]
fn estimate_batch(
    batch: &mut Vec<(FramePoints, Option<frames::WorkingFrame>)>,
    sequence: &mut Sequence,
    outputs: &mut Outputs,
    staging: &Staging,
    painter: Option<&Painter>,
    args: &Args,
    input_name: &str,
    rows: &mut Vec<(usize, f32, usize, u32)>,
    progress: &indicatif::ProgressBar,
) -> Result<()> {
    if batch.is_empty() {
        return Ok(());
    }
    let results = {
        let inputs: Vec<FrameInput> = batch
            .iter()
            .map(|(f, _)| FrameInput { frame: f.frame, points: &f.points_px, time_s: f.frame as f32 / args.fps })
            .collect();
        sequence.frames(&inputs).with_context(|| input_name.to_string())?
    };
    // Each frame's rows are made, and its images painted and written, in parallel; the rows
    // are then written in order.
    let rows_made = batch
        .par_drain(..)
        .zip(results.par_iter())
        .map(|((frame, input_image), result)| -> Result<FrameOutput> {
            if let (Some(painter), Some(input)) = (painter, &input_image) {
                let (regenerated_png, side_by_side_png) = painter.paint(&input.image, &result.regenerated_px)?;
                staging.write(&format!("frames/regenerated_{:04}.png", result.frame), &regenerated_png)?;
                staging.write(&format!("frames/side_by_side_{:04}.png", result.frame), &side_by_side_png)?;
            }
            let tracked = frame.points_px.iter().map(|(&v, &p)| (v, Some(p)));
            let regenerated = (0u32..).zip(result.regenerated_px.iter().map(|p| p.map(|p| p.to_array())));
            Ok(FrameOutput {
                muscles_row: tracks::muscle_csv_row(frame.frame, &result.muscles),
                tracked_rows: tracks::tracks_csv_rows(frame.frame, tracked),
                regenerated_rows: tracks::tracks_csv_rows(frame.frame, regenerated),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    for (output, result) in rows_made.into_iter().zip(&results) {
        outputs.muscles.write_all(output.muscles_row.as_bytes())?;
        outputs.tracked.write_all(output.tracked_rows.as_bytes())?;
        outputs.regenerated.write_all(output.regenerated_rows.as_bytes())?;
        rows.push((result.frame, result.feature_error_px, result.feature_points_seen, result.solver_steps));
        progress.inc(1);
    }
    Ok(())
}

fn stem_out(path: &Path) -> PathBuf {
    PathBuf::from("out").join(path.file_stem().map_or("estimate".into(), |s| s.to_string_lossy().into_owned()))
}

/// A regenerated frame as PNG, quickly (a run writes many).
fn fast_png(image: &image::RgbImage) -> Result<Vec<u8>> {
    let colour = image::ExtendedColorType::Rgb8;
    Ok(muscle_face::output::png_bytes(
        image.as_raw(),
        image.width(),
        image.height(),
        colour,
        muscle_face::output::PngEffort::Fast,
    )?)
}
